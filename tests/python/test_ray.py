"""`mjil sweep --ray` on a real Ray cluster of several nodes on this machine
(`ray.cluster_utils.Cluster`: a head and worker nodes, each its own raylet, one CPU each): the
same sweep.csv as a local sweep, a node killed mid-sweep, the driver killed and the command
run again. Every node the tests start is stopped at the end, also when a test fails."""

import csv
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import ROOT, need_experts

ray = pytest.importorskip("ray", reason="ray is not installed (requirements-ray.txt)")
from ray.cluster_utils import Cluster  # noqa: E402

BIN = Path(os.environ.get("MJIL_BIN_DIR", ROOT / "target" / "release"))


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    address = c.address
    try:
        c.add_node(num_cpus=1)
        c.wait_for_nodes()
        yield c
    finally:
        c.shutdown()
        # Nothing of it is left running (its processes name the head's address).
        deadline = time.time() + 20
        while True:
            left = subprocess.run(["pgrep", "-f", address], capture_output=True, text=True)
            if not left.stdout.strip() or time.time() > deadline:
                break
            time.sleep(0.5)
        assert left.stdout.strip() == "", f"processes of the test cluster still run: {left.stdout}"


def sweep_cmd(out: Path, values: str, seeds: str, ray_address: str | None, steps: int = 100):
    d = need_experts()
    cmd = [str(BIN / "mjil"), "sweep", "--param", "learning_rate", "--values", values, "--seeds", seeds]
    if ray_address:
        cmd += ["--ray", ray_address]
    cmd += ["--", "-epf", str(d / "Hopper.pkl"), "-ed", str(d / "expert_data_Hopper-v4.pkl"),
            "-env", "Hopper-v4", "-exp", "ray", "--video_log_freq", "-1", "--ep_len", "200",
            "--eval_batch_size", "400", "--num_agent_train_steps_per_iter", str(steps),
            "--output_dir", str(out)]
    return cmd


