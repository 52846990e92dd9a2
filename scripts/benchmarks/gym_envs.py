"""Gymnasium anchor for `./scripts/bench envs`: env steps/s of gymnasium.make(ID) with uniform
random actions (resets counted as they come), for every id in RUST.jsonl (`mjil bench envs
--json`'s lines), printed beside mjil's as one markdown table.

Usage: python scripts/benchmarks/gym_envs.py RUST.jsonl STEPS"""
import json
import sys
import time

import gymnasium as gym
import numpy as np

rust = [json.loads(line) for line in open(sys.argv[1]) if line.startswith("{")]
steps = int(sys.argv[2])
print("| env | obs | act | max_episode_steps | mjil env/s | mj_step/s | mjil / mj_step "
      "| VecEnv 8 envs, 1 / 2 threads | gymnasium.make/s | mjil / Gymnasium |")
print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for r in rust:
    env = gym.make(r["env"], max_episode_steps=10**9)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    acts = rng.uniform(low, high, size=(steps, len(low)))
    t = time.perf_counter()
    for a in acts:
        _, _, term, _, _ = env.step(a)
        if term:
            env.reset()
    gym_rate = steps / (time.perf_counter() - t)
    env.close()
    ours, floor = r["rust_env_steps_per_s"], r["mj_step_floor_per_s"]
    print(f"| {r['env']} | {r['obs_dim']} | {r['act_dim']} | {r['max_episode_steps']} | {ours:,.0f} "
          f"| {floor:,.0f} | {ours / floor:.2f} | {r['vec_1_thread']:,.0f} / {r['vec_2_threads']:,.0f} "
          f"| {gym_rate:,.0f} | {ours / gym_rate:.1f}x |")
