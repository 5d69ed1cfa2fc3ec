"""Optimise a DMP's weights by policy search, driven by a YAML config.

Usage::

    python -m scripts.optimise_dmp CONFIG.yaml [--updates N]
    python -m scripts.optimise_dmp CONFIG.yaml --explore 1,5,20

The config (schema in :mod:`optimisation.config`) names the DMP or demonstration, the searched
weight rows, the exploration ``σ``, the updater, the samples per update, the number of updates,
the cost weights, the mode (``kinematic``: batched DMP rollouts; ``physical``: grasp episodes in
the simulated work cell), the seed and the output folder. It is validated completely before
anything runs; an invalid one exits with status 2 and a message naming the file and field.

A run is a resumable learning session in ``<output>/session`` (interrupt it and run the same
command again to continue exactly where it stopped; ``--updates N`` runs to N updates instead of
the config's number). It writes into ``<output>``:

- ``learning_curve.png``: the cost of the mean per update and component;
- ``rollouts.png``: the rollouts of the first update's samples (the published Fig. C.2);
- ``trajectories.png``: initial vs optimised end-effector path with the demonstration
  (Fig. C.1b; simulated TCP paths in physical mode);
- ``initial_dmp.npz``, ``optimised_dmp.npz``: the DMPs;
- ``summary.json``: the initial and final costs and, in physical mode, the before/after report
  (acceleration, largest deviation from the demonstration, grasp success over seeded episodes),
  also printed as a table.

``--explore 1,5,20`` is the exploration-tuning helper: it rolls out one batch of samples for
each σ (in the config's unit) around the initial DMP, plots them side by side in
``<output>/exploration.png`` and prints how far they stray from the demonstration; no learning.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from hybrid_env.execution import BackendSpec
from optimisation import physical
from optimisation.config import CostConfig, OptimisationConfig, load_config
from optimisation.costs import (
    Acceleration,
    CompositeCost,
    CostTerm,
    Deviation,
    GoalError,
    Jerk,
    JointLimitMargin,
    ViaPoint,
    WorkspaceBounds,
)
from optimisation.distributions import GaussianDistribution
from optimisation.errors import ConfigError, OptimisationError
from optimisation.evaluation import (
    CartesianRollout,
    Evaluator,
    KinematicEvaluator,
    WeightLayout,
    forcing_sigma_scale,
)
from optimisation.plots import plot_learning_curve, plot_rollouts, plot_trajectories
from optimisation.records import UpdateRecord
from optimisation.session import LearningSession
from skills.arguments import float_list, integer
from skills.cli import CommandFailedError, make_parser, run_main, write_output
from skills.demonstrations import Demonstration
from skills.dmp import CartesianDMP
from skills.errors import SkillsError
from skills.file_arguments import check_writable_folder, existing_file


def load_source(config: OptimisationConfig) -> tuple[CartesianDMP, np.ndarray, float]:
    """The initial DMP and the demonstration it stands for: positions (R, 3) and their step (s).

    A stored DMP without a demonstration stands for its own rollout.
    """
    source = config.source
    if source.synthetic_grasp is not None:
        task = physical.GraspTask(robot=config.robot, configuration=config.physical.configuration)
        demonstration = physical.synthetic_grasp_demonstration(task, **source.synthetic_grasp)
    elif source.demonstration is not None:
        demonstration = Demonstration.load(source.demonstration)
    else:
        assert source.dmp is not None
        dmp = CartesianDMP.load(source.dmp)
        _, positions, _ = dmp.rollout(config.dt)
        return dmp, positions, config.dt
    if source.dmp is not None:
        dmp = CartesianDMP.load(source.dmp)
    else:
        dmp = CartesianDMP.fit(
            demonstration.t, demonstration.position, demonstration.quaternion, source.n_basis
        )
    step = float(np.mean(np.diff(demonstration.t)))
    return dmp, demonstration.position.copy(), step


def cost_term(
    spec: CostConfig,
    config: OptimisationConfig,
    dmp: CartesianDMP,
    reference: np.ndarray,
    reference_dt: float,
) -> CostTerm:
    """The cost term of one config entry (not ``failure``, which the physical mode adds)."""
    params = spec.parameters
    if spec.name == "acceleration":
        return Acceleration()
    if spec.name == "jerk":
        return Jerk()
    if spec.name == "deviation":
        return Deviation(reference, params["metric"], reference_dt)
    if spec.name == "goal":
        return GoalError(dmp.goal_position)
    if spec.name == "via_point":
        return ViaPoint(params["point"], params["time"], params["radius"])
    if spec.name == "workspace":
        return WorkspaceBounds(params["low"], params["high"])
    robot = physical.work_cell_robot(config.robot)
    task = physical.GraspTask(robot=config.robot, configuration=config.physical.configuration)
    seed = physical.start_configuration(task, robot)
    return JointLimitMargin(robot.model, robot.tcp_frame, seed, params["margin"], params["points"])


def build_evaluator(
    config: OptimisationConfig,
    dmp: CartesianDMP,
    layout: WeightLayout,
    reference: np.ndarray,
    reference_dt: float,
) -> Evaluator:
    """The kinematic or physical evaluator of the config."""
    terms = {
        spec.name: (spec.weight, cost_term(spec, config, dmp, reference, reference_dt))
        for spec in config.costs
        if spec.name != "failure"
    }
    cost = CompositeCost(terms)
    deviation = Deviation(reference)
    if config.mode == "kinematic":
        return KinematicEvaluator(CartesianRollout(dmp, layout, config.dt), cost, deviation)
    failure = sum(spec.weight for spec in config.costs if spec.name == "failure")
    return physical.PhysicalEvaluator(
        dmp,
        layout,
        grasp_task(config),
        cost,
        failure_weight=failure,
        deviation=deviation,
        workers=config.physical.workers,
        backend=BackendSpec(config.physical.backend, config.physical.address),
    )


def grasp_task(config: OptimisationConfig, pick_offset: float | None = None) -> physical.GraspTask:
    """The physical episode settings of the config."""
    settings = config.physical
    return physical.GraspTask(
        robot=config.robot,
        block_seed=settings.block_seed,
        pick_offset=settings.pick_offset if pick_offset is None else pick_offset,
        configuration=settings.configuration,
        close_time=settings.close_time,
        lift=settings.lift,
        lift_time=settings.lift_time,
        dt=config.dt,
    )


def sigma_scale(config: OptimisationConfig, dmp: CartesianDMP) -> float:
    """Weight units per unit of the config's σ."""
    return forcing_sigma_scale(dmp) if config.sigma_unit == "forcing" else 1.0


