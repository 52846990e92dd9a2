"""The wheel in a venv of its own (target/venv-wheel, which scripts/setup-test makes before the
tests from the wheel and what it declares, at requirements.txt's pins: nothing is installed
here): it imports, finds the libmujoco of the installed mujoco package without
LD_LIBRARY_PATH, renders and runs run_hw1 with its videos on what it declares alone, and
refuses another mujoco version by name."""

import hashlib
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT, need_experts

VENV = ROOT / "target" / "venv-wheel"


def wheel() -> Path:
    """The wheel under test: MJIL_WHEEL (./scripts/test sets it), else target/wheels'."""
    if os.environ.get("MJIL_WHEEL"):
        return Path(os.environ["MJIL_WHEEL"])
    (w,) = sorted((ROOT / "target" / "wheels").glob("mjil-*.whl"))
    return w


def clean_env():
    return {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "LD_LIBRARY", "MJIL_"))}


def venv_python() -> Path:
    py = VENV / "bin" / "python"
    if not py.exists():
        pytest.fail(f"{VENV} does not exist: ./scripts/test makes it (scripts/setup-test WHEEL) before the tests")
    return py


def run_in_venv(code: str, cwd: Path, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(venv_python()), "-c", code], cwd=cwd, env=clean_env(), capture_output=True,
                          text=True, **kw)


def test_the_venv_holds_this_wheel_and_only_what_it_declares(tmp_path):
    py = venv_python()
    # The installed extension is the wheel's, byte for byte.
    with zipfile.ZipFile(wheel()) as z:
        (name,) = [n for n in z.namelist() if n.startswith("mjil/_mjil") and n.endswith(".so")]
        want = hashlib.sha256(z.read(name)).hexdigest()
    out = run_in_venv("import mjil._mjil as m; print(m.__file__)", tmp_path, check=True)
    assert hashlib.sha256(Path(out.stdout.strip()).read_bytes()).hexdigest() == want
    # Nothing but mjil and its declared dependencies' closure: no torch, ray, pytest ...
    freeze = subprocess.run([str(py), "-m", "pip", "freeze"], env=clean_env(), capture_output=True, text=True,
                            check=True).stdout.lower()
    for extra in ("torch", "ray", "pytest", "stable-baselines3", "maturin"):
        assert f"\n{extra}==" not in "\n" + freeze, freeze


def test_the_wheel_imports_and_finds_its_libmujoco(tmp_path):
    code = ("import mjil, gymnasium as gym, numpy as np; "
            "e = gym.make('mjil/Hopper-v4'); o, _ = e.reset(seed=0); "
            "print(mjil.__version__, mjil._mjil.MUJOCO_VERSION, o.shape, e.step(np.zeros(3))[1] > 0)")
    out = run_in_venv(code, tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0.1.0", "3.17.0", "(11,)", "True"]
    # The extension's libmujoco is the one inside that venv's mujoco package.
    maps = run_in_venv("import mjil; print(open('/proc/self/maps').read())", tmp_path, check=True).stdout
    libs = {line.split()[-1] for line in maps.splitlines() if "libmujoco" in line}
    assert len(libs) == 1 and str(VENV) in libs.pop()
    # Without importing the mujoco package (which slows MuJoCo's stepping in the process).
    mods = run_in_venv("import sys, mjil, gymnasium as gym; gym.make('mjil/Ant-v5').reset(seed=0); "
                       "print('mujoco' in sys.modules)", tmp_path, check=True).stdout
    assert mods.strip() == "False"


def test_what_the_wheel_declares_is_enough_to_check_render_and_run_with_videos(tmp_path):
    # Gymnasium's check_env (which imports imageio even without a render mode), a rendered
    # frame, and run_hw1 at its default video settings: imageio, imageio-ffmpeg and PyOpenGL
    # come with the wheel.
    code = ("import gymnasium as gym, mjil; from gymnasium.utils.env_checker import check_env; "
            "check_env(gym.make('mjil/Hopper-v4').unwrapped, skip_render_check=True); "
            "f = gym.make('mjil/Hopper-v4', render_mode='rgb_array', width=64, height=48); f.reset(seed=0); "
            "print(f.render().shape)")
    out = run_in_venv(code, tmp_path, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "(48, 64, 3)", out.stdout
    d = need_experts()
    code = ("import mjil, sys; logdir, _ = mjil.run_hw1(['-epf', sys.argv[1], '-ed', sys.argv[2], "
            "'-env', 'Hopper-v4', '-exp', 'wheel', '--ep_len', '40', '--eval_batch_size', '80', "
            "'--num_agent_train_steps_per_iter', '20', '--output_dir', sys.argv[3]]); print(logdir)")
    out = subprocess.run([str(venv_python()), "-c", code, str(d / "Hopper.pkl"),
                          str(d / "expert_data_Hopper-v4.pkl"), str(tmp_path / "data")],
                         cwd=tmp_path, env=clean_env(), capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    logdir = out.stdout.split()[-1]
    assert list(Path(logdir).glob("eval_rollouts_itr0_*.mp4")), os.listdir(logdir)


@pytest.mark.parametrize("package, version, said", [
    ("mujoco", "3.16.0", "mjil was built for mujoco 3.17.0, but mujoco 3.16.0 is installed"),
    ("gymnasium", "1.3.0", "mjil reproduces gymnasium 1.4.0's MuJoCo envs, but gymnasium 1.3.0 is installed"),
])
def test_another_mujoco_or_gymnasium_version_is_refused_by_name(tmp_path, package, version, said):
    # The package at another version as importlib.metadata sees it, ahead on sys.path.
    fake = tmp_path / "fake" / f"{package}-{version}.dist-info"
    fake.mkdir(parents=True)
    (fake / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {package}\nVersion: {version}\n")
    # Ahead of the rest of PYTHONPATH (./scripts/test puts the build under test there).
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(fake.parent), os.environ.get("PYTHONPATH")])))
    out = subprocess.run([sys.executable, "-c", "import mjil"], env=env, capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode != 0
    assert f"ImportError: {said}" in out.stderr
