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
- ``mjil.sac(**settings)``: CleanRL's SAC, in-process.
- ``mjil.iqlearn(**settings)``, ``mjil.sqil(**settings)``, ``mjil.dac(**settings)``: imitation from
  demonstrations alone.
"""

from __future__ import annotations

import importlib.metadata as _metadata

# The extension is linked against one libmujoco, the one inside the installed `mujoco`
# package, which it finds beside itself in site-packages (run path $ORIGIN/../mujoco). The
# version is read from the package's metadata: importing `mujoco` itself is not needed, and it
# costs: after `import mujoco` MuJoCo's stepping runs about 13% slower in this process
# (measured on Hopper-v4, docs/benchmarks.md).
def _require(package: str, version: str, claim: str) -> None:
    """The installed `package` must be `version` (read from its metadata, not imported)."""
    try:
        installed = _metadata.version(package)
    except _metadata.PackageNotFoundError:
        raise ImportError(f"mjil needs the {package} package: pip install {package}=={version}") from None
    if installed != version:
        raise ImportError(
            f"mjil {claim}, but {package} {installed} is installed: pip install {package}=={version}")


_require("mujoco", "3.17.0", "was built for mujoco 3.17.0")
# The envs reproduce this Gymnasium's MuJoCo envs and read their XML assets from it: another
# version's envs may differ, so the pin is exact (pyproject.toml) and checked here for an
# install that skipped it (pip --no-deps).
_require("gymnasium", "1.4.0", "reproduces gymnasium 1.4.0's MuJoCo envs")

try:
    from . import _mjil
except ImportError as e:
    if "libmujoco" not in str(e):
        raise
    # mujoco installed in another site-packages than mjil: loading it first makes its
    # libmujoco the one the extension binds to.
    import mujoco as _mujoco  # noqa: F401
    from . import _mjil
from ._api import (Expert, Policy, dac, iqlearn, load_expert, load_paths, make, run_hw1, sac,  # noqa: E402
                   save_paths, sqil)
from ._env import MjilEnv  # noqa: E402
from ._registration import register_envs  # noqa: E402
from ._vector import MjilVectorEnv  # noqa: E402

__version__ = _mjil.__version__
ENV_IDS: list[str] = list(_mjil.ENV_IDS)
InputError = _mjil.InputError

register_envs()

__all__ = ["ENV_IDS", "Expert", "InputError", "MjilEnv", "MjilVectorEnv", "Policy", "dac", "iqlearn",
           "load_expert", "load_paths", "make", "run_hw1", "sac", "save_paths", "sqil", "__version__"]
