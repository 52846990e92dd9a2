"""`MjilVectorEnv`: mjil's threaded Rust vector env as a `gymnasium.vector.VectorEnv`.

What `gymnasium.make_vec("mjil/Hopper-v4", num_envs=64, vectorization_mode="vector_entry_point")`
returns. It behaves as Gymnasium's `SyncVectorEnv` of the same envs (seeds, NEXT_STEP, SAME_STEP and
DISABLED autoreset, infos as arrays with `_key` masks), with the envs stepped in Rust on
`num_threads` threads (every core by default) while the GIL is released; results do not
depend on `num_threads`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium import error, spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _mjil
from ._env import MjilEnv, options

# The attributes every env of the vector env has (Gymnasium's `env.get_wrapper_attr(name)`),
# equal for all of them: those of a single MjilEnv of the same id and arguments that stepping
# does not change, plus each constructor argument as `_<name>`.
_ENV_ATTRS = ("observation_space", "action_space", "metadata", "render_mode", "spec", "env_id",
              "frame_skip", "dt", "init_qpos", "init_qvel")


class _SubEnv:
    """Env ``i`` of a vector env as ``call``/``get_attr`` reach it (its ``unwrapped``): its
    live state (``qpos``, ``qvel``, ``state_vector()``) and mujoco's own ``model`` and
    ``data`` over the memory the Rust env steps, as a single env's."""

    def __init__(self, venv: "MjilVectorEnv", i: int) -> None:
        self._venv, self._i = venv, i

    @property
    def unwrapped(self) -> "_SubEnv":
        return self

    @property
    def qpos(self) -> np.ndarray:
        return self._venv._venv.env_state(self._i)[0]

    @property
    def qvel(self) -> np.ndarray:
        return self._venv._venv.env_state(self._i)[1]

    def state_vector(self) -> np.ndarray:
        return np.concatenate(self._venv._venv.env_state(self._i))

    @property
    def model(self):
        return self._venv._venv.mujoco_objects(self._i)[0]

    @property
    def data(self):
        return self._venv._venv.mujoco_objects(self._i)[1]

    def __getattr__(self, name: str) -> Any:
        return self._venv._env_attr(self._i, name)

    def __repr__(self) -> str:
        return f"<env {self._i} of {self._venv.num_envs} mjil/{self._venv.env_id}>"


# What each env's view (`_SubEnv`) answers itself: its own state, not the fixed attributes.
_LIVE_ATTRS = ("unwrapped", "qpos", "qvel", "state_vector", "model", "data")


