"""The training pipeline: config validation, checkpoints, resuming, evaluation (tiny budgets)."""

import json
from pathlib import Path

import pytest

from hybrid_env.errors import (
    BudgetError,
    IncompatibleConfigError,
    TrainingConfigError,
    UnknownAlgorithmError,
    UnknownEnvKwargError,
    UnknownHyperparameterError,
)
from hybrid_env.training.checkpoints import latest_checkpoint, read_sidecar
from hybrid_env.training.config import load_config, parse_config
from hybrid_env.training.curves import LearningCurve
from hybrid_env.training.envs import make_env
from hybrid_env.training.session import train
from hybrid_env.training.strategy import LEARNED_OPTIONS, episode_arguments, run_learned_episode

CONFIGS = sorted((Path(__file__).resolve().parents[3] / "configs" / "train").glob("*.yaml"))
QUICK = {
    "hybrid_env/IiwaBlockAssemblyOptions-v0": {
        "env_kwargs": {"options": ["gripper(open)", "gripper(close)"], "corrected_options": []},
        "max_episode_steps": 6,
        "hyperparameters": {"n_steps": 48, "batch_size": 48, "n_epochs": 2},
    },
    "hybrid_env/IiwaBlockAssembly-v0": {
        "max_episode_steps": 24,
        "hyperparameters": {"buffer_size": 2000, "learning_starts": 48, "batch_size": 32},
    },
}
"""Per env: what makes a few hundred steps cheap (gripper options only, short episodes)."""


def quick_config(path: Path, output: Path, steps: int):
    env = load_config(path).env
    overrides = {
        **QUICK[env],
        "n_envs": 1,
        "vec_env": "dummy",
        "budget": {"timesteps": steps, "wall_clock_s": None},
        "evaluation": {"every_steps": 96, "episodes": 1, "n_envs": 1},
        "checkpoint": {"every_steps": 96},
        "output": str(output),
    }
    return load_config(path, overrides)


def test_there_are_ppo_and_sac_her_configs():
    configs = [load_config(path) for path in CONFIGS]
    kinds = {(c.algorithm, c.env, c.her is not None) for c in configs}
    assert ("ppo", "hybrid_env/IiwaBlockAssemblyOptions-v0", False) in kinds
    assert ("sac", "hybrid_env/IiwaBlockAssembly-v0", True) in kinds


@pytest.mark.slow
@pytest.mark.parametrize("path", CONFIGS, ids=[path.stem for path in CONFIGS])
def test_a_config_trains_checkpoints_resumes_and_evaluates(path, tmp_path, capsys):
    first = train(quick_config(path, tmp_path, 192), progress=False)
    assert first.num_timesteps == 192
    assert first.checkpoint.name == "step_000000192.zip" and first.checkpoint.is_file()
    assert (first.checkpoint.parent / "step_000000096.zip").is_file()
    _, state = read_sidecar(first.checkpoint)
    assert state.num_timesteps == 192 and state.sim_seconds > 0.0

    config = quick_config(path, tmp_path, 288)
    resumed = train(config, resume="latest", progress=False)
    assert resumed.num_timesteps == 288
    assert latest_checkpoint(config.run_dir).name == "step_000000288.zip"
    curve = LearningCurve.load(config.run_dir / "curve.json")
    steps = [point.env_steps for point in curve.points]
    assert steps == [0, 96, 192, 288]
    walls = [point.wall_seconds for point in curve.points]
    sims = [point.sim_seconds for point in curve.points]
    assert walls == sorted(walls) and sims == sorted(sims) and sims[-1] > sims[1] > 0.0
    assert 0.0 <= curve.points[-1].success_rate <= 1.0
    assert len(list((config.run_dir / "tensorboard").iterdir())) == 1  # the same run goes on

    from scripts.evaluate import main

    report = tmp_path / "evaluation.json"
    assert (
        main([str(resumed.checkpoint), "--episodes", "1", "--workers", "1", "--json", str(report)])
        == 0
    )
    cells = json.loads(report.read_text())["cells"]
    (cell,) = cells.values()
    assert cell["episodes"] == 1 and cell["success_rate"] in (0.0, 1.0)
    assert cell["compute_per_decision_ms_median"] > 0.0
    assert "success" in capsys.readouterr().out


