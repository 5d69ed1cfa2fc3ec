"""The grid of the strategy benchmark: its cells, the episodes they run and the run itself.

:func:`run_grid` checks the grid, skips the episodes its journal already holds, runs the others
on a backend of :mod:`hybrid_env.execution` (the local process pool or Ray; :func:`run_one`,
one fresh worker process per episode), journals each as it ends (with where it ran and what the
backend cost), aggregates every cell and writes the JSON document and the
tables and figures beside it. A SIGINT or SIGTERM stops it cleanly (see the package doc).
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from tqdm import tqdm

from benchmarks.compare_strategies.errors import GridError
from benchmarks.compare_strategies.journal import (
    append_record,
    journal_path,
    other_conditions,
    read_journal,
)
from benchmarks.compare_strategies.report import (
    COLLISION_NOTE,
    scheduling_summary,
    write_outputs,
)
from benchmarks.compare_strategies.variations import Variations
from hybrid_env.evaluation import (
    KEY_FIELDS,
    NO_BIAS,
    EpisodeRecord,
    Key,
    aggregate,
    episode_key,
    episode_metrics,
)
from hybrid_env.execution import (
    DEFAULT_BACKEND,
    BackendSpec,
    Outcome,
    RunReport,
    StopSignals,
    interrupted,
    make_backend,
    run_tasks,
)
from hybrid_env.perception import PERCEPTION_MODES as PERCEPTIONS
from hybrid_env.resources import config_path
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.robot_model import ROBOT_MODELS
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS
from hybrid_env.strategies import LEARNED_OPTIONS, STRATEGIES
from skills.demonstrations import Demonstration
from skills.fileio import atomic_write_text

ROBOTS: tuple[str, ...] = ROBOT_NAMES[::-1]
"""The robots, the iiwa 14 first."""
Offset = float | tuple[tuple[float, float], tuple[float, float]]
CONDITIONS: dict[str, Offset] = {
    "none": 0.0,
    "x16": ((0.16, 0.16), (0.0, 0.0)),
    "x40": ((0.4, 0.4), (0.0, 0.0)),
    "uniform16": 0.16,
    "uniform8": 0.08,
}
"""The goal-offset conditions: the feeder's and the assembly site's offset (m) by name."""
DEFAULT_CONDITIONS: tuple[str, ...] = ("none", "x16", "x40", "uniform16")
BENCHMARK_STRATEGIES: tuple[str, ...] = (*STRATEGIES, LEARNED_OPTIONS)
"""Every strategy this benchmark runs; ``learned_options`` needs a checkpoint."""
SETUP: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "planning_only": ((), ()),
    "dmp_only": ((), ("assembly",)),
    "hybrid": (("grasp", "assembly"), ("grasp", "place")),
    "hybrid_published": (("grasp", "assembly"), ("grasp", "place")),
    LEARNED_OPTIONS: (("grasp", "assembly"), ("grasp", "place")),
}
"""What each strategy was taught: stored joint configurations and demonstrations (file stems)."""


def run_one(task: dict[str, Any]) -> EpisodeRecord:
    """Run one episode in a worker process and return its record.

    Args:
        task: the episode key fields plus ``keep_trajectory`` (return the TCP path),
            ``blocks``, ``variations`` (:meth:`.variations.Variations.to_json`) and
            ``checkpoint`` (the policy of ``learned_options``, else None).

    Returns:
        The record, with its ``trajectory`` if asked (``positions``: list of [x, y, z] in m
        every 10 ms; ``kinds``; ``quaternions``, w-x-y-z).
    """
    from hybrid_env.strategies import run_episode
    from skills.planning import seed_ompl

    seed_ompl(int(task["seed"]) + 1)  # OMPL turns a seed of 0 into 1
    offset = CONDITIONS[task["condition"]]
    variations = Variations.checked(**task["variations"])
    episode: dict[str, Any] = {
        "robot": task["robot"],
        "robot_model": task["robot_model"],
        "perception": task["perception"],
        "pick_offset": offset,
        "place_offset": offset,
        "seed": int(task["seed"]),
        **variations.episode_arguments(task["perception"], int(task["seed"])),
    }
    if task["strategy"] == LEARNED_OPTIONS:
        from hybrid_env.training.strategy import run_learned_episode

        # the grid's perception error, not the one the policy was trained with
        result = run_learned_episode(task["checkpoint"], **{"perception_noise": 0.0, **episode})
    else:
        result = run_episode(task["strategy"], n_blocks=int(task["blocks"]), **episode)
    trajectory = None
    if task["keep_trajectory"]:
        trajectory = {
            "positions": np.asarray(result.trajectory.positions).reshape(-1, 3).tolist(),
            "kinds": list(result.trajectory.kinds),
            "quaternions": np.asarray(result.trajectory.quaternions).tolist(),
        }
    return EpisodeRecord(
        **{name: task[name] for name in KEY_FIELDS},
        **episode_metrics(result),
        blocks=int(task["blocks"]),
        **variations.record_fields(),
        checkpoint=task["checkpoint"],
        trajectory=trajectory,
    )


def failed_record(task: dict[str, Any], error: BaseException) -> EpisodeRecord:
    """The record of an episode that raised ``error``: a failure, metrics NaN."""
    nan = math.nan
    return EpisodeRecord(
        **{name: task[name] for name in KEY_FIELDS},
        success=False,
        position_error=nan,
        orientation_error=nan,
        duration=nan,
        compute_time=nan,
        **dict.fromkeys(PEAK_FORCE_KEYS, nan),
        path_length=nan,
        mean_squared_jerk=nan,
        decisions=0,
        tree_status="error",
        tree_reason=f"{type(error).__name__}: {error}",
        ticks=0,
        blocks=int(task["blocks"]),
        blocks_placed=0,
        **Variations.checked(**task["variations"]).record_fields(),
        checkpoint=task["checkpoint"],
        error=f"{type(error).__name__}: {error}",
    )


def setup_effort(strategy: str, robot: str, checkpoint: str | None = None) -> dict[str, Any]:
    """What ``strategy`` was taught on ``robot``: stored configurations and demonstrations, and
    for ``learned_options`` the training of its ``checkpoint``.

    Returns:
        ``configurations`` (names), ``demonstrations`` (names), ``demonstration_count``,
        ``demonstration_duration_s`` (total, s) and ``demonstration_path_length_m`` (total, m);
        for ``learned_options`` also ``checkpoint``, ``training_env_steps``,
        ``training_sim_s`` (simulated s of every training env) and ``training_wall_s``.
    """
    configurations, demonstrations = SETUP[strategy]
    stored = yaml.safe_load(config_path("configurations", f"{robot}.yaml").read_text())
    missing = [name for name in configurations if name not in stored["configurations"]]
    if missing:
        raise ValueError(f"configs/configurations/{robot}.yaml lacks configurations {missing}")
    demos = [
        Demonstration.load(config_path("demonstrations", robot, f"{name}.npz"))
        for name in demonstrations
    ]
    effort: dict[str, Any] = {
        "configurations": list(configurations),
        "demonstrations": list(demonstrations),
        "demonstration_count": len(demos),
        "demonstration_duration_s": float(sum(demo.duration for demo in demos)),
        "demonstration_path_length_m": float(sum(demo.path_length for demo in demos)),
    }
    if strategy == LEARNED_OPTIONS:
        from hybrid_env.training.checkpoints import read_sidecar

        if checkpoint is None:
            raise ValueError(f"{LEARNED_OPTIONS} needs a checkpoint")
        _, state = read_sidecar(checkpoint)
        effort.update(
            checkpoint=str(checkpoint),
            training_env_steps=state.num_timesteps,
            training_sim_s=state.sim_seconds,
            training_wall_s=state.wall_seconds,
        )
    return effort


def _tasks(
    strategies: Sequence[str],
    robots: Sequence[str],
    robot_models: Sequence[str],
    perceptions: Sequence[str],
    conditions: Sequence[str],
    seeds: Sequence[int],
    blocks: int,
    variations: Variations,
    checkpoint: str | None,
) -> list[dict[str, Any]]:
    """Every episode of the grid as a task for :func:`run_one`, in key order."""
    return [
        {
            "strategy": strategy,
            "robot": robot,
            "robot_model": robot_model,
            "perception": perception,
            "condition": condition,
            "seed": seed,
            "keep_trajectory": seed == seeds[0],
            "blocks": blocks,
            "variations": variations.to_json(),
            "checkpoint": checkpoint if strategy == LEARNED_OPTIONS else None,
        }
        for strategy in strategies
        for robot in robots
        for robot_model in robot_models
        for perception in perceptions
        for condition in conditions
        for seed in seeds
    ]


def _execute(
    todo: list[dict[str, Any]],
    journal: Path,
    done: dict[Key, EpisodeRecord],
    workers: int | None,
    backend: BackendSpec,
    progress: bool,
    stop: StopSignals,
) -> tuple[RunReport, list[EpisodeRecord]]:
    """Run ``todo`` on ``backend``, a fresh worker process per episode, until done or stopped
    (see :func:`hybrid_env.execution.run_tasks`), journaling each finished episode (flushed and
    synced; with its node, wait and overhead) and adding it to ``done`` as it ends.

    Returns:
        The run's report and the records it journaled, in the order they finished.
    """
    ran: list[EpisodeRecord] = []
    if not todo:
        return RunReport(submitted=0), ran
    journal.parent.mkdir(parents=True, exist_ok=True)
    with (
        make_backend(backend, workers) as pool,
        journal.open("a", encoding="utf-8") as handle,
        tqdm(total=len(todo), desc="episodes", unit="ep", disable=not progress) as bar,
    ):

        def keep(outcome: Outcome) -> None:
            record = outcome.value
            if outcome.error is not None:  # an episode's crash is a result, not the run's end
                record = failed_record(outcome.argument, outcome.error)
            record = replace(
                record,
                node=outcome.node or None,
                wait_s=_finite(outcome.wait_s),
                overhead_s=_finite(outcome.overhead_s),
            )
            append_record(handle, record)
            done.setdefault(record.key, record)
            ran.append(record)
            bar.update(1)

        report = run_tasks(
            pool, run_one, todo, keep, stop, notify=lambda text: tqdm.write(text, file=sys.stderr)
        )
    return report, ran


def _finite(value: float) -> float | None:
    """``value``, or None where it is NaN (unknown)."""
    return None if math.isnan(value) else value


def _check_checkpoint(
    checkpoint: str | os.PathLike[str] | None, strategies: Sequence[str]
) -> str | None:
    """The ``learned_options`` checkpoint as a string (None when the strategy is not run),
    checked to be a policy of the options env."""
    if LEARNED_OPTIONS not in strategies:
        return None
    if checkpoint is None:
        raise GridError(
            f"{LEARNED_OPTIONS} needs --checkpoint PATH.zip: a policy trained on the options env "
            f"by scripts.train (e.g. configs/policies/ppo_options.zip)"
        )
    from hybrid_env.training.checkpoints import read_sidecar
    from hybrid_env.training.config import OPTIONS_ENV

    config, _ = read_sidecar(checkpoint)
    if config.env != OPTIONS_ENV:
        raise GridError(
            f"{checkpoint}: a policy of {config.env}; {LEARNED_OPTIONS} runs one of {OPTIONS_ENV}"
        )
    return str(checkpoint)


def run_grid(
    output: str | os.PathLike[str],
    *,
    strategies: Sequence[str] = STRATEGIES,
    robots: Sequence[str] = ROBOTS,
    perceptions: Sequence[str] = PERCEPTIONS,
    conditions: Sequence[str] = DEFAULT_CONDITIONS,
    robot_models: Sequence[str] = ("ideal",),
    seeds: Sequence[int] = tuple(range(10)),
    blocks: int = 1,
    perception_bias: Sequence[float] = NO_BIAS,
    perception_noise: float = 0.0,
    site_yaw: float = 0.0,
    patch_seeds: bool = False,
    checkpoint: str | os.PathLike[str] | None = None,
    workers: int | None = 2,
    backend: BackendSpec = DEFAULT_BACKEND,
    progress: bool = True,
    notes: Sequence[str] = (),
    command: Sequence[str] = (),
    figures: bool = True,
) -> dict[str, Any]:
    """Run (or resume) a grid of episodes and write every output next to ``output``.

    Args:
        output: the JSON file; the journal, CSV, Markdown and figures go next to it.
        strategies, robots, perceptions, conditions: the grid (names from the module constants).
        robot_models: the simulated robots, ``"ideal"`` and/or ``"realistic"`` (a grid axis;
            see :mod:`hybrid_env.robot_model`).
        seeds: the episode seeds, the same for every cell; the first keeps its trajectory.
        blocks: blocks per patch (``dmp_only`` and ``learned_options`` only with 1).
        perception_bias: (3,) m, world, added to every position-only perception (all
            strategies).
        perception_noise: standard deviation (m) of position-only perception's error.
        site_yaw: the assembly site's yaw (rad) in every episode.
        patch_seeds: seed each episode's Voronoi patch by its seed (else patch 0). See
            :mod:`.variations` for all four.
        checkpoint: the policy of ``learned_options`` (a ``scripts.train`` checkpoint of the
            options env); needed when it is among ``strategies``.
        workers: episodes at a time; None: this machine's CPUs (pool) or the cluster's (Ray).
        backend: where the episodes run (the local process pool, or Ray).
        progress: show a tqdm progress bar.
        notes: extra lines for the report (e.g. what was skipped).
        command: the command line, stored in the JSON.
        figures: write the PNG figures.

    Returns:
        The JSON document: ``cells``, ``episodes`` (sorted by key, without trajectories),
        ``executed`` (episodes run by this call), ``notes``, ``machine``, ``command``,
        ``grid``, ``backend``, ``scheduling`` (the backend's overhead per episode run by this
        call, see :func:`.report.scheduling_summary`) and ``outputs``.
    """
    for name, given, accepted in (
        ("strategy", strategies, BENCHMARK_STRATEGIES),
        ("robot", robots, ROBOTS),
        ("robot model", robot_models, ROBOT_MODELS),
        ("perception", perceptions, PERCEPTIONS),
        ("condition", conditions, tuple(CONDITIONS)),
    ):
        unknown = [value for value in given if value not in accepted]
        if unknown:
            raise GridError(f"unknown {name} {unknown}; accepted: {', '.join(accepted)}")
    if not seeds:
        raise GridError("at least one seed is needed")
    if not 1 <= blocks <= 4:
        raise GridError(f"blocks must be from 1 to 4, got {blocks}")
    for single in ("dmp_only", LEARNED_OPTIONS):
        if blocks > 1 and single in strategies:
            raise GridError(f"{single} places one block; leave it out of a run with blocks > 1")
    variations = Variations.checked(perception_bias, perception_noise, site_yaw, patch_seeds)
    if LEARNED_OPTIONS in strategies and variations.beyond_perception:
        raise GridError(
            f"{LEARNED_OPTIONS} runs in its training's scene (a perception bias and noise at "
            "most); leave it out of a run with a site yaw or patch seeds"
        )
    policy = _check_checkpoint(checkpoint, strategies)
    output = Path(output)
    journal = journal_path(output)
    tasks = _tasks(
        strategies, robots, robot_models, perceptions, conditions, seeds, blocks, variations, policy
    )
    done = read_journal(journal)
    mismatch = other_conditions(done.values(), blocks, variations, policy)
    if mismatch is not None:
        raise GridError(
            f"{journal} holds episodes of other conditions: {mismatch}; give another --json"
        )
    todo = [task for task in tasks if episode_key(task) not in done]
    if variations.describe():
        notes = [*notes, variations.describe()]
    start = time.perf_counter()
    with StopSignals() as stop:
        report, ran = _execute(todo, journal, done, workers, backend, progress, stop)
        wall = time.perf_counter() - start
        records = sorted(
            (done[key] for key in map(episode_key, tasks) if key in done), key=lambda rec: rec.key
        )
        missing = len(tasks) - len(records)
        if missing:
            notes = [
                *notes,
                f"partial: {len(records)} of {len(tasks)} episodes (interrupted by "
                f"{stop.name}); rerun the command to complete the tables",
            ]
        document: dict[str, Any] = {
            "benchmark": "compare_strategies",
            "grid": {
                "strategies": list(strategies),
                "robots": list(robots),
                "robot_models": list(robot_models),
                "perceptions": list(perceptions),
                "conditions": {name: CONDITIONS[name] for name in conditions},
                "seeds": list(seeds),
                "blocks": blocks,
                **variations.to_json(),
                "checkpoint": policy,
            },
            "notes": [COLLISION_NOTE, *notes],
            "backend": backend.describe(),
            "scheduling": scheduling_summary(ran),
            "executed": report.finished,
            "missing": missing,
            "wall_time_s": wall,
            "cells": _cells(
                records, strategies, robots, robot_models, perceptions, conditions, policy
            ),
            "episodes": [
                {k: v for k, v in record.to_json().items() if k != "trajectory"}
                for record in records
            ],
            "machine": {
                "platform": platform.platform(),
                "python": platform.python_version(),
                "processor": platform.machine(),
                "cpu_count": os.cpu_count(),
                "workers": workers,
            },
            "command": list(command),
        }
        outputs = write_outputs(output, document, records, figures and not missing)
        document["outputs"] = [str(path) for path in outputs]
        atomic_write_text(output, json.dumps(document, indent=2) + "\n")
    if stop.signum is not None:
        raise interrupted(
            stop,
            f"{len(records)} of {len(tasks)} episodes journaled in {journal} "
            f"({report.finished} run now, {len(report.cancelled)} cancelled), the tables of "
            f"those in {output} and beside it",
            command,
        )
    return document


def _cells(
    records: Sequence[EpisodeRecord],
    strategies: Sequence[str],
    robots: Sequence[str],
    robot_models: Sequence[str],
    perceptions: Sequence[str],
    conditions: Sequence[str],
    policy: str | None,
) -> list[dict[str, Any]]:
    """The figures of every cell of the grid that has episodes in ``records``."""
    setups = {(s, r): setup_effort(s, r, policy) for s in strategies for r in robots}
    cells = []
    for strategy in strategies:
        for robot in robots:
            for robot_model in robot_models:
                for perception in perceptions:
                    for condition in conditions:
                        cell_key = (strategy, robot, robot_model, perception, condition)
                        members = [rec.to_json() for rec in records if rec.key[:5] == cell_key]
                        if members:
                            cells.append(
                                dict(zip(KEY_FIELDS[:5], cell_key, strict=True))
                                | aggregate(members, setups[(strategy, robot)])
                            )
    return cells
