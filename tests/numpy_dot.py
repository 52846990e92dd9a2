"""Reference side of the numpy-dot tests (tests/integration/numpy_blas.rs): numpy's own `dot`
and `np.linalg.norm` under whatever OpenBLAS kernel this process loaded, and which kernel that
was, as OpenBLAS names it (`openblas_get_corename` of numpy's bundled scipy-openblas).

Usage:
  python tests/numpy_dot.py corename
      prints the kernel OpenBLAS chose in this process (OPENBLAS_CORETYPE as set, or cpuid).
  python tests/numpy_dot.py dots OUT.npz
      writes, for n = 1..80, 40 vector pairs each (`x_<n>`, `y_<n>`, [40, n], magnitudes spread
      over 1e-3..1e2) with `dot_<n>` (np.dot of each pair), and `norm_x`, `norm` (100000
      2-vectors and np.linalg.norm(v, ord=2) of each, as Gymnasium's Ant computes
      distance_from_origin); OUT.corename holds the kernel's name.
"""
import ctypes
import glob
import os
import sys

import numpy as np


def corename() -> str:
    libs = os.path.join(os.path.dirname(os.path.dirname(np.__file__)), "numpy.libs")
    (lib,) = glob.glob(os.path.join(libs, "libscipy_openblas64_*.so"))
    f = ctypes.CDLL(lib).scipy_openblas_get_corename64_
    f.restype = ctypes.c_char_p
    return f().decode()


def vectors(rng, shape):
    # Only sums, products and exact scalings: nothing here depends on the CPU but the dot.
    return rng.standard_normal(shape) * np.ldexp(1.0, rng.integers(-10, 7, shape))


def dots(out: str) -> None:
    rng = np.random.default_rng(20261216)
    result = {}
    for n in range(1, 81):
        x, y = vectors(rng, (40, n)), vectors(rng, (40, n))
        # Fresh contiguous rows, as Gymnasium's small temporaries are (16-byte aligned).
        d = [np.dot(np.array(x[i]), np.array(y[i])) for i in range(40)]
        result[f"x_{n}"], result[f"y_{n}"], result[f"dot_{n}"] = x, y, np.array(d)
    v = vectors(rng, (100_000, 2))
    result["norm_x"] = v
    result["norm"] = np.array([np.linalg.norm(np.array(r), ord=2) for r in v])
    np.savez(out, **result)
    with open(out + ".corename", "w") as f:
        f.write(corename() + "\n")


if __name__ == "__main__":
    if sys.argv[1:] == ["corename"]:
        print(corename())
    elif len(sys.argv) == 3 and sys.argv[1] == "dots":
        dots(sys.argv[2])
    else:
        sys.exit(__doc__)
