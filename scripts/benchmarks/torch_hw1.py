"""PyTorch anchor for `./scripts/bench hw1`: CS285 hw1's BC/DAgger loop as the homework's
skeleton has it (run_hw1.py / bc_trainer), with the completed TODOs: Gymnasium env, the
course's LoadedGaussianPolicy expert (numpy), MLPPolicySL (build_mlp + L1 loss + Adam), a
replay buffer, sample_trajectories until batch_size steps, eval until eval_batch_size steps.

Usage: python torch_hw1.py EXPERT.pkl EXPERT_DATA.pkl ENV_ID N_ITER EVAL_BATCH_SIZE [--dagger] [--lr LR] [--seed S]
Prints the Eval_AverageReturn per iteration and the wall time.
"""
import itertools
import pickle
import sys
import time

import gymnasium as gym
import numpy as np
import torch
from torch import nn

t0 = time.time()
torch.set_num_threads(1)
epf, ed, env_id, n_iter, eval_batch = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
dagger = "--dagger" in sys.argv
def flag(name, default):
    return type(default)(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


steps_per_iter, batch_size, train_batch = 1000, 1000, 100
lr, seed = flag("--lr", 5e-3), flag("--seed", 1)
np.random.seed(seed)
torch.manual_seed(seed)


class LoadedGaussianPolicy:
    def __init__(self, path):
        d = pickle.load(open(path, "rb"))
        self.nonlin = np.tanh if d["nonlin_type"] == "tanh" else (lambda x: 0.5 * 1.01 * x + 0.5 * 0.99 * abs(x))
        p = d["GaussianPolicy"]
        s = p["obsnorm"]["Standardizer"]
        self.mean, self.std = s["mean_1_D"], np.sqrt(np.maximum(0, s["meansq_1_D"] - np.square(s["mean_1_D"])))
        h = p["hidden"]["FeedforwardNet"]
        self.layers = [(h[k]["AffineLayer"]["W"], h[k]["AffineLayer"]["b"]) for k in sorted(h)]
        self.out = (p["out"]["AffineLayer"]["W"], p["out"]["AffineLayer"]["b"])

    def get_action(self, obs):
        obs = np.atleast_2d(obs)
        d = self.mean.shape[1]
        x = np.zeros((obs.shape[0], d))
        x[:, : min(d, obs.shape[1])] = obs[:, :d]
        h = (x - self.mean) / (self.std + 1e-6)
        for W, b in self.layers:
            h = self.nonlin(h @ W + b)
        return h @ self.out[0] + self.out[1]


def build_mlp(ob, ac, n_layers=2, size=64):
    layers, w = [], ob
    for _ in range(n_layers):
        layers += [nn.Linear(w, size), nn.Tanh()]
        w = size
    layers.append(nn.Linear(w, ac))
    return nn.Sequential(*layers)


env = gym.make(env_id)
ob_dim, ac_dim = env.observation_space.shape[0], env.action_space.shape[0]
ep_len = env.spec.max_episode_steps
expert = LoadedGaussianPolicy(epf)
mean_net = build_mlp(ob_dim, ac_dim)
logstd = nn.Parameter(torch.zeros(ac_dim))
opt = torch.optim.Adam(itertools.chain([logstd], mean_net.parameters()), lr=lr)


def get_action(ob):
    with torch.no_grad():
        return mean_net(torch.from_numpy(ob.astype(np.float32))[None]).numpy()[0]


def sample_trajectories(min_steps):
    paths, total = [], 0
    while total < min_steps:
        ob, _ = env.reset()
        obs, acs, rews = [], [], []
        for steps in range(1, ep_len + 1):
            ac = get_action(ob)
            next_ob, rew, term, trunc, _ = env.step(ac)
            obs.append(ob)
            acs.append(ac)
            rews.append(rew)
            ob = next_ob
            if term or trunc:
                break
        paths.append({"observation": np.array(obs), "action": np.array(acs), "reward": np.array(rews)})
        total += len(rews)
    return paths


env.reset(seed=seed)
obs_buf = acs_buf = None
for itr in range(n_iter):
    if itr == 0:
        paths = pickle.load(open(ed, "rb"))
    else:
        paths = sample_trajectories(batch_size)
        for p in paths:
            p["action"] = expert.get_action(p["observation"])
    o = np.concatenate([p["observation"] for p in paths]).astype(np.float32)
    a = np.concatenate([p["action"] for p in paths]).astype(np.float32)
    obs_buf = o if obs_buf is None else np.concatenate([obs_buf, o])[-1000000:]
    acs_buf = a if acs_buf is None else np.concatenate([acs_buf, a])[-1000000:]
    for _ in range(steps_per_iter):
        idx = np.random.permutation(len(obs_buf))[:train_batch]
        loss = nn.L1Loss()(mean_net(torch.from_numpy(obs_buf[idx])), torch.from_numpy(acs_buf[idx]))
        opt.zero_grad()
        loss.backward()
        opt.step()
    eval_paths = sample_trajectories(eval_batch)
    print(f"itr {itr} Eval_AverageReturn {np.mean([p['reward'].sum() for p in eval_paths]):.1f}", flush=True)
print(f"wall_s {time.time() - t0:.2f}")