def initial_distribution(
    config: OptimisationConfig, layout: WeightLayout, sigma: float
) -> GaussianDistribution:
    """``N(θ_fit, σ² I)``, stored isotropic or as a full matrix."""
    mean = layout.initial()
    if config.covariance == "isotropic":
        return GaussianDistribution.isotropic(mean, sigma)
    return GaussianDistribution(mean, sigma**2 * torch.eye(layout.size, dtype=torch.float64))


def explore(
    config: OptimisationConfig,
    dmp: CartesianDMP,
    layout: WeightLayout,
    reference: np.ndarray,
    sigmas: list[float],
) -> Path:
    """Roll out one batch per σ, plot them side by side, print their largest deviations."""
    scale = sigma_scale(config, dmp)
    rollout = CartesianRollout(dmp, layout, config.dt)
    deviation = Deviation(reference)
    panels, means = {}, {}
    for sigma in sigmas:
        generator = torch.Generator().manual_seed(config.seed)
        distribution = GaussianDistribution.isotropic(layout.initial(), sigma * scale)
        samples = distribution.sample(config.samples_per_update, generator)
        with torch.no_grad():
            trajectory = rollout(samples)
            mean = rollout(distribution.mean[None]).positions[0].numpy()
        label = f"σ = {sigma:g} ({config.sigma_unit})"
        panels[label] = trajectory.positions.numpy()
        means[label] = mean
        distances = deviation.distances(trajectory).amax(dim=1)
        print(
            f"{label}: largest deviation from the demonstration per sample: median "
            f"{1e3 * float(distances.median()):.1f} mm, max {1e3 * float(distances.max()):.1f} mm"
        )
    path = config.output / "exploration.png"
    plot_rollouts(
        panels, path, config.dt, mean=means, reference=reference, title="exploration rollouts"
    )
    return path


