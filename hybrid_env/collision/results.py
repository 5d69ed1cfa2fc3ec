"""What a collision check reports: the offending geom pairs and the outcome of a path check."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Contact:
    """One offending pair of geoms.

    Attributes:
        first: name of the moving geom (for an environment pair), else of the first geom.
        second: name of the other geom.
        distance: signed distance (m); negative is penetration.
        self_collision: whether both geoms move with the arm (the pair must not penetrate);
            otherwise it is a moving/environment pair that must keep the margin.
    """

    first: str
    second: str
    distance: float
    self_collision: bool

    def __str__(self) -> str:
        kind = "self-collision" if self.self_collision else "collision"
        return f"{kind} {self.first} / {self.second} at {1000.0 * self.distance:+.1f} mm"


@dataclass(frozen=True)
class PathCheck:
    """Result of :meth:`~hybrid_env.collision.WorkCellChecker.check_path`.

    Attributes:
        collision_free: whether every checked configuration is valid.
        samples: how many configurations were checked.
        waypoint: index of the path row at or before the first invalid configuration, or
            ``None`` when the path is free.
        q: the first invalid configuration (rad), or ``None``.
        contacts: the offending pairs at ``q``, closest first.
    """

    collision_free: bool
    samples: int
    waypoint: int | None
    q: np.ndarray | None
    contacts: tuple[Contact, ...]

    @property
    def reason(self) -> str:
        """The outcome in words."""
        if self.q is None:
            return f"collision free ({self.samples} configurations checked)"
        pairs = "; ".join(str(contact) for contact in self.contacts)
        return f"collision after waypoint {self.waypoint}: {pairs}; q = {self.q.tolist()}"
