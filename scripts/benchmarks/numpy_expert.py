"""numpy anchor for `./scripts/bench expert`: relabel N Ant-v4 observations (the expert data's,
tiled) with the course loader's formula, float64. Prints the seconds taken."""
import json
import pickle
import sys
import time

import numpy as np

policy = pickle.load(open(sys.argv[1], "rb"))
paths = pickle.load(open(sys.argv[2], "rb"))
n = int(sys.argv[3])
obs = np.concatenate([p["observation"] for p in paths])
obs = np.tile(obs, (n // len(obs) + 1, 1))[:n]
p = policy["GaussianPolicy"]
mean = p["obsnorm"]["Standardizer"]["mean_1_D"]
std = np.sqrt(np.maximum(0, p["obsnorm"]["Standardizer"]["meansq_1_D"] - np.square(mean)))
h_layers = p["hidden"]["FeedforwardNet"]
t = time.perf_counter()
x = np.zeros((n, mean.shape[1]))
w = min(mean.shape[1], obs.shape[1])
x[:, :w] = obs[:, :w]
h = (x - mean) / (std + 1e-6)
for k in sorted(h_layers):
    h = np.tanh(h @ h_layers[k]["AffineLayer"]["W"] + h_layers[k]["AffineLayer"]["b"])
out = h @ p["out"]["AffineLayer"]["W"] + p["out"]["AffineLayer"]["b"]
print(json.dumps({"numpy_relabel_s": time.perf_counter() - t, "n": n}))
