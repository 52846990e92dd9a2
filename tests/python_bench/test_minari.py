"""Minari 0.5.4 (in .venv-bench, with jax for its DataCollector) and mjil's Minari datasets: a
dataset written by Minari's own DataCollector on Gymnasium's Hopper-v4 trains BC in mjil to the
metrics.csv of the same episodes given as a CS285 pickle, and `mjil collect --format minari`
writes a dataset that minari.load_dataset reads with the arrays of the same collect's pickle,
whose env comes back with recover_environment() and whose scores normalize."""

import csv
import os
import pickle
import subprocess
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import mjil

minari = pytest.importorskip("minari")
ROOT = Path(__file__).resolve().parents[2]
EXPERT = ROOT / "experts" / "Hopper-v4.safetensors"
BIN = Path(os.environ.get("MJIL_BIN_DIR", ROOT / "target" / "debug"))


def metrics(logdir):
    rows = list(csv.DictReader(open(Path(logdir) / "metrics.csv")))
    return [{k: v for k, v in r.items() if k != "TimeSinceStart"} for r in rows]


def bc(data, out):
    args = ["-epf", str(EXPERT), "-ed", data, "-env", "Hopper-v4", "-exp", "minari",
            "--num_agent_train_steps_per_iter", "200", "--eval_batch_size", "1000",
            "--video_log_freq", "-1", "--output_dir", str(out)]
    return mjil.run_hw1(args).logdir


def test_a_datacollector_dataset_trains_bc_as_the_same_episodes_as_a_pickle(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    expert = mjil.load_expert(EXPERT)
    env = minari.DataCollector(gym.make("Hopper-v4"))
    paths = []
    for seed in range(3):  # the expert's episodes, the first cut by a 300-step budget
        obs, _ = env.reset(seed=seed)
        path = {k: [] for k in ("observation", "action", "reward", "next_observation", "terminal")}
        for t in range(1000):
            action = np.asarray(expert(obs[None])[0], dtype=np.float32)
            nxt, r, term, trunc, _ = env.step(action)
            for k, v in zip(path, (obs, action, r, nxt, term or trunc)):
                path[k].append(v)
            obs = nxt
            if term or trunc:
                break
        paths.append({k: np.array(v, dtype=d) for (k, v), d in
                      zip(path.items(), (np.float64, np.float32, np.float64, np.float64, bool))})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Minari's warnings about unset author fields
        env.create_dataset(dataset_id="test/hopper/expert-v0", algorithm_name="mjil expert")
    pkl = tmp_path / "expert_data_Hopper-v4.pkl"
    pickle.dump(paths, open(pkl, "wb"))
    from_minari = bc("minari:test/hopper/expert-v0", tmp_path / "a")
    from_pickle = bc(str(pkl), tmp_path / "b")
    assert metrics(from_minari) == metrics(from_pickle)
    assert float(metrics(from_minari)[0]["Initial_DataCollection_AverageReturn"]) > 3000
    loaded = mjil.load_paths("minari:test/hopper/expert-v0")
    for a, b in zip(loaded, paths):
        for k in ("observation", "action", "reward", "next_observation"):
            assert np.array_equal(a[k], b[k]), k


def test_mjil_collect_writes_what_minari_loads_with_the_pickles_arrays(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    common = [str(BIN / "mjil"), "collect", "--expert_policy_file", str(EXPERT),
              "--env_name", "Hopper-v4", "--num_trajs", "2", "--seed", "4", "--ep_len", "400"]
    pkl = tmp_path / "data.pkl"
    subprocess.run(common + ["--output", str(pkl)], check=True, capture_output=True)
    subprocess.run(common + ["--format", "minari", "--dataset_id", "mjil/hopper/expert-v0",
                             "--author", "A. Student", "--num_episodes_average_score", "5"],
                   check=True, capture_output=True)
    paths = pickle.load(open(pkl, "rb"))
    ds = minari.load_dataset("mjil/hopper/expert-v0")
    episodes = list(ds.iterate_episodes())
    assert ds.total_episodes == 2 and ds.total_steps == sum(len(p["reward"]) for p in paths)
    for ep, p in zip(episodes, paths):
        assert np.array_equal(ep.observations[:-1], p["observation"])
        assert np.array_equal(ep.observations[1:], p["next_observation"])
        assert np.array_equal(ep.actions, p["action"]) and ep.actions.dtype == np.float32
        assert np.array_equal(ep.rewards, p["reward"])
        # The expert stands through the 400-step limit: a truncation, not a termination.
        assert ep.truncations[-1] and not ep.terminations.any()
    assert ds.spec.env_spec.id == "Hopper-v4" and ds.spec.env_spec.max_episode_steps == 400
    recovered = ds.recover_environment()
    assert recovered.spec.id == "Hopper-v4"
    assert ds.storage.metadata["author"] == {"A. Student"}
    score = minari.get_normalized_score(ds, np.array([ds.storage.metadata["ref_max_score"]]))
    assert np.allclose(score, 1.0)
    assert ds.storage.metadata["ref_min_score"] < 100 < ds.storage.metadata["ref_max_score"]
