"""`MjilEnv`: one of mjil's Rust envs as a `gymnasium.Env`, equal to Gymnasium's own.

Spaces, observation and info values (with their Python and numpy types), seeding and errors
follow Gymnasium's MuJoCo envs; `gymnasium.make("mjil/Hopper-v4")` adds the same wrappers
(`TimeLimit`, `OrderEnforcing`, `PassiveEnvChecker`) that `gymnasium.make("Hopper-v4")` does.
"""

from __future__ import annotations

import numbers
import sys
from typing import Any

import numpy as np
import gymnasium as gym
from gymnasium import error, spaces

from . import _mjil

# Gymnasium's metadata of its MuJoCo envs; render_fps is 1 / dt, set per instance.
_RENDER_MODES = ["rgb_array"]


def number_value(value: Any) -> int | float | None:
    """A number by its value, numpy's as Python's (np.float32(0.1) is 0.10000000149011612, as
    Gymnasium's env computes with it); None for anything else. The one rule for env arguments
    and the trainer's settings."""
    if isinstance(value, bool) or isinstance(value, np.bool_):
        return None
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        return float(value)
    return None


def option_text(name: str, value: Any) -> str:
    """A Gymnasium constructor argument in the syntax of mjil's env options."""
    if isinstance(value, bool) or isinstance(value, np.bool_):
        return "true" if value else "false"
    if isinstance(value, (tuple, list, np.ndarray)):
        return ",".join(repr(float(v)) for v in value)
    number = number_value(value)
    if number is not None:
        return repr(number)
    if isinstance(value, str):
        return value
    raise TypeError(f"{name}: expected a number, a bool, a (low, high) pair or a str, got {type(value).__name__}")


def options(kwargs: dict[str, Any]) -> list[tuple[str, str]]:
    return [(k, option_text(k, v)) for k, v in kwargs.items()]


def check_seed(seed: Any, what: str = "seed", offset: int = 0) -> int | None:
    """Gymnasium's seed rule (a non-negative Python int or None), within mjil's 64 bits: the
    Rust side's rule (`offset` is added first, as a vector env seeds env i with seed + i)."""
    return _mjil.check_seed(seed, what, offset)


