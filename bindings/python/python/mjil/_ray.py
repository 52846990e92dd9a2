"""``mjil sweep --ray`` and ``mjil tune``: a sweep's runs as Ray tasks, one CPU each, and a
tuning of an algorithm's flags (run_hw1's by default) on Ray Tune.

``mjil sweep`` (Rust) decides the runs, their algorithm, flags and folders; this module only
carries them out on a Ray cluster: every run is a task that runs the algorithm (``hw1``:
``mjil.run_hw1``; ``sac``) in its worker (single-threaded, so its numbers equal a lone run's) in a scratch folder and sends the
finished log folder back as a tar, which is unpacked into the sweep folder on this machine and
renamed into place whole. Nothing depends on a shared disk: the expert files travel through
Ray's object store, mjil itself through ``runtime_env`` (``py_modules`` with the wheel this
repository builds). A task lost with its node is retried by Ray (``max_retries``); a run that
fails is reported and the others go on. Run as ``python -m mjil._ray sweep SPEC.json``.

``mjil tune`` (``python -m mjil._ray tune SPEC.json``): Tune's search algorithm (random, or
Optuna's TPE through Tune) picks each trial's flags; the trial runs the algorithm with
``on_iteration`` reporting every logged iteration's metrics to Tune, so ASHA can stop a bad
trial after any iteration. Each trial is a normal log folder in the tune folder's
``trials/``, which must be on a disk every node sees (Tune's own rule for its storage);
``tune.csv`` lists the trials best first, with why any stopped early.
"""
from __future__ import annotations

import io
import json
import os
import shutil
import sys
import tarfile
import tempfile
import time
import zipfile
from pathlib import Path

# Task retries when a worker or its node dies (Ray's own default is 3).
MAX_RETRIES = 5


def _write_inputs(tmp: str, files) -> dict[str, str]:
    """The run's input files (path on the driver, bytes) written into this worker's scratch
    folder; returns where each went, to point the run's flags there."""
    local = {}
    for i, (path, data) in enumerate(files):
        q = os.path.join(tmp, f"input{i}-{os.path.basename(path)}")
        with open(q, "wb") as f:
            f.write(data)
        local[path] = q
    return local


def _settings(config: dict, local: dict) -> dict:
    """A run's config (as the Rust side made it) with its input files pointed at where this
    worker wrote them; settings without a value are left out."""
    return {k: local.get(v, v) if isinstance(v, str) else v
            for k, v in config.items() if v is not None}


def _run(name: str, algorithm: str, config: dict, paths: list[str], *datas: bytes) -> tuple[bytes, dict]:
    """One run in this worker: its inputs written to a scratch folder, the run of
    ``algorithm`` (``hw1``: ``mjil.run_hw1``; ``sac``) with its config, the ``done`` marker,
    and the folder as an uncompressed tar."""
    t0 = time.perf_counter()
    import mjil

    first = not getattr(mjil, "_ray_worker_used", False)
    mjil._ray_worker_used = True
    with tempfile.TemporaryDirectory(prefix="mjil-ray-") as tmp:
        local = _write_inputs(tmp, zip(paths, datas))
        logdir = os.path.join(tmp, name)
        t1 = time.perf_counter()
        result = mjil._api._run(algorithm, None, None, {**_settings(config, local), "logdir": logdir})
        t2 = time.perf_counter()
        open(os.path.join(logdir, "done"), "wb").close()
        buf = io.BytesIO()
        with tarfile.open(fileobj=buf, mode="w") as tar:
            tar.add(logdir, arcname=name)
        seconds = {"run": t2 - t1, "task": time.perf_counter() - t0, "first": first}
        return buf.getvalue(), {"inputs": local, "logdir": logdir, "metrics": result.metrics,
                                "seconds": seconds}


def _install(sweep_dir: Path, name: str, blob: bytes, where: dict) -> None:
    """Unpacks a finished run beside its place, points its params.json at where it now is
    (and at the original input files), and renames it into place."""
    part = sweep_dir / f".{name}.ray-part"
    shutil.rmtree(part, ignore_errors=True)
    part.mkdir()
    with tarfile.open(fileobj=io.BytesIO(blob), mode="r") as tar:
        tar.extractall(part, filter="data")
    run = part / name
    params_file = run / "params.json"
    params = json.loads(params_file.read_text())
    back = {v: k for k, v in where["inputs"].items()}
    for k, v in list(params["args"].items()):
        if isinstance(v, str) and v in back:
            params["args"][k] = back[v]
    # As a local sweep records it: no --logdir flag, the run's folder in the sweep.
    params["args"]["logdir"] = None
    params["logdir"] = str(sweep_dir / name)
    from . import _mjil
    _mjil.write_atomic(params_file, (json.dumps(params, indent=2, sort_keys=True) + "\n").encode())
    final = sweep_dir / name
    # A folder without `done` is what an interrupted run left (the sweep lock is held).
    if final.exists():
        shutil.rmtree(final)
    os.replace(run, final)
    part.rmdir()


