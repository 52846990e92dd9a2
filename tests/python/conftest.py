"""Shared fixtures of the Python package's tests (run by ./scripts/test with .venv's pytest)."""

import os
import warnings
from pathlib import Path

import pytest

import mjil  # noqa: F401  (registers mjil/<id>)

ROOT = Path(__file__).resolve().parents[2]
ENV_IDS = ["Ant-v4", "Ant-v5", "HalfCheetah-v4", "HalfCheetah-v5", "Hopper-v4", "Hopper-v5",
           "Walker2d-v4", "Walker2d-v5", "InvertedPendulum-v4", "InvertedPendulum-v5",
           "InvertedDoublePendulum-v4", "InvertedDoublePendulum-v5", "Swimmer-v4", "Swimmer-v5",
           "Reacher-v4", "Reacher-v5", "Pusher-v5", "Humanoid-v4", "Humanoid-v5", "HumanoidStandup-v4",
           "HumanoidStandup-v5"]


def experts_dir():
    """MJIL_EXPERTS, then experts/, then ../shared/experts (as the Rust tests look)."""
    for d in (os.environ.get("MJIL_EXPERTS"), ROOT / "experts", ROOT.parent / "shared" / "experts"):
        if d and (Path(d) / "Hopper.pkl").is_file():
            return Path(d)
    return None


def need_experts():
    d = experts_dir()
    if d is None:
        if os.environ.get("MJIL_REQUIRE_EXPERTS"):
            pytest.fail("expert files not found (MJIL_EXPERTS, experts/, ../shared/experts) and MJIL_REQUIRE_EXPERTS is set")
        pytest.skip("expert files not found (MJIL_EXPERTS, experts/, ../shared/experts)")
    return d


@pytest.fixture(autouse=True)
def _quiet_deprecations():
    # Gymnasium warns that v4 ids are out of date, for its own envs as for mjil's.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*is out of date.*")
        yield
