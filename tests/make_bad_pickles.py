"""Writes the crafted input files of the expert-bridge tests into OUTDIR.

Usage: python tests/make_bad_pickles.py OUTDIR MARKER
The malicious ones would create MARKER if they were ever executed. The well-formed references
they are cut from are synthetic (no course material): `reference.pkl`, an expert policy of
Hopper-v4's widths (11 in, 3 out, two tanh layers of 64) in CS285's GaussianPolicy format, and
`reference_data.pkl`, two 1000-step paths of Hopper-v4's widths in CS285's paths format. Besides code payloads they
hold the resource attacks found against the loader: tiny files that expand through shared
references or the allowed numpy helpers, zip bombs, values out of float32's range, empty
data, and text that would drive a terminal. Prints one line per file: name.
"""
import io
import os
import pickle
import struct
import sys
import zipfile
import zlib

import numpy as np

out, marker = sys.argv[1:3]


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


def write(name, data):
    with open(os.path.join(out, name), "wb") as f:
        f.write(data)
    print(name)


def dump(name, obj):
    write(name, pickle.dumps(obj, protocol=2))


# Raw pickle opcodes, for what pickle.dumps will not write.
PROTO2 = b"\x80\x02"


def glob(module, name):
    return b"c" + module.encode() + b"\n" + name.encode() + b"\n"


def unicode(s):
    b = s.encode("utf-8")
    return b"X" + struct.pack("<I", len(b)) + b


def binbytes(b):
    return b"B" + struct.pack("<I", len(b)) + b


def binint(i):
    return b"J" + struct.pack("<i", i)


def dtype_f8():
    # numpy.dtype('f8', False, True), as numpy pickles it
    return glob("numpy", "dtype") + unicode("f8") + b"\x89\x88\x87R"


def synthetic_policy(rng, obs=11, act=3, hidden=(64, 64)):
    """CS285's GaussianPolicy layout (layer_0, layer_2, ...: the course files' names)."""
    layers, width = {}, obs
    for i, h in enumerate(hidden):
        layers[f"layer_{2 * i}"] = {"AffineLayer": {"W": 0.1 * rng.standard_normal((width, h)),
                                                   "b": 0.1 * rng.standard_normal((1, h))}}
        width = h
    return {"nonlin_type": "tanh", "GaussianPolicy": {
        "obsnorm": {"Standardizer": {"mean_1_D": rng.standard_normal((1, obs)),
                                     "meansq_1_D": rng.random((1, obs)) + 2.0}},
        "hidden": {"FeedforwardNet": layers},
        "out": {"AffineLayer": {"W": 0.1 * rng.standard_normal((width, act)),
                                "b": 0.1 * rng.standard_normal((1, act))}},
        "logstdevs_1_Da": rng.standard_normal((1, act))}}


def synthetic_paths(rng, n=2, t=1000, obs=11, act=3):
    return [{"observation": rng.standard_normal((t, obs)), "action": rng.standard_normal((t, act)).astype("f4"),
             "reward": rng.standard_normal(t), "next_observation": rng.standard_normal((t, obs)),
             "terminal": np.zeros(t, dtype=bool)} for _ in range(n)]


rng = np.random.default_rng(0)
raw = pickle.dumps(synthetic_policy(rng), protocol=2)
write("reference.pkl", raw)
dump("reference_data.pkl", synthetic_paths(rng))

