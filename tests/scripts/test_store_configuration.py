"""Tests of scripts.store_configuration at the desk: Enter in the viewer stores the dragged arm's
joints and the window says so (on a window-less viewer handle), and ``--help`` lists the keys.

Frames and units: radians.
"""

from __future__ import annotations

from pathlib import Path

import fake_viewer
import numpy as np
import pytest

from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import HOME_Q, build_scene
from scripts import store_configuration
from skills.configurations import ConfigurationStore

ENTER, KEYPAD_ENTER, LETTER_A = 257, 335, 65
"""GLFW key codes."""


def stored(path: Path, name: str) -> np.ndarray:
    scene = build_scene(robot="iiwa14", n_blocks=1, block_seed=0)
    limits = scene.robot.limits
    return ConfigurationStore(path, "iiwa14", ARM_JOINTS, limits.lower, limits.upper).get(name)


def test_enter_in_the_viewer_stores_the_joints_and_says_so(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    handles = fake_viewer.install(monkeypatch, keys={2: LETTER_A, 3: ENTER}, frames=6)
    path = tmp_path / "cell.yaml"
    assert store_configuration.main(["taught", "--file", str(path)]) == 0
    assert "stored 'taught'" in capsys.readouterr().out
    (handle,) = handles
    assert handle.closed
    shown = handle.ever_shown()
    assert "store_configuration taught" in shown and "store the joints as 'taught'" in shown
    assert "'taught' is not stored" in shown
    final = handle.overlay()
    assert "gravity compensation: on (damping 3 N m s/rad)" in final
    assert "stored 'taught' at " in final and "in cell.yaml" in final
    assert np.max(np.abs(stored(path, "taught") - HOME_Q)) < 1e-3


def test_a_stored_name_starts_there_and_a_refusal_is_shown(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "cell.yaml"
    into_table = ["0", "1.2", "0", "-1.4", "0", "1.14", "0"]
    argv = ["bad", "--joints", *into_table, "--allow-collision", "--file", str(path)]
    assert store_configuration.main(argv) == 0
    before = path.read_bytes()
    handles = fake_viewer.install(monkeypatch, keys={2: KEYPAD_ENTER}, frames=4)
    assert store_configuration.main(["bad", "--file", str(path)]) == 0
    assert "not stored: configuration 'bad' collides" in capsys.readouterr().err
    (handle,) = handles
    assert "'bad' is stored: the arm starts there" in handle.ever_shown()
    assert "not stored: configuration 'bad' collides with the work cell" in handle.overlay()
    assert path.read_bytes() == before


def test_help_shows_the_usage_the_options_and_the_viewer_keys(
    capsys: pytest.CaptureFixture[str],
) -> None:
    with pytest.raises(SystemExit) as done:
        store_configuration.main(["--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: python -m scripts.store_configuration")
    for expected in (
        "Enter (or keypad Enter)",
        "Ctrl + right mouse drag",
        "close the window, or Ctrl + Q",
        "gravity compensation",
        "python -m scripts.move_to NAME",
        "--joints Q Q Q Q Q Q Q",
        "(rad)",
        "{home,grasp,assembly}",
        "N·m·s/rad",
        "(default: 3.0)",
        "Exit status",
    ):
        assert expected in text, expected
