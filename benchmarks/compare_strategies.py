"""Planning-only vs DMP-only vs hybrid (vs a learned option policy) on the same seeded episodes.

Every cell of the grid strategy × robot × perception (``exact``, ``position_only``) × goal-offset
condition runs N seeded episodes (seeds START..START+N-1, the same for every strategy). The
conditions move the feeder and the assembly site:

- ``none``: not at all;
- ``x16``: both +16 cm along x;
- ``x40``: both +40 cm along x;
- ``uniform16``: each uniformly within ±16 cm in x and y;
- ``uniform8``: each uniformly within ±8 cm (not in the default grid: for patches of several
  blocks, whose outer slots a ±16 cm offset can put beyond the arms' reach).

``--checkpoint PATH.zip`` adds the fourth strategy, ``learned_options``: a policy trained over
the options env by ``scripts.train`` (its sidecar ``PATH.json`` beside it), run with
deterministic actions on the same seeded episodes; its setup effort is the hybrid's (the options
it runs) plus its training (env steps, simulated and wall-clock time). ``--bias X,Y,Z`` (m,
world) adds a systematic error, as a camera calibration error, to every position that
position-only perception reports, for every strategy (exact perception has none); a policy
trained under a bias has learnt to correct that bias.

``--blocks K`` builds K-block patches (one tree run per block; ``dmp_only`` places one block
only and is left out, and so is ``learned_options``, trained on one), success meaning every block
in its slot; errors are the worst block's.

Per cell it reports the success rate with a 95 % Wilson score interval; the final block position
error (mm, median and mean) and orientation error (deg); the execution time (simulated s); the
TCP path length (m) and the mean squared jerk of the TCP path (third finite difference of the
10 ms samples, m²/s⁶); the peak robot contact force (N); collisions, the number of episodes whose
peak contact force exceeds 150 N; the setup effort (stored configurations used; number, total
duration and path length of the demonstrations used); and the compute time per decision (ms,
the episode's wall-clock time divided by its number of behaviour-tree leaf results).

Episodes run in spawned worker processes, one fresh process per episode: OMPL's random number
generator is process-wide and can be seeded only once, so each episode seeds it with its own
seed, and the results do not depend on the number of workers or on the order of the episodes.
Every finished episode is appended to a JSONL journal next to the JSON output
(``OUT.json`` → ``OUT.episodes.jsonl``); a new run skips the episodes already journaled, and the
tables are computed from the journal. An episode that raises is journaled as a failure with its
error (``error``; its metrics NaN) and the run goes on.

Outputs: ``OUT.json``, ``OUT.csv``, ``OUT.md``, the 3-D TCP path of the first episode of each
strategy in the position-only / uniform16 cell (``OUT.trajectory_<robot>_<strategy>.png``) and a
bar chart per condition of success rate and orientation error (``OUT.bars_<condition>.png``).

``--quick`` runs the iiwa 14, both perceptions, conditions none and uniform16, 2 episodes, and
skips ``dmp_only`` (its long DMP runs into the tick limit: about 85 s of compute per episode).

Usage: ``python -m benchmarks.compare_strategies [--quick] --json OUT.json [--episodes N]
[--seeds START] [--workers N] [--robots iiwa14,iiwa7] [--strategies hybrid,...]
[--perceptions exact,position_only] [--conditions none,x16,x40,uniform16,uniform8] [--blocks K]
[--checkpoint PATH.zip] [--bias X,Y,Z] [--no-progress]``
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import multiprocessing
import os
import platform
import sys
import time
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from matplotlib.figure import Figure
from tqdm import tqdm

from hybrid_env.errors import HybridEnvError
from hybrid_env.perception import PERCEPTION_MODES as PERCEPTIONS
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.strategies import LEARNED_OPTIONS, STRATEGIES, EpisodeResult
from skills.demonstrations import Demonstration
from skills.errors import FileFormatError
from skills.fileio import atomic_write, atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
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
DEFAULT_CONDITIONS: tuple[str, ...] = ("none", "x16", "x40", "uniform16")
BENCHMARK_STRATEGIES: tuple[str, ...] = (*STRATEGIES, LEARNED_OPTIONS)
"""Every strategy this benchmark runs; ``learned_options`` needs a checkpoint."""
NO_BIAS: tuple[float, float, float] = (0.0, 0.0, 0.0)
COLLISION_FORCE = 150.0
SAMPLE_PERIOD = 0.01
WILSON_Z = 1.959963984540054
FIGURE_CELL = ("position_only", "uniform16")
QUICK_SKIPPED = "dmp_only"
QUICK_NOTE = (
    "--quick skips dmp_only: its long whole-assembly DMP runs into the tick limit, "
    "about 85 s of compute per episode"
)
COLLISION_NOTE = f"collisions: episodes whose peak robot contact force exceeds {COLLISION_FORCE} N"
# What each strategy was taught: stored joint configurations and demonstrations (file stems).
SETUP: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "planning_only": ((), ()),
    "dmp_only": ((), ("assembly",)),
    "hybrid": (("grasp", "assembly"), ("grasp", "place")),
    LEARNED_OPTIONS: (("grasp", "assembly"), ("grasp", "place")),
}
KEY_FIELDS: tuple[str, ...] = ("strategy", "robot", "perception", "condition", "seed")
Key = tuple[str, str, str, str, int]


class GridError(ValueError):
    """A grid that cannot run: an unknown name, a bad seed, block count, bias or checkpoint, or
    a journal of other conditions. The message names what was wrong and what is accepted."""


def episode_key(record: dict[str, Any]) -> Key:
    """The key that identifies an episode: (strategy, robot, perception, condition, seed)."""
    return (
        str(record["strategy"]),
        str(record["robot"]),
        str(record["perception"]),
        str(record["condition"]),
        int(record["seed"]),
    )


def wilson_interval(successes: int, n: int, z: float = WILSON_Z) -> tuple[float, float]:
    """The Wilson score interval (fractions in [0, 1]) of ``successes`` out of ``n`` trials."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    return (max(0.0, centre - half), min(1.0, centre + half))