def sweep_csv(out: Path):
    (d,) = list(out.glob("sweep_*"))
    with open(d / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("TimeSinceStart")
    return d, rows


def run(cmd, **kw):
    p = subprocess.run(cmd, capture_output=True, text=True, **kw)
    assert p.returncode == 0, p.stdout + p.stderr
    return p


def runs_done(d: Path):
    return sorted(p.name for p in d.glob("q1_*") if (p / "done").is_file())


def test_a_sweep_over_the_cluster_gives_the_local_sweeps_csv(tmp_path, cluster):
    local = tmp_path / "local"
    run(sweep_cmd(local, "1e-3,5e-3", "1,2", None))
    over = tmp_path / "ray"
    p = run(sweep_cmd(over, "1e-3,5e-3", "1,2", cluster.address))
    assert "ray: 4 runs on 2 CPUs of 2 node(s)" in p.stdout, p.stdout
    # One line per finished run, with its result and the counts.
    assert p.stdout.count("done q1_ray_Hopper-v4_learning_rate") == 4, p.stdout
    assert "(4 done, 0 running, 0 pending" in p.stdout
    d, rows = sweep_csv(over)
    _, want = sweep_csv(local)
    assert rows == want
    # Each run folder is a whole, normal run folder.
    for name in runs_done(d):
        files = {f.name for f in (d / name).iterdir()}
        assert {"metrics.csv", "params.json", "done", "checkpoint"} <= files, files
    assert not list(d.glob(".*")), "no parts left behind"


def running_a_run(raylet_pid: int) -> bool:
    """Whether a worker of this raylet is executing a sweep run (Ray titles it ray::_run)."""
    for d in Path("/proc").iterdir():
        try:
            ppid = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if ppid == raylet_pid and (d / "cmdline").read_bytes().startswith(b"ray::_run"):
                return True
        except (OSError, ValueError, IndexError):
            continue
    return False


def test_a_node_killed_mid_sweep_still_gives_every_run_once(tmp_path, cluster):
    extra = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    raylet = extra.all_processes["raylet"][0].process.pid
    out = tmp_path / "kill_node"
    # 4 runs on 3 nodes of one CPU: the extra node takes one of the first three.
    proc = subprocess.Popen(sweep_cmd(out, "1e-3,5e-3", "1,2", cluster.address, steps=5000),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        start = time.time()
        # Killed while it runs one of the sweep's runs, so that run must be retried elsewhere.
        while not running_a_run(raylet):
            assert proc.poll() is None, proc.stdout.read()
            assert time.time() - start < 240, "the extra node never ran a run"
            time.sleep(0.05)
        done_at_kill = len(list(out.glob("sweep_*/q1_*/done")))
        cluster.remove_node(extra, allow_graceful=False)
        text, _ = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, text
    assert done_at_kill < 4
    d, rows = sweep_csv(out)
    assert len(runs_done(d)) == 4
    assert sorted((r["learning_rate"], r["seed"]) for r in rows) == sorted(
        (v, s) for v in ["1e-3", "5e-3"] for s in ["1", "2"])
    for name in runs_done(d):
        with open(d / name / "metrics.csv") as f:
            assert len(f.read().splitlines()) == 2, f"{name}: header and iteration 0"


def test_a_killed_driver_resumes_when_the_command_is_run_again(tmp_path, cluster):
    out = tmp_path / "kill_driver"
    cmd = sweep_cmd(out, "1e-3,5e-3", "1,2", cluster.address, steps=3000)
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        start = time.time()
        while not list(out.glob("sweep_*/q1_*/done")):
            assert proc.poll() is None, "the sweep ended before it was killed"
            assert time.time() - start < 240, "no run finished"
            time.sleep(0.2)
    finally:
        # kill -9 of mjil and its Ray driver.
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    (d,) = list(out.glob("sweep_*"))
    before = runs_done(d)
    assert 1 <= len(before) < 4, before
    p = run(cmd)
    assert f"4 runs, {len(before)} already done, {4 - len(before)} to run" in p.stdout, p.stdout
    _, rows = sweep_csv(out)
    assert len(rows) == 4 and len(runs_done(d)) == 4
    # The finished runs were kept, not rerun.
    assert p.stdout.count("done q1_ray") == 4 - len(before)


def tune_cmd(out: Path, ray_address: str, extra: list[str], n_iter: int = 6, samples: int = 6):
    d = need_experts()
    return ([str(BIN / "mjil"), "tune", "--param", "learning_rate=loguniform:1e-5,1e-1",
             "--param", "size=choice:16,64", "--num_samples", str(samples), "--ray", ray_address]
            + extra
            + ["--", "-epf", str(d / "Hopper.pkl"), "-ed", str(d / "expert_data_Hopper-v4.pkl"),
               "-env", "Hopper-v4", "-exp", "tune", "--do_dagger", "--n_iter", str(n_iter),
               "--video_log_freq", "-1", "--ep_len", "200", "--batch_size", "400",
               "--eval_batch_size", "400", "--num_agent_train_steps_per_iter", "200",
               "--output_dir", str(out)])


def tune_rows(out: Path):
    (d,) = list(out.glob("tune_*"))
    with open(d / "tune.csv", newline="") as f:
        return d, list(csv.DictReader(f))


def test_tune_with_asha_stops_a_bad_trial_early_and_says_why(tmp_path, cluster):
    out = tmp_path / "tune"
    p = run(tune_cmd(out, cluster.address, ["--scheduler", "asha", "--search", "optuna",
                                            "--seed", "1"]))
    d, rows = tune_rows(out)
    assert len(rows) == 6
    early = [r for r in rows if r["status"] == "stopped early"]
    assert early, rows
    for r in early:
        k = int(r["iterations"])
        assert 1 <= k < 6
        assert r["why"].startswith(f"asha stopped it after {k} of 6 iterations"), r["why"]
        # The trial's folder holds exactly the iterations it reported.
        with open(Path(r["logdir"]) / "metrics.csv") as f:
            assert len(f.read().splitlines()) == 1 + k
    # Best first, by the metric; each trial a normal log folder with its sampled flags.
    values = [float(r["Eval_AverageReturn"]) for r in rows]
    assert values == sorted(values, reverse=True)
    import json
    for r in rows:
        args = json.loads((Path(r["logdir"]) / "params.json").read_text())["args"]
        assert args["size"] == int(r["size"]) and abs(args["learning_rate"] - float(r["learning_rate"])) < 1e-12
    assert (d / "tune.png").stat().st_size > 1000
    assert p.stdout.count("\ndone ") + p.stdout.startswith("done ") == 6, p.stdout


def test_an_interrupted_tune_resumes(tmp_path, cluster):
    out = tmp_path / "tune_resume"
    cmd = tune_cmd(out, cluster.address, ["--seed", "2"], n_iter=3, samples=4)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        start = time.time()
        while len(list(out.glob("tune_*/trials/*/done"))) < 2:
            assert proc.poll() is None, proc.stdout.read()
            assert time.time() - start < 240, "no trial finished"
            time.sleep(0.2)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode != 0
    before = len(list(out.glob("tune_*/trials/*/done")))
    assert before < 4
    resume = cmd[:2] + ["--resume"] + cmd[2:]
    p = run(resume)
    assert "tune: resuming" in p.stdout, p.stdout
    d, rows = tune_rows(out)
    assert len(rows) == 4 and all(r["status"] == "completed" for r in rows), rows
    assert len(list(d.glob("trials/*/done"))) == 4


def test_tune_under_fifo_completes_every_trial_whatever_it_reported(tmp_path, cluster):
    # --scalar_log_freq 2 over 4 iterations reports iterations 1 and 3 only: fewer reports than
    # n_iter, and yet no scheduler stopped anything. n_iter is tuned too (ASHA's max_t).
    # A relative --output_dir (as the default `data` is): Ray's storage needs it absolute.
    cmd = tune_cmd(Path("tune_fifo"), cluster.address, ["--seed", "3"], n_iter=4, samples=2)
    cmd[cmd.index("size=choice:16,64")] = "n_iter=choice:4,2"
    cmd += ["--scalar_log_freq", "2"]
    run(cmd, cwd=tmp_path)
    _, rows = tune_rows(tmp_path / "tune_fifo")
    assert len(rows) == 2
    for r in rows:
        assert r["status"] == "completed" and r["why"] == "", r
        assert int(r["iterations"]) == int(r["n_iter"]) - 1, r
