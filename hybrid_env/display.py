"""Whether a window can be opened: the one display check of the viewers and scripts.

A window needs an X11 or a Wayland display on Linux (:data:`DISPLAY_VARIABLES`); on macOS and
Windows (:data:`WINDOWED_PLATFORMS`) one is always assumed. A display variable that is set is
not enough: GLFW, which the MuJoCo viewer opens its window with, ends the whole process (an
uncatchable exit) when the display it names cannot be opened. So the display is first probed in
a short subprocess that initialises GLFW (:data:`PROBE_SCRIPT`), and only a display that answers
counts. :func:`require_display` raises :class:`NoDisplayError` with a message that names what
needed the window, the display and why it cannot be used, and, where the caller gives one, the
headless alternative.
"""

from __future__ import annotations

import os
import subprocess
import sys

from hybrid_env.errors import HybridEnvError

DISPLAY_VARIABLES: tuple[str, ...] = ("DISPLAY", "WAYLAND_DISPLAY")
"""The environment variables that name an X11 and a Wayland display."""

WINDOWED_PLATFORMS: tuple[str, ...] = ("darwin", "win32")
"""The ``sys.platform`` values on which a window can always be opened."""

PROBE_TIMEOUT = 10.0
"""Longest time (s) the display probe may take; a display that does not answer within it
counts as unusable."""

PROBE_SCRIPT = """\
import sys
import glfw
glfw.ERROR_REPORTING = "ignore"
glfw.set_error_callback(lambda code, text: print(text.decode(errors="replace")))
ok = glfw.init()
if ok:
    glfw.terminate()
sys.exit(0 if ok else 1)
"""
"""What the probe runs (``python -c``): initialise GLFW, print its errors, exit 0 if it could."""


class NoDisplayError(HybridEnvError, RuntimeError):
    """A window (the MuJoCo viewer) was asked for where none can be opened."""


def _named_displays() -> str:
    """The display variables that are set, as ``NAME='value'`` joined by ``and``."""
    return " and ".join(
        f"{variable}={os.environ[variable]!r}"
        for variable in DISPLAY_VARIABLES
        if os.environ.get(variable)
    )


def probe_display() -> str | None:
    """Try the display in a subprocess that initialises GLFW (:data:`PROBE_SCRIPT`).

    Returns:
        None if GLFW could open it, else why not (GLFW's message, or that the probe timed out
        after :data:`PROBE_TIMEOUT` s).
    """
    try:
        result = subprocess.run(
            [sys.executable, "-c", PROBE_SCRIPT],
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return f"it did not answer within {PROBE_TIMEOUT:g} s"
    if result.returncode == 0:
        return None
    lines = result.stdout.strip().splitlines() or result.stderr.strip().splitlines()
    return lines[-1] if lines else f"the probe exited with status {result.returncode}"


def display_problem() -> str | None:
    """Why no window can be opened now, or None if one can.

    On :data:`WINDOWED_PLATFORMS` always None; elsewhere a display variable must be set and the
    display it names must answer :func:`probe_display`.
    """
    if sys.platform in WINDOWED_PLATFORMS:
        return None
    named = _named_displays()
    if not named:
        return f"neither {' nor '.join(DISPLAY_VARIABLES)} is set"
    problem = probe_display()
    if problem is None:
        return None
    return f"{named} cannot be opened: {problem}"


def display_available() -> bool:
    """Whether a window can be opened (:func:`display_problem` finds nothing in the way)."""
    return display_problem() is None


def require_display(
    what: str, alternative: str | None = None, *, error: type[NoDisplayError] = NoDisplayError
) -> None:
    """Raise unless a window can be opened (:func:`display_problem`); call it before opening one.

    Args:
        what: what needs the window, the subject of the message (e.g. ``"--viewer"``).
        alternative: what to do headless instead, appended to the message.
        error: the class raised, :class:`NoDisplayError` or a subclass of it.

    Raises:
        NoDisplayError: no usable display (``error``, with a message naming ``what``, the
            display variables and why the display cannot be used, and ``alternative``).
    """
    problem = display_problem()
    if problem is None:
        return
    message = f"{what} needs a display ({problem})"
    if alternative is not None:
        message += f"; {alternative}"
    raise error(message)
