"""Evaluate a trained policy on seeded episodes, with the strategy comparison's metrics.

Usage::

    python -m scripts.evaluate CHECKPOINT.zip [--episodes 20] [--seed 0] [--workers 2]
        [--backend pool|ray] [--address HOST:PORT] [--robot iiwa14]
        [--perception position_only] [--offset 0.16] [--bias 0.04,-0.032,0]
        [--baseline hybrid] [--json OUT.json]

Runs the checkpoint's policy (deterministic actions; see
:func:`hybrid_env.training.strategy.run_learned_episode`) for episodes seeded ``seed`` ..
``seed + episodes - 1``, by default under the conditions of its training config (robot,
perception, perception bias, feeder and assembly-site offsets); the flags replace them.
``--baseline hybrid`` also runs the hand-written hybrid behaviour tree on the same episodes
(with the same perception bias). Each episode runs in a fresh worker process that seeds OMPL
with the episode's seed, as ``benchmarks.compare_strategies`` does, so the results do not
depend on ``--workers`` or on the backend (``--backend ray`` runs them on a Ray cluster, see
``benchmarks.compare_strategies``; each record then names its ``node``, its ``wait_s`` before
it started and the backend's ``overhead_s``). With ``--json OUT.json`` every finished episode
is journaled in ``OUT.episodes.jsonl`` as it ends, and a rerun of the same command runs only
the episodes the journal lacks. Ctrl-C (SIGINT) or SIGTERM stops the run as
``benchmarks.compare_strategies`` does: nothing new starts, the running episodes have 10 s to
finish, the figures of the finished ones are printed (and written), and the run exits with 130
(143) saying how to resume.

Prints, per strategy, the figures of ``benchmarks.compare_strategies``
(:func:`hybrid_env.evaluation.aggregate`): success rate with its 95 % Wilson interval, final
block position error (mm) and orientation error (deg), execution time (simulated s), peak robot
contact force (N) and compute time per decision (ms, the episode's wall-clock time over its
decisions: options, or low-level actions); ``--json`` writes them with the episode records.
"""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_env.evaluation import SAMPLE_PERIOD, aggregate, episode_metrics
from hybrid_env.execution import (
    DEFAULT_BACKEND,
    BackendSpec,
    JournalError,
    Outcome,
    RunInterruptedError,
    StopSignals,
    add_backend_arguments,
    append_json_line,
    backend_spec,
    interrupted,
    make_backend,
    read_json_lines,
    run_tasks,
)
from hybrid_env.perception import PERCEPTION_MODES
from hybrid_env.robot import ROBOT_NAMES
from hybrid_env.scene.contacts import PEAK_FORCE_KEYS
from hybrid_env.training.checkpoints import policy_checkpoint, read_sidecar
from hybrid_env.training.config import LOW_LEVEL_ENV
from skills.arguments import finite_float, float_list, integer, seed_integer
from skills.cli import make_parser, run_main, write_output
from skills.file_arguments import output_file

BASELINES: tuple[str, ...] = ("hybrid",)


def run_one(task: dict[str, Any]) -> dict[str, Any]:
    """One episode in a worker process, as a plain record: its strategy, robot, perception and
    seed and the figures of :func:`hybrid_env.evaluation.episode_metrics`."""
    from hybrid_env.strategies import run_episode
    from hybrid_env.training.strategy import run_learned_episode
    from skills.planning import seed_ompl

    seed = int(task["seed"])
    seed_ompl(seed + 1)  # OMPL turns a seed of 0 into 1
    conditions = task["conditions"]
    period = SAMPLE_PERIOD
    if task["strategy"] == "policy":
        result = run_learned_episode(task["checkpoint"], seed=seed, **conditions)
        config, _ = read_sidecar(task["checkpoint"])
        if config.env == LOW_LEVEL_ENV:
            period = 1.0 / float(config.env_kwargs.get("control_freq", 20.0))
    else:
        bias = conditions["perception_bias"] or (0.0, 0.0, 0.0)
        result = run_episode(task["strategy"], seed=seed, **{**conditions, "perception_bias": bias})
    return {
        "strategy": result.strategy,
        "robot": result.robot,
        "perception": result.perception,
        "seed": seed,
        **episode_metrics(result, period),
    }


