"""Where an env's episode stands, and the refusal to step outside one.

Gymnasium's convention: ``step()`` is only defined between a ``reset()`` and the step that ends
the episode (``terminated`` or ``truncated``); its ``OrderEnforcing`` wrapper refuses a step
before the first reset with :class:`gymnasium.error.ResetNeeded`. Both envs of the work cell
refuse, the same way, a step before the first reset and a step after the episode ended, also
when they are used without the wrappers. Vectorised envs (SB3's ``VecEnv``, Gymnasium's
autoreset) reset an env when its episode ends, so they never meet the refusal.
"""

from __future__ import annotations

from gymnasium.error import ResetNeeded


class EpisodeGuard:
    """Whether an episode runs; refuses steps outside one.

    Attributes:
        started: whether the env was ever reset.
        running: whether an episode runs (reset, and not ended since).
    """

    def __init__(self) -> None:
        self.started = False
        self.running = False

    def start(self) -> None:
        """An episode starts (the env was reset)."""
        self.started = self.running = True

    def finish(self, terminated: bool, truncated: bool) -> None:
        """The env stepped; the episode ends if the step ``terminated`` or ``truncated`` it."""
        if terminated or truncated:
            self.running = False

    def check_step(self) -> None:
        """Raise unless an episode runs.

        Raises:
            ResetNeeded: before the first reset, or after the step that ended the episode.
        """
        if self.running:
            return
        if not self.started:
            raise ResetNeeded("cannot call step() before reset(); call reset() first")
        raise ResetNeeded(
            "cannot call step() after the episode ended (the last step returned terminated or "
            "truncated); call reset() to start a new episode"
        )
