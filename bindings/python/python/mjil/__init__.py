"""mjil: MuJoCo imitation learning, from Python.

- ``mjil.make("Hopper-v4", **kwargs)``: a Gymnasium env backed by mjil's Rust env, equal to
  ``gymnasium.make("Hopper-v4", **kwargs)``. ``import mjil`` registers ``mjil/Ant-v4`` ...
  ``mjil/Walker2d-v5``, so ``gymnasium.make("mjil/Hopper-v4")`` and ``gymnasium.make_vec(
  "mjil/Hopper-v4", num_envs=64, vectorization_mode="vector_entry_point", num_threads=2)``
  (the threaded Rust vector env) work too.
- ``mjil.load_expert(path)``: a CS285 expert pickle, read by the restricted unpickler.
- ``mjil.load_paths`` / ``mjil.save_paths``: CS285 expert data.
- ``mjil.Policy.load(path)``: a policy that run_hw1 saved (safetensors).
- ``mjil.run_hw1(**flags)``: the trainer, in-process.
"""

from __future__ import annotations

import mujoco as _mujoco

# The extension is linked against one libmujoco; importing mujoco first loads the one inside
# the installed package, which the extension then uses (no LD_LIBRARY_PATH).
_BUILT_FOR = "3.17.0"
if _mujoco.__version__ != _BUILT_FOR:
    raise ImportError(
        f"mjil was built for mujoco {_BUILT_FOR}, but mujoco {_mujoco.__version__} is installed: "
        f"pip install mujoco=={_BUILT_FOR}")

from . import _mjil  # noqa: E402
from ._api import Expert, Policy, load_expert, load_paths, make, run_hw1, save_paths  # noqa: E402
from ._env import MjilEnv  # noqa: E402
from ._registration import register_envs  # noqa: E402
from ._vector import MjilVectorEnv  # noqa: E402

__version__ = _mjil.__version__
ENV_IDS: list[str] = list(_mjil.ENV_IDS)
InputError = _mjil.InputError

register_envs()

__all__ = ["ENV_IDS", "Expert", "InputError", "MjilEnv", "MjilVectorEnv", "Policy", "load_expert",
           "load_paths", "make", "run_hw1", "save_paths", "__version__"]
