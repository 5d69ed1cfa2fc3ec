"""Tests of scripts.record_demonstration at the desk: ``--interactive`` records through the
viewer's keys (on a window-less viewer handle) and ``--help`` lists them.

Frames and units: seconds.
"""

from __future__ import annotations

from pathlib import Path

import fake_viewer
import pytest

from hybrid_env.teaching.interactive import GRIPPER_KEY, RECORD_KEY
from scripts import record_demonstration
from skills.demonstrations import Demonstration


@pytest.mark.slow
def test_interactive_recording_through_the_viewer_keys(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    handles = fake_viewer.install(
        monkeypatch, keys={1: RECORD_KEY, 10: GRIPPER_KEY, 30: RECORD_KEY}, frames=32
    )
    out = tmp_path / "taught.npz"
    argv = ["--kind", "grasp", "--interactive", "--out", str(out)]
    assert record_demonstration.main(argv) == 0
    printed = capsys.readouterr().out
    demonstration = Demonstration.load(out)
    assert f"wrote {out}: " in printed and f"{len(demonstration)} samples" in printed
    assert len(demonstration) == 29 * 16 // 10
    (handle,) = handles
    assert handle.closed and "gripper: closed" in handle.ever_shown()
    assert "recording: ON" in handle.ever_shown()
    assert "gripper: open" in handle.overlay() and "recording: off" in handle.overlay()


def test_help_lists_the_viewer_keys(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as done:
        record_demonstration.main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m scripts.record_demonstration")
    for expected in (
        "F10",
        "F12",
        "close the window, or Ctrl + Q",
        "recording: ON",
        "{grasp,place,assembly}",
        "recording rate (Hz), at least 100 (default: 100.0)",
        "Exit status",
    ):
        assert expected in text, expected