def costs_of(record: UpdateRecord) -> dict[str, float]:
    """The mean's cost components and total."""
    values = {name: float(v[0]) for name, v in record.mean_costs.components.items()}
    values["total"] = record.mean_cost
    values.update({name: float(v[0]) for name, v in record.mean_metrics.items()})
    return values


def physical_report(
    config: OptimisationConfig,
    evaluator: physical.PhysicalEvaluator,
    initial: torch.Tensor,
    final: torch.Tensor,
) -> dict[str, Any]:
    """Before/after: acceleration and largest deviation from the demonstration on the learning
    layout (seed 0), and acceleration and grasp success over the seeded report episodes (their
    feeder moves, so their paths leave the demonstration by the goal shift)."""
    seeds = list(range(config.physical.report_episodes))
    report: dict[str, Any] = {}
    with evaluator.with_task(pick_offset=config.physical.report_pick_offset) as seeded:
        for label, theta in (("initial", initial), ("optimised", final)):
            learning = physical.measure(evaluator, theta, [0])
            episodes = physical.measure(seeded, theta, seeds)
            report[label] = {
                "acceleration": learning.acceleration,
                "max_deviation": learning.max_deviation,
                "seeded_acceleration": episodes.acceleration,
                "successes": episodes.successes,
                "episodes": episodes.episodes,
            }
    return report


def report_table(report: dict[str, Any], offset: float) -> str:
    """The before/after table."""
    before, after = report["initial"], report["optimised"]
    rows = [
        ("acceleration cost (m²/s⁴), learning layout", "acceleration", "{:.4f}", 1.0),
        ("largest deviation (mm), learning layout", "max_deviation", "{:.2f}", 1e3),
        (f"acceleration cost, ±{offset * 100:g} cm episodes", "seeded_acceleration", "{:.4f}", 1.0),
    ]
    lines = [f"{'':<46} {'initial':>10} {'optimised':>10}"]
    for label, key, fmt, factor in rows:
        lines.append(
            f"{label:<46} {fmt.format(factor * before[key]):>10} "
            f"{fmt.format(factor * after[key]):>10}"
        )
    success = f"grasp success ({before['episodes']} seeded episodes)"
    lines.append(
        f"{success:<46} {before['successes']:>7}/{before['episodes']:<2} "
        f"{after['successes']:>7}/{after['episodes']:<2}"
    )
    return "\n".join(lines)


def figures(
    config: OptimisationConfig,
    dmp: CartesianDMP,
    layout: WeightLayout,
    records: list[UpdateRecord],
    reference: np.ndarray,
    evaluator: Evaluator,
) -> None:
    """Learning curve, the first update's rollouts and initial vs optimised path."""
    output = config.output
    plot_learning_curve(records, output / "learning_curve.png", title=config.path.stem)
    rollout = CartesianRollout(dmp, layout, config.dt)
    with torch.no_grad():
        initial = rollout(records[0].distribution.mean[None]).positions[0].numpy()
        final = rollout(records[-1].distribution.mean[None]).positions[0].numpy()
        if len(records) > 1:
            sampled = rollout(records[1].samples).positions.numpy()
            label = f"update 1, σ = {config.sigma:g} ({config.sigma_unit})"
            plot_rollouts(
                {label: sampled},
                output / "rollouts.png",
                config.dt,
                mean={label: initial},
                reference=reference,
            )
    paths = {"demonstration": reference, "initial DMP": initial, "optimised DMP": final}
    if isinstance(evaluator, physical.PhysicalEvaluator):
        means = torch.stack([records[0].distribution.mean, records[-1].distribution.mean])
        episodes = evaluator.episodes(means, [0, 0])
        paths["initial (simulated TCP)"] = episodes[0].tcp_positions
        paths["optimised (simulated TCP)"] = episodes[1].tcp_positions
    plot_trajectories(paths, output / "trajectories.png", config.dt, title="initial vs optimised")


