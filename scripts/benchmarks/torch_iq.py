"""IQ-Learn's update in PyTorch, timed: the anchor of `./scripts/bench il`. The update is
scripts/make_golden_iq.py's (a port of the authors' `iq_update` on SAC's networks, the one
mjil's golden test checks), at the authors' MuJoCo sizes on Hopper-v4 (11 observations,
3 actions, 256-256 networks, 256 policy and 256 expert rows), on a fixed random batch with
fresh draws each update, on THREADS threads; prints JSON: seconds per update for each loss.

usage: torch_iq.py THREADS UPDATES
"""
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from make_golden_iq import Learner  # noqa: E402

OB, AC, H, B = 11, 3, 256, 256


def seconds_per_update(loss_kind, updates):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    learner = Learner(OB, AC, H, np.ones(AC, dtype=np.float32), np.zeros(AC, dtype=np.float32))
    n = 2 * B
    t = lambda *shape: torch.tensor(rng.uniform(-1, 1, size=shape).astype(np.float32))
    obs, next_obs, action = t(n, OB), t(n, OB), t(n, AC)
    done = torch.zeros(n, 1)
    sizes = {"eps_v": n, "eps_next": n, "eps_v0": B, "eps_pi": n}
    eps = lambda k: torch.randn(sizes[k], AC)
    for _ in range(20):
        learner.update(loss_kind, obs, next_obs, action, done, eps)
    start = time.perf_counter()
    for _ in range(updates):
        learner.update(loss_kind, obs, next_obs, action, done, eps)
    return (time.perf_counter() - start) / updates


def main():
    threads, updates = int(sys.argv[1]), int(sys.argv[2])
    torch.set_num_threads(threads)
    out = {k: seconds_per_update(k, updates) for k in ("v0", "value")}
    out.update(threads=torch.get_num_threads(), torch=torch.__version__)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
