#!/usr/bin/env python3
"""Fuzzes mjil's restricted unpickler and npz reader: the exact helper code the Rust bridge
embeds (bindings/src/bridge.py), fed mutations of synthetic files in CS285's
formats (a GaussianPolicy dict and expert paths, pickled with protocols 2, 4 and 5, and
.npz files saved plain and compressed).

A finding is a case that crashes the interpreter, runs longer than --timeout seconds, runs
out of memory under a 3 GB address-space limit, lets an exception escape load_pickle (it must
return a status), or returns a malformed table. Findings are minimized and written to
tests/fuzz_cases/, which the integration tests replay through the real binaries.

Usage: .venv/bin/python scripts/fuzz_loaders.py [--minutes 30] [--seed 0] [--timeout 5]
Not a test: run it by hand (it prints a summary line per minute and one at the end).
"""
import argparse
import io
import os
import pickle
import random
import re
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CASES = os.path.join(ROOT, "tests", "fuzz_cases")


def helper_source():
    return open(os.path.join(ROOT, "bindings", "src", "bridge.py")).read()


def max_input_bytes():
    """The file limit the bindings give the helper: `MAX_INPUT_BYTES` as python.rs declares it
    (`1 << N` or a number), read rather than written again here."""
    text = open(os.path.join(ROOT, "bindings", "src", "python.rs")).read()
    m = re.search(r"pub const MAX_INPUT_BYTES: u64 = (?:1 << (\d+)|(\d+));", text)
    return 1 << int(m.group(1)) if m.group(1) else int(m.group(2))


def seeds(rng):
    """Synthetic files in the course formats (no course material)."""
    def policy(obs, act, hidden):
        layers, width = {}, obs
        for i, h in enumerate(hidden):
            layers[f"layer_{2 * i}"] = {"AffineLayer": {"W": rng.standard_normal((width, h)).astype("f4"),
                                                       "b": rng.standard_normal((1, h)).astype("f4")}}
            width = h
        return {"nonlin_type": "tanh", "GaussianPolicy": {
            "obsnorm": {"Standardizer": {"mean_1_D": rng.standard_normal((1, obs)),
                                         "meansq_1_D": rng.random((1, obs)) + 1}},
            "hidden": {"FeedforwardNet": layers},
            "out": {"AffineLayer": {"W": rng.standard_normal((width, act)).astype("f4"),
                                    "b": rng.standard_normal((1, act)).astype("f4")}},
            "logstdevs_1_Da": rng.standard_normal((1, act))}}

    def paths(n, t, obs, act):
        return [{"observation": rng.standard_normal((t, obs)), "action": rng.standard_normal((t, act)).astype("f4"),
                 "reward": rng.standard_normal(t), "next_observation": rng.standard_normal((t, obs)),
                 "terminal": np.zeros(t, dtype=bool)} for _ in range(n)]

    out = []
    for obj in (policy(11, 3, [8, 8]), policy(5, 2, [4]), paths(2, 6, 11, 3), paths(1, 3, 4, 2)):
        for proto in (2, 4, 5):
            out.append(("pkl", pickle.dumps(obj, protocol=proto)))
    for compress in (False, True):
        buf = io.BytesIO()
        arrays = {f"path0_{k}": v for k, v in paths(1, 5, 4, 2)[0].items()}
        (np.savez_compressed if compress else np.savez)(buf, **arrays)
        out.append(("npz", buf.getvalue()))
    return out


def mutate(data, rng, pool):
    b = bytearray(data)
    for _ in range(rng.randint(1, 4)):
        op = rng.randrange(7)
        i = rng.randrange(len(b)) if b else 0
        if op == 0 and b:
            b[i] = rng.randrange(256)
        elif op == 1 and b:
            del b[i:i + rng.randint(1, 16)]
        elif op == 2:
            b[i:i] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 8)))
        elif op == 3 and b:
            j = rng.randrange(len(b))
            b[i:i] = b[j:j + rng.randint(1, 64)]
        elif op == 4 and len(b) > 4:
            # an interesting integer where a length, count or shape may be
            b[i:i + 4] = rng.choice([0, 1, 0x7FFFFFFF, 0xFFFFFFFF, 1 << 24, 1 << 30]).to_bytes(4, "little")
        elif op == 5:
            other = rng.choice(pool)[1]
            j = rng.randrange(len(other))
            b[i:] = other[j:]
        elif op == 6 and b:
            b[i:i + 1] = rng.choice([b"(", b"t", b"R", b"h\x00", b"]", b"a", b"e", b"\x85", b"\x86", b"b"])
    return bytes(b)


