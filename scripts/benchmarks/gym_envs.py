"""Gymnasium anchor for `./scripts/bench envs`: env steps/s of gymnasium.make(ID) with uniform
random actions (resets counted as they come). Prints one JSON line per env."""
import json
import sys
import time

import gymnasium as gym
import numpy as np

steps = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
for env_id in ["Ant-v4", "HalfCheetah-v4", "Hopper-v4", "Walker2d-v4"]:
    env = gym.make(env_id, max_episode_steps=10**9)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = env.action_space.low.astype(np.float64), env.action_space.high.astype(np.float64)
    acts = rng.uniform(low, high, size=(steps, len(low)))
    t = time.perf_counter()
    for a in acts:
        _, _, term, _, _ = env.step(a)
        if term:
            env.reset()
    print(json.dumps({"env": env_id, "gymnasium_steps_per_s": steps / (time.perf_counter() - t)}))
