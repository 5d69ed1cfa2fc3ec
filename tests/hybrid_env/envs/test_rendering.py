"""Human rendering: paced to ``render_fps``, a closed window reported, an unusable display refused.

The viewer is the window-less stand-in of ``tests/fake_viewer.py`` and the pacer's clock a fake
one, so nothing here needs a display or takes time.
"""

import os
import subprocess
import sys
from pathlib import Path

import fake_viewer
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import hybrid_env  # noqa: F401  (registers the env ids)
import hybrid_env.viewer as desk

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
ROOT = Path(__file__).resolve().parents[3]
OPEN_FOR = 6
"""Frames after which the user closes the window."""
STEP_COST = 0.01
"""Wall time (s) a step takes, on the fake clock."""


class FakeClock:
    """The pacer's wall clock: it moves only when slept on or advanced."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def perf_counter(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(round(seconds, 9))
        self.now += seconds


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeClock:
    fake = FakeClock()
    monkeypatch.setattr(desk.time, "perf_counter", fake.perf_counter)
    monkeypatch.setattr(desk.time, "sleep", fake.sleep)
    return fake


def test_human_steps_are_paced_to_render_fps_and_a_closed_window_ends_the_episode(
    monkeypatch, clock
):
    handles = fake_viewer.install(monkeypatch, keys={}, frames=OPEN_FOR)
    env = gym.make(ENV_ID, render_mode="human", control_freq=25).unwrapped
    assert env.metadata["render_fps"] == 25
    env.reset(seed=0)  # the first frame
    for _ in range(OPEN_FOR - 2):
        clock.now += STEP_COST
        *_, truncated, info = env.step(np.zeros(7))
        assert not truncated and not info["window_closed"]
    # the user closes the window after the last frame: the step that drew it says so
    clock.now += STEP_COST
    *_, terminated, truncated, info = env.step(np.zeros(7))
    assert truncated and not terminated and info["window_closed"] and handles[0].closed
    # a frame every 40 ms of wall time: each step waited out what its 10 ms left of it
    assert clock.sleeps == [0.04] + [0.03] * (OPEN_FOR - 1)
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(7))
    env.reset(seed=1)
    assert len(handles) == 2 and handles[1].frame == 1
    env.close()
    assert handles[1].closed


def test_rgb_frames_are_not_paced(monkeypatch, clock):
    handles = fake_viewer.install(monkeypatch, keys={}, frames=OPEN_FOR)
    env = gym.make(ENV_ID, render_mode="rgb_array", width=64, height=48).unwrapped
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(7))
        assert env.render().shape == (48, 64, 3)
    assert clock.sleeps == [] and handles == []
    env.close()


def test_the_options_env_shows_its_options_paced_and_reports_a_closed_window(monkeypatch, clock):
    handles = fake_viewer.install(monkeypatch, keys={}, frames=OPEN_FOR)
    env = gym.make(OPTIONS_ID, render_mode="human", options=("gripper(open)", "gripper(close)"))
    env.reset(seed=0)
    (handle,) = handles
    shown = handle.frame  # the reset's frame (and the construction's, which resets once)
    *_, truncated, info = env.step(0)  # gripper(open): a frame every 50 ms of simulated time
    assert info["duration_s"] >= (OPEN_FOR - shown) * 0.05
    assert handle.frame == OPEN_FOR and len(handles) == 1
    assert clock.sleeps == [0.05] * OPEN_FOR  # no wall time passed but the pacer's
    assert truncated and info["window_closed"] and handle.closed
    env.close()


def _free_display() -> str:
    """An X display number with no server."""
    number = next(n for n in range(99, 200) if not Path(f"/tmp/.X11-unix/X{n}").exists())
    return f":{number}"


def test_a_display_with_nothing_behind_it_is_refused_with_a_message_not_an_exit():
    display = _free_display()
    script = (
        "import gymnasium as gym, hybrid_env\n"
        "from hybrid_env.display import NoDisplayError\n"
        f"env = gym.make({ENV_ID!r}, render_mode='human')\n"
        "try:\n"
        "    env.reset(seed=0)\n"
        "except NoDisplayError as exc:\n"
        "    print('refused:', exc)\n"
    )
    environment = {**os.environ, "DISPLAY": display, "PYTHONPATH": str(ROOT)}
    environment.pop("WAYLAND_DISPLAY", None)
    result = subprocess.run(
        [sys.executable, "-c", script],
        capture_output=True,
        text=True,
        env=environment,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    expected = f"refused: render_mode='human' needs a display (DISPLAY='{display}' cannot be opened"
    assert result.stdout.startswith(expected)
    assert result.stdout.rstrip().endswith("use render_mode='rgb_array' headless")
