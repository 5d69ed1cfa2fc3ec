"""Tests of hybrid_env.display: the one check whether a window can be opened."""

from __future__ import annotations

import sys

import pytest

from hybrid_env.display import NoDisplayError, display_available, require_display
from hybrid_env.envs.assembly import EnvSpecError, NoDisplayEnvError
from hybrid_env.errors import HybridEnvError


def test_a_display_variable_or_a_windowed_platform_is_needed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not display_available()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert display_available()
    monkeypatch.delenv("WAYLAND_DISPLAY")
    monkeypatch.setenv("DISPLAY", ":0")
    assert display_available()
    monkeypatch.delenv("DISPLAY")
    monkeypatch.setattr(sys, "platform", "darwin")
    assert display_available()


def test_require_display_names_what_and_the_alternative(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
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
    monkeypatch.setenv("DISPLAY", ":0")
    require_display("the viewer")
