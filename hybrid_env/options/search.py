"""The spiral search of a compliant place: feel the way into a slot seen only approximately.

Started where a held block sits on a wall of its slot (a contact felt above the slot floor, see
:mod:`hybrid_env.options.contact`). The lateral (world x, y) stiffness drops to
``search_stiffness``; the reference presses down with ``press_force`` (it follows the measured TCP
at the lead ``press_force / K_z``, never lower than ``press_depth`` below the place's goal, never
descending faster than :data:`DESCENT_SPEED`); and its horizontal position runs along the
Archimedean spiral :math:`r = p\\,θ / 2π` (pitch ``p = search_pitch``) around the TCP's position at
the contact, at ``search_speed`` along the path, out to ``search_radius``; an integral term (time
constant :data:`TRACKING_TIME`, at most :data:`MAX_TRACKING_OFFSET`) moves the reference ahead so
that the measured TCP follows the spiral against the friction of the block on the wall top. Once
the measured TCP has fallen ``drop_height`` below its slow height (a low-pass of time constant
:data:`SLOW_TIME`, which a block creeping up between the pads under the press follows; a block that
drops falls fast) and is no higher than ``seated_height`` above the place's goal (the table's
height is known, so the goal's is), the block went in; a spiral that reaches its radius with the
TCP that low and ``drop_height`` below the first contact let the block slide in too slowly for a
fall, and it is seated from there too. Once the TCP lags the spiral sideways by more than
``blocked_offset`` with the integral term at its limit (a block sliding on a wall top needs far
less), an edge holds the block: where the block is entering the slot (fallen
:data:`ENTERING_DEPTH`) or low enough to be in it, the spiral starts again around where the TCP is,
at most :data:`BLOCKED_RESTARTS` times, after which a block that fell on its way in and is
``drop_height`` below the first contact is held by the slot's walls; otherwise a corner caught on
an edge above the slot (a gap between the fixed cells, the slot's rim): the reference stops pushing
sideways and lifts the block to :data:`HOP_HEIGHT` over the first contact for :data:`HOP_TIME`
while the spiral's point goes on. Once the block is in, the spiral stops, the reference holds the
TCP's horizontal position and presses with ``seat_force`` until the TCP has been at rest (vertical
speed below :data:`REST_SPEED`) for ``settle_time``; then the block is down. The stiffness is
restored when the search ends, whichever way.

Frames and units: world frame; metres, seconds, newtons; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from hybrid_env.fine import tcp_pose
from hybrid_env.options.contact import ContactSettings
from skills.options import OptionResult

if TYPE_CHECKING:
    from hybrid_env.options.robot import SimulatedRobot

TRACKING_TIME = 0.1
"""Time constant (s) of the integral term that makes the TCP follow the spiral against the
friction of the block on the wall top."""
MAX_TRACKING_OFFSET = 0.006
"""Largest integral offset (m) of the reference from the spiral: it bounds the lateral force to
``search_stiffness`` times this plus the lag."""
SATURATED = 0.99
"""Fraction of :data:`MAX_TRACKING_OFFSET` at which the integral term counts as at its limit."""
BLOCKED_RESTARTS = 2
"""How many times a spiral that the slot's walls block starts again around where the TCP is
blocked (the block is entering the slot or low enough to be in it) before a block that fell on
its way in counts as held in it."""
SLOW_TIME = 1.0
"""Time constant (s) of the slow height that a fall of the TCP is measured from: a block that
drops into its slot falls 10 mm or more within a fraction of a second, one that the press makes
creep up between the pads moves a fraction of a millimetre a second."""
ENTERING_DEPTH = 0.001
"""Depth (m) below the first contact from which a blocked block counts as entering the slot (the
spiral starts again around it, as in the slot) rather than caught on an edge."""
HOP_HEIGHT = 0.003
"""Height (m) over the first contact to which the search lifts a block that an edge caught above
its slot (a corner dipped into a gap between the fixed cells, or into the slot past its rim);
the spiral's point goes on meanwhile."""
HOP_TIME = 0.15
"""How long (s) such a lift lasts before the search presses down again."""
REST_SPEED = 0.002
"""Vertical TCP speed (m/s) below which the pressed block is at rest."""
DESCENT_SPEED = 0.01
"""Fastest downward speed (m/s) of the reference: a block that drops into its slot takes the
hand down with it no faster, so it lands on the slot floor without an impact that the stiff
pads would pass to the arm (a free drop jolted joint 2 by 19-23 N·m, over the collision
detection's 15 N·m)."""
DOWN_TIMEOUT = 2.0
"""Longest time (s) after the drop for the pressed block to come to rest."""


