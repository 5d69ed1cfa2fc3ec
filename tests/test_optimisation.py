"""Search distributions, updaters, costs and kinematic rollouts of :mod:`optimisation`."""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from optimisation.costs import (
    Acceleration,
    CompositeCost,
    CostBreakdown,
    Deviation,
    GoalError,
    Jerk,
    JointLimitMargin,
    Trajectory,
    ViaPoint,
    WorkspaceBounds,
)
from optimisation.distributions import GaussianDistribution, SigmaBounds
from optimisation.errors import (
    CostError,
    DistributionError,
    UpdaterError,
    WeightShapeError,
)
from optimisation.evaluation import (
    CartesianRollout,
    Evaluation,
    KinematicEvaluator,
    PositionRollout,
    WeightLayout,
    forcing_sigma_scale,
)
from optimisation.gradient import Adam
from optimisation.loop import optimise
from optimisation.updaters import (
    CEM,
    CMAES,
    PIBB,
    CMAConstants,
    CovarianceRule,
    PoWER,
    Updater,
    pibb_weights,
)
from skills import spatial
from skills.dmp import CartesianDMP

F64 = torch.float64


class FunctionEvaluator:
    """An evaluator of a plain function of the weights (the optimisation benchmarks)."""

    def __init__(self, function: Callable[[torch.Tensor], torch.Tensor], size: int) -> None:
        self.function = function
        self._size = size

    @property
    def size(self) -> int:
        return self._size

    def __call__(self, samples: torch.Tensor, seeds: list[int]) -> Evaluation:
        return Evaluation(CostBreakdown({"f": self.function(samples)}))


OPTIMUM = torch.linspace(-1.0, 1.0, 10, dtype=F64)
CURVATURE = torch.logspace(0.0, 1.0, 10, dtype=F64)


def quadratic(x: torch.Tensor) -> torch.Tensor:
    """``(x - x*)ᵀ A (x - x*)`` with ``A = diag(1 ... 10)``, minimum 0 at ``x*``."""
    return ((x - OPTIMUM) ** 2 * CURVATURE).sum(dim=1)


def rosenbrock(x: torch.Tensor) -> torch.Tensor:
    """``Σ 100 (x_{i+1} - x_i²)² + (1 - x_i)²``, minimum 0 at (1, ..., 1)."""
    return (100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1.0 - x[:, :-1]) ** 2).sum(dim=1)


def test_pibb_weights_equal_the_formula() -> None:
    costs = torch.tensor([3.0, 1.0, 2.0, 5.0, 1.5], dtype=F64)
    h = 10.0
    expected = np.exp(-h * (costs.numpy() - 1.0) / (5.0 - 1.0))
    expected /= expected.sum()
    weights = pibb_weights(costs, h)
    np.testing.assert_allclose(weights.numpy(), expected, rtol=1e-15, atol=0)
    assert float(weights.sum()) == pytest.approx(1.0, abs=1e-15)
    assert int(weights.argmax()) == 1
    flat = pibb_weights(torch.full((4,), 2.0, dtype=F64), h)
    assert flat.tolist() == [0.25] * 4


def test_pibb_update_is_the_weighted_average() -> None:
    distribution = GaussianDistribution.isotropic(torch.zeros(3, dtype=F64), 1.0)
    samples = torch.tensor([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]], dtype=F64)
    costs = torch.tensor([0.0, 1.0, 2.0], dtype=F64)
    result = PIBB(eliteness=2.0).update(distribution, {}, samples, costs)
    p = np.exp(-2.0 * np.array([0.0, 0.5, 1.0]))
    p /= p.sum()
    np.testing.assert_allclose(result.distribution.mean.numpy(), p * [1.0, 2.0, 3.0], rtol=1e-15)
    assert result.distribution.sigma == 1.0


UPDATERS: dict[str, tuple[Updater, int, int]] = {
    "pibb_decay": (PIBB(10.0, CovarianceRule("decay", decay=0.9)), 10, 150),
    "pibb_adapt": (PIBB(10.0, CovarianceRule("adapt", min_sigma=1e-8)), 20, 150),
    "cem": (CEM(0.3), 20, 200),
    "cmaes": (CMAES(), 10, 150),
    "power": (PoWER(10, 10.0, CovarianceRule("decay", decay=0.9)), 10, 150),
    "adam": (Adam(learning_rate=0.05), 1, 300),
}