def run_episodes(
    tasks: list[dict[str, Any]],
    workers: int,
    output: Path | None,
    command: list[str],
    backend: BackendSpec = DEFAULT_BACKEND,
) -> tuple[list[dict[str, Any]], RunInterruptedError | None]:
    """Run the tasks' episodes in fresh worker processes of ``backend``
    (:mod:`hybrid_env.execution`); each record gets the ``node`` it ran on, its ``wait_s``
    before it started and the backend's ``overhead_s``.

    With an ``output`` (``OUT.json``) each finished episode is appended to the journal
    ``OUT.episodes.jsonl`` as it ends (``{"task": ..., "record": ...}``), and the episodes of
    ``tasks`` journaled by an earlier run are not run again. An episode that raises ends the
    run with its error. SIGINT or SIGTERM stops the run (see
    :func:`hybrid_env.execution.run_tasks`).

    Returns:
        The records of the finished episodes, in the order of ``tasks``, and the error to raise
        once they are reported if a stop signal ended the run early (else None).
    """
    journal = None if output is None else output.with_name(f"{output.stem}.episodes.jsonl")
    done: dict[str, dict[str, Any]] = {}
    for number, entry in [] if journal is None else read_json_lines(journal):
        if not (isinstance(entry, dict) and {"task", "record"} <= set(entry)):
            raise JournalError(f"{journal}, line {number}: not an episode of scripts.evaluate")
        done[_key(entry["task"])] = entry["record"]
    todo = [task for task in tasks if _key(task) not in done]
    with StopSignals() as stop, make_backend(backend, workers) as pool, ExitStack() as files:
        handle = None
        if journal is not None:
            journal.parent.mkdir(parents=True, exist_ok=True)
            handle = files.enter_context(journal.open("a", encoding="utf-8"))

        def keep(outcome: Outcome) -> None:
            if outcome.error is not None:
                raise outcome.error
            record = outcome.value | {
                "node": outcome.node,
                "wait_s": outcome.wait_s,
                "overhead_s": outcome.overhead_s,
            }
            if handle is not None:
                entry = {"task": outcome.argument, "record": record}
                append_json_line(handle, entry, default=_plain)
            done[_key(outcome.argument)] = record

        run_tasks(pool, run_one, todo, keep, stop)
    records = [done[_key(task)] for task in tasks if _key(task) in done]
    if stop.signum is None:
        return records, None
    kept = f"{len(records)} of {len(tasks)} episodes"
    if journal is None:
        kept += " finished (their figures above; --json OUT.json would keep them for a rerun)"
    else:
        kept += f" journaled in {journal} (their figures above)"
    return records, interrupted(stop, kept, command)


def _key(task: dict[str, Any]) -> str:
    """A task (or its journaled JSON form) as canonical JSON: equal for the same episode."""
    return json.dumps(task, sort_keys=True, default=_plain)


def conditions_of(checkpoint: str, args: argparse.Namespace) -> dict[str, Any]:
    """The episode conditions: the training config's, replaced by the flags given."""
    config, _ = read_sidecar(checkpoint)
    kwargs = config.env_kwargs
    offset = args.offset
    perception = args.perception or kwargs.get("perception", "exact")
    bias = kwargs.get("perception_bias", (0.0, 0.0, 0.0)) if args.bias is None else args.bias
    return {
        "robot": args.robot or kwargs.get("robot", "iiwa14"),
        "perception": perception,
        "pick_offset": kwargs.get("pick_offset", 0.0) if offset is None else offset,
        "place_offset": kwargs.get("place_offset", 0.0) if offset is None else offset,
        "perception_bias": None if perception == "exact" else tuple(float(v) for v in bias),
    }