class SpiralSearch:
    """A spiral search from the present TCP pose (see the module documentation).

    Args:
        robot: the robot.
        name: the option's name, for the reasons.
        settings: the library's contact settings.
        quaternion: the TCP orientation (w, x, y, z) to hold.
        goal: the place's TCP goal height (m, world); the reference presses no lower than
            ``press_depth`` below it.
    """

    def __init__(
        self,
        robot: SimulatedRobot,
        name: str,
        settings: ContactSettings,
        quaternion: np.ndarray,
        goal: float,
    ) -> None:
        self.robot = robot
        self.name = name
        self.settings = settings
        self.quaternion = np.array(quaternion, dtype=float)
        self.goal = float(goal)
        self.floor = self.goal - settings.press_depth
        position, _ = tcp_pose(robot)
        self.centre = position[:2].copy()
        self.contact_height = float(position[2])
        self._stiffness = robot.controller.target("stiffness")
        lowered = self._stiffness.copy()
        lowered[:2] = np.minimum(lowered[:2], settings.search_stiffness)
        robot.controller.set_stiffness(lowered)
        self._k_z = float(self._stiffness[2])
        self._theta = 0.0
        self._held: np.ndarray | None = None
        self._integral = np.zeros(2)
        self._previous_z = self.contact_height
        self._z = self.contact_height
        self._rest = 0.0
        self._down = 0.0
        self.radius = 0.0
        """The spiral's radius (m) reached so far."""
        self.how = ""
        """How the search ended (the block dropped, or the walls hold it)."""
        self.restarts = 0
        """How many times the spiral started again where the walls blocked it in the slot."""
        self.hops = 0
        """How many times it lifted the block off an edge that caught it above the slot."""
        self._hop = 0.0
        self._lifted = 0.0
        self._lift = np.zeros(3)
        self._slow = self.contact_height
        self._entered = False
        self.done = False

    def restore(self) -> None:
        """Give the controller its stiffness back and hold the TCP where it is."""
        if not self.done:
            self.done = True
            self.robot.controller.set_stiffness(self._stiffness)
            self.robot.hold_here()

    def step(self, n_steps: int) -> OptionResult:
        """Advance up to ``n_steps`` physics steps: RUNNING, SUCCESS once the block is down, or
        FAILURE when the spiral has reached its radius without the block in the slot."""
        robot, s = self.robot, self.settings
        dt = robot.dt
        press, seat = s.press_force / self._k_z, s.seat_force / self._k_z
        for _ in range(n_steps):
            position, _ = tcp_pose(robot)
            if self._held is None:
                self._theta += s.search_speed * dt / max(self.radius, s.search_pitch)
                self.radius = s.search_pitch * self._theta / (2.0 * math.pi)
                if self.radius > s.search_radius and not self._slid_in(float(position[2])):
                    self.restore()
                    return OptionResult.failure(
                        f"{self.name}: no drop within the {s.search_radius * 1e3:.0f} mm search "
                        f"radius: the TCP is {(position[2] - self.goal) * 1e3:.1f} mm above "
                        "its goal"
                    )
            if self._held is None:
                turn = np.array([math.cos(self._theta), math.sin(self._theta)])
                xy = self.centre + self.radius * turn
                if self._hop <= 0.0:
                    self._integral += (xy - position[:2]) * dt / TRACKING_TIME
                norm = float(np.linalg.norm(self._integral))
                if norm > MAX_TRACKING_OFFSET:
                    self._integral *= MAX_TRACKING_OFFSET / norm
                command = xy + self._integral if self._hop <= 0.0 else self._lift[:2]
            else:
                xy = command = self._held
            lead = press if self._held is None else seat
            z = max(float(position[2]) - lead, self.floor, self._z - DESCENT_SPEED * dt)
            if self._hop > 0.0:
                self._hop -= dt
                z = float(self._lift[2])
            self._z = z
            robot.set_reference(np.array([command[0], command[1], z]), self.quaternion)
            robot.physics_step()
            height = float(robot.data.site_xpos[robot.scene.tcp_site][2])
            fell = self._track(height, dt)
            inside = height <= self.goal + s.seated_height
            if self._held is None and inside and fell > s.drop_height:
                self._held = robot.data.site_xpos[robot.scene.tcp_site][:2].copy()
                self.how = f"dropped into the slot {fell * 1e3:.1f} mm"
            elif self._held is None and self._hop <= 0.0 and self._blocked(xy):
                self._on_blocked(height, inside, entering=fell > ENTERING_DEPTH)
            elif self._held is not None:
                self._down += dt
                speed = abs(height - self._previous_z) / dt
                self._rest = self._rest + dt if speed < REST_SPEED else 0.0
                if self._rest >= s.settle_time:
                    self.restore()
                    return OptionResult.success(
                        f"{self.name}: {self.how} after a {self.radius * 1e3:.1f} mm spiral search"
                        f" ({self.hops} lift(s) off an edge)"
                    )
                if self._down > DOWN_TIMEOUT:
                    self.restore()
                    return OptionResult.failure(
                        f"{self.name}: the block dropped but did not come to rest within "
                        f"{DOWN_TIMEOUT:.0f} s"
                    )
            self._previous_z = height
        return OptionResult.running()

    def _slid_in(self, height: float) -> bool:
        """At the spiral's end: whether the block slid into the slot too slowly to count as a
        drop (the TCP at ``height`` (m) no higher than ``seated_height`` above the goal and
        ``drop_height`` below the first contact); if so it is seated from where it is."""
        s = self.settings
        slid = height <= self.goal + s.seated_height and (
            height < self.contact_height - s.drop_height
        )
        if slid:
            self._held = self.robot.data.site_xpos[self.robot.scene.tcp_site][:2].copy()
            self.how = f"slid into the slot {(self.contact_height - height) * 1e3:.1f} mm"
        return slid

    def _track(self, height: float, dt: float) -> float:
        """Follow the TCP's ``height`` (m) with the slow height (time constant
        :data:`SLOW_TIME`; equal to it during a lift and the same time after); how far (m) the
        TCP is below it: a fall, where the block creeping up in the hand is slow."""
        if self._lifted > 0.0:
            self._lifted -= dt
            self._slow = height
        else:
            self._slow += (height - self._slow) * dt / SLOW_TIME
        return self._slow - height

    def _on_blocked(self, height: float, inside: bool, entering: bool) -> None:
        """The walls block the TCP at ``height`` (m; see the module documentation): start the
        spiral again around the TCP where the block is entering the slot (``entering``) or low
        enough to be in it (``inside``), at most :data:`BLOCKED_RESTARTS` times; then take it as
        held by the slot's walls if it also fell on its way in since the last lift and is
        ``drop_height`` below the first contact; else lift it off the edge that caught it."""
        robot = self.robot
        here = robot.data.site_xpos[robot.scene.tcp_site][:2].copy()
        self._entered |= entering
        if (entering or inside) and self.restarts < BLOCKED_RESTARTS:
            self.restarts += 1
            self.centre, self._theta, self.radius = here, 0.0, 0.0
            self._integral[:] = 0.0
        elif inside and self._entered and height < self.contact_height - self.settings.drop_height:
            self._held = here
            self.how = "held by the slot's walls"
        else:
            self.restarts = 0
            self._entered = False
            self.hops += 1
            self._hop = HOP_TIME
            self._lifted = 2.0 * HOP_TIME
            self._integral[:] = 0.0
            self._lift = robot.data.site_xpos[robot.scene.tcp_site].copy()
            self._lift[2] = self.contact_height + HOP_HEIGHT

    def _blocked(self, xy: np.ndarray) -> bool:
        """Whether the walls block the TCP: it lags the spiral's point ``xy`` by more than
        ``blocked_offset`` with the integral term at its limit."""
        tcp = self.robot.data.site_xpos[self.robot.scene.tcp_site][:2]
        saturated = float(np.linalg.norm(self._integral)) >= SATURATED * MAX_TRACKING_OFFSET
        return saturated and float(np.linalg.norm(tcp - xy)) > self.settings.blocked_offset