WORKER = r"""
import os, resource, signal, sys, types
resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
helper = types.ModuleType("mjil_bridge")
exec(compile(open(sys.argv[1]).read(), "mjil_bridge.py", "exec"), helper.__dict__)
helper.set_limits(int(sys.argv[4]))
case = sys.argv[2]

class Timeout(BaseException):
    pass

def alarm(*_):
    raise Timeout()

signal.signal(signal.SIGALRM, alarm)
timeout = int(sys.argv[3])
for line in sys.stdin:
    kind, path = line.split()
    signal.alarm(timeout)
    try:
        if kind == "pkl":
            status, payload = helper.load_pickle(path)
            if status == "ok":
                root, table = payload
                for i, (tag, p) in enumerate(table):
                    kids = [j for _, j in p] if tag == "dict" else (p if tag == "list" else [])
                    assert all(type(j) is int and 0 <= j < i for j in kids), "table refers forward"
                assert 0 <= root < len(table)
            else:
                assert status in ("refused", "refused_global", "unpickle_error") and isinstance(payload, str)
        else:
            try:
                helper.load_npz(path)
            except (MemoryError, Timeout):
                raise
            except Exception:
                pass  # any ordinary error becomes an exit-2 message naming the file
        verdict = "ok"
    except Timeout:
        verdict = "timeout"
    except MemoryError:
        verdict = "memory"
    except BaseException as e:
        verdict = "escaped:" + type(e).__name__ + ":" + str(e)[:100].replace("\n", " ")
    signal.alarm(0)
    print(verdict, flush=True)
"""


class Runner:
    """A worker interpreter that judges one case at a time; a crash restarts it."""

    def __init__(self, helper_path, tmp, timeout):
        self.helper_path, self.tmp, self.timeout = helper_path, tmp, timeout
        self.proc = None

    def start(self):
        self.proc = subprocess.Popen([sys.executable, "-I", "-c", WORKER, self.helper_path, "x", str(self.timeout),
                                      str(max_input_bytes())],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def judge(self, kind, data):
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        path = os.path.join(self.tmp, "case." + kind)
        with open(path, "wb") as f:
            f.write(data)
        self.proc.stdin.write(f"{kind} {path}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline().strip()
        if not line:
            self.proc.wait()
            self.proc = None
            return f"crash:{self.proc_code()}"
        return line

    def proc_code(self):
        return "signal"


def minimize(runner, kind, data, verdict):
    """Drops chunks while the case keeps the same kind of verdict."""
    want = verdict.split(":")[0]
    chunk = max(1, len(data) // 2)
    while chunk >= 1:
        i, changed = 0, False
        while i < len(data):
            cand = data[:i] + data[i + chunk:]
            if cand and runner.judge(kind, cand).split(":")[0] == want:
                data, changed = cand, True
            else:
                i += chunk
        if not changed:
            chunk //= 2
    return data


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timeout", type=int, default=5)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    pool = seeds(np.random.default_rng(args.seed))
    os.makedirs(CASES, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        helper_path = os.path.join(tmp, "helper.py")
        with open(helper_path, "w") as f:
            f.write(helper_source())
        runner = Runner(helper_path, tmp, args.timeout)
        start, last, n, found, seen = time.time(), time.time(), 0, 0, set()
        while time.time() - start < args.minutes * 60:
            kind, data = rng.choice(pool)
            case = mutate(data, rng, [p for p in pool if p[0] == kind])
            verdict = runner.judge(kind, case)
            n += 1
            if verdict != "ok":
                key = (kind, verdict.split(":")[0], verdict[:60])
                if key not in seen:
                    seen.add(key)
                    small = minimize(runner, kind, case, verdict)
                    found += 1
                    # .pickle, not .pkl: course .pkl files are kept out of git by name.
                    ext = "pickle" if kind == "pkl" else kind
                    name = os.path.join(CASES, f"{verdict.split(':')[0]}_{found}.{ext}")
                    with open(name, "wb") as f:
                        f.write(small)
                    print(f"finding {found}: {verdict} ({len(case)} -> {len(small)} bytes) -> {name}", flush=True)
            if time.time() - last > 60:
                last = time.time()
                print(f"{(last - start) / 60:.0f} min: {n} cases, {found} findings", flush=True)
        print(f"done: {n} cases in {(time.time() - start) / 60:.1f} min, {found} findings", flush=True)


if __name__ == "__main__":
    main()
