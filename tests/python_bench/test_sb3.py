"""Stable-Baselines3 2.9.2 (torch 2.15.0, CPU) on mjil's envs, in .venv-bench
(./scripts/test runs it there): SB3's own `check_env`, and PPO through SB3's own vec-env
wrapping giving exactly the logs of the same PPO on Gymnasium's Hopper-v4."""

import csv
import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch

import mjil  # noqa: F401  (registers mjil/<id>)
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure


@pytest.mark.parametrize("env_id", ["Hopper-v4", "Ant-v5"])
def test_sb3_check_env_passes(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(mjil.make(env_id).unwrapped, warn=True)
    ours = sorted({str(w.message) for w in caught if "out of date" not in str(w.message)})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped, warn=True)
    theirs = sorted({str(w.message) for w in caught if "out of date" not in str(w.message)})
    assert [w for w in ours if w not in theirs] == []


def ppo_log(env_id, folder):
    torch.set_num_threads(1)
    venv = make_vec_env(env_id, n_envs=1, seed=0)
    model = PPO("MlpPolicy", venv, n_steps=1024, batch_size=64, seed=0, device="cpu", verbose=0)
    model.set_logger(configure(str(folder), ["csv"]))
    model.learn(total_timesteps=4096)
    rows = list(csv.DictReader(open(folder / "progress.csv")))
    params = torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy()
    return rows, params


def test_ppo_on_mjil_hopper_logs_what_it_logs_on_gymnasiums(tmp_path):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        theirs, p_theirs = ppo_log("Hopper-v4", tmp_path / "gym")
        ours, p_ours = ppo_log("mjil/Hopper-v4", tmp_path / "mjil")
    assert len(ours) == len(theirs) == 4
    for i, (a, b) in enumerate(zip(theirs, ours)):
        keys = [k for k in a if not k.startswith("time/")]  # wall-clock columns
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}, f"iteration {i}"
    assert any(float(r["rollout/ep_rew_mean"] or 0) > 0 for r in ours)
    assert np.array_equal(p_theirs, p_ours)
