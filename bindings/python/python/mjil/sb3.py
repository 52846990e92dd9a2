"""Stable-Baselines3 on mjil's Rust vector env: ``mjil.sb3.make_vec_env``.

``make_vec_env("Hopper-v4", n_envs=8, seed=0)`` takes SB3's ``make_vec_env`` arguments and
returns an SB3 ``VecEnv`` that behaves as SB3's ``DummyVecEnv`` of ``Monitor``-wrapped
``gymnasium.make`` envs (what SB3's own ``make_vec_env`` builds): env ``i`` is seeded with
``seed + i`` at the first reset, a finished episode resets in the same step with
``terminal_observation`` and ``TimeLimit.truncated`` in its info, rewards come as float32,
and ``info["episode"]`` carries the episode's return and length as ``Monitor`` writes them.
The envs step in Rust on ``num_threads`` threads (``vec_env_kwargs``) with the GIL released;
results do not depend on the thread count. Importing this module needs stable-baselines3.
"""

from __future__ import annotations

import time
from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from ._vector import MjilVectorEnv

__all__ = ["MjilSb3VecEnv", "make_vec_env"]


class MjilSb3VecEnv(VecEnv):
    """``n_envs`` of mjil's env ``env_id`` as an SB3 ``VecEnv`` (see the module's text)."""

    def __init__(self, env_id: str, n_envs: int = 1, env_kwargs: dict[str, Any] | None = None,
                 num_threads: int | None = None) -> None:
        self._venv = MjilVectorEnv(env_id, n_envs, num_threads=num_threads,
                                   autoreset_mode=AutoresetMode.SAME_STEP, **(env_kwargs or {}))
        self.env_id = env_id
        super().__init__(n_envs, self._venv.single_observation_space, self._venv.single_action_space)
        self._actions: np.ndarray | None = None
        self._returns = [0.0] * n_envs
        self._lengths = [0] * n_envs
        self._t_start = time.time()

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        options = self._options[0] if self._options and self._options[0] else None
        obs, infos = self._venv.reset(seed=seeds, options=options)
        self.reset_infos = self._split(infos, np.ones(self.num_envs, bool))
        self._returns = [0.0] * self.num_envs
        self._lengths = [0] * self.num_envs
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, rewards, terminated, truncated, infos = self._venv.step(self._actions)
        dones = terminated | truncated
        # A finished env's top-level info is its reset's (SAME_STEP); its step's is final_info.
        top = self._split(infos, np.ones(self.num_envs, bool))
        finals = self._split(infos.get("final_info", {}), dones)
        out = []
        for i in range(self.num_envs):
            # Monitor's sum: the rewards as Python floats, added in order.
            self._returns[i] += float(rewards[i])
            self._lengths[i] += 1
            info = top[i]
            if dones[i]:
                info, self.reset_infos[i] = finals[i], top[i]
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            if dones[i]:
                info["terminal_observation"] = infos["final_obs"][i]
                info["episode"] = {"r": round(self._returns[i], 6), "l": self._lengths[i],
                                   "t": round(time.time() - self._t_start, 6)}
                self._returns[i], self._lengths[i] = 0.0, 0
            out.append(info)
        return obs, rewards.astype(np.float32), dones, out

    def _split(self, infos: dict[str, Any], which: np.ndarray) -> list[dict[str, Any]]:
        """Gymnasium's batched infos (arrays with `_key` masks) as one dict per env, for the
        envs in `which` (the others get {})."""
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for k, v in infos.items():
            if k.startswith("_") or k in ("final_obs", "final_info"):
                continue
            mask = infos.get("_" + k)
            for i in np.flatnonzero(which):
                if mask is None or mask[i]:
                    out[i][k] = v[i]
        return out

    def close(self) -> None:
        self._venv.close()

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        """An attribute of each env: `MjilVectorEnv`'s per-env attributes (see its `call`)."""
        return [self._venv._env_attr(i, attr_name) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in self._indices(indices):
            self._venv._set_env_attr(i, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """SB3's ``env_method``: ``reset`` resets the envs at ``indices`` alone (their Monitor
        counts start again, as Monitor's reset does) and gives each one's (obs, info); any
        other name is each env's callable attribute (``state_vector``), called."""
        which = list(self._indices(indices))
        if method_name == "reset":
            mask = np.zeros(self.num_envs, bool)
            mask[which] = True
            seed = method_kwargs.pop("seed", None)
            if method_args or method_kwargs:
                raise TypeError(f"reset takes seed= alone here, got {method_args} {method_kwargs}")
            seeds = [seed if i in which else None for i in range(self.num_envs)]
            obs, infos = self._venv.reset(seed=seeds, options={"reset_mask": mask})
            split = self._split(infos, mask)
            for i in which:
                self._returns[i], self._lengths[i] = 0.0, 0
            return [(obs[i], split[i]) for i in which]
        out = []
        for i in which:
            method = self._venv._env_attr(i, method_name)
            if not callable(method):
                raise AttributeError(f"env {i}'s {method_name!r} is not a method")
            out.append(method(*method_args, **method_kwargs))
        return out

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        # Each env behaves as Monitor-wrapped (info["episode"]), as SB3's make_vec_env wraps it.
        return [issubclass(Monitor, wrapper_class) for _ in self._indices(indices)]


def make_vec_env(env_id: str, n_envs: int = 1, seed: int | None = None, start_index: int = 0,
                 monitor_dir: str | None = None, wrapper_class=None,
                 env_kwargs: dict[str, Any] | None = None, vec_env_cls=None,
                 vec_env_kwargs: dict[str, Any] | None = None, monitor_kwargs: dict[str, Any] | None = None,
                 wrapper_kwargs: dict[str, Any] | None = None):
    """SB3's ``make_vec_env`` over mjil's envs: the same arguments, the same numbers.
    ``env_id`` is mjil's id (``"Hopper-v4"`` or ``"mjil/Hopper-v4"``). With SB3's defaults it
    returns mjil's Rust vector env (``MjilSb3VecEnv``; ``vec_env_kwargs`` may give
    ``num_threads``). What needs a Python env per index (``wrapper_class``, ``monitor_dir``,
    ``monitor_kwargs``, ``wrapper_kwargs``, another ``vec_env_cls`` such as ``SubprocVecEnv``, a
    ``start_index``) is SB3's own ``make_vec_env`` over ``mjil.make`` envs: each env steps in
    Rust, one Python env per index, as SB3 builds them."""
    env_id = env_id.removeprefix("mjil/")
    per_env = [name for name, value in [("wrapper_class", wrapper_class), ("monitor_dir", monitor_dir),
                                        ("vec_env_cls", vec_env_cls), ("monitor_kwargs", monitor_kwargs),
                                        ("wrapper_kwargs", wrapper_kwargs)] if value]
    if start_index != 0:
        per_env.append("start_index")
    extra = dict(vec_env_kwargs or {})
    if per_env:
        if "num_threads" in extra:
            raise TypeError(f"mjil.sb3.make_vec_env: num_threads is for mjil's Rust vector env, which "
                            f"{', '.join(per_env)} does not use (SB3's own make_vec_env builds those envs)")
        import functools

        from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

        from ._api import make

        # mjil.make by reference: a SubprocVecEnv's child imports mjil (and registers its envs)
        # when it unpickles the env function.
        return sb3_make_vec_env(functools.partial(make, env_id), n_envs=n_envs, seed=seed,
                                start_index=start_index, monitor_dir=monitor_dir,
                                wrapper_class=wrapper_class, env_kwargs=env_kwargs,
                                vec_env_cls=vec_env_cls, vec_env_kwargs=vec_env_kwargs,
                                monitor_kwargs=monitor_kwargs, wrapper_kwargs=wrapper_kwargs)
    num_threads = extra.pop("num_threads", None)
    if extra:
        raise TypeError(f"mjil.sb3.make_vec_env: unknown vec_env_kwargs {sorted(extra)}; it takes num_threads")
    venv = MjilSb3VecEnv(env_id, n_envs, env_kwargs, num_threads)
    venv.seed(seed)
    return venv