@pytest.mark.parametrize("name", list(UPDATERS))
def test_each_updater_minimises_a_quadratic_to_its_optimum(name: str) -> None:
    updater, samples, updates = UPDATERS[name]
    start = GaussianDistribution.isotropic(torch.zeros(10, dtype=F64), 0.5)
    records = optimise(start, updater, FunctionEvaluator(quadratic, 10), samples, updates, seed=1)
    error = float((records[-1].distribution.mean - OPTIMUM).abs().max())
    assert records[0].mean_cost == pytest.approx(float(quadratic(torch.zeros(1, 10, dtype=F64))))
    assert error < 1e-3, f"{name}: mean {error:.2e} from the optimum"
    assert records[-1].mean_cost < 1e-6


def test_cmaes_minimises_rosenbrock_10d_below_1e_6() -> None:
    start = GaussianDistribution.isotropic(torch.zeros(10, dtype=F64), 0.5)
    records = optimise(start, CMAES(), FunctionEvaluator(rosenbrock, 10), 10, 800, seed=0)
    costs = [r.mean_cost for r in records]
    reached = next(k for k, c in enumerate(costs) if c < 1e-6)
    print(f"CMA-ES on 10-D Rosenbrock: below 1e-6 after {reached} generations ({10 * reached} f)")
    assert costs[-1] < 1e-6
    assert float((records[-1].distribution.mean - 1.0).abs().max()) < 1e-3
    assert reached < 800


def test_cmaes_constants_follow_the_tutorial() -> None:
    k = CMAConstants.default(10, 10)
    assert k.mu == 5
    assert float(k.weights.sum()) == pytest.approx(1.0, abs=1e-15)
    assert bool((k.weights[:-1] > k.weights[1:]).all())
    assert k.mu_eff == pytest.approx(3.1672, abs=1e-4)
    assert k.chi_n == pytest.approx(math.sqrt(10) * (1 - 1 / 40 + 1 / 2100))
    assert k.c_1 + k.c_mu < 1.0


def test_cmaes_needs_two_samples() -> None:
    start = GaussianDistribution.isotropic(torch.zeros(3, dtype=F64), 1.0)
    updater = CMAES()
    with pytest.raises(UpdaterError, match="at least 2 samples"):
        updater.update(start, updater.initial_state(start), torch.zeros(1, 3), torch.zeros(1))


def test_samples_have_the_requested_covariance() -> None:
    generator = torch.Generator().manual_seed(3)
    iso = GaussianDistribution.isotropic(torch.ones(4, dtype=F64), 0.2)
    samples = iso.sample(20000, generator)
    assert samples.shape == (20000, 4)
    np.testing.assert_allclose(samples.std(dim=0).numpy(), 0.2, rtol=0.03)
    covariance = torch.tensor([[1.0, 0.6], [0.6, 0.5]], dtype=F64)
    full = GaussianDistribution(torch.zeros(2, dtype=F64), covariance)
    estimate = torch.cov(full.sample(20000, generator).T)
    np.testing.assert_allclose(estimate.numpy(), covariance.numpy(), atol=0.03)


def test_bounds_clip_the_principal_standard_deviations() -> None:
    covariance = torch.diag(torch.tensor([1e-6, 1.0, 100.0], dtype=F64))
    bounded = SigmaBounds(0.01, 5.0).apply(GaussianDistribution(torch.zeros(3), covariance))
    np.testing.assert_allclose(
        torch.linalg.eigvalsh(bounded.covariance).sqrt().numpy(), [0.01, 1.0, 5.0], rtol=1e-12
    )
    iso = SigmaBounds(0.5, 2.0).apply(GaussianDistribution.isotropic(torch.zeros(3), 0.1))
    assert iso.sigma == 0.5
    decayed = CovarianceRule("decay", decay=0.5, min_sigma=0.3).next(
        GaussianDistribution.isotropic(torch.zeros(2), 1.0),
        torch.ones(2, dtype=F64),
        torch.zeros(1, 2),
        torch.ones(1),
        torch.zeros(2),
    )
    assert decayed.sigma == 0.5
    assert decayed.mean.tolist() == [1.0, 1.0]


