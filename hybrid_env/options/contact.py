"""Contact-aware fine skills: what they feel, and the settings of the option library's ``contact``.

The fine skills of a robot with joint-torque sensing feel their contacts through the external
wrench that the safety controller's generalised-momentum observer estimates
(:class:`~hybrid_env.safety.observer.MomentumObserver`): the joint torques that the robot's own
dynamic model does not explain, mapped to a force and a moment at the TCP. They never read the
simulator's contact list. A contact is a rise of the upward external force on the TCP over its
value when the skill started to descend (which holds the weight of a block in the hand that the
controller's model does not know) by more than ``contact_force``, for ``contact_time``.

- The **place** (a fine skill toward the slot that leaves the gripper alone) descends as its DMP
  demonstrates. A contact no higher than ``floor_band`` above its goal (which holds the block
  3 mm above the slot floor) is the floor: it stops there and succeeds. Higher up it cannot tell
  from the height alone whether the block is on the slot floor or on a wall (a perception error
  in z moves the goal by as much as the slot is deep), so it runs a spiral search
  (:class:`SpiralSearch`): lateral stiffness lowered to
  ``search_stiffness``, pressing down with ``press_force`` (the reference follows the TCP at
  that force's lead), the reference moving along an Archimedean spiral of ``search_pitch``
  between turns at ``search_speed`` out to ``search_radius`` around where the contact was felt,
  until the measured TCP falls by ``drop_height`` (the block went in), or the
  TCP lags the spiral sideways by more than ``blocked_offset`` (the spiral's integral term makes
  a block that slides on a wall top follow it closely: the block is held by the slot's walls,
  it is in the slot already); then
  it presses the block down with ``seat_force`` and succeeds once the TCP has come to rest. A
  spiral that ends without either fails with the reason.
- The **grasp** (a fine skill toward the block that leaves the gripper alone) descends likewise;
  a contact more than ``landing_height`` above its goal is a finger or pad landing on the block
  (the pads reach 15 mm below the TCP, the block's top is 5 mm above the grasp). The
  contact point's horizontal offset from the TCP is estimated from the observer's force and
  moment (:func:`contact_offset`); the hand rises by ``recentre_lift``, moves ``recentre_step``
  toward that side (the block lies farther that way than perceived) and descends again, at
  most ``recentre_attempts`` times; then it fails with the reason.
- The **retreat** (``retreat(up)``, :mod:`hybrid_env.options.retreat`) rises to
  ``retreat_clearance`` above the perceived grasp point.

A library can switch the sensing off (``sensing: false``): its fine skills then run as plain
DMPs, as the published system's did, and feel nothing (the ``hybrid_published`` strategy).

Library file section (every field optional, defaults as below)::

    contact:
      sensing: true             # feel contacts (false: plain DMPs, as published)
      contact_force: 3.0        # N, rise of the upward external force that counts as contact
      contact_time: 0.01        # s, for this long without a break
      floor_band: 0.004         # m above the place's goal: a lower contact is the slot floor
      landing_height: 0.008     # m above the grasp goal: a higher contact is a finger landing
      press_depth: 0.025        # m below the place's goal: the search presses no lower
      search_radius: 0.03       # m, covers the perception error (10 mm std on block and slot)
      search_pitch: 0.003       # m between the spiral's turns (the slot's clearance is 3 mm
                                # a side: a block within 3 mm of its slot drops in)
      search_speed: 0.01        # m/s along the spiral
      search_stiffness: 800.0   # N/m, lateral (world x, y) stiffness during the search
      press_force: 2.0          # N, downward while searching
      seat_force: 8.0           # N, downward once the block went in, to seat it on the floor
      blocked_offset: 0.004     # m, lateral lag of the TCP behind the spiral: held by the slot
      drop_height: 0.005        # m of a fast fall of the TCP: the block went in
      seated_height: 0.008      # m above the place's goal: a block lower is in its slot
      settle_time: 0.2          # s at rest after the drop: the block is down
      recentre_step: 0.01       # m, lateral move of a grasp re-centre
      recentre_lift: 0.01       # m, rise before it
      recentre_attempts: 2
      retreat_clearance: 0.1    # m above the perceived grasp point

Frames and units: world frame; metres, seconds, newtons, N/m.
"""

from __future__ import annotations

from typing import Annotated, Self

import numpy as np
from pydantic import Field, model_validator

from hybrid_env.options.errors import OptionSpecError
from skills.schema import StrictModel

Positive = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
MAX_PRESS_FORCE = 30.0
"""Largest ``press_force`` and ``seat_force`` (N) a library may set: well under the safety
controller's collision thresholds (12-15 N·m on the large joints, about 25 N at the TCP of a
stretched arm)."""
MAX_SEARCH_RADIUS = 0.05
"""Largest ``search_radius`` (m): a search wider than the blocks' clearance to their neighbours
would wander onto other slots."""
CHECK_STEPS = 5
"""Physics steps between two checks of the external-force estimate during a descent (5 ms)."""


