"""Reference side of the video parity test: Gymnasium's own loop renders its own states.

Usage: MUJOCO_GL=B python tests/gym_render_frames.py ENV_ID SEED WIDTH HEIGHT ACTIONS.npz OUT.npz
       [--camera_name=NAME]
gymnasium.make(ENV_ID, render_mode="rgb_array", width, height[, camera_name]), reset(seed=SEED),
then for each action (ACTIONS.npz's `a`, [T, act_dim]): render, step (CS285's
sample_trajectory order). OUT holds `frames` ([T, H, W, 3] uint8).
"""
import sys
import warnings

import gymnasium as gym
import numpy as np

env_id, seed, width, height, actions, out = sys.argv[1:7]
kwargs = dict(a[2:].split("=", 1) for a in sys.argv[7:])
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    env = gym.make(env_id, render_mode="rgb_array", width=int(width), height=int(height), **kwargs)
env.reset(seed=int(seed))
frames = []
for a in np.load(actions)["a"]:
    frames.append(env.render())
    env.step(a)
np.savez(out, frames=np.stack(frames))
env.close()