def test_invalid_distributions_and_updaters_are_refused() -> None:
    with pytest.raises(DistributionError, match="sigma must be a finite number > 0"):
        GaussianDistribution.isotropic(torch.zeros(3), 0.0)
    with pytest.raises(DistributionError, match="symmetric"):
        GaussianDistribution(torch.zeros(2), torch.tensor([[1.0, 0.5], [0.0, 1.0]]))
    indefinite = GaussianDistribution(torch.zeros(2), torch.tensor([[1.0, 2.0], [2.0, 1.0]]))
    with pytest.raises(DistributionError, match="not positive definite"):
        indefinite.sample(1, torch.Generator())
    with pytest.raises(WeightShapeError, match=r"shape \(2, 2\)"):
        GaussianDistribution(torch.zeros(2), torch.eye(3))
    with pytest.raises(UpdaterError, match="eliteness must be a finite number > 0"):
        PIBB(eliteness=0.0)
    with pytest.raises(UpdaterError, match="decay must lie in"):
        CovarianceRule("decay", decay=1.5)
    with pytest.raises(UpdaterError, match="needs min_sigma > 0"):
        CovarianceRule("adapt")
    with pytest.raises(UpdaterError, match="covariance mode"):
        CovarianceRule("grow")
    start = GaussianDistribution.isotropic(torch.zeros(3), 1.0)
    with pytest.raises(WeightShapeError, match=r"samples must have shape \(B, 3\)"):
        PIBB().update(start, {}, torch.zeros(4, 2), torch.zeros(4))
    with pytest.raises(WeightShapeError, match="one per sample"):
        PIBB().update(start, {}, torch.zeros(4, 3), torch.zeros(3))
    with pytest.raises(UpdaterError, match="costs must be finite"):
        PIBB().update(start, {}, torch.zeros(2, 3), torch.tensor([0.0, math.nan]))


def test_power_keeps_the_best_samples_of_all_updates() -> None:
    start = GaussianDistribution.isotropic(torch.zeros(1, dtype=F64), 1.0)
    power = PoWER(n_best=2, eliteness=1.0)
    state = power.initial_state(start)
    first = power.update(start, state, torch.tensor([[1.0], [2.0]]), torch.tensor([1.0, 2.0]))
    second = power.update(
        first.distribution, first.state, torch.tensor([[3.0], [4.0]]), torch.tensor([0.5, 3.0])
    )
    assert second.state["pool_samples"].ravel().tolist() == [3.0, 1.0]
    assert second.state["pool_costs"].tolist() == [0.5, 1.0]
    rewards = np.exp(-np.array([0.0, 1.0]))
    rewards /= rewards.sum()
    assert float(second.distribution.mean) == pytest.approx(rewards @ [3.0, 1.0], rel=1e-15)
    assert second.weights.tolist() == pytest.approx([rewards[0], 0.0], rel=1e-15)


def minimum_jerk_path(
    t: np.ndarray, duration: float, start: np.ndarray, goal: np.ndarray
) -> np.ndarray:
    return start + (goal - start) * spatial.minimum_jerk(t / duration)[:, None]


def cartesian_dmp(n_basis: int = 8) -> CartesianDMP:
    t = np.linspace(0.0, 1.0, 101)
    positions = minimum_jerk_path(t, 1.0, np.array([0.5, 0.0, 0.3]), np.array([0.6, 0.1, 0.2]))
    positions[:, 1] += 0.03 * np.sin(np.pi * t)
    angles = 0.4 * t
    quats = np.stack([np.cos(angles / 2), np.sin(angles / 2), 0 * t, 0 * t], axis=1)
    return CartesianDMP.fit(t, positions, quats, n_basis)


