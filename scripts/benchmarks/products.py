"""The products of one SAC update, as `mjil bench sac_update --json` lists them (stdin), timed
alone on one thread with numpy's OpenBLAS and with PyTorch's CPU matmul (MKL), in the layouts
mjil gives them; prints one JSON object: each library's time for a step's products.

Run with OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1 (scripts/bench does).
"""
import json
import sys
import time

import numpy as np
import torch

torch.set_num_threads(1)


def best_seconds(f):
    """The best of 7 rounds of f's seconds per call, each round about 20 ms long."""
    t = time.perf_counter()
    f()
    once = max(time.perf_counter() - t, 1e-7)
    reps = min(max(int(0.02 / once), 1), 100_000)
    best = float("inf")
    for _ in range(7):
        t = time.perf_counter()
        for _ in range(reps):
            f()
        best = min(best, (time.perf_counter() - t) / reps)
    return best


def operands(layout, m, n, k, rng):
    """dst, lhs, rhs as mjil lays them out (nn/linear.rs), lhs @ rhs the product."""
    def uniform(*shape):
        return rng.uniform(-1, 1, shape).astype(np.float32)

    dst = np.zeros((m, n), np.float32)
    if layout == "forward":  # y[batch × out] = x[batch × in] · Wᵀ, W [out × in]
        return dst, uniform(m, k), uniform(n, k).T
    if layout == "grad_weight":  # dW[out × in] = dyᵀ · x, dy [batch × out]
        return dst, uniform(k, m).T, uniform(k, n)
    return dst, uniform(m, k), uniform(k, n)  # dx[batch × in] = dy · W


def main():
    bench = json.load(sys.stdin)
    rng = np.random.default_rng(0)
    totals = {"numpy": 0.0, "torch": 0.0}
    rows = []
    for row in bench["products"]:
        p = row["product"]
        dst, lhs, rhs = operands(p["layout"], p["m"], p["n"], p["k"], rng)
        tdst, tlhs, trhs = (torch.from_numpy(x) for x in (dst, lhs, rhs))
        t_np = best_seconds(lambda: np.matmul(lhs, rhs, out=dst))
        t_torch = best_seconds(lambda: torch.matmul(tlhs, trhs, out=tdst))
        totals["numpy"] += t_np * p["count"]
        totals["torch"] += t_torch * p["count"]
        rows.append({**p, "faer_us": row["faer_us"], "numpy_us": t_np * 1e6, "torch_us": t_torch * 1e6})
    print(json.dumps({"numpy_products_us": totals["numpy"] * 1e6, "torch_products_us": totals["torch"] * 1e6,
                      "products": rows}))


if __name__ == "__main__":
    main()
