"""Reference side of the seed-for-seed reset test: Gymnasium's observations after
`reset(seed=s)` and three further unseeded resets, for seeds 0..N-1.

Usage: python tests/gym_resets.py ENV_ID N OUT.npz  -> `obs` [N, 4, obs_dim] float64
"""
import sys

import gymnasium as gym
import numpy as np

env_id, n, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
env = gym.make(env_id)
obs = []
for s in range(n):
    row = [env.reset(seed=s)[0]]
    for _ in range(3):
        row.append(env.reset()[0])
    obs.append(row)
np.savez(out, obs=np.array(obs, dtype=np.float64))
