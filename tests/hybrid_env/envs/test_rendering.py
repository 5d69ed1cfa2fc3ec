"""Human rendering: paced to ``render_fps``, a closed window reported, an unusable display refused.

The viewer is a stand-in and the clock a fake one, so nothing here needs a display or time.
"""

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import mujoco.viewer
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import hybrid_env.display  # (also registers the env ids)
from hybrid_env.envs.rendering import FramePacer

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
OPTIONS_ID = "hybrid_env/IiwaBlockAssemblyOptions-v0"
ROOT = Path(__file__).resolve().parents[3]


class FakeClock:
    """A wall clock that moves only when slept on or advanced."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


class FakeViewer:
    """Stands in for the passive viewer's handle; the user closes it after ``open_for`` syncs."""

    def __init__(self, clock: FakeClock, open_for: int, frame_cost: float) -> None:
        self.clock, self.open_for, self.frame_cost = clock, open_for, frame_cost
        self.syncs = 0
        self.closed = False

    def is_running(self) -> bool:
        return self.syncs < self.open_for

    def sync(self) -> None:
        self.syncs += 1
        self.clock.now += self.frame_cost  # the env's step and the drawing take wall time

    def close(self) -> None:
        self.closed = True


class Viewers:
    """The viewers the envs open, on one fake wall clock; each closes after ``OPEN_FOR`` syncs."""

    OPEN_FOR = 6
    FRAME_COST = 0.01
    """Wall time (s) the env's step and the drawing take per frame."""

    def __init__(self) -> None:
        self.clock = FakeClock()
        self.opened: list[FakeViewer] = []

    def launch(self, model: mujoco.MjModel, data: mujoco.MjData) -> FakeViewer:
        self.opened.append(FakeViewer(self.clock, self.OPEN_FOR, self.FRAME_COST))
        return self.opened[-1]

    def pace(self, env: gym.Env) -> None:
        """Give ``env``'s viewer a pacer on the fake clock."""
        unwrapped = env.unwrapped
        renderer = unwrapped.low.renderer if hasattr(unwrapped, "low") else unwrapped.renderer
        fps = unwrapped.metadata["render_fps"]
        renderer.pacer = FramePacer(fps, clock=self.clock.clock, sleep=self.clock.sleep)


@pytest.fixture
def viewers(monkeypatch: pytest.MonkeyPatch) -> Viewers:
    """Fake viewers, a usable display assumed."""
    fakes = Viewers()
    monkeypatch.setattr(hybrid_env.display, "display_problem", lambda: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", fakes.launch)
    return fakes


def test_the_pacer_sleeps_out_each_frame_period_and_never_catches_up():
    clock = FakeClock()
    pacer = FramePacer(20.0, clock=clock.clock, sleep=clock.sleep)
    pacer.wait()  # the first frame is due at once
    for cost in (0.01, 0.03, 0.0):
        clock.now += cost
        pacer.wait()
    assert clock.sleeps == pytest.approx([0.04, 0.02, 0.05])
    clock.now += 0.2  # a late frame is not made up for by the next ones
    pacer.wait()
    clock.now += 0.01
    pacer.wait()
    assert clock.sleeps[3:] == pytest.approx([0.04])


def test_human_steps_are_paced_to_render_fps_and_a_closed_window_ends_the_episode(viewers):
    env = gym.make(ENV_ID, render_mode="human", control_freq=25).unwrapped
    assert env.metadata["render_fps"] == 25
    viewers.pace(env)
    env.reset(seed=0)  # the first frame
    for _ in range(viewers.OPEN_FOR - 2):
        *_, truncated, info = env.step(np.zeros(7))
        assert not truncated and not info["window_closed"]
    # the user closes the window after the last frame: the step that drew it says so
    *_, terminated, truncated, info = env.step(np.zeros(7))
    assert truncated and not terminated and info["window_closed"] and viewers.opened[0].closed
    # a frame every 40 ms of wall time: each step waited out what its 10 ms left of it
    assert viewers.clock.sleeps == pytest.approx([0.03] * (viewers.OPEN_FOR - 1))
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(7))
    env.reset(seed=1)
    assert len(viewers.opened) == 2 and viewers.opened[1].syncs == 1
    env.close()
    assert viewers.opened[1].closed


def test_rgb_frames_are_not_paced(viewers):
    env = gym.make(ENV_ID, render_mode="rgb_array", width=64, height=48).unwrapped
    viewers.pace(env)
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.zeros(7))
        assert env.render().shape == (48, 64, 3)
    assert viewers.clock.sleeps == [] and viewers.opened == []
    env.close()


def test_the_options_env_shows_its_options_paced_and_reports_a_closed_window(viewers):
    env = gym.make(OPTIONS_ID, render_mode="human", options=("gripper(open)", "gripper(close)"))
    viewers.pace(env)
    env.reset(seed=0)
    viewer = viewers.opened[0]
    shown = viewer.syncs  # the reset's frame (and the construction's, which resets once)
    *_, truncated, info = env.step(0)  # gripper(open): a frame every 50 ms of simulated time
    assert info["duration_s"] >= viewers.OPEN_FOR * 0.05
    assert viewer.syncs == viewers.OPEN_FOR and len(viewers.opened) == 1
    assert viewers.clock.sleeps == pytest.approx([0.04] * (viewers.OPEN_FOR - shown))
    assert truncated and info["window_closed"] and viewer.closed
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