# Code payloads.
dump("os_system.pkl", {"nonlin_type": "tanh", "GaussianPolicy": OsSystem()})
dump("builtins_eval.pkl", [BuiltinsEval()])
dump("popen.pkl", {"x": Popen()})
dump("object_array.pkl", {"nonlin_type": "tanh", "a": np.array([1, "two", None], dtype=object)})
dump("structured_array.pkl", {"a": np.zeros(3, dtype=[("x", "f8"), ("y", "i4")])})
write("truncated.pkl", raw[: len(raw) // 2])
write("not_a_pickle.pkl", b"this is a text file, not a pickle\n")

# Schema faults.
missing = pickle.loads(raw)
del missing["GaussianPolicy"]["obsnorm"]
dump("missing_obsnorm.pkl", missing)
unchained = pickle.loads(raw)
layer = unchained["GaussianPolicy"]["hidden"]["FeedforwardNet"]["layer_2"]["AffineLayer"]
layer["W"] = np.zeros((5, layer["W"].shape[1]))
dump("unchained.pkl", unchained)
zero_width = pickle.loads(raw)
layer = zero_width["GaussianPolicy"]["hidden"]["FeedforwardNet"]["layer_0"]["AffineLayer"]
layer["W"] = np.zeros((layer["W"].shape[0], 0))
layer["b"] = np.zeros((1, 0))
write("zero_width_layer.pkl", pickle.dumps(zero_width, protocol=4))
huge = pickle.loads(raw)
huge["GaussianPolicy"]["out"]["AffineLayer"]["W"][0, 0] = 1e300
dump("f32_overflow.pkl", huge)

# Resource attacks: each file is a few hundred bytes to a few MB.
# A "billion laughs": 30 levels of 10 references to the level below, 10^30 leaves.
laughs = ["lol"]
for _ in range(30):
    laughs = [laughs] * 10
dump("billion_laughs.pkl", laughs)
# Nested _codecs.encode through a growing codec: each level doubles (hex), 32 levels.
body = binbytes(b"A" * 64)
for _ in range(32):
    body = glob("_codecs", "encode") + b"(" + body + unicode("hex") + b"tR"
write("codecs_bomb.pkl", PROTO2 + body + b".")
# numpy.ndarray called directly: a stride-0 view of 8 bytes claiming 1.1 GB.
write(
    "stride0.pkl",
    PROTO2 + glob("numpy", "ndarray") + b"(" + b"J" + struct.pack("<i", 140_000_000) + b"\x85"
    + dtype_f8() + binbytes(b"\0" * 8) + binint(0) + binint(0) + b"\x85" + b"tR.",
)
# _reconstruct asked for a 1.1 GB array straight from a number.
write(
    "reconstruct_alloc.pkl",
    PROTO2 + glob("numpy.core.multiarray", "_reconstruct") + b"(" + glob("numpy", "ndarray")
    + binint(140_000_000) + b"\x85" + b"C\x01b" + b"tR.",
)
# 3000 references to one expert-data path: 1 MB on disk, about 1 GB once expanded.
with open(os.path.join(out, "reference_data.pkl"), "rb") as f:
    data = pickle.load(f)
dump("shared_paths.pkl", [data[0]] * 3000)
# Nesting 100000 deep, and a list that contains itself.
write("deep.pkl", PROTO2 + b"]" * 100_001 + b"a" * 100_000 + b".")
write("cycle.pkl", PROTO2 + b"]q\x00h\x00a.")  # x = []; x.append(x)
# An integer of 4000 bits where a 64-bit one is read.
write("huge_int.pkl", PROTO2 + b"}" + unicode("n") + b"\x8b" + struct.pack("<i", 500) + b"\x01" * 500 + b"s.")
# A global whose name is terminal control text (sets the window title, rings the bell).
write("escape_global.pkl", PROTO2 + glob("os", "\x1b]0;pwned\x07\x1b[31msystem") + b".")
# Expert data with an observation float32 cannot hold.
overflow = {k: v.copy() for k, v in data[0].items()}
overflow["observation"][3, 2] = 1e300
dump("f32_overflow_data.pkl", [overflow])
# Expert data without paths, and with a path of zero steps.
dump("zero_paths.pkl", [])
empty = {k: v[:0] for k, v in data[0].items()}
write("zero_step_path.pkl", pickle.dumps([empty], protocol=4))

# An .npz zip bomb: 1.5 GiB of zeros deflated to about 1.5 MB. The deflate stream is built
# from one compressed 16 MiB block repeated (each ends on a full flush, which resets the
# compressor, so every block's bytes are the same) and written as a plain zip entry: zipfile
# would spend seconds deflating every block.
def zip_one_deflated_entry(path, name, head, chunk, repeat):
    c = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = c.compress(head) + c.flush(zlib.Z_FULL_FLUSH)
    block = c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH)
    assert c.compress(chunk) + c.flush(zlib.Z_FULL_FLUSH) == block
    data = first + block * repeat + c.flush()
    crc = zlib.crc32(head)
    for _ in range(repeat):
        crc = zlib.crc32(chunk, crc)
    size = len(head) + len(chunk) * repeat
    name = name.encode()
    # version 20, no flags, deflate, 1980-01-01 00:00, then CRC, sizes and the name's length.
    fields = struct.pack("<HHHHHIIIHH", 20, 0, 8, 0, 0x21, crc, len(data), size, len(name), 0)
    local = b"PK\x03\x04" + fields + name
    central = (b"PK\x01\x02" + struct.pack("<H", 20) + fields
               + struct.pack("<HHHII", 0, 0, 0, 0, 0) + name)
    end = b"PK\x05\x06" + struct.pack("<HHHHIIH", 0, 0, 1, 1, len(central),
                                       len(local) + len(data), 0)
    with open(path, "wb") as f:
        f.write(local + data + central + end)


header = io.BytesIO()
n = 3 << 29
np.lib.format.write_array_header_1_0(header, {"descr": "|u1", "fortran_order": False, "shape": (n,)})
chunk = b"\0" * (1 << 24)
zip_one_deflated_entry(os.path.join(out, "bomb.npz"), "path0_observation.npy", header.getvalue(),
                       chunk, n // len(chunk))
print("bomb.npz")
# An .npz whose header claims far more data than the entry holds.
with zipfile.ZipFile(os.path.join(out, "lying_header.npz"), "w") as z:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (100_000_000,)})
    z.writestr("path0_observation.npy", header.getvalue() + b"\0" * 64)
print("lying_header.npz")
