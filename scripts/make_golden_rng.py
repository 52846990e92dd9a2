"""Writes tests/golden/rng_numpy.npz: numpy's own draws for the RNG parity test.

Run: .venv/bin/python scripts/make_golden_rng.py   (numpy 2.4.6 from requirements.txt)
For each seed s in 0, 1, 42, 2**32 - 1, 2**63: `uniform_<s>` = the first 10,000 draws of
Generator(PCG64(s)).uniform(-0.1, 0.1) and `normal_<s>` = the first 10,000 of a fresh
Generator(PCG64(s)).standard_normal() (these include ziggurat tail draws, |x| > 3.654), and
`state_<s>` = SeedSequence(s).generate_state(8, uint32) (the 4 uint64 words, low half first).
"""
import os

import numpy as np

SEEDS = [0, 1, 42, 2**32 - 1, 2**63]
out = {}
for s in SEEDS:
    out[f"uniform_{s}"] = np.random.Generator(np.random.PCG64(s)).uniform(-0.1, 0.1, 10000)
    out[f"normal_{s}"] = np.random.Generator(np.random.PCG64(s)).standard_normal(10000)
    out[f"state_{s}"] = np.random.SeedSequence(s).generate_state(8, np.uint32).astype(np.float64)
path = os.path.join(os.path.dirname(__file__), "..", "tests", "golden", "rng_numpy.npz")
np.savez(path, **out)
tails = sum(int((np.abs(out[f"normal_{s}"]) > 3.6541528853610088).sum()) for s in SEEDS)
print(f"wrote {os.path.normpath(path)} ({tails} tail draws) with numpy {np.__version__}")
