"""The package as a plain wheel: built, installed into a folder, and run from outside the checkout.

The wheel is built from a copy of the sources (so the checkout gets no ``build/``), installed with
``pip install --no-deps --target``, and exercised by a fresh interpreter whose working directory is
outside the repository and whose ``PYTHONPATH`` puts the installed folder first (the venv supplies
the dependencies; an editable install's finder comes after ``PYTHONPATH`` on ``sys.path``).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
BUILD_INPUTS = ("pyproject.toml", "README.md", "hybrid_env", "skills", "optimisation", "configs")
"""What the build reads: the project metadata, the packages and the data tree."""
REQUIRED_DATA = (
    "options/iiwa14.yaml",
    "configurations/iiwa7.yaml",
    "demonstrations/iiwa14/grasp.npz",
    "dmps/iiwa7/assembly.npz",
    "trees/hybrid.yaml",
    "train/sac_her_lowlevel.yaml",
    "optimisation/grasp_physical.yaml",
    "policies/ppo_options.zip",
    "policies/ppo_options.json",
)
"""One file of every kind of ``configs/`` (below it); the wheel carries all of them."""
PIP_TIMEOUT_S = 120
"""Upper bound (s) on one pip call; a hung build fails the test instead of the suite."""
PROBE_TIMEOUT_S = 120
"""Upper bound (s) on the installed package's probe run."""

PROBE = """
import json, sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import hybrid_env
import skills
from optimisation.physical.task import CONFIG_DIR
from hybrid_env.options import OptionLibrary, SimulatedRobot, default_library_path
from hybrid_env.resources import asset_path, config_path
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.strategies import STRATEGIES, TREE_DIR
from hybrid_env.training.checkpoints import read_sidecar
from hybrid_env.training.config import load_config
from skills.configurations import ConfigurationStore
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.tree import load_tree

env = gym.make("hybrid_env/IiwaBlockAssemblyOptions-v0", options=["reach(grasp)"])
obs, _ = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(0)
options_env = env.unwrapped
limits = options_env.low.scene.robot.limits
store = ConfigurationStore(
    config_path("configurations", "iiwa14.yaml"), "iiwa14", ARM_JOINTS, limits.lower, limits.upper
)
library = OptionLibrary.load(config_path("options", "iiwa7.yaml"))
sim = SimulatedRobot(options_env.low, options_env.library)
trees = [type(load_tree(TREE_DIR / f"{name}.yaml", sim)).__name__ for name in STRATEGIES]
dmp = CartesianDMP.load(config_path("dmps", "iiwa14", "grasp.npz"))
demonstration = Demonstration.load(config_path("demonstrations", "iiwa14", "grasp.npz"))
policy, state = read_sidecar(config_path("policies", "ppo_options.zip"))
training = load_config(config_path("train", "ppo_options.yaml"))
print(json.dumps({
    "package": hybrid_env.__file__,
    "skills": skills.__file__,
    "optimisation_configurations": str(CONFIG_DIR),
    "configs": str(config_path()),
    "assets": str(asset_path()),
    "library": str(default_library_path("iiwa14")),
    "library_store": str(options_env.library.store.path),
    "option": info["option"],
    "outcome": info["outcome"],
    "started": bool(info["started"]),
    "reward": float(reward),
    "finite": bool(all(np.all(np.isfinite(v)) for v in obs.values())),
    "terminated": bool(terminated),
    "truncated": bool(truncated),
    "configurations": store.names(),
    "iiwa7_store": str(library.store.path),
    "trees": trees,
    "dmp_weights": list(dmp.weights.shape),
    "demonstration_samples": len(demonstration.t),
    "policy_env": policy.env,
    "policy_steps": state.num_timesteps,
    "training_name": training.name,
}))
"""
"""The installed package's check, run by a fresh interpreter; prints one JSON line."""


def _data_files(folder: Path) -> set[str]:
    """Every file below ``folder`` (relative, POSIX), hidden files and folders excepted."""
    return {
        path.relative_to(folder).as_posix()
        for path in folder.rglob("*")
        if path.is_file()
        and not any(part.startswith(".") for part in path.relative_to(folder).parts)
    }


def _pip(*args: str) -> None:
    subprocess.run(
        [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q", *args],
        check=True,
        timeout=PIP_TIMEOUT_S,
        capture_output=True,
    )


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The built wheel and the folder it is installed into."""
    base = tmp_path_factory.mktemp("wheel")
    source = base / "source"
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(
                src, source / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__")
            )
        else:
            source.mkdir(exist_ok=True)
            shutil.copy2(src, source / name)
    dist = base / "dist"
    _pip("wheel", "--no-deps", "--no-build-isolation", "-w", str(dist), str(source))
    (wheel,) = dist.glob("*.whl")
    site = base / "site"
    _pip("install", "--no-deps", "--target", str(site), str(wheel))
    return wheel, site


def test_the_wheel_carries_the_models_and_every_data_file(installed: tuple[Path, Path]) -> None:
    wheel, _ = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    configs = {f"hybrid_env/configs/{name}" for name in _data_files(ROOT / "configs")}
    assets = {f"hybrid_env/assets/{name}" for name in _data_files(ROOT / "hybrid_env" / "assets")}
    kinds = {f"hybrid_env/configs/{name}" for name in REQUIRED_DATA}
    assert kinds <= configs and {"hybrid_env/assets/iiwa14.xml"} <= assets
    assert configs <= names, sorted(configs - names)
    assert assets <= names, sorted(assets - names)
    assert {"skills/tree.py", "optimisation/physical/task.py", "hybrid_env/resources.py"} <= names
    assert not any(name.startswith(("scripts/", "benchmarks/", "tests/")) for name in names)


def test_the_installed_wheel_runs_the_options_env_from_outside_the_checkout(
    installed: tuple[Path, Path], tmp_path: Path
) -> None:
    _, site = installed
    env = {**os.environ, "PYTHONPATH": str(site), "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    result = subprocess.run(
        [sys.executable, "-c", PROBE],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=PROBE_TIMEOUT_S,
    )
    assert result.returncode == 0, result.stderr[-4000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    for key in ("package", "skills"):
        package = Path(report[key])
        assert package.is_relative_to(site) and not package.is_relative_to(ROOT), package
    for key in (
        "configs",
        "assets",
        "library",
        "library_store",
        "iiwa7_store",
        "optimisation_configurations",
    ):
        assert Path(report[key]).is_relative_to(site / "hybrid_env"), (key, report[key])
    assert Path(report["library"]) == site / "hybrid_env" / "configs" / "options" / "iiwa14.yaml"
    assert report["option"] == "reach(grasp)" and report["started"]
    assert report["outcome"] == "success" and report["finite"]
    assert not (report["terminated"] or report["truncated"])
    assert {"home", "grasp", "assembly"} <= set(report["configurations"])
    shipped = sorted((ROOT / "configs" / "trees").glob("*.yaml"))
    assert report["trees"] == ["AssemblyTree"] * len(shipped) and len(shipped) == 4
    assert report["dmp_weights"][0] == 6 and report["demonstration_samples"] > 100
    assert report["policy_env"] == "hybrid_env/IiwaBlockAssemblyOptions-v0"
    assert report["policy_steps"] > 0 and report["training_name"] == "ppo_options"
