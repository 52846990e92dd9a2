"""`./scripts/bench python`: env steps/s seen from Python, uniform random float32 actions
(drawn before timing), episodes reset as they end, best of 3 rounds.

single: mjil.make(ID) vs gymnasium.make(ID) on the same actions and seeds (so the same
trajectories: the envs are exact), and what a step costs outside MuJoCo's stepping (wall time
minus the env's own thread CPU time inside mj_step, both measured in this process; it holds
Gymnasium's three wrappers, the Python-Rust crossing and the Rust env's own bookkeeping).
vector: mjil's vector env vs the Rust VecEnv stepping the same float32 actions from the same
seeds (`mjil bench vec --actions`), Gymnasium's SyncVectorEnv and AsyncVectorEnv (the same
trajectories too) and EnvPool's envpool.make_gymnasium (its own reset noise: other
trajectories), at the same env counts and threads (AsyncVectorEnv runs one process per env
whatever the thread count: its column is the same at 1 and 2 threads).
Usage: python scripts/benchmarks/python_envs.py MJIL_BIN STEPS  (prints a Markdown table)"""
import json
import subprocess
import sys
import tempfile
import time
import warnings

import gymnasium as gym
import numpy as np

import mjil  # noqa: F401

warnings.filterwarnings("ignore")
mjil_bin, steps = sys.argv[1], int(sys.argv[2])
IDS = ["Ant-v4", "Hopper-v4"]


def best(f, rounds=3):
    return max(f() for _ in range(rounds))


def single_rate(make, env_id, physics=None):
    """(steps/s, µs per step outside mj_step) over the same actions and seeds."""
    env = make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(env.action_space.low, env.action_space.high, (steps, env.action_space.shape[0])).astype(np.float32)

    def run():
        env.reset(seed=0)
        p0 = physics(env) if physics else 0.0
        t = time.perf_counter()
        seed = 1
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset(seed=seed)
                seed += 1
        wall = time.perf_counter() - t
        outside = (wall - (physics(env) - p0)) / steps * 1e6 if physics else float("nan")
        return steps / wall, outside
    return max(run() for _ in range(3))


def vec_actions(env_id, n):
    space = gym.make(env_id).action_space
    rng = np.random.default_rng(0)
    rounds = max(steps // n, 20)
    return rng.uniform(space.low, space.high, (rounds, n, space.shape[0])).astype(np.float32)


def vec_rate(env, n, acts):
    def run():
        env.reset(seed=0)
        t = time.perf_counter()
        for a in acts:
            env.step(a)
        return len(acts) * n / (time.perf_counter() - t)
    return best(run)


def envpool_rate(env_id, n, threads, acts):
    import envpool
    env = envpool.make_gymnasium(env_id, num_envs=n, num_threads=threads, batch_size=n, seed=0)

    def run():
        env.reset()
        t = time.perf_counter()
        for a in acts:
            env.step(a)
        return len(acts) * n / (time.perf_counter() - t)
    rate = best(run)
    env.close()
    return rate


print("single env, steps/s (resets counted as they come)")
print("| env | gymnasium.make | mjil.make | ratio | µs/step mjil.make | of which outside mj_step |")
print("|---|---:|---:|---:|---:|---:|")
for env_id in IDS:
    g, _ = single_rate(gym.make, env_id)
    m, outside = single_rate(mjil.make, env_id, physics=lambda e: e.unwrapped._env.physics_seconds())
    print(f"| {env_id} | {g:,.0f} | {m:,.0f} | {m / g:.2f}x | {1e6 / m:.2f} | {outside:.2f} |")

print()
print("vector envs, env steps/s")
print("| env | envs | threads | Rust VecEnv | mjil vector | of Rust | SyncVectorEnv | AsyncVectorEnv | EnvPool 1.2.5 | mjil / EnvPool |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
tmp = tempfile.mkdtemp()
for env_id in IDS:
    for n in (8, 64):
        acts = vec_actions(env_id, n)
        np.save(f"{tmp}/a.npy", acts)
        own = {}
        for line in subprocess.run([mjil_bin, "bench", "vec", "--env", env_id, "--threads", "1,2", "--actions",
                                    f"{tmp}/a.npy"], capture_output=True, text=True, check=True).stdout.splitlines():
            d = json.loads(line)
            own[(d["num_envs"], d["threads"])] = d["rust_vec_steps_per_s"]
        sync = vec_rate(gym.make_vec(env_id, num_envs=n, vectorization_mode="sync"), n, acts)
        asy_env = gym.make_vec(env_id, num_envs=n, vectorization_mode="async")
        asy = vec_rate(asy_env, n, acts)
        asy_env.close()
        for threads in (1, 2):
            ours = vec_rate(gym.make_vec("mjil/" + env_id, num_envs=n, vectorization_mode="vector_entry_point",
                                         num_threads=threads), n, acts)
            ep = envpool_rate(env_id, n, threads, acts)
            r = own[(n, threads)]
            print(f"| {env_id} | {n} | {threads} | {r:,.0f} | {ours:,.0f} | {ours / r:.2f} | {sync:,.0f} | {asy:,.0f} | "
                  f"{ep:,.0f} | {ours / ep:.2f}x |")
