"""PyTorch anchor for `./scripts/bench train`: CS285's MLPPolicySL update (build_mlp, L1 loss,
Adam) at batch 100, single-threaded. Prints one JSON line per net."""
import itertools
import json
import sys
import time

import torch
from torch import nn

torch.set_num_threads(1)
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 2000


def build_mlp(ob, ac, n_layers, size):
    layers, width = [], ob
    for _ in range(n_layers):
        layers += [nn.Linear(width, size), nn.Tanh()]
        width = size
    layers.append(nn.Linear(width, ac))
    return nn.Sequential(*layers)


for ob, ac, n_layers, size in [(27, 8, 2, 64), (376, 17, 2, 256)]:
    torch.manual_seed(0)
    net = build_mlp(ob, ac, n_layers, size)
    logstd = nn.Parameter(torch.zeros(ac))
    opt = torch.optim.Adam(itertools.chain([logstd], net.parameters()), lr=5e-3)
    obs = torch.randn(100, ob)
    act = torch.randn(100, ac)
    loss_fn = nn.L1Loss()

    def step():
        loss = loss_fn(net(obs), act)
        opt.zero_grad()
        loss.backward()
        opt.step()
        return loss.item()

    for _ in range(50):
        step()
    t = time.perf_counter()
    for _ in range(steps):
        step()
    rate = steps / (time.perf_counter() - t)
    print(json.dumps({"net": f"{ob}->{n_layers}x{size}->{ac}", "batch": 100, "train_steps_per_s": rate}))