def test_position_rollout_is_the_cartesian_dmp_rollout() -> None:
    dmp = cartesian_dmp()
    weights = dmp.weights
    weights[:2] += np.random.default_rng(0).normal(0.0, 0.05, (2, dmp.n_basis))
    dmp.weights = weights
    rollout = PositionRollout(
        dmp.start_position[:2], dmp.goal_position[:2], dmp.tau, 0.01, dmp.n_basis
    )
    _, positions, _ = dmp.rollout(0.01)
    ours = rollout(torch.as_tensor(weights[:2].ravel())[None]).positions[0].numpy()
    np.testing.assert_allclose(ours, positions[:, :2], atol=1e-12)
    t = np.arange(51) * 0.01
    demonstration = minimum_jerk_path(t, 0.5, np.zeros(1), np.ones(1))
    fitted, theta = PositionRollout.fit(t, demonstration, 10, 0.01)
    reproduced = fitted(theta[None]).positions[0].numpy()
    assert theta.shape == (10,)
    assert float(np.abs(reproduced - demonstration).max()) < 2e-3


def test_weight_layout_searches_only_the_chosen_rows() -> None:
    dmp = cartesian_dmp()
    layout = WeightLayout(dmp.weights, ["z", "x"])
    assert layout.dims == ("x", "z") and layout.size == 2 * dmp.n_basis
    np.testing.assert_array_equal(layout.weights(layout.initial()), dmp.weights)
    theta = layout.initial() + 1.0
    full = layout.weights(theta)
    np.testing.assert_array_equal(full[[1, 3, 4, 5]], dmp.weights[[1, 3, 4, 5]])
    np.testing.assert_array_equal(full[[0, 2]], dmp.weights[[0, 2]] + 1.0)
    with pytest.raises(WeightShapeError, match=r"shape \(B, 16\)"):
        layout.expand(torch.zeros(2, 15))
    with pytest.raises(WeightShapeError, match="dims must be distinct names"):
        WeightLayout(dmp.weights, ["x", "q"])


def test_cartesian_rollout_matches_the_dmp_and_is_differentiable() -> None:
    dmp = cartesian_dmp()
    layout = WeightLayout(dmp.weights, ["x", "y", "z"])
    rollout = CartesianRollout(dmp, layout, 0.02)
    _, positions, quats = dmp.rollout(0.02)
    trajectory = rollout(layout.initial()[None])
    np.testing.assert_allclose(trajectory.positions[0].numpy(), positions, atol=1e-12)
    np.testing.assert_allclose(trajectory.quaternions[0].numpy(), quats, atol=1e-12)
    cost = CompositeCost(
        {"acceleration": (1.0, Acceleration()), "deviation": (100.0, Deviation(positions))}
    )
    evaluator = KinematicEvaluator(rollout, cost, Deviation(positions))
    theta = (layout.initial() + 0.01 * torch.arange(layout.size, dtype=F64).sin())[None]
    theta.requires_grad_(True)
    evaluation = evaluator(theta, [0])
    (gradient,) = torch.autograd.grad(evaluation.costs.total.sum(), theta)
    for i in (0, 9, 20):
        step = torch.zeros_like(theta)
        step[0, i] = 1e-6
        with torch.no_grad():
            up = float(evaluator(theta + step, [0]).costs.total[0])
            down = float(evaluator(theta - step, [0]).costs.total[0])
        assert float(gradient[0, i]) == pytest.approx((up - down) / 2e-6, rel=1e-5)
    assert float(evaluation.metrics["max_deviation"][0]) > 0.0


def test_forcing_units_divide_sigma_by_the_stiffness() -> None:
    dmp = cartesian_dmp()
    assert forcing_sigma_scale(dmp) == pytest.approx(1.0 / 156.25)


def straight(values: np.ndarray, dt: float) -> Trajectory:
    return Trajectory(dt, torch.as_tensor(values, dtype=F64)[None])


