"""The wheel (./scripts/build-wheel, which ./scripts/setup runs) in a fresh venv that has only
the pinned mujoco, gymnasium and numpy: it imports, finds the libmujoco of the installed mujoco
package without LD_LIBRARY_PATH, and refuses another mujoco version by name."""

import os
import subprocess
import sys
import venv
from pathlib import Path

from conftest import ROOT


def pins():
    want = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        name = line.split("==")[0].strip()
        if name in ("mujoco", "gymnasium", "numpy"):
            want[name] = line.strip()
    return list(want.values())


def wheel():
    (w,) = sorted((ROOT / "target" / "wheels").glob("mjil-*.whl"))
    return w


def clean_env():
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_LIBRARY", "MJIL_"))}
    return env


def test_the_wheel_installs_and_imports_in_a_fresh_venv(tmp_path):
    target = tmp_path / "venv"
    venv.create(target, with_pip=True)
    py = target / "bin" / "python"
    pip = [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    subprocess.run(pip + pins(), check=True, env=clean_env())
    subprocess.run(pip + ["--no-deps", str(wheel())], check=True, env=clean_env())
    code = ("import mjil, gymnasium as gym, numpy as np; "
            "e = gym.make('mjil/Hopper-v4'); o, _ = e.reset(seed=0); "
            "print(mjil.__version__, mjil._mjil.MUJOCO_VERSION, o.shape, e.step(np.zeros(3))[1] > 0)")
    out = subprocess.run([str(py), "-c", code], cwd=tmp_path, env=clean_env(), capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0.1.0", "3.17.0", "(11,)", "True"]
    # The extension's libmujoco is the one inside that venv's mujoco package.
    maps = subprocess.run([str(py), "-c", "import mjil; print(open('/proc/self/maps').read())"],
                          cwd=tmp_path, env=clean_env(), capture_output=True, text=True, check=True).stdout
    libs = {line.split()[-1] for line in maps.splitlines() if "libmujoco" in line}
    assert len(libs) == 1 and str(target) in libs.pop()
    # Without importing the mujoco package (which slows MuJoCo's stepping in the process).
    mods = subprocess.run([str(py), "-c", "import sys, mjil, gymnasium as gym; gym.make('mjil/Ant-v5').reset(seed=0); "
                           "print('mujoco' in sys.modules)"], cwd=tmp_path, env=clean_env(), capture_output=True,
                          text=True, check=True).stdout
    assert mods.strip() == "False"


def test_another_mujoco_version_is_refused_by_name(tmp_path):
    # An installed mujoco 3.16.0 as importlib.metadata sees it, ahead on sys.path.
    fake = tmp_path / "fake" / "mujoco-3.16.0.dist-info"
    fake.mkdir(parents=True)
    (fake / "METADATA").write_text("Metadata-Version: 2.1\nName: mujoco\nVersion: 3.16.0\n")
    env = dict(os.environ, PYTHONPATH=str(fake.parent))
    out = subprocess.run([sys.executable, "-c", "import mjil"], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode != 0
    assert "ImportError: mjil was built for mujoco 3.17.0, but mujoco 3.16.0 is installed" in out.stderr
