"""Reference for the expert-inference test: the course loader's formula in numpy (float64).

Usage: python tests/expert_numpy.py EXPERT.pkl EXPERT_DATA.pkl OUT.npz
Writes `obs` (the data file's observations, stacked) and `actions` (the expert's mean action):
obs zero-padded or truncated to the expert's width, normalized with (obs - mean) / (std + 1e-6)
where std = sqrt(max(0, meansq - mean^2)), then tanh (or lrelu) hidden layers in name order and
the affine output layer.
"""
import pickle
import sys

import numpy as np

policy = pickle.load(open(sys.argv[1], "rb"))
paths = pickle.load(open(sys.argv[2], "rb"))
p = policy["GaussianPolicy"]
mean = p["obsnorm"]["Standardizer"]["mean_1_D"]
meansq = p["obsnorm"]["Standardizer"]["meansq_1_D"]
std = np.sqrt(np.maximum(0, meansq - np.square(mean)))
obs = np.concatenate([path["observation"] for path in paths]).astype(np.float64)
d = mean.shape[1]
x = np.zeros((obs.shape[0], d))
w = min(d, obs.shape[1])
x[:, :w] = obs[:, :w]
h = (x - mean) / (std + 1e-6)
layers = p["hidden"]["FeedforwardNet"]
if policy["nonlin_type"] == "tanh":
    f = np.tanh
else:
    f = lambda v: 0.5 * 1.01 * v + 0.5 * 0.99 * np.abs(v)
for name in sorted(layers, key=lambda k: int(k.split("_")[-1])):
    L = layers[name]["AffineLayer"]
    h = f(h @ L["W"] + L["b"])
out = h @ p["out"]["AffineLayer"]["W"] + p["out"]["AffineLayer"]["b"]
np.savez(sys.argv[3], obs=obs, actions=out)
