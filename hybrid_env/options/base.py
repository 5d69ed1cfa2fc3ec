"""What every option of the simulated work cell shares."""

from __future__ import annotations

import functools
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, TypeVar

from hybrid_env.perception import ObjectNotSeenError
from skills.options import OptionResult

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot


Method = TypeVar("Method", bound=Callable[..., OptionResult])


def fails_unseen(method: Method) -> Method:
    """Decorate an option's ``can_start``, ``start`` or ``step``: when the perception does not
    see the block or slot it asked for (:class:`~hybrid_env.perception.ObjectNotSeenError`),
    the option stops (holds the current TCP pose) and fails with the perception's reason."""

    @functools.wraps(method)
    def checked(self: SimulatedOption) -> OptionResult:
        try:
            return method(self)
        except ObjectNotSeenError as error:
            self.abort()
            return OptionResult.failure(f"{self.name}: not seen: {error}")

    return checked  # type: ignore[return-value]


class SimulatedOption(ABC):
    """The base of the options that :class:`~hybrid_env.options.robot.SimulatedRobot` serves.

    It implements :class:`skills.options.Option` up to ``start`` and :meth:`advance` (one tick
    of the option's own work), which each kind of option adds: the initiation check that every
    option makes (a stable simulation, a robot the safety controller has not stopped), a
    :meth:`step` that fails with the safety controller's reason once it has stopped the robot,
    and an abort that holds the current TCP pose.

    Attributes:
        kind: what drives the TCP while the option runs, as the trajectory log records it:
            ``"plan"``, ``"dmp"``, ``"move"`` or ``"gripper"``.
        robot: the robot the option runs on.
        name: the option's name, e.g. ``"reach(grasp)"``.
        steps_per_tick: physics steps of one option step (the library's tick, at least one).
    """

    kind = "move"

    def __init__(self, robot: SimulatedRobot, name: str) -> None:
        self.robot = robot
        self.name = name
        self.steps_per_tick = max(1, round(robot.library.tick / robot.dt))

    def can_start(self) -> OptionResult:
        """Fails at once when the simulation is unstable or the safety controller has stopped
        the robot."""
        if self.robot.sim_unstable:
            return OptionResult.failure("the simulation is unstable")
        stop = self.robot.safety_stop
        if stop is not None:
            return OptionResult.failure(f"{self.name}: {stop}")
        return OptionResult.success("ready")

    def step(self) -> OptionResult:
        """One tick (:meth:`advance`); a failure with the safety controller's reason once it
        has stopped the robot (whatever the tick's own outcome)."""
        result = self.advance()
        stop = self.robot.safety_stop
        if stop is not None:
            return OptionResult.failure(f"{self.name}: {stop}")
        return result

    @abstractmethod
    def advance(self) -> OptionResult:
        """Advance the option's own work by one tick; RUNNING until SUCCESS or FAILURE."""

    def abort(self) -> None:
        """Stop now: the current TCP pose becomes the reference."""
        self.robot.hold_here()
