"""Writes the crafted pickles of the expert-bridge tests into OUTDIR.

Usage: python tests/make_bad_pickles.py OUTDIR MARKER REFERENCE_EXPERT.pkl
The malicious ones would create MARKER if they were ever executed.
"""
import os
import pickle
import sys

import numpy as np

out, marker, reference = sys.argv[1], sys.argv[2], sys.argv[3]


class OsSystem:
    def __reduce__(self):
        return (os.system, (f"touch {marker}",))


class BuiltinsEval:
    def __reduce__(self):
        import builtins
        return (builtins.eval, (f"open({marker!r}, 'w').write('pwned')",))


class Popen:
    def __reduce__(self):
        import subprocess
        return (subprocess.Popen, (["touch", marker],))


def dump(name, obj):
    with open(os.path.join(out, name), "wb") as f:
        pickle.dump(obj, f)


with open(reference, "rb") as f:
    raw = f.read()
good = pickle.loads(raw)

dump("os_system.pkl", {"nonlin_type": "tanh", "GaussianPolicy": OsSystem()})
dump("builtins_eval.pkl", [BuiltinsEval()])
dump("popen.pkl", {"x": Popen()})
dump("object_array.pkl", {"nonlin_type": "tanh", "a": np.array([1, "two", None], dtype=object)})
with open(os.path.join(out, "truncated.pkl"), "wb") as f:
    f.write(raw[: len(raw) // 2])
with open(os.path.join(out, "not_a_pickle.pkl"), "wb") as f:
    f.write(b"this is a text file, not a pickle\n")
missing = pickle.loads(raw)
del missing["GaussianPolicy"]["obsnorm"]
dump("missing_obsnorm.pkl", missing)
unchained = pickle.loads(raw)
layer = unchained["GaussianPolicy"]["hidden"]["FeedforwardNet"]["layer_2"]["AffineLayer"]
layer["W"] = np.zeros((5, layer["W"].shape[1]))
dump("unchained.pkl", unchained)
