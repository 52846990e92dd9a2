"""Reference side of the seed-for-seed reset test: Gymnasium's observations after
`reset(seed=s)` and three further unseeded resets, for seeds 0..N-1, of each id given
(one interpreter for all of them: its start and Gymnasium's import are most of the time).

Usage: python tests/gym_resets.py N OUT_DIR ENV_ID...  -> OUT_DIR/<ENV_ID>.npz, `obs`
[N, 4, obs_dim] float64
"""
import os
import sys

import gymnasium as gym
import numpy as np

n, out_dir, env_ids = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
for env_id in env_ids:
    env = gym.make(env_id)
    obs = []
    for s in range(n):
        row = [env.reset(seed=s)[0]]
        for _ in range(3):
            row.append(env.reset()[0])
        obs.append(row)
    np.savez(os.path.join(out_dir, f"{env_id}.npz"), obs=np.array(obs, dtype=np.float64))
    env.close()
