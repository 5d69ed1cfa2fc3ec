"""The calibration's arm poses, and the views of the marker taken at them.

:class:`CalibrationRun` moves the arm of a simulated cell through the impedance controller to
each TCP pose of :data:`CALIBRATION_POSES` (IK, an OMPL plan in the work cell, the path
followed and the goal held by the joint impedance controller until the joints settle, as
``scripts.move_to`` does), and at rest takes one colour image and the measured joint
positions: a :class:`~.calibration.MarkerView`.

The poses hold the gripper pointing down, its palm across the line from the base, so that the
marker on the palm's end shows beside the wrist to the camera over the base: 10 poses over the
assembly site's side of the table and the feeder's, at three heights (the marker 0.24-0.44 m
above the table), spread over 0.7 m × 0.4 m of the table. Found by rendering a grid of poses
(x in [-0.2, 0.2] m, |y| in [0.3, 0.5] m): elsewhere the forearm hides the marker from the
overhead camera, which looks down on the arm from over its base.

Frames and units: world frame, metres, radians; quaternions (w, x, y, z).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_env.collision import WorkCellChecker
from hybrid_env.perception.camera.calibration import (
    MARKER_GEOM,
    CalibrationError,
    MarkerNotSeenError,
    MarkerView,
    detect_marker,
    marker_in_tcp,
)
from hybrid_env.perception.camera.sensor import DepthCamera
from hybrid_env.reach import ArmSimulation, follow_trajectory
from hybrid_env.scene import HOME_Q, ROBOT_PREFIX, TABLE_TOP
from skills import spatial
from skills.planning import IKSolver, JointSpacePlanner, PlannerSettings

CALIBRATION_POSES: tuple[tuple[float, float, float, bool], ...] = (
    (-0.2, 0.4, 0.15, False),
    (-0.2, 0.4, 0.25, False),
    (-0.2, 0.5, 0.35, False),
    (-0.1, 0.5, 0.25, False),
    (-0.1, 0.5, 0.15, False),
    (0.0, 0.5, 0.15, False),
    (0.2, 0.5, 0.15, False),
    (0.1, 0.5, 0.15, True),
    (0.2, -0.5, 0.15, True),
    (0.2, -0.5, 0.25, True),
)
"""TCP poses: x, y (m, world), height above the table (m), and whether the palm is turned by
π (the marker on the other side of the wrist); in the order the arm visits them."""
POINTING_DOWN = np.array([0.0, 0.0, 1.0, 0.0])
"""TCP orientation with the approach axis along world -z and the palm's long axis along world
y (a half turn about world y)."""
PLANNER_SETTINGS = PlannerSettings(planning_margin=0.015, time_limit=2.0)
"""The planning query of each move (``scripts.move_to``'s)."""


def tcp_goal(x: float, y: float, height: float, turned: bool) -> tuple[np.ndarray, np.ndarray]:
    """The TCP pose of a calibration pose (see :data:`CALIBRATION_POSES`): position (m, world)
    and quaternion, the palm's long axis across the line from the base."""
    yaw = math.atan2(y, x) + (math.pi if turned else 0.0)
    return np.array([x, y, TABLE_TOP + height]), spatial.multiply(
        spatial.about_z(yaw), POINTING_DOWN
    )


class CalibrationRun:
    """Takes marker views on a simulated cell: moves the arm, captures, detects.

    Args:
        sim: the simulated arm (the low-level env, reset), at rest.
        sensor: the camera (its true mount in the simulation, its nominal pose as known).

    Attributes:
        offset: the marker's centre in the TCP frame (m).
        radius: the marker's radius (m).
    """

    def __init__(self, sim: ArmSimulation, sensor: DepthCamera) -> None:
        self.sim = sim
        self.sensor = sensor
        scene = sim.scene
        self.offset = marker_in_tcp(scene.model, ROBOT_PREFIX)
        self.radius = float(scene.model.geom(ROBOT_PREFIX + MARKER_GEOM).size[0])
        self._checker = WorkCellChecker(scene)
        limits = scene.robot.limits
        self._planner = JointSpacePlanner(
            limits.lower, limits.upper, limits.velocity, self._checker, PLANNER_SETTINGS
        )
        self._ik = IKSolver(scene.robot.model, scene.robot.tcp_frame, rest=HOME_Q)

    def close(self) -> None:
        """Release the planner's OMPL objects."""
        self._planner.close()

    def goal(self, position: np.ndarray, quat: np.ndarray) -> np.ndarray:
        """The joint configuration (rad) that puts the TCP at ``position`` (m, world), ``quat``.

        Raises:
            CalibrationError: out of the arm's reach.
        """
        seed = HOME_Q.copy()
        seed[0] = math.atan2(position[1], position[0])
        found = self._ik.solve_pose(position, quat, seed)
        if not found.success:
            raise CalibrationError(
                f"TCP pose at {np.round(position, 3).tolist()} m: out of the arm's reach "
                f"({found.reason})"
            )
        return found.q

    def move_to(self, position: np.ndarray, quat: np.ndarray) -> None:
        """Move the TCP to ``position`` (m, world), ``quat`` and let the arm settle.

        Raises:
            CalibrationError: no IK solution, no plan, or the arm did not settle.
        """
        sim = self.sim
        goal = self.goal(position, quat)
        where = f"TCP pose at {np.round(position, 3).tolist()} m"
        self._checker.sync(sim.data)
        plan = self._planner.plan(sim.data.qpos[sim.scene.arm_qpos], goal)
        if plan.trajectory is None:
            raise CalibrationError(f"{where}: no collision-free path ({plan.reason})")
        outcome = follow_trajectory(sim, plan.trajectory, hold="joint")
        if not outcome.success:
            raise CalibrationError(f"{where}: the arm did not settle ({outcome.reason})")

    def marker_world(self) -> tuple[np.ndarray, np.ndarray]:
        """The marker's centre (m, world) and its face's normal, from the forward kinematics of
        the measured joint positions."""
        sim = self.sim
        position, quat = sim.scene.robot.tcp_pose(sim.data.qpos[sim.scene.arm_qpos])
        return position + spatial.rotate(quat, self.offset), spatial.rotate(quat, [0, 0, -1.0])

    def expected_pixels(self, world: np.ndarray, normal: np.ndarray) -> float:
        """The marker's area (px) in the nominal camera when seen whole, at ``world`` (m)
        facing ``normal``."""
        camera = self.sensor.camera
        position, quat = camera.nominal_pose()
        local = spatial.rotate(spatial.conjugate(quat), world - position)
        facing = abs(float(np.dot(spatial.rotate(spatial.conjugate(quat), normal), local)))
        # solid angle π r² cos θ / d², spread over f² / cos³ α pixels per steradian off axis
        return math.pi * (self.radius * camera.focal) ** 2 * facing / float(local[2]) ** 3

    def view(self, rng: np.random.Generator) -> MarkerView:
        """The marker view now: its world position by kinematics, its pixel from a capture."""
        world, normal = self.marker_world()
        image = self.sensor.capture(self.sim.data, rng, rgb=True)
        assert image.rgb is not None
        try:
            pixel = detect_marker(image.rgb, self.expected_pixels(world, normal))
        except MarkerNotSeenError as error:
            return MarkerView(world, np.full(2, np.nan), str(error))
        return MarkerView(world, pixel)

    def views(
        self, poses: tuple[tuple[float, float, float, bool], ...], rng: np.random.Generator
    ) -> list[MarkerView]:
        """Move to each pose in turn and take its view (see :data:`CALIBRATION_POSES`).

        Raises:
            CalibrationError: a pose that the arm cannot reach.
        """
        found = []
        for pose in poses:
            self.move_to(*tcp_goal(*pose))
            found.append(self.view(rng))
        return found