def path_length(positions: np.ndarray) -> float:
    """Length (m) of a path of positions of shape (T, 3)."""
    if len(positions) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(positions, axis=0), axis=1).sum())


def mean_squared_jerk(positions: np.ndarray, dt: float = SAMPLE_PERIOD) -> float:
    """Mean squared jerk (m²/s⁶) of positions (T, 3) sampled every ``dt`` s (3rd differences)."""
    if len(positions) < 4:
        return 0.0
    jerk = np.diff(positions, n=3, axis=0) / dt**3
    return float(np.mean(np.sum(jerk * jerk, axis=1)))


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """Run one episode in a worker process and return its record as plain data.

    Args:
        task: the episode key fields plus ``keep_trajectory`` (return the TCP path),
            ``blocks``, ``perception_bias`` ((3,) m, position-only perception) and
            ``checkpoint`` (the policy of ``learned_options``, else None).

    Returns:
        The key fields, ``success``, ``position_error`` (m), ``orientation_error`` (rad),
        ``duration`` (simulated s), ``compute_time`` (s), ``peak_contact_force`` (N),
        ``path_length`` (m), ``mean_squared_jerk`` (m²/s⁶), ``decisions`` (leaf results),
        ``tree_status``, ``tree_reason``, ``ticks`` and, if asked, ``trajectory``
        (``positions``: list of [x, y, z] in m every 10 ms; ``kinds``; ``quaternions``, w-x-y-z).
    """
    from hybrid_env.strategies import run_episode
    from skills.planning import seed_ompl

    seed_ompl(int(task["seed"]) + 1)  # OMPL turns a seed of 0 into 1
    offset = CONDITIONS[task["condition"]]
    bias = tuple(task["perception_bias"]) if task["perception"] == "position_only" else NO_BIAS
    episode: dict[str, Any] = {
        "robot": task["robot"],
        "perception": task["perception"],
        "pick_offset": offset,
        "place_offset": offset,
        "seed": int(task["seed"]),
        "perception_bias": bias,
    }
    if task["strategy"] == LEARNED_OPTIONS:
        from hybrid_env.training.strategy import run_learned_episode

        result = run_learned_episode(task["checkpoint"], **episode)
    else:
        result = run_episode(task["strategy"], n_blocks=int(task["blocks"]), **episode)
    record: dict[str, Any] = {name: task[name] for name in KEY_FIELDS}
    record.update(
        episode_metrics(result),
        blocks=int(task["blocks"]),
        perception_bias=list(task["perception_bias"]),
        checkpoint=task["checkpoint"],
    )
    if task["keep_trajectory"]:
        record["trajectory"] = {
            "positions": np.asarray(result.trajectory.positions).reshape(-1, 3).tolist(),
            "kinds": list(result.trajectory.kinds),
            "quaternions": np.asarray(result.trajectory.quaternions).tolist(),
        }
    return record