class MjilEnv(gym.Env):
    """A Gymnasium env backed by mjil's Rust env `env_id` (e.g. ``"Hopper-v4"``).

    Keyword arguments are Gymnasium's constructor arguments for that env, by name
    (``ctrl_cost_weight=0.1``, ``healthy_z_range=(0.8, 2.0)``, ``xml_file=...``). Like
    Gymnasium's unwrapped MuJoCo envs it never truncates by itself: ``gymnasium.make`` adds the
    1000-step ``TimeLimit``.
    """

    metadata = {"render_modes": _RENDER_MODES, "render_fps": 20}

    def __init__(self, env_id: str, render_mode: str | None = None, width: int = 480,
                 height: int = 480, **kwargs: Any) -> None:
        if env_id not in _mjil.ENV_IDS:
            raise error.UnregisteredEnv(f"No mjil env {env_id!r}; mjil has {', '.join(_mjil.ENV_IDS)}")
        if render_mode is not None and render_mode not in _RENDER_MODES:
            raise ValueError(f"render_mode must be one of {_RENDER_MODES} or None, got {render_mode!r}")
        self._options = options(kwargs)
        self._env = _mjil.Env(env_id, self._options, sys.maxsize)
        # Gymnasium's `init_qpos`/`init_qvel`: the model's state when the env is made.
        self.init_qpos, self.init_qvel = self._env.qpos().copy(), self._env.qvel().copy()
        # Gymnasium keeps each constructor argument as `_<name>` (`_ctrl_cost_weight`): the
        # value given, else the default mjil declares (read-only: the Rust env holds them).
        declared = _mjil.env_facts(env_id)["defaults"]
        self._arguments = {name: kwargs.get(name, default) for name, default in declared.items()
                           if name not in ("xml_file", "frame_skip")}
        spec = self._env.spec()
        self.env_id = env_id
        self.frame_skip = spec["frame_skip"]
        self._dt = spec["dt"]
        self.metadata = {"render_modes": _RENDER_MODES, "render_fps": int(np.round(1.0 / self.dt))}
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.observation_space = spaces.Box(-np.inf, np.inf, (spec["obs_dim"],), np.float64)
        self.action_space = spaces.Box(np.array(spec["action_low"], np.float32),
                                       np.array(spec["action_high"], np.float32), dtype=np.float32)
        # Gymnasium's step, done in Rust: shape and dtype checks, ResetNeeded, the step with the
        # GIL released, and the result with Gymnasium's types (see env.rs).
        self.step = self._env.step

    def __getattr__(self, name: str) -> Any:
        arguments = self.__dict__.get("_arguments", {})
        if name.startswith("_") and name[1:] in arguments:
            return arguments[name[1:]]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("_") and name[1:] in self.__dict__.get("_arguments", {}):
            raise AttributeError(
                f"{name} is fixed when the env is made (the Rust env holds it): pass "
                f"{name[1:]}={value!r} to gymnasium.make('mjil/{self.env_id}', ...) instead")
        if name == "frame_skip" and "frame_skip" in self.__dict__:
            raise AttributeError(
                f"frame_skip is fixed when the env is made (the Rust env steps it): pass "
                f"frame_skip={value!r} to gymnasium.make('mjil/{self.env_id}', ...) (v5 ids)")
        super().__setattr__(name, value)

    @property
    def dt(self) -> float:
        """Gymnasium's `dt`: `model.opt.timestep * frame_skip` (read-only, as Gymnasium's)."""
        return self._dt

    def __getstate__(self) -> dict[str, Any]:
        """A pickle or ``copy.deepcopy`` holds the Rust env's whole state (MuJoCo's integration
        state, the reset-noise generator, the step counter): the copy continues the same
        trajectory. The render worker is not copied; the copy starts its own."""
        state = self.__dict__.copy()
        del state["step"]
        state["_env"] = self._env.save_state()
        if self.__dict__.get("_model_shared"):
            # An edited model (masses, frictions) goes with the copy, as Gymnasium's does.
            state["_mj_model"] = self.model
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        saved = state.pop("_env")
        model = state.pop("_mj_model", None)
        self.__dict__.update(state)
        self._env = _mjil.Env(self.env_id, self._options, sys.maxsize)
        if model is not None:
            _mjil.copy_model(self._env, model)
        self._env.load_state(saved)
        # The copy's init_qpos/init_qvel (edited or not) hold before its next reset too (the
        # info of a step reads them: Humanoid's z_distance_from_origin).
        self._push_init_state()
        self.step = self._env.step

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = check_seed(seed)
        super().reset(seed=seed)
        # Gymnasium's reset_model reads init_qpos/init_qvel: an edit (in place or a new array)
        # counts from the next reset, as there.
        self._push_init_state()
        return self._env.reset(seed)

    def _push_init_state(self) -> None:
        self._env.set_init_state(np.ascontiguousarray(self.init_qpos, dtype=np.float64),
                                 np.ascontiguousarray(self.init_qvel, dtype=np.float64))

    def step(self, action):
        """Gymnasium's ``step`` (an instance's ``step`` is the native one, set in ``__init__``)."""
        return self._env.step(action)

    def set_state(self, qpos, qvel) -> None:
        """Gymnasium's `MujocoEnv.set_state`: writes qpos and qvel, then `mj_forward`."""
        self._env.set_state(np.ascontiguousarray(qpos, dtype=np.float64),
                            np.ascontiguousarray(qvel, dtype=np.float64))

    @property
    def model(self) -> "mujoco.MjModel":
        """Gymnasium's `model`: mujoco's own `MjModel` over the model the Rust env steps, so
        an edit (``model.body_mass[1] *= 1.2``, ``model.geom_friction``) counts from the next
        step, as on Gymnasium's env."""
        self._model_shared = True
        return _mjil.mujoco_objects(self._env)[0]

    @property
    def data(self) -> "mujoco.MjData":
        """Gymnasium's `data`: mujoco's own `MjData` over the state the Rust env steps: a
        read sees the live state (``data.xpos``, ``data.cfrc_ext``), a write counts from the
        next step."""
        return _mjil.mujoco_objects(self._env)[1]

    def do_simulation(self, ctrl, n_frames) -> None:
        """Gymnasium's `do_simulation`: `ctrl` into `data.ctrl`, `n_frames` MuJoCo steps, then
        `mj_rnePostConstraint`, on the state the env steps (the step counter is untouched)."""
        import mujoco

        if np.array(ctrl).shape != (self.action_space.shape[0],):
            raise ValueError(
                f"Action dimension mismatch. Expected {(self.action_space.shape[0],)}, found {np.array(ctrl).shape}")
        model, data = self.model, self.data
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=n_frames)
        mujoco.mj_rnePostConstraint(model, data)

    @property
    def qpos(self) -> np.ndarray:
        return self._env.qpos()

    @property
    def qvel(self) -> np.ndarray:
        return self._env.qvel()

    @property
    def is_healthy(self) -> bool:
        """Gymnasium's `is_healthy` of the current state (the Rust env's own rule)."""
        return self._health()[0]

    @property
    def healthy_reward(self) -> float:
        """Gymnasium's `healthy_reward` property (what the next step pays for health)."""
        return self._health()[1]

    def _health(self) -> tuple[bool, float]:
        health = self._env.health()
        if health is None:
            raise AttributeError(f"{self.env_id} has no is_healthy or healthy_reward (nor has Gymnasium's)")
        return health

    def state_vector(self) -> np.ndarray:
        return np.concatenate([self._env.qpos(), self._env.qvel()])

    def render(self):
        """An ``(height, width, 3)`` uint8 frame of the current state, drawn by Gymnasium's
        own MuJoCo renderer in a worker process (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                f'You can specify the render_mode at initialization, e.g. gym.make("mjil/{self.env_id}", render_mode="rgb_array")')
            return None
        return self._env.render(self.width, self.height)

    def close(self) -> None:
        self._env.close()
