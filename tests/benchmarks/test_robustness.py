"""The robustness sweep: its points, the curves from each point's journal, resuming and refusing
a journal of another perception error (episodes journaled beforehand, so nothing runs here;
the episodes themselves are the strategy benchmark's, tested in test_compare_strategies)."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from benchmarks.compare_strategies.errors import GridError
from benchmarks.compare_strategies.journal import journal_path
from benchmarks.robustness.cli import main
from benchmarks.robustness.points import POINTS, select
from benchmarks.robustness.sweep import point_output
from hybrid_env.evaluation import EpisodeRecord


def _record(seed: int, success: bool, **variations: object) -> EpisodeRecord:
    """A finished hybrid episode of the iiwa 14, position-only, ±16 cm."""
    record = EpisodeRecord(
        strategy="hybrid",
        robot="iiwa14",
        perception="position_only",
        condition="uniform16",
        seed=seed,
        success=success,
        position_error=0.001 if success else 0.012,
        orientation_error=0.002,
        duration=25.0,
        compute_time=40.0,
        peak_force_environment=0.0,
        peak_force_block=20.0 + seed,
        peak_force_person=0.0,
        peak_force_self=0.0,
        path_length=3.4,
        mean_squared_jerk=400.0,
        decisions=12,
        tree_status="success" if success else "failure",
        tree_reason="done",
        ticks=900,
        blocks_placed=int(success),
    )
    return replace(record, **variations)  # type: ignore[arg-type]


def _journal(output: Path, point: str, records: list[EpisodeRecord]) -> None:
    path = journal_path(point_output(output, POINTS[point]))
    path.write_text("".join(json.dumps(r.to_json()) + "\n" for r in records))


ARGS = ["--strategies", "hybrid", "--robots", "iiwa14", "--workers", "1", "--no-progress"]


def test_the_points_and_groups() -> None:
    assert [p.name for p in select(["noise"])] == [f"noise_{mm}" for mm in (0, 1, 2, 5, 10)]
    assert POINTS["noise_5"].variations == {"perception_noise": 0.005}
    assert POINTS["bias_-y"].variations == {"perception_bias": [0.0, -0.01, 0.0]}
    assert POINTS["yaw_30"].perception == "exact"
    assert POINTS["yaw_30"].variations["site_yaw"] == pytest.approx(math.radians(30.0))
    assert set(POINTS["noise_0"].strategies) == {
        "planning_only",
        "dmp_only",
        "hybrid",
        "hybrid_published",
        "learned_options",
    }
    assert POINTS["patches"].strategies == ("hybrid",)
    # a group and one of its points: each point once, in the sweep's order
    assert [p.name for p in select(["bias_+z", "yaw", "bias_+x"])] == [
        "bias_+x",
        "bias_+z",
        "yaw_10",
        "yaw_20",
        "yaw_30",
    ]
    with pytest.raises(GridError, match=r"unknown robustness point \['noise_3'\]; accepted"):
        select(["noise_3"])


def test_the_curves_come_from_the_points_journals_and_a_rerun_runs_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "robust.json"
    noise = {"perception_noise": 0.005}
    _journal(output, "noise_5", [_record(s, s != 1, **noise) for s in range(3)])
    _journal(
        output, "bias_+y", [_record(s, True, perception_bias=(0.0, 0.01, 0.0)) for s in range(3)]
    )
    argv = ["--json", str(output), "--points", "noise_5,bias_+y", "--episodes", "3", *ARGS]
    document = main(argv)
    assert document["executed"] == 0 and document["episodes_per_point"] == 3
    rows = {row["point"]: row for row in document["rows"]}
    assert rows["noise_5"]["successes"] == 2 and rows["noise_5"]["episodes"] == 3
    low, high = rows["noise_5"]["success_ci95"]
    assert low == pytest.approx(0.2077, abs=1e-3) and high == pytest.approx(0.9385, abs=1e-3)
    assert rows["bias_+y"]["successes"] == 3 and rows["bias_+y"]["peak_force_block_n_max"] == 22.0
    assert rows["noise_5"]["x"] == 5 and rows["bias_+y"]["group"] == "bias"
    points = {p["name"]: p for p in document["points"]}
    assert points["noise_5"]["compute_s"] == pytest.approx(120.0)
    assert points["bias_+y"]["variations"]["perception_bias"] == [0.0, 0.01, 0.0]
    table = output.with_suffix(".md").read_text()
    assert "| noise_5 | hybrid | iiwa14 | position_only | 2 / 3 (21–94 %) |" in table
    assert "6 episodes, 0.07 h of episode compute" in table
    assert table in capsys.readouterr().out
    assert output.with_suffix(".png").stat().st_size > 10_000
    assert json.loads(output.read_text())["rows"] == document["rows"]
    # a journal of another perception error is refused before anything runs
    _journal(output, "bias_+y", [_record(0, True, **noise)])
    with pytest.raises(GridError, match=r"perception bias \(0.0, 0.0, 0.0\) \(this run: "):
        main(argv)


POLICY = "configs/policies/ppo_options_unbiased.zip"


def test_the_learned_policy_runs_the_noise_points_given_its_checkpoint(tmp_path: Path) -> None:
    """``learned_options`` runs the noise points only (the bias point gives it no row), with
    the policy of ``--checkpoint``; without one it is refused, saying what it needs."""
    output = tmp_path / "robust.json"
    noise = {"perception_noise": 0.002, "strategy": "learned_options", "checkpoint": POLICY}
    _journal(output, "noise_2", [_record(s, s != 0, **noise) for s in range(2)])
    argv = ["--json", str(output), "--points", "noise_2,bias_+x", "--episodes", "2"]
    argv += ["--strategies", "learned_options", "--robots", "iiwa14", "--no-progress"]
    with pytest.raises(GridError, match=r"learned_options needs --checkpoint PATH.zip"):
        main(argv)
    document = main([*argv, "--checkpoint", POLICY])
    assert document["executed"] == 0
    rows = [(r["point"], r["strategy"], r["successes"]) for r in document["rows"]]
    assert rows == [("noise_2", "learned_options", 1)]
