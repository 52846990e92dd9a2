"""./scripts/bench datasets: the wall time to load every episode of a local Minari dataset as
numpy arrays, mjil (`mjil.load_paths("minari:<id>")`: the Rust reader through the bridge's h5py,
every check included) against Minari's own `minari.load_dataset(id)` + `iterate_episodes()`,
in this process, 3 alternating rounds, the best of each.

Usage: python minari_load.py DATASET_ID  (MINARI_DATASETS_PATH names the root)"""
import sys
import time

import minari
import numpy as np

import mjil

dataset_id = sys.argv[1]


def with_mjil():
    paths = mjil.load_paths(f"minari:{dataset_id}")
    return sum(len(p["reward"]) for p in paths), len(paths)


def with_minari():
    ds = minari.load_dataset(dataset_id)
    steps = episodes = 0
    for ep in ds.iterate_episodes():
        steps += len(ep.rewards)
        episodes += 1
    return steps, episodes


best = {"mjil": np.inf, "minari": np.inf}
for _ in range(3):
    for name, load in (("mjil", with_mjil), ("minari", with_minari)):
        start = time.perf_counter()
        steps, episodes = load()
        best[name] = min(best[name], time.perf_counter() - start)
print(f"{steps} transitions in {episodes} episodes: mjil {best['mjil']:.2f} s, "
      f"minari {best['minari']:.2f} s: {best['minari'] / best['mjil']:.2f}x")
