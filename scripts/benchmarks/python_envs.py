"""`./scripts/bench python`: env steps/s seen from Python, float32 actions drawn uniformly
before timing, best of 3 rounds. Every contender runs in a fresh process of its own: importing
the `mujoco` Python package (which Gymnasium's MuJoCo envs do) slows MuJoCo's stepping in that
process by about 13%, and mjil does not import it.

single: mjil.make(ID) vs gymnasium.make(ID) on the same actions and seeds (so the same
trajectories: the envs are exact), episodes reset as they end, and the Python cost of a step:
mjil.make's time per step call minus the Rust env's own (`mjil bench single`, the same actions
and seeds, steps only in both; it holds Gymnasium's three wrappers and the Python-Rust
crossing).
vector: mjil's vector env vs the Rust VecEnv stepping the same float32 actions from the same
seeds (`mjil bench vec --actions`), Gymnasium's SyncVectorEnv and AsyncVectorEnv (the same
trajectories too) and EnvPool's envpool.make_gymnasium (its own reset noise: other
trajectories), at the same env counts and threads (AsyncVectorEnv runs one process per env
whatever the thread count: its column is the same at 1 and 2 threads).
Usage: python scripts/benchmarks/python_envs.py MJIL_BIN STEPS [single]  (prints Markdown tables;
`single` only the single-env one)"""
import json
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np

IDS = ["Ant-v4", "Hopper-v4"]
ACT_DIM = {"Ant-v4": 8, "Hopper-v4": 3}


def actions(shape, seed=0):
    # Ant's and Hopper's action spaces are [-1, 1] in every dimension.
    return np.random.default_rng(seed).uniform(-1.0, 1.0, shape).astype(np.float32)


def worker(kind, env_id, n, threads, steps):
    """Runs in its own process; prints one JSON line."""
    warnings.filterwarnings("ignore")
    import gymnasium as gym
    if kind in ("mjil-single", "mjil-vec"):
        import mjil  # noqa: F401
    if kind.endswith("single"):
        env = gym.make(("mjil/" if kind.startswith("mjil") else "") + env_id, max_episode_steps=1000)
        acts = actions((steps, ACT_DIM[env_id]))
        rate, step_us = 0.0, float("inf")
        for _ in range(3):
            env.reset(seed=0)
            seed, step_wall = 1, 0.0
            t0 = time.perf_counter()
            for a in acts:
                s = time.perf_counter()
                _, _, term, trunc, _ = env.step(a)
                step_wall += time.perf_counter() - s
                if term or trunc:
                    env.reset(seed=seed)
                    seed += 1
            rate = max(rate, steps / (time.perf_counter() - t0))
            step_us = min(step_us, step_wall / steps * 1e6)
        print(json.dumps({"rate": rate, "step_us": step_us}))
        return
    acts = actions((max(steps // n, 20), n, ACT_DIM[env_id]))
    if kind == "envpool":
        import envpool
        env = envpool.make_gymnasium(env_id, num_envs=n, num_threads=threads, batch_size=n, seed=0)
        reset = env.reset
    else:
        mode = {"mjil-vec": "vector_entry_point", "sync": "sync", "async": "async"}[kind]
        extra = {"num_threads": threads} if kind == "mjil-vec" else {}
        env = gym.make_vec(("mjil/" if kind == "mjil-vec" else "") + env_id, num_envs=n, vectorization_mode=mode, **extra)
        reset = lambda: env.reset(seed=0)  # noqa: E731
    best = 0.0
    for _ in range(3):
        reset()
        t = time.perf_counter()
        for a in acts:
            env.step(a)
        best = max(best, len(acts) * n / (time.perf_counter() - t))
    env.close()
    print(json.dumps({"rate": best}))


def run(kind, env_id, n, threads, steps):
    out = subprocess.run([sys.executable, __file__, "--worker", kind, env_id, str(n), str(threads), str(steps)],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(mjil_bin, steps, what="all"):
    print("single env, steps/s (resets counted as they come)")
    print("| env | gymnasium.make | mjil.make | ratio | µs per step call, mjil.make | Rust env alone | Python cost |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    tmp = tempfile.mkdtemp()
    for env_id in IDS:
        np.save(f"{tmp}/s.npy", actions((steps, ACT_DIM[env_id])))
        rust = json.loads(subprocess.run([mjil_bin, "bench", "single", "--env", env_id, "--actions", f"{tmp}/s.npy"],
                                         capture_output=True, text=True, check=True).stdout)["rust_step_us"]
        g = run("gym-single", env_id, 1, 1, steps)
        m = run("mjil-single", env_id, 1, 1, steps)
        print(f"| {env_id} | {g['rate']:,.0f} | {m['rate']:,.0f} | {m['rate'] / g['rate']:.2f}x | "
              f"{m['step_us']:.2f} | {rust:.2f} | {m['step_us'] - rust:.2f} |")
    if what == "single":
        return
    print()
    print("vector envs, env steps/s")
    print("| env | envs | threads | Rust VecEnv | mjil vector | of Rust | SyncVectorEnv | AsyncVectorEnv | EnvPool 1.2.5 | mjil / EnvPool |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for env_id in IDS:
        for n in (8, 64):
            np.save(f"{tmp}/a.npy", actions((max(steps // n, 20), n, ACT_DIM[env_id])))
            own = {}
            for line in subprocess.run([mjil_bin, "bench", "vec", "--env", env_id, "--threads", "1,2", "--actions",
                                        f"{tmp}/a.npy"], capture_output=True, text=True, check=True).stdout.splitlines():
                d = json.loads(line)
                own[d["threads"]] = d["rust_vec_steps_per_s"]
            sync = run("sync", env_id, n, 1, steps)["rate"]
            asy = run("async", env_id, n, 1, steps)["rate"]
            for threads in (1, 2):
                ours = run("mjil-vec", env_id, n, threads, steps)["rate"]
                ep = run("envpool", env_id, n, threads, steps)["rate"]
                r = own[threads]
                print(f"| {env_id} | {n} | {threads} | {r:,.0f} | {ours:,.0f} | {ours / r:.2f} | {sync:,.0f} | "
                      f"{asy:,.0f} | {ep:,.0f} | {ours / ep:.2f}x |")


if __name__ == "__main__":
    if sys.argv[1] == "--worker":
        worker(sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5]), int(sys.argv[6]))
    else:
        main(sys.argv[1], int(sys.argv[2]), *sys.argv[3:4])
