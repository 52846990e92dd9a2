"""The package's functions: envs, experts, policies, expert data and the trainer, each a thin
layer over the same Rust code the command line runs."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Callable, NamedTuple

import numpy as np
import gymnasium as gym

from . import _mjil
from ._env import number_value


def make(env_id: str, **kwargs: Any) -> gym.Env:
    """``gymnasium.make("mjil/" + env_id, **kwargs)``: mjil's Rust env with Gymnasium's
    wrappers, a drop-in for ``gymnasium.make(env_id, **kwargs)``."""
    if env_id.startswith("mjil/"):
        env_id = env_id[len("mjil/"):]
    if env_id not in _mjil.ENV_IDS:
        raise gym.error.UnregisteredEnv(f"No mjil env {env_id!r}; mjil has {', '.join(_mjil.ENV_IDS)}")
    return gym.make("mjil/" + env_id, **kwargs)


def _batch_call(native, obs) -> np.ndarray:
    x = np.asarray(obs, dtype=np.float64)
    if x.ndim == 1:
        return native.act(np.ascontiguousarray(x[None, :]))[0]
    if x.ndim != 2:
        raise ValueError(f"obs has shape {x.shape}; expected (obs_dim,) or (n, obs_dim)")
    return native.act(np.ascontiguousarray(x))


class Expert:
    """A CS285 expert policy (``Hopper.pkl`` ...), read by mjil's restricted unpickler: only
    numpy arrays and plain values come out of the file, and no code in it runs. Call it on an
    observation ``(width,)`` or a batch ``(n, width)`` for its mean actions (float64); as the
    course's loader and the command line do, observations narrower than the expert's
    ``obs_dim`` are zero-padded (``Ant.pkl`` takes 111 values, Ant-v4 observes 27) and wider
    ones truncated."""

    def __init__(self, path: str | os.PathLike) -> None:
        self._native = _mjil.Expert(os.fspath(path))
        self.obs_dim: int = self._native.obs_dim
        self.act_dim: int = self._native.act_dim
        self.path = Path(self._native.path)

    def __call__(self, obs) -> np.ndarray:
        return _batch_call(self._native, obs)

    # CS285's LoadedGaussianPolicy.get_action.
    get_action = __call__

    def __repr__(self) -> str:
        return f"Expert({str(self.path)!r}, obs_dim={self.obs_dim}, act_dim={self.act_dim})"


def load_expert(path: str | os.PathLike) -> Expert:
    """Loads a CS285 expert pickle; a refused or broken file raises ``mjil.InputError`` with
    the command line's message."""
    return Expert(path)