def sweep(spec_path: str) -> int:
    spec = json.loads(Path(spec_path).read_text())
    import ray

    sweep_dir = Path(spec["dir"])
    for stale in sweep_dir.glob(".*.ray-part"):
        shutil.rmtree(stale, ignore_errors=True)
    unpacked = _unpack(spec["wheel"])
    _init(ray, spec["address"], os.path.join(unpacked, "mjil"))
    try:
        return _sweep(ray, spec, sweep_dir)
    finally:
        ray.shutdown()
        shutil.rmtree(unpacked, ignore_errors=True)


def _sweep(ray, spec: dict, sweep_dir: Path) -> int:
    task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(_run)
    jobs = spec["jobs"]
    files = sorted({p for j in jobs for p in j["inputs"]})
    # Each file once in the object store. The tasks take the references as arguments, which
    # Ray fetches before a task starts (a ray.get inside the task cost 0.08 core-s more per
    # run: docs/benchmarks.md).
    refs = {p: ray.put(Path(p).read_bytes()) for p in files}
    start = time.time()
    running = {}
    for j in jobs:
        paths = sorted(j["inputs"])
        running[task.remote(j["name"], j["algorithm"], j["config"], paths, *[refs[p] for p in paths])] = j
    cpus = int(ray.cluster_resources().get("CPU", 1))
    print(f"ray: {len(jobs)} runs on {cpus} CPUs of {len(ray.nodes())} node(s)", flush=True)
    done, failed, timings, unpacking = 0, [], [], 0.0
    while running:
        ready, _ = ray.wait(list(running), num_returns=1)
        job = running.pop(ready[0])
        try:
            blob, where = ray.get(ready[0])
        except Exception as e:  # the run's own error, after Ray's retries for lost workers
            failed.append(job["name"])
            # The exception's own message, without Ray's traceback of the task.
            cause = getattr(e, "cause", None) or e
            lines = [l for l in str(cause).splitlines() if l.strip()]
            why = lines[-1] if lines else repr(cause)
            print(f"failed {job['name']}: {why.strip()}", flush=True)
            continue
        t = time.perf_counter()
        _install(sweep_dir, job["name"], blob, where)
        unpacking += time.perf_counter() - t
        done += 1
        left = len(running)
        active = min(left, cpus)
        ret = where["metrics"].get("Eval_AverageReturn")
        print(f"done {job['name']}: Eval_AverageReturn {ret} ({done} done, {active} running, "
              f"{left - active} pending; {time.time() - start:.1f} s)", flush=True)
        timings.append(where["seconds"])
    if timings:
        # Where a run's time goes inside the workers: run_hw1 itself, the rest of the task
        # (inputs, tar), and a worker's first task, which imports mjil.
        later = [t for t in timings if not t["first"]] or timings
        mean = lambda xs: sum(xs) / len(xs)
        print(f"ray: in the workers, run_hw1 {mean([t['run'] for t in later]):.3f} s and the "
              f"whole task {mean([t['task'] for t in later]):.3f} s per run; a worker's first "
              f"task {mean([t['task'] for t in timings if t['first']] or [0]):.3f} s "
              f"({sum(t['first'] for t in timings)} workers); here, unpacking the folders "
              f"{unpacking / len(timings):.3f} s per run", flush=True)
    if failed:
        print(f"ray: {len(failed)} run(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def _unpack(wheel: str) -> str:
    """The wheel unpacked into a scratch folder, its `mjil` folder shipped as a module: Ray
    names a .whl package by its file name, so a rebuilt wheel of the same version would meet
    the old one cached in the cluster, where a folder is named by the hash of its contents."""
    unpacked = tempfile.mkdtemp(prefix="mjil-wheel-")
    with zipfile.ZipFile(wheel) as whl:
        whl.extractall(unpacked)
    return unpacked


def _init(ray, address: str, py_module: str) -> None:
    kwargs = dict(runtime_env={"py_modules": [py_module]}, log_to_driver=False,
                  logging_level="ERROR")
    if address == "local":
        ray.init(include_dashboard=False, **kwargs)
    else:
        ray.init(address=address, **kwargs)


def _trial(config: dict, spec: dict, inputs: dict) -> None:
    """One Tune trial: the run of ``spec["algorithm"]`` (``hw1``: run_hw1) with the sampled
    flags into trials/<trial name>, reporting each logged iteration."""
    from ray import tune

    import mjil

    name = tune.get_context().get_trial_name()
    trial_dir = Path(spec["dir"]) / "trials" / name
    # A trial that Tune restarts (after a stop of the tune) starts over, as Tune does.
    if trial_dir.exists() and not (trial_dir / "done").exists():
        shutil.rmtree(trial_dir)
    with tempfile.TemporaryDirectory(prefix="mjil-tune-") as tmp:
        local = _write_inputs(tmp, sorted(inputs.items()))
        settings = {**_settings(spec["config"], local), **config}

        def report(itr: int, row: dict) -> None:
            m = {k: v for k, v in row.items() if v == v}  # NaN: not logged this iteration
            # ASHA's time is the iteration (1-based), not the count of reports: with
            # --scalar_log_freq > 1 not every iteration reports.
            tune.report({**m, "mjil_iteration": itr + 1, "mjil_logdir": str(trial_dir)})

        mjil._api._run(spec["algorithm"], None, report, {**settings, "logdir": str(trial_dir)})
    (trial_dir / "done").touch()


def _space(tune, params: list) -> dict:
    space = {}
    for p in params:
        a = p["args"]
        space[p["name"]] = {
            "loguniform": lambda: tune.loguniform(float(a[0]), float(a[1])),
            "uniform": lambda: tune.uniform(float(a[0]), float(a[1])),
            "randint": lambda: tune.randint(int(a[0]), int(a[1]) + 1),  # both ends included
            "choice": lambda: tune.choice(list(a)),
        }[p["dist"]]()
    return space


def tune_main(spec_path: str) -> int:
    spec = json.loads(Path(spec_path).read_text())
    # Tune's legacy reporter honours verbose=0; the progress lines are ours (_Progress).
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    import ray
    from ray import tune
    from ray.tune.schedulers import ASHAScheduler, FIFOScheduler

    tune_dir = Path(spec["dir"])
    (tune_dir / "trials").mkdir(exist_ok=True)
    unpacked = _unpack(spec["wheel"])
    _init(ray, spec["address"], os.path.join(unpacked, "mjil"))
    try:
        inputs = {p: Path(p).read_bytes() for p in spec["inputs"]}
        trainable = tune.with_resources(
            tune.with_parameters(_trial, spec=spec, inputs=inputs), {"cpu": 1})
        experiment = tune_dir / "ray" / "tune"
        if spec["resume"] and tune.Tuner.can_restore(str(experiment)):
            print(f"tune: resuming {experiment}", flush=True)
            tuner = tune.Tuner.restore(str(experiment), trainable, resume_unfinished=True,
                                       resume_errored=True)
        else:
            if spec["scheduler"] == "asha":
                scheduler = _recording(ASHAScheduler, tune_dir / "scheduler_stops")(
                    time_attr="mjil_iteration", max_t=spec["max_t"],
                    grace_period=spec["grace_period"], reduction_factor=2)
            else:
                scheduler = FIFOScheduler()
            if spec["search"] == "optuna":
                from ray.tune.search.optuna import OptunaSearch
                search = OptunaSearch(seed=spec["seed"])
            else:
                from ray.tune.search.basic_variant import BasicVariantGenerator
                search = BasicVariantGenerator(random_state=spec["seed"])
            tuner = tune.Tuner(
                trainable, param_space=_space(tune, spec["params"]),
                tune_config=tune.TuneConfig(metric=spec["metric"], mode=spec["mode"],
                                            num_samples=spec["num_samples"],
                                            scheduler=scheduler, search_alg=search),
                run_config=tune.RunConfig(name="tune", storage_path=str(tune_dir / "ray"),
                                          verbose=0,
                                          callbacks=[_Progress(spec)]))
        results = tuner.fit()
        return _write_tune_csv(spec, results)
    finally:
        ray.shutdown()
        shutil.rmtree(unpacked, ignore_errors=True)


def _recording(scheduler_class, stops: Path):
    """`scheduler_class` that also writes `stops/<trial_id>` (the iteration) whenever it stops a
    trial before `max_t`: tune.csv's "stopped early" is the scheduler's own decision, kept on
    disk so that a restored tune knows it too."""

    class Recording(scheduler_class):
        def on_trial_result(self, tune_controller, trial, result):
            decision = super().on_trial_result(tune_controller, trial, result)
            t = result.get(self._time_attr)
            if decision == self.STOP and t is not None and t < self._max_t:
                stops.mkdir(exist_ok=True)
                (stops / trial.trial_id).write_text(f"{int(t)}\n")
            return decision

    Recording.__name__ = Recording.__qualname__ = f"Recording{scheduler_class.__name__}"
    return Recording


class _Progress:
    """One line per finished trial, and the counts (Tune's own table is turned off)."""

    def __new__(cls, spec):
        from ray.tune import Callback

        class Progress(Callback):
            def on_trial_complete(self, iteration, trials, trial, **info):
                self._line(trials, trial, "done")

            def on_trial_error(self, iteration, trials, trial, **info):
                self._line(trials, trial, "failed")

            def _line(self, trials, trial, what):
                m = trial.last_result or {}
                others = [t.status for t in trials if t is not trial]
                finished = sum(s in ("TERMINATED", "ERROR") for s in others) + 1
                running = others.count("RUNNING")
                # Trials the search has not made yet are pending too.
                pending = others.count("PENDING") + max(
                    spec["num_samples"] - len(trials), 0)
                print(f"{what} {trial.trial_id}: {spec['metric']} {m.get(spec['metric'])} after "
                      f"{m.get('training_iteration', 0)} iteration(s) ({finished} done, {running} "
                      f"running, {pending} pending)", flush=True)

        return Progress()


def _write_tune_csv(spec: dict, results) -> int:
    """tune.csv, best trial first: the flags, iterations, the metric, and how each ended
    (written through the Rust side's CSV writer, atomically)."""

    metric = spec["metric"]
    stops = Path(spec["dir"]) / "scheduler_stops"
    rows, failed = [], 0
    for r in results:
        m = r.metrics or {}
        k = int(m.get("mjil_iteration", 0))
        name = Path(r.path).name if r.path else ""
        trial = m.get("trial_id", name)
        # The trial's own n_iter (it may be tuned).
        n_iter = int(r.config.get("n_iter", spec["n_iter"]))
        if r.error:
            failed += 1
            status, why = "error", str(r.error).strip().splitlines()[-1]
        elif (stops / str(trial)).is_file() and k < n_iter:
            status = "stopped early"
            why = (f"{spec['scheduler']} stopped it after {k} of {n_iter} iterations: its "
                   f"{metric} was below the cutoff of its rung")
        else:
            status, why = "completed", ""
        value = m.get(metric, float("nan"))
        trial_dir = m.get("mjil_logdir", "")
        rows.append({"trial": trial, **{p["name"]: r.config.get(p["name"]) for p in spec["params"]},
                     "iterations": k, metric: value, "status": status, "why": why,
                     "logdir": trial_dir})
    sign = -1 if spec["mode"] == "max" else 1
    rows.sort(key=lambda r: (r[metric] != r[metric], sign * (r[metric] if r[metric] == r[metric] else 0)))
    header = list(rows[0]) if rows else ["trial"]
    cells = [["" if r[h] is None else str(r[h]) for h in header] for r in rows]
    from . import _mjil
    _mjil.write_csv(Path(spec["dir"]) / "tune.csv", header, cells)
    stopped = sum(r["status"] == "stopped early" for r in rows)
    print(f"tune: {len(rows)} trials, {stopped} stopped early, {failed} failed; best "
          f"{metric} {rows[0][metric] if rows else None}", flush=True)
    return 1 if failed else 0


def main(argv: list[str]) -> int:
    if len(argv) != 2 or argv[0] not in ("sweep", "tune"):
        print("usage: python -m mjil._ray sweep|tune SPEC.json", file=sys.stderr)
        return 2
    try:
        return sweep(argv[1]) if argv[0] == "sweep" else tune_main(argv[1])
    except KeyboardInterrupt:
        print("ray: interrupted; rerun the same sweep to finish it (finished runs are kept)",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
