"""Test-only stand-in for ``mujoco.viewer.launch_passive``: a window-less viewer handle that
presses keys at given frames, so the viewers' loops run headless; nothing in the package
imports it."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from typing import Any

import mujoco
import mujoco.viewer
import pytest

import hybrid_env.display


class FakeHandle:
    """Stands in for the passive viewer's handle: presses ``keys[frame]`` at that frame's sync
    and reports the window closed after ``frames`` syncs (or :meth:`close`)."""

    def __init__(self, key_callback: Callable[[int], None], keys: dict[int, int], frames: int):
        self.key_callback = key_callback
        self.keys = keys
        self.frames = frames
        self.frame = 0
        self.cam = mujoco.MjvCamera()
        self.shown: list[list[tuple[int, int, str, str]]] = []
        self.closed = False
        self.options: dict[str, Any] = {}

    def is_running(self) -> bool:
        return not self.closed and self.frame < self.frames

    def lock(self) -> contextlib.nullcontext[None]:
        return contextlib.nullcontext()

    def sync(self) -> None:
        self.frame += 1
        if self.frame in self.keys:
            self.key_callback(self.keys[self.frame])

    def set_texts(self, texts: list[tuple[int, int, str, str]]) -> None:
        for box in texts:
            for part in box[2:]:
                assert part.isascii(), f"the viewer's font draws ASCII only: {part!r}"
        self.shown.append(texts)

    def close(self) -> None:
        self.closed = True

    def overlay(self) -> str:
        """Everything the last overlay shows, the boxes' columns joined."""
        return "\n".join(part for box in self.shown[-1] for part in box[2:] if part)

    def ever_shown(self) -> str:
        """Everything any overlay showed."""
        return "\n".join(part for texts in self.shown for box in texts for part in box[2:] if part)


def install(monkeypatch: pytest.MonkeyPatch, keys: dict[int, int], frames: int) -> list[FakeHandle]:
    """Make ``mujoco.viewer.launch_passive`` open :class:`FakeHandle` viewers (and pretend a
    display exists); returns the list the opened handles are appended to."""
    handles: list[FakeHandle] = []

    def launch(
        model: mujoco.MjModel,
        data: mujoco.MjData,
        *,
        key_callback: Callable[[int], None],
        **options: Any,
    ) -> FakeHandle:
        handle = FakeHandle(key_callback, keys, frames)
        handle.options = options
        handles.append(handle)
        return handle

    monkeypatch.setattr(hybrid_env.display, "display_problem", lambda: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch)
    return handles
