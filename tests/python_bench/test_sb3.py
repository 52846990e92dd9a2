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
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=64, seed=0, device="cpu", verbose=0)
    model.set_logger(configure(str(folder), ["csv"]))
    # Two rollouts of 256 steps (Hopper's episodes end in each) and the update between them
    # (the update's 40 minibatches decide the second rollout).
    model.learn(total_timesteps=512)
    rows = list(csv.DictReader(open(folder / "progress.csv")))
    params = torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy()
    return rows, params


def test_ppo_on_mjil_hopper_logs_what_it_logs_on_gymnasiums(tmp_path):
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        theirs, p_theirs = ppo_log("Hopper-v4", tmp_path / "gym")
        ours, p_ours = ppo_log("mjil/Hopper-v4", tmp_path / "mjil")
    assert len(ours) == len(theirs) == 2
    for i, (a, b) in enumerate(zip(theirs, ours)):
        keys = [k for k in a if not k.startswith("time/")]  # wall-clock columns
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}, f"iteration {i}"
    assert any(float(r["rollout/ep_rew_mean"] or 0) > 0 for r in ours)
    assert np.array_equal(p_theirs, p_ours)


def ppo_run(venv, folder):
    torch.set_num_threads(1)
    model = PPO("MlpPolicy", venv, n_steps=512, batch_size=64, seed=0, device="cpu", verbose=0)
    model.set_logger(configure(str(folder), ["csv"]))
    model.learn(total_timesteps=4096)
    rows = list(csv.DictReader(open(folder / "progress.csv")))
    params = torch.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy()
    return rows, params


def test_ppo_on_mjil_sb3_make_vec_env_equals_sb3s_make_vec_env_of_gymnasiums_env(tmp_path):
    # Hopper's episodes end early (terminations) and by the 1000-step limit within 4096 steps
    # of 4 envs: both resets, the terminal observations and the bootstrap on truncation count.
    import mjil.sb3

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        theirs, p_theirs = ppo_run(make_vec_env("Hopper-v4", n_envs=4, seed=3), tmp_path / "sb3")
    ours_env = mjil.sb3.make_vec_env("Hopper-v4", n_envs=4, seed=3, vec_env_kwargs={"num_threads": 2})
    assert ours_env.env_is_wrapped(__import__("stable_baselines3").common.monitor.Monitor) == [True] * 4
    assert ours_env.get_attr("render_mode") == [None] * 4
    ours, p_ours = ppo_run(ours_env, tmp_path / "mjil")
    assert len(ours) == len(theirs) == 2
    for i, (a, b) in enumerate(zip(theirs, ours)):
        keys = [k for k in a if not k.startswith("time/")]
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}, f"iteration {i}"
    assert any(float(r["rollout/ep_rew_mean"] or 0) > 0 for r in ours)
    assert np.array_equal(p_theirs, p_ours)


def test_mjil_sb3_make_vec_env_steps_as_sb3s_dummy_vec_env():
    import mjil.sb3

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        theirs = make_vec_env("Hopper-v4", n_envs=2, seed=7)
    ours = mjil.sb3.make_vec_env("mjil/Hopper-v4", n_envs=2, seed=7)
    assert np.array_equal(theirs.reset(), ours.reset())
    rng = np.random.default_rng(0)
    ends = 0
    for _ in range(300):
        a = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        o1, r1, d1, i1 = theirs.step(a)
        o2, r2, d2, i2 = ours.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and r2.dtype == np.float32
        assert np.array_equal(d1, d2)
        for x, y in zip(i1, i2):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
            if "terminal_observation" in x:
                ends += 1
                assert np.array_equal(x["terminal_observation"], y["terminal_observation"])
                assert (x["episode"]["r"], x["episode"]["l"]) == (y["episode"]["r"], y["episode"]["l"])
            for k in x:
                if k not in ("episode", "terminal_observation"):
                    assert x[k] == y[k], k
    assert ends > 2
    # env_method("reset") on one env, as SB3's DummyVecEnv of Monitor-wrapped envs does it.
    want, got = theirs.env_method("reset", indices=[1]), ours.env_method("reset", indices=[1])
    assert np.array_equal(want[0][0], got[0][0]) and want[0][1] == got[0][1]
    for a, b in zip(theirs.env_method("state_vector"), ours.env_method("state_vector")):
        assert np.array_equal(a, b)
    for _ in range(120):
        a = rng.uniform(-1, 1, (2, 3)).astype(np.float32)
        o1, r1, d1, i1 = theirs.step(a)
        o2, r2, d2, i2 = ours.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        for x, y in zip(i1, i2):
            if "episode" in x:
                assert (x["episode"]["r"], x["episode"]["l"]) == (y["episode"]["r"], y["episode"]["l"])


def test_mjil_sb3_make_vec_env_takes_sb3s_per_env_arguments_as_sb3_does(tmp_path):
    """wrapper_class, monitor_dir, start_index and SubprocVecEnv: SB3's own make_vec_env over
    mjil's envs, stepping as the same call over Gymnasium's."""
    import mjil.sb3
    from gymnasium.wrappers import ClipAction
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # Forked workers: a spawned one imports torch again (seconds each).
    kwargs = dict(n_envs=2, seed=7, start_index=3, wrapper_class=ClipAction, vec_env_cls=SubprocVecEnv,
                  vec_env_kwargs={"start_method": "fork"})
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*out of date.*")
        theirs = make_vec_env("Hopper-v4", monitor_dir=str(tmp_path / "theirs"), **kwargs)
    ours = mjil.sb3.make_vec_env("Hopper-v4", monitor_dir=str(tmp_path / "ours"), **kwargs)
    assert isinstance(ours, SubprocVecEnv)
    assert np.array_equal(theirs.reset(), ours.reset())
    rng = np.random.default_rng(0)
    for _ in range(60):
        a = rng.uniform(-2, 2, (2, 3)).astype(np.float32)  # ClipAction clips them
        o1, r1, d1, _ = theirs.step(a)
        o2, r2, d2, _ = ours.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
    assert ours.env_is_wrapped(ClipAction) == [True, True]
    theirs.close()
    ours.close()
    # Monitor's files, one per index from start_index, as SB3 names them.
    assert sorted(p.name for p in (tmp_path / "ours").iterdir()) == ["3.monitor.csv", "4.monitor.csv"]
    with pytest.raises(TypeError, match="num_threads is for mjil's Rust vector env"):
        mjil.sb3.make_vec_env("Hopper-v4", start_index=1, vec_env_kwargs={"num_threads": 2})