def episode_metrics(result: EpisodeResult, period: float = SAMPLE_PERIOD) -> dict[str, Any]:
    """The figures of one episode as plain data (see :func:`run_one`); ``period`` (s) is the
    sampling period of its TCP path."""
    positions = np.asarray(result.trajectory.positions, dtype=float).reshape(-1, 3)
    return {
        "success": bool(result.success),
        "position_error": result.position_error,
        "orientation_error": result.orientation_error,
        "duration": result.duration,
        "compute_time": result.compute_time,
        "peak_contact_force": float(result.peak_contact_force),
        "path_length": path_length(positions),
        "mean_squared_jerk": mean_squared_jerk(positions, period),
        "decisions": len(result.run.log),
        "tree_status": result.run.status,
        "tree_reason": result.run.reason,
        "ticks": result.run.ticks,
        "blocks_placed": result.blocks_placed,
    }


def failed_record(task: dict[str, Any], error: BaseException) -> dict[str, Any]:
    """The record of an episode that raised ``error``: a failure, metrics NaN."""
    record: dict[str, Any] = {name: task[name] for name in KEY_FIELDS}
    nan = math.nan
    record.update(
        success=False,
        position_error=nan,
        orientation_error=nan,
        duration=nan,
        compute_time=nan,
        peak_contact_force=nan,
        path_length=nan,
        mean_squared_jerk=nan,
        decisions=0,
        tree_status="error",
        tree_reason=f"{type(error).__name__}: {error}",
        ticks=0,
        blocks=int(task["blocks"]),
        blocks_placed=0,
        perception_bias=list(task["perception_bias"]),
        checkpoint=task["checkpoint"],
        error=f"{type(error).__name__}: {error}",
    )
    return record


def journal_path(output: Path) -> Path:
    """The episode journal next to ``output``: ``OUT.json`` → ``OUT.episodes.jsonl``."""
    return output.with_name(f"{output.stem}.episodes.jsonl")


