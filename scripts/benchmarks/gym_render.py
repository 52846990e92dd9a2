"""Gymnasium anchor for `./scripts/bench render`: frames/s of
gymnasium.make(ID, render_mode="rgb_array", width=250, height=250) stepping with uniform random
actions and calling env.render() each step, the way CS285 records its videos. Uses the
backend in MUJOCO_GL. Usage: gym_render.py ENV_ID FRAMES -> one JSON line."""
import json
import sys
import time
import warnings

import gymnasium as gym
import numpy as np

env_id, frames = sys.argv[1], int(sys.argv[2])
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    env = gym.make(env_id, render_mode="rgb_array", width=250, height=250)
env.reset(seed=0)
env.render()  # the GL context is made at the first frame: not counted
rng = np.random.default_rng(0)
t = time.perf_counter()
for _ in range(frames):
    _, _, term, trunc, _ = env.step(rng.uniform(env.action_space.low, env.action_space.high))
    env.render()
    if term or trunc:
        env.reset()
dt = time.perf_counter() - t
env.close()  # before exit: EGL contexts freed at interpreter teardown print tracebacks
print(json.dumps({"env": env_id, "frames": frames, "gymnasium_frames_per_s": frames / dt}))
