"""The strategy benchmark's error."""

from __future__ import annotations

from skills.cli import CommandError


class GridError(CommandError):
    """A grid that cannot run: an unknown name, a bad seed, block count, variation or
    checkpoint, or a journal of other conditions. The message names what was wrong and what is
    accepted."""
