"""scripts.calibrate_camera: a mis-mounted camera calibrated through the controller, and bad
arguments refused before any work."""

from __future__ import annotations

import json

import pytest

from scripts import calibrate_camera


@pytest.mark.slow
def test_calibrates_a_mis_mounted_camera(tmp_path, capsys) -> None:
    out, report = tmp_path / "overhead.json", tmp_path / "report.json"
    status = calibrate_camera.main(
        [
            "--mount-error",
            "0.02,-0.015,0,2,-0.5,0.5",
            "--poses",
            "7",
            "--layouts",
            "1",
            "--out",
            str(out),
            "--report",
            str(report),
        ]
    )
    assert status == 0, capsys.readouterr().err
    data = json.loads(report.read_text())
    assert data["pose_error_before"]["position_mm"] > 20.0
    assert data["pose_error_before"]["angle_deg"] > 2.0
    assert data["pose_error_after"]["position_mm"] < 2.0
    assert data["pose_error_after"]["angle_deg"] < 0.2
    assert data["views_seen"] >= 6
    estimator = data["estimator"]
    assert estimator["calibrated"]["block_mm"]["max"] < 4.0
    assert estimator["nominal"]["block_mm"]["max"] > 10.0
    assert json.loads(out.read_text())["kind"] == "camera_calibration"
    assert "camera pose error: before 25.0 mm" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("arguments", "message"),
    [
        (["--poses", "3"], "argument --poses: expected an integer from 6 to 10, got '3'"),
        (["--mount-error", "0.02,0"], "argument --mount-error"),
        (["--out", "calibration.yaml"], "argument --out"),
    ],
)
def test_bad_arguments_are_refused(arguments, message, capsys) -> None:
    with pytest.raises(SystemExit) as stop:
        calibrate_camera.main(arguments)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and message in err and err.count("\n") == 1
