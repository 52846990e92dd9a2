"""`./scripts/bench python`: env steps/s seen from Python, uniform random float32 actions
(drawn before timing), episodes reset as they end, best of 3 rounds.

single: mjil.make(ID) vs gymnasium.make(ID), and the Python cost per step (the gymnasium.make
step of mjil minus the Rust env's own step time, which `mjil bench envs` measures).
vector: mjil's vector env vs Gymnasium's SyncVectorEnv and AsyncVectorEnv and EnvPool's
envpool.make_gymnasium, at the same env counts and threads (AsyncVectorEnv runs one process
per env whatever the thread count: its column is the same at 1 and 2 threads).
Usage: python scripts/benchmarks/python_envs.py MJIL_BIN STEPS  (prints a Markdown table)"""
import json
import subprocess
import sys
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


def single_rate(make, env_id):
    env = make(env_id)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.uniform(env.action_space.low, env.action_space.high, (steps, env.action_space.shape[0])).astype(np.float32)

    def run():
        env.reset(seed=0)
        t = time.perf_counter()
        for a in acts:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        return steps / (time.perf_counter() - t)
    return best(run)


def vec_rate(env, n):
    rng = np.random.default_rng(0)
    rounds = max(steps // n, 20)
    low, high = env.single_action_space.low, env.single_action_space.high
    acts = rng.uniform(low, high, (rounds, n, len(low))).astype(np.float32)

    def run():
        env.reset(seed=0)
        t = time.perf_counter()
        for a in acts:
            env.step(a)
        return rounds * n / (time.perf_counter() - t)
    return best(run)


def envpool_rate(env_id, n, threads):
    import envpool
    env = envpool.make_gymnasium(env_id, num_envs=n, num_threads=threads, batch_size=n, seed=0)
    rate = vec_rate_envpool(env, n)
    env.close()
    return rate


def vec_rate_envpool(env, n):
    rng = np.random.default_rng(0)
    rounds = max(steps // n, 20)
    low, high = env.action_space.low, env.action_space.high
    acts = rng.uniform(low, high, (rounds, n, len(low))).astype(np.float32)

    def run():
        env.reset()
        t = time.perf_counter()
        for a in acts:
            env.step(a)
        return rounds * n / (time.perf_counter() - t)
    return best(run)


rust = {}
for line in subprocess.run([mjil_bin, "bench", "envs", "--steps", str(steps), "--json"], capture_output=True,
                           text=True, check=True).stdout.splitlines():
    d = json.loads(line)
    rust[d["env"]] = d["rust_env_steps_per_s"]

print("single env, steps/s")
print("| env | gymnasium.make | mjil.make | ratio | µs/step mjil.make | µs/step Rust env | Python cost µs/step |")
print("|---|---:|---:|---:|---:|---:|---:|")
for env_id in IDS:
    g = single_rate(gym.make, env_id)
    m = single_rate(mjil.make, env_id)
    over = 1e6 / m - 1e6 / rust[env_id]
    print(f"| {env_id} | {g:,.0f} | {m:,.0f} | {m / g:.2f}x | {1e6 / m:.2f} | {1e6 / rust[env_id]:.2f} | {over:.2f} |")

print()
print("vector envs, env steps/s")
print("| env | envs | threads | Rust VecEnv | mjil vector | of Rust | SyncVectorEnv | AsyncVectorEnv | EnvPool 1.2.5 | mjil / EnvPool |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for env_id in IDS:
    own = {}
    for line in subprocess.run([mjil_bin, "bench", "vec", "--env", env_id, "--num_envs", "8,64", "--threads", "1,2",
                                "--steps", str(steps), ], capture_output=True, text=True, check=True).stdout.splitlines():
        d = json.loads(line)
        own[(d["num_envs"], d["threads"])] = d["rust_vec_steps_per_s"]
    for n in (8, 64):
        sync = vec_rate(gym.make_vec(env_id, num_envs=n, vectorization_mode="sync"), n)
        asy_env = gym.make_vec(env_id, num_envs=n, vectorization_mode="async")
        asy = vec_rate(asy_env, n)
        asy_env.close()
        for threads in (1, 2):
            ours = vec_rate(gym.make_vec("mjil/" + env_id, num_envs=n, vectorization_mode="vector_entry_point",
                                         num_threads=threads), n)
            ep = envpool_rate(env_id, n, threads)
            r = own[(n, threads)]
            print(f"| {env_id} | {n} | {threads} | {r:,.0f} | {ours:,.0f} | {ours / r:.2f} | {sync:,.0f} | {asy:,.0f} | "
                  f"{ep:,.0f} | {ours / ep:.2f}x |")