class ContactSettings(StrictModel, frozen=True):
    """The ``contact`` section of an option library (see the module documentation).

    Raises:
        OptionSpecError: ``search_pitch`` not below ``search_radius``, or ``drop_height`` not
            below ``press_depth`` (the library loader reports it, and a value out of range, with
            the file and the field).
    """

    sensing: bool = True
    contact_force: Positive = 3.0
    contact_time: Positive = 0.01
    floor_band: Annotated[float, Field(ge=0.0, le=0.05)] = 0.004
    landing_height: Positive = 0.008
    press_depth: Annotated[float, Field(gt=0.0, le=0.1)] = 0.025
    search_radius: Annotated[float, Field(gt=0.0, le=MAX_SEARCH_RADIUS)] = 0.03
    search_pitch: Positive = 0.003
    search_speed: Annotated[float, Field(gt=0.0, le=0.1)] = 0.01
    search_stiffness: Annotated[float, Field(ge=50.0, le=5000.0)] = 800.0
    press_force: Annotated[float, Field(gt=0.0, le=MAX_PRESS_FORCE)] = 2.0
    seat_force: Annotated[float, Field(gt=0.0, le=MAX_PRESS_FORCE)] = 8.0
    blocked_offset: Positive = 0.004
    drop_height: Positive = 0.005
    seated_height: Annotated[float, Field(gt=0.0, le=0.05)] = 0.008
    settle_time: Positive = 0.2
    recentre_step: Annotated[float, Field(gt=0.0, le=MAX_SEARCH_RADIUS)] = 0.01
    recentre_lift: Positive = 0.01
    recentre_attempts: Annotated[int, Field(ge=0, le=10)] = 2
    retreat_clearance: Annotated[float, Field(gt=0.0, le=0.5)] = 0.1

    @model_validator(mode="after")
    def _consistent(self) -> Self:
        if self.search_pitch >= self.search_radius:
            raise OptionSpecError(
                f"search_pitch ({self.search_pitch} m) must be below search_radius "
                f"({self.search_radius} m)"
            )
        if self.drop_height >= self.press_depth:
            raise OptionSpecError(
                f"drop_height ({self.drop_height} m) must be below press_depth "
                f"({self.press_depth} m)"
            )
        return self


def contact_offset(force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """The horizontal offset (m, world x, y) from the TCP of a point contact's line of action.

    A force ``F`` through the point ``r`` (relative to the TCP) makes the moment ``M = r × F``;
    the component of ``r`` normal to ``F`` is ``F × M / |F|²``. For a vertical contact force
    that is the contact point's horizontal offset.

    Args:
        force: (3,) the external force on the TCP (N, world).
        moment: (3,) the external moment about the TCP (N·m, world).

    Returns:
        (2,) the offset's x and y (m); zeros for a zero force.
    """
    norm2 = float(force @ force)
    if norm2 <= 0.0:
        return np.zeros(2)
    return (np.cross(force, moment) / norm2)[:2]


class ContactSense:
    """Feels a contact from the momentum observer's external wrench (module documentation).

    Args:
        observer: the safety controller's estimate (``None`` when the safety controller is
            switched off: then nothing is ever felt).
        settings: the library's contact settings (with ``sensing`` off nothing is felt either).
        dt: the physics timestep (s).
    """

    def __init__(self, observer: object | None, settings: ContactSettings, dt: float) -> None:
        self._observer = observer if settings.sensing else None
        self._settings = settings
        self._dt = dt
        self._baseline = np.zeros(6)
        self._felt_for = 0.0

    @property
    def available(self) -> bool:
        """Whether there is an observer to feel with and the library senses contacts."""
        return self._observer is not None

    def reset(self) -> None:
        """Take the present estimate as the baseline (no contact now)."""
        self._felt_for = 0.0
        if self._observer is not None:
            self._baseline = np.array(self._observer.filtered_wrench)  # type: ignore[attr-defined]

    def change(self) -> np.ndarray:
        """The external wrench (6: N, N·m; world) minus the baseline."""
        if self._observer is None:
            return np.zeros(6)
        return np.array(self._observer.filtered_wrench) - self._baseline  # type: ignore[attr-defined]

    def update(self, elapsed: float) -> bool:
        """Account ``elapsed`` seconds at the present estimate; whether a contact is felt (the
        upward force has risen by ``contact_force`` for ``contact_time``)."""
        if self._observer is None:
            return False
        if self.change()[2] > self._settings.contact_force:
            self._felt_for += elapsed
        else:
            self._felt_for = 0.0
        return self._felt_for >= self._settings.contact_time - 0.5 * self._dt

    def offset(self) -> np.ndarray:
        """The felt contact's horizontal offset (m, world x, y) from the TCP
        (:func:`contact_offset` of the wrench's change)."""
        change = self.change()
        return contact_offset(change[:3], change[3:])
