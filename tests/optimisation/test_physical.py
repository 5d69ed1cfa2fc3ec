"""Physical evaluation of grasp DMPs in the simulated work cell, in parallel processes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from optimisation.costs import Acceleration, CompositeCost, Deviation
from optimisation.distributions import GaussianDistribution
from optimisation.errors import EvaluationError
from optimisation.evaluation import WeightLayout, forcing_sigma_scale
from optimisation.physical import (
    GraspTask,
    PhysicalEvaluator,
    measure,
    start_configuration,
    synthetic_grasp_demonstration,
    work_cell_robot,
)
from optimisation.session import LearningSession
from optimisation.updaters import PIBB, CovarianceRule
from skills import spatial
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP

F64 = torch.float64
REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def approach() -> tuple[CartesianDMP, np.ndarray]:
    """A DMP fitted to a 10 cm, 1 s minimum-jerk approach straight down from the TCP pose of
    the stored ``grasp`` configuration (10 cm above the feeder block's grasp)."""
    robot = work_cell_robot("iiwa14")
    position, quat = robot.tcp_pose(start_configuration(GraspTask(), robot))
    t = np.linspace(0.0, 1.0, 101)
    profile = spatial.minimum_jerk(t)
    positions = position - 0.1 * profile[:, None] * np.array([0.0, 0.0, 1.0])
    quats = np.tile(quat, (len(t), 1))
    helper = synthetic_grasp_demonstration(GraspTask(), duration=1.0, depth=0.1)
    np.testing.assert_allclose(helper.position, positions, atol=1e-12)
    return CartesianDMP.fit(t, positions, quats, 15), positions


def evaluator_for(dmp: CartesianDMP, reference: np.ndarray, workers: int) -> PhysicalEvaluator:
    deviation = Deviation(reference)
    cost = CompositeCost({"acceleration": (1.0, Acceleration()), "deviation": (1e3, deviation)})
    return PhysicalEvaluator(
        dmp,
        WeightLayout(dmp.weights),
        GraspTask(),
        cost,
        failure_weight=1.0,
        deviation=deviation,
        workers=workers,
    )


@pytest.mark.slow
def test_parallel_episodes_equal_serial_ones_and_the_demonstration_grasps(
    approach: tuple[CartesianDMP, np.ndarray],
) -> None:
    dmp, reference = approach
    layout = WeightLayout(dmp.weights)
    sigma = 1.0 * forcing_sigma_scale(dmp)
    generator = torch.Generator().manual_seed(0)
    samples = torch.cat(
        (
            layout.initial()[None],
            GaussianDistribution.isotropic(layout.initial(), sigma).sample(1, generator),
        )
    )
    with evaluator_for(dmp, reference, workers=2) as parallel:
        in_workers = parallel(samples, [0, 1])
    serial = evaluator_for(dmp, reference, workers=0)(samples, [0, 1])
    for name in ("acceleration", "deviation", "failure"):
        assert torch.equal(in_workers.costs.components[name], serial.costs.components[name]), name
    for name in ("success", "reached", "rise", "max_deviation"):
        assert torch.equal(in_workers.metrics[name], serial.metrics[name]), name
    metrics = serial.metrics
    assert metrics["success"].tolist() == [1.0, 1.0]
    assert metrics["reached"].tolist() == [1.0, 1.0]
    assert float(metrics["rise"].min()) > 0.08
    assert float(metrics["max_deviation"].max()) < 0.01
    assert serial.costs.components["failure"].tolist() == [0.0, 0.0]
    acceleration = serial.costs.components["acceleration"]
    assert 0.05 < float(acceleration[0]) < 1.0, "a 10 cm, 1 s approach: about 0.15 m²/s⁴"
    print(
        f"synthetic approach: acceleration {acceleration.tolist()} m²/s⁴, largest deviation "
        f"{(1e3 * metrics['max_deviation']).tolist()} mm, rise {metrics['rise'].tolist()} m"
    )


@pytest.mark.slow
def test_a_short_physical_session_keeps_the_grasp(
    approach: tuple[CartesianDMP, np.ndarray], tmp_path: Path
) -> None:
    dmp, reference = approach
    layout = WeightLayout(dmp.weights)
    scale = forcing_sigma_scale(dmp)
    start = GaussianDistribution.isotropic(layout.initial(), 1.0 * scale)
    updater = PIBB(10.0, CovarianceRule("decay", decay=0.9))
    with evaluator_for(dmp, reference, workers=2) as evaluator:
        records = LearningSession(tmp_path, start, updater, evaluator, 3, seed=0).run(2)
        after = measure(evaluator, records[-1].distribution.mean, [0])
    assert [len(r.samples) for r in records] == [0, 3, 3]
    for record in records[1:]:
        assert record.metrics["success"].tolist() == [1.0, 1.0, 1.0]
        assert float(record.metrics["max_deviation"].max()) < 0.01
    assert records[-1].distribution.sigma == pytest.approx(0.81 * scale)
    assert after.successes == 1 and after.max_deviation < 0.01
    assert after.acceleration == pytest.approx(
        float(records[-1].mean_costs.components["acceleration"][0]), rel=1e-12
    )


@pytest.mark.slow
@pytest.mark.skipif(
    not (REPO / "configs" / "dmps" / "iiwa14" / "grasp.npz").exists(),
    reason="the recorded grasp DMP is not there",
)
def test_the_recorded_grasp_dmp_grasps_in_the_simulated_cell() -> None:
    dmp = CartesianDMP.load(REPO / "configs" / "dmps" / "iiwa14" / "grasp.npz")
    demonstration = Demonstration.load(REPO / "configs" / "demonstrations" / "iiwa14" / "grasp.npz")
    evaluator = evaluator_for(dmp, demonstration.position, workers=0)
    result = measure(evaluator, WeightLayout(dmp.weights).initial(), [0])
    assert result.successes == 1
    assert result.max_deviation < 0.01


def test_physical_evaluation_refuses_gradients_and_mismatched_seeds(
    approach: tuple[CartesianDMP, np.ndarray],
) -> None:
    dmp, reference = approach
    evaluator = evaluator_for(dmp, reference, workers=0)
    theta = WeightLayout(dmp.weights).initial()[None]
    with pytest.raises(EvaluationError, match="not differentiable"):
        evaluator(theta.clone().requires_grad_(True), [0])
    with pytest.raises(EvaluationError, match="need as many seeds"):
        evaluator(theta, [0, 1])
    with pytest.raises(EvaluationError, match="pick_offset must be a finite number >= 0"):
        GraspTask(pick_offset=-0.1)


def test_the_physical_config_names_a_backend_and_refuses_an_address_without_ray() -> None:
    from pydantic import ValidationError

    from optimisation.config_sections import PhysicalConfig

    assert PhysicalConfig().backend == "pool"
    assert PhysicalConfig(backend="ray", address="head:6379").address == "head:6379"
    with pytest.raises(ValidationError, match="address head:6379 needs backend: ray"):
        PhysicalConfig(address="head:6379")
    with pytest.raises(ValidationError, match=r"expected HOST:PORT .* got 'head'"):
        PhysicalConfig(backend="ray", address="head")