class Policy:
    """A policy saved by ``run_hw1`` (``policy_itr_<i>.safetensors``); call it on observations
    for its mean actions (float64). A policy trained with ``--history_len K`` reads rows of K
    observations, oldest first (``obs_dim`` is K times the env's width): ``history_len``."""

    def __init__(self, native) -> None:
        self._native = native
        self.history_len: int = native.history_len
        self.obs_dim: int = native.obs_dim
        self.act_dim: int = native.act_dim
        self.loss: str = native.loss
        self.path = Path(native.path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Policy":
        return cls(_mjil.Policy(os.fspath(path)))

    def __call__(self, obs) -> np.ndarray:
        return _batch_call(self._native, obs)

    get_action = __call__

    def act_history(self, observations) -> np.ndarray:
        """The action for the last of an episode's observations so far (``[t + 1, env width]``,
        oldest first), through the window the policy was trained on (``history_len``)."""
        return self._native.act_history(np.ascontiguousarray(observations, dtype=np.float64))

    def __repr__(self) -> str:
        return (f"Policy({str(self.path)!r}, obs_dim={self.obs_dim}, act_dim={self.act_dim}, "
                f"loss={self.loss!r}, history_len={self.history_len})")


def load_paths(path: str | os.PathLike) -> list[dict[str, np.ndarray]]:
    """CS285 expert data (``expert_data_Hopper-v4.pkl``, or mjil's ``.npz``), or a local Minari
    dataset's episodes (``"minari:mujoco/hopper/expert-v0"``, read from ``MINARI_DATASETS_PATH``
    else ``~/.minari/datasets``): a list of dicts of ``observation``, ``action``, ``reward``,
    ``next_observation`` and ``terminal`` arrays (and ``executed_action`` in data ``mjil collect
    --action_noise`` made)."""
    return _mjil.load_paths(os.fspath(path))


def save_paths(path: str | os.PathLike, paths: list[dict[str, Any]]) -> None:
    """Writes paths in CS285's format (a pickle that a bare ``pickle.load`` reads, or ``.npz``
    when the name ends so), atomically."""
    _mjil.save_paths(os.fspath(path), list(paths))


class RunResult(NamedTuple):
    """What ``run_hw1`` and ``sac`` return: the log folder and its last row of
    ``metrics.csv``."""

    logdir: Path
    metrics: dict[str, Any]


def _setting_json(v: Any) -> Any:
    """A setting's value as JSON: paths as text, numpy scalars as numbers."""
    if isinstance(v, os.PathLike):
        return os.fspath(v)
    number = number_value(v)
    if number is not None:
        return number
    raise TypeError(f"a setting's value must be a number, text, a bool or a path, not {v!r}")


def _last_metrics(logdir: Path) -> dict[str, Any]:
    records = _mjil.read_csv(logdir / "metrics.csv")
    if len(records) < 2:
        return {}
    out: dict[str, Any] = {}
    for k, v in zip(records[0], records[-1]):
        if v == "":
            out[k] = None  # not logged this iteration (Validation_Loss without a split)
            continue
        try:
            out[k] = int(v) if v.lstrip("-").isdigit() else float(v)
        except ValueError:
            out[k] = v
    return out


def run_hw1(args: list[str] | None = None, *, on_iteration: Callable[[int, dict], Any] | None = None,
            **flags: Any) -> RunResult:
    """Runs CS285's ``run_hw1`` in this process, with the GIL released: either a list of
    command-line arguments (``["-env", "Hopper-v4", ...]``) or the flags by name
    (``env_name="Hopper-v4", do_dagger=True, n_iter=5``; ``None`` leaves a setting at its
    default), or both. The settings are the command line's, with the same defaults and rules;
    ``resume=DIR`` alone continues a stopped run. Returns the log folder and the last
    metrics. Ctrl-C stops it at its next step, with every file valid, and raises
    ``KeyboardInterrupt``; a bad value raises ``ValueError`` and an unknown setting
    ``TypeError``, each naming it.
    ``on_iteration(itr, metrics)`` is called after each logged iteration with its metrics.csv
    row (a tuner reports it); an exception it raises stops the run there and is raised."""
    return _run("hw1", args, on_iteration, flags)


def _run(algorithm: str, args, on_iteration, flags: dict[str, Any]) -> RunResult:
    if isinstance(args, (str, bytes, os.PathLike)):
        # A string is a sequence of characters: each would be taken as an argument.
        raise TypeError(f"args is a list of command-line arguments, not one string: give "
                        f"shlex.split({args!r}) or the flags by name")
    argv = [str(a) for a in (args or [])]
    settings = json.dumps({k: v for k, v in flags.items() if v is not None}, default=_setting_json)
    code, logdir = _mjil.run(algorithm, argv, settings, on_iteration)
    if logdir is None:
        raise RuntimeError(f"{algorithm} ended with exit code {code} before making a log folder")
    logdir = Path(logdir)
    return RunResult(logdir, _last_metrics(logdir))


def sac(args: list[str] | None = None, *, on_iteration: Callable[[int, dict], Any] | None = None,
        **settings: Any) -> RunResult:
    """Runs ``mjil sac`` (CleanRL's SAC) in this process, with the GIL released, with the
    command line's settings by name (``env_name="HalfCheetah-v4", total_timesteps=50000``) or
    as a list of its words. Returns the log folder and its last ``metrics.csv`` row (one row
    per evaluation); ``on_iteration(itr, metrics)`` is told each row. Ctrl-C stops it at its
    next step, with every file valid, and raises ``KeyboardInterrupt``; a bad value raises
    ``ValueError`` and an unknown setting ``TypeError``, each naming it."""
    return _run("sac", args, on_iteration, settings)


def iqlearn(args: list[str] | None = None, *, on_iteration: Callable[[int, dict], Any] | None = None,
            **settings: Any) -> RunResult:
    """Runs ``mjil iqlearn`` (IQ-Learn from expert demonstrations, on SAC's learner) in this
    process, with the GIL released, with the command line's settings by name
    (``env_name="Hopper-v4", expert_data="expert_data_Hopper-v4.pkl"``) or as a list of its
    words. Returns the log folder and its last ``metrics.csv`` row (one per evaluation), as
    ``sac`` does."""
    return _run("iqlearn", args, on_iteration, settings)


def sqil(args: list[str] | None = None, *, on_iteration: Callable[[int, dict], Any] | None = None,
         **settings: Any) -> RunResult:
    """Runs ``mjil sqil`` (SAC with reward 1 on the expert's transitions and 0 on its own) in
    this process, as ``iqlearn`` does."""
    return _run("sqil", args, on_iteration, settings)


def dac(args: list[str] | None = None, *, on_iteration: Callable[[int, dict], Any] | None = None,
        **settings: Any) -> RunResult:
    """Runs ``mjil dac`` (DAC: a discriminator's reward with absorbing states at terminations,
    on SAC's learner) in this process, as ``iqlearn`` does."""
    return _run("dac", args, on_iteration, settings)


def _settings_doc(algorithm: str) -> str:
    """The settings section of a function's docstring: each setting's name, default and help
    from its declaration, the words of ``--help`` and of the manual's flag tables."""
    lines = ["", "", "Settings (by name; the command line's, with the same defaults):", ""]
    for name, default, text in _mjil.settings_help(algorithm):
        lines.append(f"    {name} (default: {default}): {text}")
    return "\n".join(lines)


run_hw1.__doc__ = (run_hw1.__doc__ or "") + _settings_doc("hw1")
sac.__doc__ = (sac.__doc__ or "") + _settings_doc("sac")
iqlearn.__doc__ = (iqlearn.__doc__ or "") + _settings_doc("iqlearn")
sqil.__doc__ = (sqil.__doc__ or "") + _settings_doc("sqil")
dac.__doc__ = (dac.__doc__ or "") + _settings_doc("dac")