class MjilVectorEnv(VectorEnv):
    """``num_envs`` copies of mjil's env ``env_id``; keyword arguments are the env's
    constructor arguments (as for one env), plus ``max_episode_steps`` (1000),
    ``num_threads`` (None: every core, as the command line's default), ``autoreset_mode``
    (``AutoresetMode.NEXT_STEP``) and ``copy`` (True: return copies of the observation array,
    as `SyncVectorEnv` does; False: the array mjil copies each result into, overwritten by the
    next call and read-only: numpy refuses to make it writeable)."""

    def __init__(self, env_id: str, num_envs: int = 1, *, max_episode_steps: int | None = 1000,
                 num_threads: int | None = None, autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 copy: bool = True, render_mode: str | None = None, **kwargs: Any) -> None:
        if env_id not in _mjil.ENV_IDS:
            raise error.UnregisteredEnv(f"No mjil env {env_id!r}; mjil has {', '.join(_mjil.ENV_IDS)}")
        if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive int, got {num_envs!r}")
        if num_threads is not None and (not isinstance(num_threads, (int, np.integer))
                                        or isinstance(num_threads, bool) or num_threads < 1):
            raise ValueError(f"num_threads must be a positive int or None, got {num_threads!r}")
        if render_mode is not None:
            raise ValueError("mjil's vector env does not render; make single envs with render_mode='rgb_array'")
        mode = autoreset_mode if isinstance(autoreset_mode, AutoresetMode) else AutoresetMode(autoreset_mode)
        names = {AutoresetMode.NEXT_STEP: "NextStep", AutoresetMode.SAME_STEP: "SameStep",
                 AutoresetMode.DISABLED: "Disabled"}
        # What a pickle remakes the vector env from (then it loads the envs' states).
        self._init = dict(kwargs, env_id=env_id, num_envs=num_envs, max_episode_steps=max_episode_steps,
                          num_threads=num_threads, autoreset_mode=mode, copy=copy)
        self._kwargs = dict(kwargs)
        self._venv = _mjil.VecEnv(env_id, options(kwargs), int(num_envs),
                                  None if num_threads is None else int(num_threads),
                                  max_episode_steps, names[mode])
        spec = self._venv.spec()
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.num_threads = self._venv.num_threads
        self.copy = copy
        self.autoreset_mode = mode
        self.render_mode = None
        self.metadata = {"render_modes": [], "render_fps": int(np.round(1.0 / spec["dt"])),
                         "autoreset_mode": mode}
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (spec["obs_dim"],), np.float64)
        self.single_action_space = spaces.Box(np.array(spec["action_low"], np.float32),
                                              np.array(spec["action_high"], np.float32), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._act_shape = (self.num_envs, spec["act_dim"])
        (self._obs, self._reward, self._terminated, self._truncated, self._info, self._info_mask,
         self._final_mask, self._final_obs, self._final_info, self._final_info_mask) = self._venv.arrays()
        self._keys = self._venv.info_keys()
        # Which values numpy computes in the action's dtype: the Rust env's rule (one rule for
        # the single and the vector env).
        self._kinds = self._venv.info_kinds()
        # Each key's columns of the info arrays.
        ends = np.cumsum(self._venv.info_widths())
        self._columns = [slice(int(e - w), int(e)) for e, w in zip(ends, self._venv.info_widths())]
        # What `set_attr` gave each env; the one single env its fixed attributes come from.
        self._attrs: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        self._single: MjilEnv | None = None

    def _infos(self, values: np.ndarray, mask: np.ndarray, f32: bool) -> dict[str, Any]:
        # As SyncVectorEnv's `_add_info` builds them: one array per key (zeros where an env
        # lacks it; the Rust side writes them so) and its `_key` mask; keys no env has are left
        # out. numpy computes the control cost in the action's dtype; Python ints batch as
        # int64; an array value (Humanoid-v5's tendons) as (num_envs, length) float64; every
        # other value (numpy or Python floats) as float64.
        infos: dict[str, Any] = {}
        for k, kind, cols in zip(self._keys, self._kinds, self._columns):
            m = mask[:, cols.start]
            if not m.any():
                continue
            if kind == "array":
                infos[k] = values[:, cols].copy()
            elif kind == "int":
                infos[k] = values[:, cols.start].astype(np.int64)
            elif f32 and kind == "action":
                infos[k] = values[:, cols.start].astype(np.float32)
            else:
                infos[k] = values[:, cols.start].copy()
            infos["_" + k] = m.copy()
        return infos

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        if seed is not None and not isinstance(seed, (int, np.integer, np.bool_)):
            seed = list(seed)  # one seed per env, from any iterable, as SyncVectorEnv takes them
        mask = None
        if options is not None and "reset_mask" in options:
            mask = options["reset_mask"]
            if not isinstance(mask, np.ndarray):
                raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
            if mask.shape != (self.num_envs,):
                raise ValueError(f"`options['reset_mask']` must have shape `({self.num_envs},)`, got {mask.shape}")
            if mask.dtype != np.bool_:
                raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
            if not np.any(mask):
                raise ValueError(
                    f"`options['reset_mask']` must contain a boolean array with at least one True value, got reset_mask={mask}")
            mask = np.ascontiguousarray(mask)
        # The seed rule (and seed + i) is the Rust side's.
        self._venv.reset(seed, mask)
        if seed is not None:
            # Gymnasium's vector envs seed their own np_random from the first seed.
            first = seed[0] if isinstance(seed, list) else seed
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(first)
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._infos(self._info, self._info_mask, False)

    def step(self, actions):
        a = actions if type(actions) is np.ndarray else np.asarray(actions)
        if a.shape != self._act_shape:
            raise ValueError(f"actions have shape {a.shape}; expected {self._act_shape} (num_envs, act_dim)")
        f32 = a.dtype == np.float32
        if f32 or a.dtype == np.float64:
            self._venv.step(a)
        elif a.dtype.kind in "fiub":
            self._venv.step(a.astype(np.float64))
        else:
            raise TypeError(f"actions have dtype {a.dtype}; expected a float array")
        infos = self._infos(self._info, self._info_mask, f32)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and self._final_mask.any():
            done = self._final_mask
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = self._final_obs[i].copy()
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"] = self._infos(self._final_info, self._final_info_mask & done[:, None], f32)
            infos["_final_info"] = done.copy()
        obs = self._obs.copy() if self.copy else self._obs
        return obs, self._reward.copy(), self._terminated.copy(), self._truncated.copy(), infos

    def _fixed(self, name: str) -> bool:
        """Whether `name` is one of the envs' fixed attributes (`_ENV_ATTRS`, `_<argument>`)."""
        if self._single is None:
            self._single = MjilEnv(self.env_id, **self._kwargs)
        return name in _ENV_ATTRS or (name.startswith("_") and name[1:] in self._single._arguments)

    def _env_attr(self, i: int, name: str) -> Any:
        if name in self._attrs[i]:
            return self._attrs[i][name]
        if name in _LIVE_ATTRS:
            return getattr(_SubEnv(self, i), name)
        if self._fixed(name):
            return getattr(self._single, name)
        raise AttributeError(
            f"mjil's {self.env_id} envs step in Rust: they have no attribute {name!r} (they have "
            f"{', '.join(_ENV_ATTRS + _LIVE_ATTRS)}, each constructor argument as _<name>, and what "
            f"set_attr gave)")

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """Each env's attribute `name`, as `SyncVectorEnv.get_attr` gives it: see `call`."""
        return self.call(name)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """`SyncVectorEnv.call`: each env's attribute `name`, called with the arguments when
        callable. The envs live in Rust: they have the single env's fixed attributes
        (spaces, metadata, `frame_skip`, `dt`, `init_qpos`, `init_qvel`, `_<argument>`), their
        live state (`qpos`, `qvel`, `state_vector`, mujoco's `model` and `data`, `unwrapped`)
        and what `set_attr` gave them."""
        out = []
        for i in range(self.num_envs):
            value = self._env_attr(i, name)
            out.append(value(*args, **kwargs) if callable(value) else value)
        return tuple(out)

    def set_attr(self, name: str, values: list[Any] | tuple[Any, ...] | Any) -> None:
        """`SyncVectorEnv.set_attr`: one value for every env, or a list of one per env. The
        fixed attributes (constructor arguments, spaces, ...) are refused: the Rust envs hold
        them; pass the argument to `gymnasium.make_vec` instead."""
        if not isinstance(values, (list, tuple)):
            values = [values for _ in range(self.num_envs)]
        if len(values) != self.num_envs:
            raise ValueError(
                f"Values must be a list or tuple with length equal to the number of environments. "
                f"Got `{len(values)}` values for {self.num_envs} environments.")
        for i, value in enumerate(values):
            self._set_env_attr(i, name, value)

    def _set_env_attr(self, i: int, name: str, value: Any) -> None:
        if name in _LIVE_ATTRS or self._fixed(name):
            raise AttributeError(
                f"{name} is fixed when the envs are made (the Rust envs hold it): pass it to "
                f"gymnasium.make_vec('mjil/{self.env_id}', ...) instead")
        self._attrs[i][name] = value

    # Attributes Gymnasium sets on a vector env that a copy keeps (make_vec's spec, the seeded
    # np_random).
    _KEPT = ("spec", "_np_random", "_np_random_seed")

    def __getstate__(self) -> dict[str, Any]:
        """A pickle (SubprocVecEnv, Ray) or ``copy.deepcopy`` holds every env's whole state:
        the copy continues the same trajectories, autoresets included."""
        if self._venv is None:
            raise ValueError("a closed mjil vector env cannot be pickled")
        return {"init": self._init, "state": self._venv.save_state(), "attrs": self._attrs,
                "kept": {k: self.__dict__[k] for k in self._KEPT if k in self.__dict__}}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(**state["init"])
        self._venv.load_state(state["state"])
        self._attrs = state["attrs"]
        self.__dict__.update(state["kept"])

    def close_extras(self, **kwargs: Any) -> None:
        if self._single is not None:
            self._single.close()
        self._venv = None
