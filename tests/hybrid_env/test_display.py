"""Tests of hybrid_env.display: the one check whether a window can be opened."""

from __future__ import annotations

import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hybrid_env.display
from hybrid_env.display import (
    PROBE_TIMEOUT,
    NoDisplayError,
    display_available,
    display_problem,
    require_display,
)
from hybrid_env.envs.arguments import EnvSpecError, NoDisplayEnvError
from hybrid_env.errors import HybridEnvError

SERVER_START = 10.0
"""Longest wait (s) for a virtual X server to open its socket."""


def _free_display() -> str:
    """An X display number with no server."""
    number = next(n for n in range(99, 200) if not Path(f"/tmp/.X11-unix/X{n}").exists())
    return f":{number}"


@pytest.fixture
def linux(monkeypatch: pytest.MonkeyPatch) -> pytest.MonkeyPatch:
    """A Linux process with no display variable set."""
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    return monkeypatch


def test_without_a_display_variable_no_window_can_be_opened(linux):
    assert display_problem() == "neither DISPLAY nor WAYLAND_DISPLAY is set"
    assert not display_available()
    linux.setattr(sys, "platform", "darwin")
    linux.setattr(hybrid_env.display, "probe_display", lambda: pytest.fail("probed"))
    assert display_available()


def test_a_variable_naming_a_display_with_nothing_behind_it_is_not_enough(linux):
    display = _free_display()
    linux.setenv("DISPLAY", display)
    assert not display_available()
    assert display_problem() == (
        f"DISPLAY={display!r} cannot be opened: X11: Failed to open display {display}"
    )
    linux.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert display_problem().startswith(f"DISPLAY={display!r} and WAYLAND_DISPLAY='wayland-0'")
    linux.setattr(hybrid_env.display, "probe_display", lambda: None)
    assert display_available()


def test_a_display_that_does_not_answer_counts_as_unusable(linux):
    def hang(*args: object, **kwargs: object) -> None:
        raise subprocess.TimeoutExpired("python", PROBE_TIMEOUT)

    linux.setenv("DISPLAY", "far-away:0")
    linux.setattr(subprocess, "run", hang)
    assert display_problem() == (
        f"DISPLAY='far-away:0' cannot be opened: it did not answer within {PROBE_TIMEOUT:g} s"
    )


@pytest.mark.skipif(shutil.which("Xvfb") is None, reason="needs Xvfb (a virtual X server)")
def test_a_virtual_x_server_is_a_usable_display(linux):
    display = _free_display()
    server = subprocess.Popen(
        ["Xvfb", display, "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        socket = Path(f"/tmp/.X11-unix/X{display[1:]}")
        deadline = time.monotonic() + SERVER_START
        while not socket.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        linux.setenv("DISPLAY", display)
        assert display_problem() is None
    finally:
        server.terminate()
        server.wait(timeout=SERVER_START)


def test_require_display_names_what_and_the_alternative(linux):
    with pytest.raises(NoDisplayError) as plain:
        require_display("the viewer")
    assert (
        str(plain.value)
        == "the viewer needs a display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    )
    assert isinstance(plain.value, HybridEnvError) and isinstance(plain.value, RuntimeError)

    with pytest.raises(NoDisplayEnvError) as env_error:
        require_display("--viewer", "use --video PATH.mp4", error=NoDisplayEnvError)
    assert str(env_error.value).endswith("is set); use --video PATH.mp4")
    assert isinstance(env_error.value, EnvSpecError)
    linux.setenv("DISPLAY", ":0")
    linux.setattr(hybrid_env.display, "probe_display", lambda: None)
    require_display("the viewer")