def run(config: OptimisationConfig, updates: int) -> dict[str, Any]:
    """Learn (or resume), write the outputs, return the summary."""
    dmp, reference, reference_dt = load_source(config)
    layout = WeightLayout(dmp.weights, config.dims)
    scale = sigma_scale(config, dmp)
    distribution = initial_distribution(config, layout, config.sigma * scale)
    updater = config.make_updater(scale)
    evaluator = build_evaluator(config, dmp, layout, reference, reference_dt)
    config.output.mkdir(parents=True, exist_ok=True)
    dmp.save(config.output / "initial_dmp.npz")
    try:
        session = LearningSession(
            config.output / "session",
            distribution,
            updater,
            evaluator,
            config.samples_per_update,
            config.seed,
            description=config.description(),
        )
        with tqdm(
            total=updates, initial=min(session.completed, updates), desc=config.path.stem
        ) as bar:

            def progress(record: UpdateRecord) -> None:
                bar.update(1)
                bar.set_postfix(cost=f"{record.mean_cost:.4g}", sigma=record.distribution.sigma)

            records = session.run(updates, progress)
        records = records[: updates + 1]
        final = records[-1].distribution.mean
        optimised = dmp.with_weights(layout.weights(final))
        optimised.save(config.output / "optimised_dmp.npz")
        figures(config, dmp, layout, records, reference, evaluator)
        summary: dict[str, Any] = {
            "config": str(config.path),
            "mode": config.mode,
            "updater": config.updater,
            "updates": len(records) - 1,
            "sigma_weight_units": config.sigma * scale,
            "initial": costs_of(records[0]),
            "final": costs_of(records[-1]),
        }
        if isinstance(evaluator, physical.PhysicalEvaluator):
            summary["report"] = physical_report(
                config, evaluator, records[0].distribution.mean, final
            )
            print(report_table(summary["report"], config.physical.report_pick_offset))
    finally:
        if isinstance(evaluator, physical.PhysicalEvaluator):
            evaluator.close()
    write_output(config.output / "summary.json", json.dumps(summary, indent=2) + "\n")
    print(
        f"cost of the mean: {summary['initial']['total']:.6g} -> {summary['final']['total']:.6g} "
        f"after {summary['updates']} updates; outputs in {config.output}"
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status (2 for an invalid config or flag, 1 for
    a run that failed)."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> None:
    """Parse the command line, then explore or run the learning session.

    Raises:
        ConfigError: an invalid config or flag.
        CommandFailedError: the run failed (an error of the optimisation or the skills).
    """
    parser = make_parser("scripts.optimise_dmp", __doc__)
    parser.add_argument(
        "config",
        type=existing_file(".yaml", ".yml", what="optimisation config"),
        help="optimisation config (YAML)",
    )
    parser.add_argument(
        "--updates", type=integer(0), help="run to this many updates (default: config)"
    )
    parser.add_argument(
        "--explore",
        type=float_list(low=0.0, low_open=True),
        help="comma-separated σ values (config unit): plot rollouts, do not learn",
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    config = load_config(args.config)
    try:
        check_writable_folder(config.output)
    except argparse.ArgumentTypeError as exc:
        raise ConfigError(f"{args.config}: field 'output': {exc}") from exc
    sigmas = None if args.explore is None else list(args.explore)
    try:
        if sigmas is not None:
            dmp, reference, _ = load_source(config)
            path = explore(config, dmp, WeightLayout(dmp.weights, config.dims), reference, sigmas)
            print(f"exploration rollouts in {path}")
            return
        run(config, config.updates if args.updates is None else args.updates)
    except (OptimisationError, SkillsError) as exc:
        raise CommandFailedError(str(exc)) from exc


if __name__ == "__main__":
    sys.exit(main())
