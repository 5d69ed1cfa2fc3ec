"""The fault-injection benchmark's quick mode on the iiwa 14: an unknown obstacle in the reach
path is detected from the external-torque estimate within 20 ms of the first robot–person
contact (the simulator's contacts), extreme actions keep every joint below its speed limit,
each stop is reported with its reason; bad arguments are refused in one line, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from benchmarks.safety.cli import main
from skills.cli import EXIT_USAGE, run_main

DETECTION_MS = 20.0
"""Largest time (ms) from the first robot–person contact to the stop."""


@pytest.fixture(scope="module")
def rows(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    output = tmp_path_factory.mktemp("safety") / "safety.json"
    argv = ["--quick", "--json", str(output), "--scenarios", "obstacle_in_reach,extreme_actions"]
    document = main([*argv, "--workers", "2"])
    assert json.loads(output.read_text()) == json.loads(json.dumps(document))
    assert output.with_suffix(".md").read_text().count("| iiwa14 |") == 2
    return {row["scenario"]: row for row in document["rows"]}


def test_the_obstacle_is_detected_within_20_ms(rows: dict[str, dict[str, Any]]) -> None:
    row = rows["obstacle_in_reach"]
    assert row["stopped"] == "safety" and "collision detection" in row["reason"]
    assert row["peak_force_person"] > 0.0 and row["onset_s"] is not None
    assert 0.0 <= row["onset_to_stop_ms"] <= DETECTION_MS
    assert row["person_transient_n"] <= row["person_transient_limit_n"]
    assert row["person_quasi_static_n"] <= row["person_quasi_static_limit_n"]
    assert row["success"] is False


@pytest.mark.parametrize("scenario", ["obstacle_in_reach", "extreme_actions"])
def test_no_joint_above_its_speed_limit(rows: dict[str, dict[str, Any]], scenario: str) -> None:
    row = rows[scenario]
    assert row["speed_ratio"] < 1.0
    assert row["peak_force_self"] == 0.0
    assert row["stopped"] == "safety" and row["reason"].startswith("safety STOP")


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--scenarios", "meteor"], "unknown scenario 'meteor'; accepted: dmp_only_seed1,"),
        (["--robots", "ur5"], "unknown robot 'ur5'; accepted: iiwa14, iiwa7"),
        (["--workers", "0"], "argument --workers"),
    ],
)
def test_bad_arguments_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], arguments: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as caught:
        run_main(main, ["--json", str(tmp_path / "out.json"), *arguments])
    assert caught.value.code == EXIT_USAGE
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and error.startswith("error: ") and message in error
    assert not (tmp_path / "out.json").exists()
