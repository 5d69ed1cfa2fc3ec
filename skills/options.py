"""Options: temporally extended skills with an initiation check, steps and a status.

An option (Sutton, Precup and Singh's options framework) is started once, stepped until it
reports SUCCESS or FAILURE, and can be aborted. The behaviour tree (:mod:`skills.tree`) ticks
options through this protocol; the simulator implements them (``hybrid_env.options``), and a
real robot could implement them the same way.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol


class OptionStatus(enum.Enum):
    """Where an option stands."""

    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


@dataclass(frozen=True)
class OptionResult:
    """An option's status and the reason for it (empty while running)."""

    status: OptionStatus
    reason: str = ""

    @classmethod
    def running(cls) -> OptionResult:
        """Still running."""
        return cls(OptionStatus.RUNNING)

    @classmethod
    def success(cls, reason: str) -> OptionResult:
        """Finished successfully, because of ``reason``."""
        return cls(OptionStatus.SUCCESS, reason)

    @classmethod
    def failure(cls, reason: str) -> OptionResult:
        """Failed, because of ``reason``."""
        return cls(OptionStatus.FAILURE, reason)

    @property
    def done(self) -> bool:
        """Whether the option has finished (either way)."""
        return self.status is not OptionStatus.RUNNING


class Option(Protocol):
    """A skill the behaviour tree can run.

    Attributes:
        name: e.g. ``"reach(grasp)"``, ``"fine(grasp)"``, ``"gripper(close)"``.
    """

    name: str

    def can_start(self) -> OptionResult:
        """The initiation check: SUCCESS if the option may start now, else FAILURE and why."""
        ...

    def start(self) -> OptionResult:
        """Begin (e.g. plan); RUNNING, or FAILURE with the reason (a failed plan)."""
        ...

    def step(self) -> OptionResult:
        """Advance by one tick; RUNNING until SUCCESS or FAILURE."""
        ...

    def abort(self) -> None:
        """Stop now, leaving the robot holding its current pose."""
        ...


class OptionProvider(Protocol):
    """What the behaviour tree needs of a robot: options by name and named conditions."""

    def option(self, name: str) -> Option:
        """A fresh option for ``name`` (e.g. ``"reach(grasp)"``)."""
        ...

    def condition(self, name: str) -> bool:
        """Evaluate a named condition (e.g. ``"block_grasped"``)."""
        ...