def test_cost_terms_give_their_closed_form_values() -> None:
    dt = 0.01
    t = np.arange(101) * dt
    parabola = np.stack([1.5 * t**2, -0.5 * t**2], axis=1)
    assert float(Acceleration()(straight(parabola, dt))) == pytest.approx(9.0 + 1.0, rel=1e-9)
    cubic = (t**3)[:, None]
    assert float(Jerk()(straight(cubic, dt))) == pytest.approx(36.0, rel=1e-6)
    line = np.stack([t, np.zeros_like(t)], axis=1)
    via = ViaPoint([0.5, 0.3], time=0.5, radius=0.1)
    assert float(via(straight(line, dt))) == pytest.approx(0.2, rel=1e-12)
    assert float(GoalError([1.0, 1.0])(straight(line, dt))) == pytest.approx(1.0, rel=1e-12)
    box = WorkspaceBounds([0.0, 0.0, 0.0], [0.5, 1.0, 1.0])
    path = np.stack([t, np.zeros_like(t), np.zeros_like(t)], axis=1)
    expected = np.mean(np.clip(t - 0.5, 0.0, None) ** 2)
    assert float(box(straight(path, dt))) == pytest.approx(expected, rel=1e-12)
    shifted = line + np.array([0.0, 0.002])
    assert float(Deviation(line)(straight(shifted, dt))) == pytest.approx(4e-6, rel=1e-9)
    slower = np.stack([0.5 * t, np.zeros_like(t)], axis=1)
    assert float(Deviation(line)(straight(slower, dt))) == pytest.approx(0.0, abs=1e-20)
    timed = Deviation(line, metric="time", reference_dt=dt)
    assert float(timed(straight(slower, dt))) == pytest.approx(np.mean((0.5 * t) ** 2), rel=1e-9)


def test_composite_cost_reports_weighted_components_summing_to_the_total() -> None:
    dt = 0.01
    t = np.arange(51) * dt
    batch = torch.as_tensor(np.stack([t**2, 2 * t**2])[:, :, None], dtype=F64)
    cost = CompositeCost({"acceleration": (0.5, Acceleration()), "goal": (2.0, GoalError([0.0]))})
    breakdown = cost(Trajectory(dt, batch))
    np.testing.assert_allclose(breakdown.components["acceleration"].numpy(), [2.0, 8.0])
    np.testing.assert_allclose(
        breakdown.components["goal"].numpy(), 2 * (t[-1] ** 2 * np.array([1.0, 2.0])) ** 2
    )
    total = breakdown.components["acceleration"] + breakdown.components["goal"]
    assert torch.equal(breakdown.total, total)
    with pytest.raises(CostError, match="finite number >= 0"):
        CompositeCost({"acceleration": (-1.0, Acceleration())})
    with pytest.raises(CostError, match="2 dimensions"):
        GoalError([0.0, 0.0])(Trajectory(dt, batch))


def test_joint_limit_margin_solves_ik_along_the_path() -> None:
    from optimisation.physical import GraspTask, start_configuration, work_cell_robot

    robot = work_cell_robot("iiwa14")
    q = start_configuration(GraspTask(), robot)
    position, quat = robot.tcp_pose(q)
    positions = position + np.outer(np.linspace(0.0, 0.1, 20), [0.0, 0.0, -1.0])
    quats = np.tile(quat, (20, 1))
    reachable = Trajectory(
        0.05,
        torch.as_tensor(np.stack([positions, positions + np.array([0.0, 0.0, 5.0])]), dtype=F64),
        torch.as_tensor(np.stack([quats, quats]), dtype=F64),
    )
    cost = JointLimitMargin(robot.model, robot.tcp_frame, q, margin=0.1, points=5)
    values = cost(reachable)
    assert 0.0 <= float(values[0]) < 1.0
    assert float(values[1]) == 1.0, "a path 5 m above the arm cannot be reached"
    strict = JointLimitMargin(robot.model, robot.tcp_frame, q, margin=0.5, points=5)
    assert float(strict(reachable)[0]) > float(values[0])


def test_benchmark_quick_run_writes_its_figures(tmp_path: Path) -> None:
    from benchmarks import policy_search

    out = tmp_path / "policy_search.json"
    report = policy_search.main(["--quick", "--json", str(out)])
    stored = json.loads(out.read_text())
    assert stored["seeds"] == [0, 1, 2]
    for task in ("1d", "2d"):
        figures = report["tasks"][task]
        assert figures["initial_cost"] > 0.2
        for method in ("pibb_decay", "cmaes", "power", "gradient_adam", "cma_package"):
            fractions = figures["methods"][method]["median_fraction"]
            assert fractions["0"] == 1.0
            assert fractions["40"] < 0.15, (task, method, fractions)
