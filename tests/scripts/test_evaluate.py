"""``scripts.evaluate``'s run loop: journaled episodes are not run again, come back in the order
of the tasks, and a journal line of something else is refused with its file and line."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from hybrid_env.execution import JournalError
from scripts.evaluate import run_episodes

CONDITIONS = {"robot": "iiwa14", "perception": "exact", "pick_offset": 0.0, "place_offset": 0.0}


def _task(strategy: str, seed: int) -> dict[str, Any]:
    conditions = CONDITIONS | {"perception_bias": None}
    return {"strategy": strategy, "checkpoint": "p.zip", "seed": seed, "conditions": conditions}


def test_journaled_episodes_are_not_run_again_and_keep_the_task_order(tmp_path: Path) -> None:
    tasks = [_task(strategy, seed) for strategy in ("policy", "hybrid") for seed in (0, 1)]
    journal = tmp_path / "out.episodes.jsonl"
    entries = [
        {"task": task, "record": {"seed": task["seed"], "of": task["strategy"]}} for task in tasks
    ]
    journal.write_text("".join(json.dumps(entry) + "\n" for entry in reversed(entries)))
    records, stopped = run_episodes(tasks, 2, tmp_path / "out.json", ["python"])
    assert stopped is None
    assert records == [entry["record"] for entry in entries]


def test_a_journal_line_that_is_not_an_evaluation_episode_is_refused(tmp_path: Path) -> None:
    journal = tmp_path / "out.episodes.jsonl"
    journal.write_text(json.dumps({"task": _task("policy", 0), "record": {}}) + "\n[1, 2]\n")
    with pytest.raises(JournalError, match=rf"{journal}, line 2: not an episode of scripts.eval"):
        run_episodes([_task("policy", 0)], 1, tmp_path / "out.json", ["python"])