@pytest.mark.slow
def test_the_learned_strategy_reports_an_episode_result(tmp_path):
    path = next(p for p in CONFIGS if load_config(p).algorithm == "ppo")
    result = train(quick_config(path, tmp_path, 48), progress=False)
    episode = run_learned_episode(result.checkpoint, perception="exact", seed=3)
    assert episode.strategy == LEARNED_OPTIONS and episode.perception == "exact"
    assert not episode.success and episode.duration > 0.0
    assert 1 <= len(episode.run.log) <= 6
    assert {record.leaf for record in episode.run.log} <= {"gripper(open)", "gripper(close)"}


@pytest.mark.parametrize(
    ("overrides", "error", "message"),
    [
        ({"algorithm": "dqn"}, UnknownAlgorithmError, r"'algorithm' is 'dqn'; accepted: ppo, sac"),
        (
            {"env_kwargs": {"colour": "red"}},
            UnknownEnvKwargError,
            r"argument\(s\) \['colour'\] that hybrid_env/IiwaBlockAssemblyOptions-v0 does not take",
        ),
        ({"budget": {"timesteps": -5}}, BudgetError, r"'budget.timesteps' must be an integer >= 1"),
        ({"budget": {"wall_clock_s": -1}}, BudgetError, r"'budget.wall_clock_s' must be a number"),
        ({"hyperparameters": {"n_stepz": 8}}, UnknownHyperparameterError, r"\['n_stepz'\]"),
        ({"her": {"n_sampled_goal": 4}}, IncompatibleConfigError, r"her needs an off-policy"),
        ({"n_envs": 0}, TrainingConfigError, r"'n_envs' must be an integer >= 1, got 0"),
    ],
)
def test_bad_configs_raise_precise_errors_naming_the_file_and_field(overrides, error, message):
    path = next(p for p in CONFIGS if load_config(p).algorithm == "ppo")
    with pytest.raises(error, match=message) as raised:
        load_config(path, overrides)
    assert str(path) in str(raised.value) and isinstance(raised.value, ValueError)


def test_sac_on_discrete_options_is_refused():
    path = next(p for p in CONFIGS if load_config(p).algorithm == "ppo")
    raw = load_config(path).raw
    raw = {**raw, "algorithm": "sac", "hyperparameters": {}}
    raw["env_kwargs"] = {**raw["env_kwargs"], "parameterised": False, "mask_unavailable": False}
    with pytest.raises(IncompatibleConfigError, match="sac needs a continuous action space"):
        parse_config(raw, source=path)


def test_a_bad_env_value_fails_before_any_training(tmp_path):
    path = next(p for p in CONFIGS if load_config(p).algorithm == "ppo")
    config = quick_config(path, tmp_path, 96)
    bad = load_config(path, {**config.raw, "env_kwargs": {"perception": "sonar"}})
    with pytest.raises(ValueError, match="unknown perception 'sonar'"):
        train(bad, progress=False)
    assert not (bad.run_dir / "checkpoints").exists()


def test_a_learned_episode_takes_the_perception_error_it_is_given() -> None:
    """The full-range config trains with 2 mm of perception noise: an episode keeps it when
    given none (None), runs with the grid's when given one (0 included), and exact perception
    has none."""
    config = load_config("configs/train/ppo_options_full.yaml")
    options = {"robot": "iiwa7", "pick_offset": 0.0, "place_offset": 0.0, "perception_bias": None}
    for noise, expected in ((None, 0.002), (0.0, 0.0), (0.005, 0.005)):
        arguments = episode_arguments(
            config, perception="position_only", perception_noise=noise, **options
        )
        env = make_env(config, **arguments)
        assert env.unwrapped.low.perception.noise_std == expected, noise
        env.close()
    exact = episode_arguments(config, perception="exact", perception_noise=0.005, **options)
    assert exact["perception_noise"] is None and exact["perception_bias"] is None
