"""Resumable learning sessions, the optimisation config and the optimise_dmp script."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
import yaml

from optimisation.config import load_config, parse_config
from optimisation.costs import Acceleration, CompositeCost, Deviation, ViaPoint
from optimisation.distributions import GaussianDistribution
from optimisation.errors import (
    ConfigError,
    ConfigFieldError,
    ConfigShapeError,
    ConfigValueError,
    SessionError,
    UnknownCostError,
    UnknownUpdaterError,
)
from optimisation.evaluation import (
    CartesianRollout,
    KinematicEvaluator,
    PositionRollout,
    WeightLayout,
)
from optimisation.gradient import Adam
from optimisation.loop import optimise
from optimisation.records import UpdateRecord
from optimisation.session import LearningSession
from optimisation.session_files import load_records
from optimisation.updaters import CMAES, PIBB, CovarianceRule, PoWER, Updater
from scripts import optimise_dmp
from skills import spatial
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.errors import FileFormatError

F64 = torch.float64
REPO = Path(__file__).resolve().parents[2]


def via_point_evaluator() -> tuple[KinematicEvaluator, torch.Tensor]:
    t = np.arange(51) * 0.01
    s = t / 0.5
    demonstration = np.outer(spatial.minimum_jerk(s), [1.0, 1.0])
    rollout, theta = PositionRollout.fit(t, demonstration, 10, 0.01)
    cost = CompositeCost(
        {
            "via_point": (1.0, ViaPoint([0.3, 0.9], 0.3, 0.1)),
            "acceleration": (1e-5, Acceleration()),
        }
    )
    return KinematicEvaluator(rollout, cost, Deviation(demonstration)), theta


def grasp_like_dmp() -> tuple[CartesianDMP, np.ndarray]:
    t = np.linspace(0.0, 1.0, 51)
    profile = spatial.minimum_jerk(t)
    positions = np.array([0.0, -0.6, 0.885]) - 0.1 * profile[:, None] * [0.0, 0.0, 1.0]
    quats = np.tile([0.0, 0.0, 1.0, 0.0], (len(t), 1))
    return CartesianDMP.fit(t, positions, quats, 6), positions


def assert_records_equal(a: list[UpdateRecord], b: list[UpdateRecord]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x.index == y.index
        assert torch.equal(x.distribution.mean, y.distribution.mean)
        assert torch.equal(x.distribution.covariance, y.distribution.covariance)
        assert torch.equal(x.samples, y.samples)
        assert np.array_equal(x.seeds, y.seeds)
        assert torch.equal(x.weights, y.weights)
        assert x.state.keys() == y.state.keys()
        for key in x.state:
            assert torch.equal(x.state[key], y.state[key]), key
        for name in x.costs.components:
            assert torch.equal(x.costs.components[name], y.costs.components[name])
            assert torch.equal(x.mean_costs.components[name], y.mean_costs.components[name])
        for name in x.metrics:
            assert torch.equal(x.metrics[name], y.metrics[name])
        assert torch.equal(x.torch_rng, y.torch_rng)
        assert x.numpy_rng == y.numpy_rng


CASES: dict[str, tuple[Updater, int]] = {
    "pibb_decay": (PIBB(10.0, CovarianceRule("decay", decay=0.9)), 10),
    "cmaes": (CMAES(), 10),
    "power": (PoWER(5, 10.0, CovarianceRule("adapt", learning_rate=0.5, min_sigma=1e-3)), 6),
    "adam": (Adam(learning_rate=0.3), 1),
}


@pytest.mark.parametrize("name", list(CASES))
def test_interrupted_session_resumes_bitwise_like_an_uninterrupted_one(
    tmp_path: Path, name: str
) -> None:
    updater, samples = CASES[name]
    evaluator, theta = via_point_evaluator()
    start = GaussianDistribution.isotropic(theta, 1.0)
    whole = LearningSession(tmp_path / "whole", start, updater, evaluator, samples, seed=7)
    uninterrupted = whole.run(6)
    first = LearningSession(tmp_path / "split", start, updater, evaluator, samples, seed=7)
    first.run(3)
    del first
    resumed = LearningSession(tmp_path / "split", start, updater, evaluator, samples, seed=7)
    assert resumed.completed == 3
    assert_records_equal(resumed.run(6), uninterrupted)
    assert_records_equal(load_records(tmp_path / "split"), uninterrupted)
    in_memory = optimise(start, updater, evaluator, samples, 6, seed=7)
    assert_records_equal(in_memory, uninterrupted)
    assert uninterrupted[-1].mean_cost < uninterrupted[0].mean_cost


def test_cartesian_session_with_a_full_covariance_resumes_bitwise(tmp_path: Path) -> None:
    dmp, positions = grasp_like_dmp()
    layout = WeightLayout(dmp.weights, ["x", "y", "z"])
    cost = CompositeCost(
        {"acceleration": (1.0, Acceleration()), "deviation": (1e3, Deviation(positions))}
    )
    evaluator = KinematicEvaluator(CartesianRollout(dmp, layout, 0.02), cost, Deviation(positions))
    sigma = 1.0 / dmp.gains.stiffness
    start = GaussianDistribution(layout.initial(), sigma**2 * torch.eye(layout.size, dtype=F64))
    updater = PIBB(10.0, CovarianceRule("adapt", learning_rate=0.5, min_sigma=0.1 * sigma))
    whole = LearningSession(tmp_path / "a", start, updater, evaluator, 6, seed=3).run(4)
    LearningSession(tmp_path / "b", start, updater, evaluator, 6, seed=3).run(2)
    resumed = LearningSession(tmp_path / "b", start, updater, evaluator, 6, seed=3).run(4)
    assert_records_equal(resumed, whole)
    assert not whole[-1].distribution.is_isotropic
    assert float(whole[-1].mean_metrics["max_deviation"][0]) < 0.01


def test_session_folder_layout_and_refusals(tmp_path: Path) -> None:
    evaluator, theta = via_point_evaluator()
    start = GaussianDistribution.isotropic(theta, 1.0)
    folder = tmp_path / "session"
    session = LearningSession(folder, start, PIBB(), evaluator, 4, seed=0, description={"a": 1})
    session.run(2)
    names = sorted(p.name for p in folder.iterdir())
    assert names == ["session.json", "update_0000", "update_0001", "update_0002"]
    identity = json.loads((folder / "session.json").read_text())
    assert identity["updater"] == "pibb" and identity["parameters"]["eliteness"] == 10.0
    (folder / ".update_0003.x.partial").mkdir()
    again = LearningSession(folder, start, PIBB(), evaluator, 4, seed=0, description={"a": 1})
    assert again.completed == 2
    assert not any(p.name.endswith(".partial") for p in folder.iterdir())
    with pytest.raises(SessionError, match="parameters differ"):
        LearningSession(folder, start, PIBB(eliteness=5.0), evaluator, 4, 0, {"a": 1})
    with pytest.raises(SessionError, match="description, seed differ"):
        LearningSession(folder, start, PIBB(), evaluator, 4, seed=1, description={"a": 2})
    (folder / "update_0002" / "record.npz").write_bytes(b"not an npz")
    with pytest.raises(FileFormatError, match="update_0002"):
        LearningSession(folder, start, PIBB(), evaluator, 4, seed=0, description={"a": 1})


def _rewrite_header(path: Path, **changes: object) -> None:
    arrays = dict(np.load(path))
    header = {**json.loads(str(arrays["header"])), **changes}
    arrays["header"] = np.array(json.dumps(header))
    np.savez(path, **arrays)


def test_session_and_record_files_are_validated_by_their_schemas(tmp_path: Path) -> None:
    evaluator, theta = via_point_evaluator()
    start = GaussianDistribution.isotropic(theta, 1.0)
    folder = tmp_path / "session"
    LearningSession(folder, start, PIBB(), evaluator, 4, seed=0).run(1)
    record = folder / "update_0001" / "record.npz"
    _rewrite_header(record, index=-1)
    with pytest.raises(FileFormatError) as raised:
        load_records(folder)
    assert str(raised.value) == f"{record}: field 'index' must be an integer >= 0, got -1"
    _rewrite_header(record, index=1, costs="via_point")
    with pytest.raises(FileFormatError, match="field 'costs' must be a list, each a string"):
        load_records(folder)
    _rewrite_header(record, costs=["via_point", "acceleration"], kind="optimisation_session")
    with pytest.raises(FileFormatError, match="'optimisation_session', expected 'optimisation_u"):
        load_records(folder)
    session_file = folder / "session.json"
    identity = json.loads(session_file.read_text())
    session_file.write_text(json.dumps({**identity, "seed": "0"}))
    with pytest.raises(FileFormatError) as raised:
        LearningSession(folder, start, PIBB(), evaluator, 4, seed=0)
    assert str(raised.value) == f"{session_file}: field 'seed' must be an integer >= 0, got '0'"
    session_file.write_text(json.dumps({**identity, "colour": "red"}))
    with pytest.raises(FileFormatError, match="unknown field 'colour'; accepted: kind, version"):
        LearningSession(folder, start, PIBB(), evaluator, 4, seed=0)


def config_data(**changes: Any) -> dict[str, Any]:
    data: dict[str, Any] = {
        "version": 1,
        "kind": "optimisation",
        "source": {"dmp": "dmp.npz", "demonstration": "demo.npz"},
        "exploration": {"sigma": 1.0},
        "updater": {"name": "pibb", "eliteness": 10},
        "costs": {"acceleration": 1.0, "deviation": {"weight": 1000.0}},
        "output": "out",
    }
    for key, value in changes.items():
        data[key] = value
    return data


@pytest.mark.parametrize(
    ("changes", "error", "message"),
    [
        (
            {"exploration": {"sigma": 0.0}},
            ConfigValueError,
            "field 'exploration.sigma' must be a finite number > 0, got 0.0",
        ),
        (
            {"exploration": {"sigma": -1.0}},
            ConfigValueError,
            "field 'exploration.sigma' must be a finite number > 0, got -1.0",
        ),
        (
            {"updater": {"name": "pibb", "eliteness": 0}},
            ConfigValueError,
            "field 'updater' has an invalid hyperparameter: eliteness must be a finite number > 0",
        ),
        (
            {"updater": {"name": "power", "eliteness": -2.0}},
            ConfigValueError,
            "eliteness must be a finite number > 0",
        ),
        (
            {"updater": {"name": "pi2"}},
            UnknownUpdaterError,
            "field 'updater.name' is 'pi2'; accepted: pibb, cem, cmaes, power, adam",
        ),
        (
            {"costs": {"acceleration": [1.0, 2.0]}},
            ConfigShapeError,
            "field 'costs.acceleration' must be a finite number >= 0 or a mapping with fields"
            " weight or null, got [1.0, 2.0]",
        ),
        (
            {"costs": {"via_point": {"weight": 1.0, "point": [0.1, 0.2, 0.3, 0.4], "time": 1}}},
            ConfigShapeError,
            "field 'costs.via_point.point' must be a list of 1 to 3 items, each a finite number",
        ),
        (
            {"costs": {"speed": 1.0}},
            UnknownCostError,
            "unknown field 'costs.speed'; accepted: acceleration, jerk, deviation, goal,",
        ),
        (
            {"costs": {"acceleration": 1.0, "failure": 1.0}},
            ConfigValueError,
            "physical-mode cost",
        ),
        (
            {"mode": "physical", "updater": {"name": "adam"}},
            ConfigValueError,
            "field 'updater' names 'adam', which needs gradients (mode 'kinematic' only)",
        ),
        (
            {"updater": {"name": "pibb", "covariance": {"mode": "adapt"}}},
            ConfigValueError,
            "needs min_sigma > 0",
        ),
        (
            {"updater": {"name": "cmaes", "eliteness": 10}},
            ConfigFieldError,
            "unknown field 'updater.eliteness'; accepted: name, min_sigma, max_sigma",
        ),
        ({"samples_per_update": 0}, ConfigValueError, "'samples_per_update' must be an integer"),
        ({"dims": ["x", "w"]}, ConfigValueError, "field 'dims[1]' is 'w'; accepted: x, y, z, rx"),
        (
            {"dims": ["x", "x"]},
            ConfigValueError,
            "field 'dims' must be a non-empty list of distinct names among x, y, z, rx, ry, rz",
        ),
        ({"source": {"synthetic_grasp": {}, "dmp": "a.npz"}}, ConfigFieldError, "alone"),
        ({"sigma": 1.0}, ConfigFieldError, "unknown field 'sigma'; accepted: kind, version, robot"),
        ({"version": 2}, ConfigValueError, "'version' is 2, expected 1"),
    ],
)
def test_invalid_configs_raise_precise_errors(
    changes: dict[str, Any], error: type[ConfigError], message: str
) -> None:
    with pytest.raises(error) as caught:
        parse_config(config_data(**changes), "bad.yaml")
    assert str(caught.value).startswith("bad.yaml: ")
    assert message in str(caught.value)


def test_committed_configs_are_valid() -> None:
    for path in sorted((REPO / "configs" / "optimisation").glob("*.yaml")):
        config = load_config(path)
        assert config.samples_per_update >= 1
        assert config.costs


def test_config_defaults_and_updater_units() -> None:
    config = parse_config(
        config_data(updater={"name": "pibb", "covariance": {"mode": "decay", "min_sigma": 0.5}}),
        "ok.yaml",
    )
    assert (config.mode, config.dt, config.seed, config.sigma_unit) == (
        "kinematic",
        0.01,
        0,
        "forcing",
    )
    assert config.dims == ("x", "y", "z", "rx", "ry", "rz")
    updater = config.make_updater(sigma_scale=0.01)
    assert isinstance(updater, PIBB)
    assert updater.covariance.min_sigma == pytest.approx(0.005)
    assert "updates" not in config.description()


def write_sources(folder: Path) -> tuple[Path, Path]:
    dmp, positions = grasp_like_dmp()
    t = np.linspace(0.0, 1.0, len(positions))
    quats = np.tile([0.0, 0.0, 1.0, 0.0], (len(t), 1))
    demo_path, dmp_path = folder / "demo.npz", folder / "dmp.npz"
    Demonstration(t, positions, quats).save(demo_path)
    dmp.save(dmp_path)
    return dmp_path, demo_path


def test_script_learns_resumes_explores_and_refuses_bad_configs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    dmp_path, demo_path = write_sources(tmp_path)
    output = tmp_path / "out"
    data = config_data(
        source={"dmp": str(dmp_path), "demonstration": str(demo_path)},
        samples_per_update=5,
        updates=2,
        dt=0.02,
        output=str(output),
    )
    config_path = tmp_path / "run.yaml"
    config_path.write_text(yaml.safe_dump(data))
    assert optimise_dmp.main([str(config_path)]) == 0
    for name in ("learning_curve.png", "rollouts.png", "trajectories.png", "optimised_dmp.npz"):
        assert (output / name).is_file(), name
    summary = json.loads((output / "summary.json").read_text())
    assert summary["updates"] == 2
    assert summary["initial"]["max_deviation"] < 1e-3
    assert optimise_dmp.main([str(config_path), "--updates", "4"]) == 0
    assert json.loads((output / "summary.json").read_text())["updates"] == 4
    records = load_records(output / "session")
    assert [r.index for r in records] == [0, 1, 2, 3, 4]
    assert optimise_dmp.main([str(config_path), "--explore", "1,20"]) == 0
    assert (output / "exploration.png").is_file()
    printed = capsys.readouterr().out
    assert "σ = 1 (forcing)" in printed and "σ = 20 (forcing)" in printed

    bad = dict(data, exploration={"sigma": -1.0}, output=str(tmp_path / "never"))
    bad_path = tmp_path / "bad.yaml"
    bad_path.write_text(yaml.safe_dump(bad))
    assert optimise_dmp.main([str(bad_path)]) == 2
    assert "field 'exploration.sigma' must be a finite number > 0" in capsys.readouterr().err
    assert not (tmp_path / "never").exists(), "nothing may run for an invalid config"