def read_journal(path: Path) -> dict[Key, dict[str, Any]]:
    """The journaled episodes by key (the first record of a key wins).

    A torn last line (a run killed while writing it) is cut off the file, so that the next
    append starts on a fresh line.
    """
    if not path.exists():
        return {}
    data = path.read_bytes()
    complete = data.rfind(b"\n") + 1
    if complete < len(data):
        os.truncate(path, complete)
    records: dict[Key, dict[str, Any]] = {}
    for line in data[:complete].decode("utf-8").splitlines():
        if line.strip():
            record = json.loads(line)
            records.setdefault(episode_key(record), record)
    return records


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
    stored = yaml.safe_load((ROOT / "configs" / "configurations" / f"{robot}.yaml").read_text())
    missing = [name for name in configurations if name not in stored["configurations"]]
    if missing:
        raise ValueError(f"configs/configurations/{robot}.yaml lacks configurations {missing}")
    demos = [
        Demonstration.load(ROOT / "configs" / "demonstrations" / robot / f"{name}.npz")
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


def training_text(setup: dict[str, Any]) -> str:
    """The training part of a setup effort as text (empty for the hand-written strategies)."""
    if "training_env_steps" not in setup:
        return ""
    return (
        f" + training: {setup['training_env_steps']} env steps, "
        f"{setup['training_sim_s'] / 3600.0:.2f} simulated h, "
        f"{setup['training_wall_s'] / 60.0:.0f} min"
    )


def _median_mean(values: Sequence[float]) -> tuple[float, float]:
    """Median and mean of the finite ``values`` (NaN for none)."""
    values = [value for value in values if math.isfinite(value)]
    if not values:
        return (math.nan, math.nan)
    return (float(np.median(values)), float(np.mean(values)))


def aggregate(records: Sequence[dict[str, Any]], setup: dict[str, Any]) -> dict[str, Any]:
    """The figures of one cell from its episode records (units in the field names)."""
    n = len(records)
    successes = sum(record["success"] for record in records)
    low, high = wilson_interval(successes, n)
    position = [1000.0 * record["position_error"] for record in records]
    orientation = [math.degrees(record["orientation_error"]) for record in records]
    per_decision = [
        1000.0 * record["compute_time"] / max(record["decisions"], 1) for record in records
    ]
    forces = [
        record["peak_contact_force"]
        for record in records
        if math.isfinite(record["peak_contact_force"])
    ]
    cell: dict[str, Any] = {
        "episodes": n,
        "successes": successes,
        "success_rate": successes / n if n else math.nan,
        "success_ci95": [low, high],
        "errors": sum("error" in record for record in records),
    }
    for name, values in (
        ("position_error_mm", position),
        ("orientation_error_deg", orientation),
        ("duration_s", [record["duration"] for record in records]),
        ("path_length_m", [record["path_length"] for record in records]),
        ("mean_squared_jerk_m2_s6", [record["mean_squared_jerk"] for record in records]),
        ("peak_contact_force_n", forces),
        ("compute_per_decision_ms", per_decision),
    ):
        cell[f"{name}_median"], cell[f"{name}_mean"] = _median_mean(values)
    cell["peak_contact_force_n_max"] = float(max(forces)) if forces else math.nan
    cell["collisions"] = sum(force > COLLISION_FORCE for force in forces)
    cell["setup"] = setup
    return cell


def _tasks(
    strategies: Sequence[str],
    robots: Sequence[str],
    perceptions: Sequence[str],
    conditions: Sequence[str],
    seeds: Sequence[int],
    blocks: int,
    perception_bias: tuple[float, float, float],
    checkpoint: str | None,
) -> list[dict[str, Any]]:
    """Every episode of the grid as a task for :func:`run_one`, in key order."""
    return [
        {
            "strategy": strategy,
            "robot": robot,
            "perception": perception,
            "condition": condition,
            "seed": seed,
            "keep_trajectory": seed == seeds[0],
            "blocks": blocks,
            "perception_bias": list(perception_bias),
            "checkpoint": checkpoint if strategy == LEARNED_OPTIONS else None,
        }
        for strategy in strategies
        for robot in robots
        for perception in perceptions
        for condition in conditions
        for seed in seeds
    ]


def _execute(
    todo: list[dict[str, Any]], journal: Path, workers: int, progress: bool
) -> Iterable[dict[str, Any]]:
    """Run ``todo`` in fresh spawned processes, journaling each finished episode (flushed)."""
    if not todo:
        return
    context = multiprocessing.get_context("spawn")
    journal.parent.mkdir(parents=True, exist_ok=True)
    with (
        ProcessPoolExecutor(max_workers=workers, mp_context=context, max_tasks_per_child=1) as pool,
        journal.open("a", encoding="utf-8") as handle,
        tqdm(total=len(todo), desc="episodes", unit="ep", disable=not progress) as bar,
    ):
        futures = {pool.submit(run_one, task): task for task in todo}
        for future in as_completed(futures):
            try:
                record = future.result()
            except Exception as exc:  # an episode's crash is a result, not the run's end
                record = failed_record(futures[future], exc)
            handle.write(json.dumps(record) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
            bar.update(1)
            yield record


def _check_bias(bias: Sequence[float]) -> tuple[float, float, float]:
    """``bias`` as three finite floats (m), else :class:`GridError`."""
    values = np.asarray(bias, dtype=float)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise GridError(f"perception bias must be three finite numbers x, y, z (m), got {bias}")
    x, y, z = (float(v) for v in values)
    return (x, y, z)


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


def _check_journal(
    journal: Path,
    records: Iterable[dict[str, Any]],
    blocks: int,
    bias: tuple[float, float, float],
    checkpoint: str | None,
) -> None:
    """Refuse a journal whose episodes ran under other conditions than this run's."""
    for record in records:
        found = {
            "blocks": record.get("blocks", 1),
            "perception bias": tuple(record.get("perception_bias", NO_BIAS)),
        }
        wanted: dict[str, Any] = {"blocks": blocks, "perception bias": bias}
        if record["strategy"] == LEARNED_OPTIONS:
            found["checkpoint"], wanted["checkpoint"] = record.get("checkpoint"), checkpoint
        differ = [name for name in wanted if found[name] != wanted[name]]
        if differ:
            detail = ", ".join(f"{n} {found[n]} (this run: {wanted[n]})" for n in differ)
            raise GridError(
                f"{journal} holds episodes of other conditions: {detail}; give another --json"
            )


def run_grid(
    output: str | os.PathLike[str],
    *,
    strategies: Sequence[str] = STRATEGIES,
    robots: Sequence[str] = ROBOTS,
    perceptions: Sequence[str] = PERCEPTIONS,
    conditions: Sequence[str] = DEFAULT_CONDITIONS,
    seeds: Sequence[int] = tuple(range(10)),
    blocks: int = 1,
    perception_bias: Sequence[float] = NO_BIAS,
    checkpoint: str | os.PathLike[str] | None = None,
    workers: int = 2,
    progress: bool = True,
    notes: Sequence[str] = (),
    command: Sequence[str] = (),
    figures: bool = True,
) -> dict[str, Any]:
    """Run (or resume) a grid of episodes and write every output next to ``output``.

    Args:
        output: the JSON file; the journal, CSV, Markdown and figures go next to it.
        strategies, robots, perceptions, conditions: the grid (names from the module constants).
        seeds: the episode seeds, the same for every cell; the first keeps its trajectory.
        blocks: blocks per patch (``dmp_only`` and ``learned_options`` only with 1).
        perception_bias: (3,) m, world, added to every position-only perception (all
            strategies).
        checkpoint: the policy of ``learned_options`` (a ``scripts.train`` checkpoint of the
            options env); needed when it is among ``strategies``.
        workers: parallel worker processes.
        progress: show a tqdm progress bar.
        notes: extra lines for the report (e.g. what was skipped).
        command: the command line, stored in the JSON.
        figures: write the PNG figures.

    Returns:
        The JSON document: ``cells``, ``episodes`` (sorted by key, without trajectories),
        ``executed`` (episodes run by this call), ``notes``, ``machine``, ``command``,
        ``grid`` and ``outputs``.
    """
    for name, given, accepted in (
        ("strategy", strategies, BENCHMARK_STRATEGIES),
        ("robot", robots, ROBOTS),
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
    bias = _check_bias(perception_bias)
    policy = _check_checkpoint(checkpoint, strategies)
    output = Path(output)
    journal = journal_path(output)
    tasks = _tasks(strategies, robots, perceptions, conditions, seeds, blocks, bias, policy)
    done = read_journal(journal)
    _check_journal(journal, done.values(), blocks, bias, policy)
    todo = [task for task in tasks if episode_key(task) not in done]
    start = time.perf_counter()
    for record in _execute(todo, journal, workers, progress):
        done.setdefault(episode_key(record), record)
    wall = time.perf_counter() - start
    records = sorted((done[episode_key(task)] for task in tasks), key=episode_key)
    setups = {(s, r): setup_effort(s, r, policy) for s in strategies for r in robots}
    cells = []
    for strategy in strategies:
        for robot in robots:
            for perception in perceptions:
                for condition in conditions:
                    cell_key = (strategy, robot, perception, condition)
                    members = [rec for rec in records if episode_key(rec)[:4] == cell_key]
                    cells.append(
                        dict(zip(KEY_FIELDS[:4], cell_key, strict=True))
                        | aggregate(members, setups[(strategy, robot)])
                    )
    document: dict[str, Any] = {
        "benchmark": "compare_strategies",
        "grid": {
            "strategies": list(strategies),
            "robots": list(robots),
            "perceptions": list(perceptions),
            "conditions": {name: CONDITIONS[name] for name in conditions},
            "seeds": list(seeds),
            "blocks": blocks,
            "perception_bias": list(bias),
            "checkpoint": policy,
        },
        "notes": [COLLISION_NOTE, *notes],
        "executed": len(todo),
        "wall_time_s": wall,
        "cells": cells,
        "episodes": [{k: v for k, v in record.items() if k != "trajectory"} for record in records],
        "machine": {
            "platform": platform.platform(),
            "python": platform.python_version(),
            "processor": platform.machine(),
            "cpu_count": os.cpu_count(),
            "workers": workers,
        },
        "command": list(command),
    }
    outputs = _write_outputs(output, document, records, figures)
    document["outputs"] = [str(path) for path in outputs]
    atomic_write_text(output, json.dumps(document, indent=2) + "\n")
    return document


CSV_FIELDS: tuple[str, ...] = (
    "strategy",
    "robot",
    "perception",
    "condition",
    "episodes",
    "successes",
    "success_rate",
    "success_ci95_low",
    "success_ci95_high",
    "position_error_mm_median",
    "position_error_mm_mean",
    "orientation_error_deg_median",
    "orientation_error_deg_mean",
    "duration_s_median",
    "duration_s_mean",
    "path_length_m_median",
    "path_length_m_mean",
    "mean_squared_jerk_m2_s6_median",
    "mean_squared_jerk_m2_s6_mean",
    "peak_contact_force_n_median",
    "peak_contact_force_n_max",
    "collisions",
    "compute_per_decision_ms_median",
    "compute_per_decision_ms_mean",
    "setup_configurations",
    "setup_demonstrations",
    "setup_demonstration_duration_s",
    "setup_demonstration_path_length_m",
)


def _csv_row(cell: dict[str, Any]) -> dict[str, Any]:
    """A cell flattened to the :data:`CSV_FIELDS`."""
    setup = cell["setup"]
    row = {name: cell[name] for name in CSV_FIELDS if name in cell}
    row.update(
        success_ci95_low=cell["success_ci95"][0],
        success_ci95_high=cell["success_ci95"][1],
        setup_configurations=len(setup["configurations"]),
        setup_demonstrations=setup["demonstration_count"],
        setup_demonstration_duration_s=setup["demonstration_duration_s"],
        setup_demonstration_path_length_m=setup["demonstration_path_length_m"],
    )
    return row


def markdown_table(cells: Sequence[dict[str, Any]]) -> str:
    """The cells as a Markdown table (one row per cell)."""
    header = (
        "| strategy | robot | perception | offsets | assembled (95 % Wilson) | position error "
        "median / mean (mm) | orientation error median (°) | simulated time (s) | TCP path (m) "
        "| mean sq. jerk (m²/s⁶) | peak force max (N) | collisions | setup: configs / demos "
        "(s, m) | compute per decision (ms) |"
    )
    lines = [header, "|" + " --- |" * 14]
    for c in cells:
        low, high = c["success_ci95"]
        setup = c["setup"]
        lines.append(
            f"| {c['strategy']} | {c['robot']} | {c['perception']} | {c['condition']} "
            f"| {c['successes']} / {c['episodes']} ({100 * low:.1f}–{100 * high:.1f} %) "
            f"| {c['position_error_mm_median']:.2f} / {c['position_error_mm_mean']:.2f} "
            f"| {c['orientation_error_deg_median']:.2f} | {c['duration_s_median']:.1f} "
            f"| {c['path_length_m_median']:.2f} | {c['mean_squared_jerk_m2_s6_median']:.3g} "
            f"| {c['peak_contact_force_n_max']:.1f} | {c['collisions']} "
            f"| {len(setup['configurations'])} / {setup['demonstration_count']} "
            f"({setup['demonstration_duration_s']:.1f} s, "
            f"{setup['demonstration_path_length_m']:.2f} m){training_text(setup)} "
            f"| {c['compute_per_decision_ms_median']:.1f} |"
        )
    return "\n".join(lines) + "\n"


def _write_outputs(
    output: Path, document: dict[str, Any], records: Sequence[dict[str, Any]], figures: bool
) -> list[Path]:
    """Write the CSV, the Markdown table and the figures; return their paths."""
    cells = document["cells"]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_FIELDS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(_csv_row(cell) for cell in cells)
    written = [atomic_write_text(output.with_suffix(".csv"), buffer.getvalue())]
    notes = "".join(f"- {note}\n" for note in document["notes"])
    written.append(
        atomic_write_text(output.with_suffix(".md"), markdown_table(cells) + "\n" + notes)
    )
    if not figures:
        return written
    from hybrid_env.options import TrajectoryLog
    from hybrid_env.plots import plot_trajectory

    seeds = document["grid"]["seeds"]
    for record in records:
        if (
            (record["perception"], record["condition"]) == FIGURE_CELL
            and record["seed"] == seeds[0]
            and "trajectory" in record
        ):
            log = TrajectoryLog(
                positions=[np.asarray(p) for p in record["trajectory"]["positions"]],
                kinds=list(record["trajectory"]["kinds"]),
                quaternions=[np.asarray(q) for q in record["trajectory"].get("quaternions", [])],
            )
            name = f"{output.stem}.trajectory_{record['robot']}_{record['strategy']}.png"
            title = (
                f"{record['strategy']}, {record['robot']}, position only, "
                f"±16 cm, seed {record['seed']}"
            )
            written.append(plot_trajectory(log, output.with_name(name), title))
    for condition in document["grid"]["conditions"]:
        written.append(_bar_chart(output, condition, cells))
    return written


def _bar_chart(output: Path, condition: str, cells: Sequence[dict[str, Any]]) -> Path:
    """A PNG of success rate (with Wilson interval) and median orientation error per cell."""
    chosen = [cell for cell in cells if cell["condition"] == condition]
    strategies = list(dict.fromkeys(cell["strategy"] for cell in chosen))
    groups = list(dict.fromkeys((cell["robot"], cell["perception"]) for cell in chosen))
    figure = Figure(figsize=(10, 4))
    success_axes, orientation_axes = figure.subplots(1, 2)
    width = 0.8 / max(len(strategies), 1)
    x = np.arange(len(groups))
    for index, strategy in enumerate(strategies):
        row = {(c["robot"], c["perception"]): c for c in chosen if c["strategy"] == strategy}
        rates = np.array([100 * row[g]["success_rate"] for g in groups])
        low = np.array([100 * row[g]["success_ci95"][0] for g in groups])
        high = np.array([100 * row[g]["success_ci95"][1] for g in groups])
        offset = x + (index - (len(strategies) - 1) / 2) * width
        success_axes.bar(
            offset, rates, width, yerr=[rates - low, high - rates], capsize=3, label=strategy
        )
        orientation_axes.bar(
            offset, [row[g]["orientation_error_deg_median"] for g in groups], width, label=strategy
        )
    labels = [f"{robot}\n{perception}" for robot, perception in groups]
    for axes, ylabel in (
        (success_axes, "assembled (%), 95 % Wilson interval"),
        (orientation_axes, "orientation error, median (°)"),
    ):
        axes.set_xticks(x, labels)
        axes.set_ylabel(ylabel)
        axes.legend(fontsize=8)
    success_axes.set_ylim(0, 105)
    figure.suptitle(f"goal offsets: {condition}")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, bbox_inches="tight")
    path = output.with_name(f"{output.stem}.bars_{condition}.png")
    return atomic_write(path, lambda handle: handle.write(buffer.getvalue()))


def _bias(text: str) -> tuple[float, ...]:
    """A comma-separated bias X,Y,Z (m)."""
    try:
        values = tuple(float(value) for value in text.split(","))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z in m, got {text!r}") from exc
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z in m, got {text!r}")
    return values


def _names(text: str) -> list[str]:
    """A comma-separated list of names."""
    return [name.strip() for name in text.split(",") if name.strip()]


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Parse the command line, run the grid, print the table; return the JSON document."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, required=True, help="the JSON output file")
    parser.add_argument("--quick", action="store_true", help="small grid (see the module doc)")
    parser.add_argument("--episodes", type=int, help="episodes per cell (default 10, quick 2)")
    parser.add_argument("--seeds", type=int, default=0, help="first seed (default 0)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--robots", type=_names, help="comma-separated (default all)")
    parser.add_argument("--strategies", type=_names, help="comma-separated (default all)")
    parser.add_argument("--perceptions", type=_names, help="comma-separated (default both)")
    parser.add_argument("--conditions", type=_names, help="comma-separated (default all)")
    parser.add_argument("--blocks", type=int, default=1, help="blocks per patch (default 1)")
    parser.add_argument(
        "--checkpoint", help=f"the {LEARNED_OPTIONS} policy (a scripts.train checkpoint .zip)"
    )
    parser.add_argument(
        "--bias",
        type=_bias,
        default=NO_BIAS,
        help="perception bias X,Y,Z (m, world) of position-only perception (default 0,0,0)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    notes: list[str] = []
    multi = args.blocks > 1
    if args.quick:
        robots = args.robots or ["iiwa14"]
        conditions: Sequence[str] = args.conditions or ("none", "uniform16")
        strategies = args.strategies or [s for s in STRATEGIES if s != QUICK_SKIPPED]
        if QUICK_SKIPPED not in strategies and not multi:
            notes.append(QUICK_NOTE)
        episodes = args.episodes or 2
    else:
        robots = args.robots or list(ROBOTS)
        conditions = args.conditions or DEFAULT_CONDITIONS
        strategies = args.strategies or [s for s in STRATEGIES if not multi or s != "dmp_only"]
        episodes = args.episodes or 10
    if args.checkpoint is not None and not args.strategies and not multi:
        strategies = [*strategies, LEARNED_OPTIONS]
    if multi:
        notes.append(f"{args.blocks}-block patches; errors are the worst block's")
    command = [sys.executable, "-m", "benchmarks.compare_strategies"]
    command += sys.argv[1:] if argv is None else list(argv)
    try:
        document = run_grid(
            args.json,
            strategies=strategies,
            robots=robots,
            perceptions=args.perceptions or PERCEPTIONS,
            conditions=conditions,
            seeds=range(args.seeds, args.seeds + episodes),
            blocks=args.blocks,
            perception_bias=args.bias,
            checkpoint=args.checkpoint,
            workers=args.workers,
            progress=not args.no_progress,
            notes=notes,
            command=command,
        )
    except (GridError, HybridEnvError, FileFormatError) as exc:
        parser.error(str(exc))
    print(markdown_table(document["cells"]))
    for note in document["notes"]:
        print(f"- {note}")
    print(
        f"{document['executed']} episodes run in {document['wall_time_s']:.1f} s "
        f"({len(document['episodes'])} in the tables); outputs next to {args.json}"
    )
    return document


if __name__ == "__main__":
    main()