def table(cells: dict[str, dict[str, Any]]) -> str:
    """The figures as a Markdown table, one row per strategy."""
    rows = [
        "| strategy | success (95 % Wilson) | position error median / max (mm) | orientation "
        "error median (deg) | execution time median (s) | peak force max: environment / block "
        "/ person / self (N) | compute per decision median (ms) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, cell in cells.items():
        low, high = cell["success_ci95"]
        success = f"{cell['successes']}/{cell['episodes']} ({100 * low:.0f}–{100 * high:.0f} %)"
        figures = (
            f"{cell['position_error_mm_median']:.1f} / {cell['position_error_mm_max']:.1f}",
            f"{cell['orientation_error_deg_median']:.2f}",
            f"{cell['duration_s_median']:.1f}",
            " / ".join(f"{cell[f'{key}_n_max']:.1f}" for key in PEAK_FORCE_KEYS),
            f"{cell['compute_per_decision_ms_median']:.0f}",
        )
        rows.append(f"| {name} | {success} | {' | '.join(figures)} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (2 for a rejected checkpoint or flag)."""
    return run_main(_main, argv)


def _main(argv: list[str] | None) -> int:
    """Parse the command line, run the episodes and print (and write) the figures."""
    parser = make_parser("scripts.evaluate", __doc__)
    parser.add_argument(
        "checkpoint", type=policy_checkpoint(), help="a checkpoint .zip (with its .json sidecar)"
    )
    parser.add_argument("--episodes", type=integer(1), default=20, help="episodes per strategy")
    parser.add_argument("--seed", type=seed_integer(), default=0, help="the first episode's seed")
    parser.add_argument("--workers", type=integer(1), default=2, help="episodes at a time")
    add_backend_arguments(parser)
    parser.add_argument(
        "--robot", choices=ROBOT_NAMES, help="the robot (default: the training config's)"
    )
    parser.add_argument(
        "--perception",
        choices=PERCEPTION_MODES,
        help="the perception (default: the training config's)",
    )
    parser.add_argument(
        "--offset", type=finite_float(0.0, unit="m"), help="± m of both layout offsets"
    )
    parser.add_argument(
        "--bias",
        type=float_list(3, names="X,Y,Z", unit="m"),
        help="perception bias x,y,z (m), position-only perception",
    )
    parser.add_argument(
        "--baseline",
        action="append",
        default=[],
        choices=BASELINES,
        help="also run this strategy on the same episodes",
    )
    parser.add_argument(
        "--json", type=output_file(".json"), help="write the figures and episodes here"
    )
    args = parser.parse_args(argv)
    backend = backend_spec(args)
    conditions = conditions_of(args.checkpoint, args)
    tasks = [
        {
            "strategy": strategy,
            "checkpoint": args.checkpoint,
            "seed": seed,
            "conditions": conditions,
        }
        for strategy in ("policy", *args.baseline)
        for seed in range(args.seed, args.seed + args.episodes)
    ]
    command = [sys.executable, "-m", "scripts.evaluate", *(sys.argv[1:] if argv is None else argv)]
    records, stopped = run_episodes(tasks, args.workers, args.json, command, backend)
    cells: dict[str, dict[str, Any]] = {}
    for name in dict.fromkeys(record["strategy"] for record in records):
        mine = [record for record in records if record["strategy"] == name]
        cell = aggregate(mine, {"checkpoint": args.checkpoint})
        cell["position_error_mm_max"] = max(1000.0 * r["position_error"] for r in mine)
        cells[name] = cell
    print(f"{args.checkpoint}: {args.episodes} episodes from seed {args.seed}, {conditions}")
    print(table(cells))
    if args.json is not None:
        report = {"conditions": conditions, "cells": cells, "episodes": records}
        write_output(args.json, json.dumps(report, indent=1, default=_plain) + "\n")
    if stopped is not None:
        raise stopped
    return 0


def _plain(value: Any) -> Any:
    """JSON for numpy numbers."""
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


if __name__ == "__main__":
    sys.exit(main())
