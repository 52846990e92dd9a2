"""DAC's update in PyTorch, timed: the anchor of `./scripts/bench il`'s DAC line. The update is
scripts/make_golden_dac.py's (the discriminator's step with its gradient penalty, then SAC's
update under the absorbing rules: the one mjil's golden test checks), on Hopper-v4's sizes
(11 observations plus the indicator, 3 actions, 256-256 networks and discriminator, 256
policy and 256 expert rows, a tenth of the SAC batch absorbing), on a fixed random batch with
fresh draws each update, on THREADS threads; prints JSON: seconds per update.

usage: torch_dac.py THREADS UPDATES
"""
import json
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
from make_golden_dac import POLICY_FREQUENCY, Learner  # noqa: E402

OB, AC, H, B = 11, 3, 256, 256


def seconds_per_update(updates):
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    learner = Learner(OB, AC, H, H, np.ones(AC, dtype=np.float32), np.zeros(AC, dtype=np.float32))
    u = lambda *shape: torch.tensor(rng.uniform(-1, 1, size=shape).astype(np.float32))
    obs = u(B, OB + 1)
    obs[:, OB] = 0
    obs[::10] = 0
    obs[::10, OB] = 1
    act = u(B, AC)
    batch = {"disc_policy": torch.cat([obs, act], 1), "disc_expert": u(B, OB + 1 + AC),
             "mix": torch.rand(B, 1), "obs": obs, "next_obs": obs.clone(), "actions": act}

    def step(t):
        noise = {"eps_next": torch.randn(B, AC), "eps_pi": torch.randn(POLICY_FREQUENCY, B, AC),
                 "eps_alpha": torch.randn(POLICY_FREQUENCY, B, AC)}
        learner.update(t, "airl", {**batch, **noise})

    for t in range(20):
        step(t)
    start = time.perf_counter()
    for t in range(20, 20 + updates):
        step(t)
    return (time.perf_counter() - start) / updates


def main():
    threads, updates = int(sys.argv[1]), int(sys.argv[2])
    torch.set_num_threads(threads)
    print(json.dumps({"dac": seconds_per_update(updates), "threads": torch.get_num_threads(),
                      "torch": torch.__version__}))


if __name__ == "__main__":
    main()
