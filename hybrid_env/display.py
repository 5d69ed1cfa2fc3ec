"""Whether a window can be opened: the one display check of the viewers and scripts.

A window needs an X11 or a Wayland display on Linux (:data:`DISPLAY_VARIABLES`); on macOS and
Windows (:data:`WINDOWED_PLATFORMS`) one is always assumed. :func:`require_display` raises
:class:`NoDisplayError` with a message that names what needed the window and, where the caller
gives one, the headless alternative.
"""

from __future__ import annotations

import os
import sys

from hybrid_env.errors import HybridEnvError

DISPLAY_VARIABLES: tuple[str, ...] = ("DISPLAY", "WAYLAND_DISPLAY")
"""The environment variables that name an X11 and a Wayland display."""

WINDOWED_PLATFORMS: tuple[str, ...] = ("darwin", "win32")
"""The ``sys.platform`` values on which a window can always be opened."""


class NoDisplayError(HybridEnvError, RuntimeError):
    """A window (the MuJoCo viewer) was asked for where none can be opened."""


def display_available() -> bool:
    """Whether a window can be opened (an X11 or Wayland display; always on macOS, Windows)."""
    if sys.platform in WINDOWED_PLATFORMS:
        return True
    return any(os.environ.get(variable) for variable in DISPLAY_VARIABLES)


def require_display(
    what: str, alternative: str | None = None, *, error: type[NoDisplayError] = NoDisplayError
) -> None:
    """Raise unless a window can be opened (:func:`display_available`).

    Args:
        what: what needs the window, the subject of the message (e.g. ``"--viewer"``).
        alternative: what to do headless instead, appended to the message.
        error: the class raised, :class:`NoDisplayError` or a subclass of it.

    Raises:
        NoDisplayError: no display (``error``, with a message naming ``what``, the variables
            checked and ``alternative``).
    """
    if display_available():
        return
    variables = " nor ".join(DISPLAY_VARIABLES)
    message = f"{what} needs a display (neither {variables} is set)"
    if alternative is not None:
        message += f"; {alternative}"
    raise error(message)
