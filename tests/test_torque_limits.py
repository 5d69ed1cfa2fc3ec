"""The torque-rate limit and saturation of every commanded torque, against configured values.

The controllers' configured rate limit is ``delta_tau_max = 1.0`` N·m per cycle per joint, set as
the default argument of :class:`~hybrid_env.control.CartesianImpedanceController` (which the
assembly env builds without overriding it), :class:`~hybrid_env.control.JointImpedanceController`
and :class:`~hybrid_env.control.GravityCompensation`. The saturation is the MJCF motors'
``ctrlrange``, read here with mujoco straight from ``hybrid_env/assets/<robot>.xml`` (not from the
controller or the Pinocchio model). The expected torques are written in closed form from those two
sources: from a previous torque ``τ_prev`` towards a demand ``τ*`` the commanded torque after ``k``
cycles is ``clip(τ_prev + clip(τ* - τ_prev, ±k Δτ_max), ±τ_max)``. Units: N·m, rad.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import hybrid_env
from hybrid_env.control import (
    CartesianImpedanceController,
    FilterFactors,
    GravityCompensation,
    JointImpedanceController,
    TorqueLimiter,
)
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.scene import HOME_Q, build_scene

DELTA_TAU_MAX = 1.0
"""The configured rate limit (N·m per cycle per joint), written as a literal."""

ROBOTS = ("iiwa14", "iiwa7")
ASSETS = Path(hybrid_env.__file__).resolve().parent / "assets"
EXACT = 1e-9
"""Tolerance (N·m) of the closed-form torque sequences (rounding only)."""


def mjcf_torque_limits(robot: str) -> np.ndarray:
    """Upper torque limits (N·m) of the arm motors, joint 1 to 7, from the robot's MJCF."""
    model = mujoco.MjModel.from_xml_path(str(ASSETS / f"{robot}.xml"))
    limits = np.empty(7)
    for i in range(model.nu):
        joint = model.joint(model.actuator_trnid[i, 0]).name
        if joint.startswith("joint"):
            low, high = model.actuator_ctrlrange[i]
            assert low == -high and model.actuator_ctrllimited[i]
            limits[int(joint.removeprefix("joint")) - 1] = high
    return limits


def limited(previous: np.ndarray, demand: np.ndarray, cycles: int, limit: np.ndarray) -> np.ndarray:
    """The torque after ``cycles`` cycles of a constant ``demand`` (closed form, see above)."""
    reach = cycles * DELTA_TAU_MAX
    return np.clip(previous + np.clip(demand - previous, -reach, reach), -limit, limit)


def test_the_mjcf_torque_limits_are_the_documented_ones() -> None:
    """Guards the independent source itself (KUKA data sheets, N·m)."""
    np.testing.assert_array_equal(mjcf_torque_limits("iiwa14"), [320, 320, 176, 176, 110, 40, 40])
    np.testing.assert_array_equal(mjcf_torque_limits("iiwa7"), [176, 176, 110, 110, 110, 40, 40])


@pytest.mark.parametrize(
    "controller", [CartesianImpedanceController, JointImpedanceController, GravityCompensation]
)
def test_controllers_are_configured_with_a_one_newton_metre_rate_limit(controller: type) -> None:
    default = inspect.signature(controller.__init__).parameters["delta_tau_max"].default
    assert default == DELTA_TAU_MAX


@pytest.mark.parametrize("robot", ROBOTS)
def test_limiter_steps_by_exactly_the_rate_limit_until_it_saturates(robot: str) -> None:
    limit = mjcf_torque_limits(robot)
    limiter = TorqueLimiter(limit, DELTA_TAU_MAX)
    limiter.reset(np.zeros(7))
    demand = np.array([7.5, -3.25, 0.4, -500.0, 500.0, -45.0, 12.0])
    previous = np.zeros(7)
    for k in range(1, 600):
        tau = limiter(demand)
        np.testing.assert_allclose(tau, limited(np.zeros(7), demand, k, limit), rtol=0, atol=EXACT)
        assert np.all(np.abs(tau - previous) <= DELTA_TAU_MAX + EXACT)
        assert np.all(np.abs(tau) <= limit)
        previous = tau
    # a step demand moves every joint by exactly the rate limit on the first cycle
    limiter.reset(np.zeros(7))
    np.testing.assert_array_equal(limiter(np.full(7, 50.0)), np.full(7, DELTA_TAU_MAX))
    np.testing.assert_array_equal(limiter(np.full(7, -50.0)), np.zeros(7))
    np.testing.assert_array_equal(limiter(np.full(7, -50.0)), np.full(7, -DELTA_TAU_MAX))
    # ends exactly at the MJCF limits, either sign
    np.testing.assert_array_equal(tau, np.sign(demand) * np.minimum(np.abs(demand), limit))


def test_limiter_starting_beyond_the_limits_saturates_at_the_mjcf_ctrlrange() -> None:
    limit = mjcf_torque_limits("iiwa14")
    limiter = TorqueLimiter(limit, DELTA_TAU_MAX)
    limiter.reset(np.full(7, 1000.0))
    np.testing.assert_array_equal(limiter.last, limit)
    np.testing.assert_array_equal(limiter(np.full(7, 1000.0)), limit)
    np.testing.assert_array_equal(limiter(np.zeros(7)), limit - DELTA_TAU_MAX)


@pytest.mark.parametrize("robot", ROBOTS)
def test_env_controller_ramps_to_gravity_at_one_newton_metre_per_cycle(robot: str) -> None:
    """The env's Cartesian controller holding the arm, started from zero torque: the demand is
    g(q) (Pinocchio, no motion, no error), reached at exactly 1 N·m per cycle per joint."""
    env = IiwaBlockAssemblyEnv(robot=robot)
    env.reset(seed=0)
    controller = env.controller
    q = env.data.qpos[env.scene.arm_qpos].copy()
    qd = np.zeros(7)
    gravity = pin.computeGeneralizedGravity(
        env.scene.robot.model, env.scene.robot.model.createData(), q
    )
    assert np.max(np.abs(gravity)) > 20.0 * DELTA_TAU_MAX
    controller.reset(q, qd, tau=np.zeros(7))
    limit = mjcf_torque_limits(robot)
    for k in range(1, 80):
        tau = controller.compute(q, qd)
        np.testing.assert_allclose(tau, limited(np.zeros(7), gravity, k, limit), rtol=0, atol=1e-6)
    env.close()


@pytest.mark.parametrize("robot", ROBOTS)
def test_joint_controller_far_from_its_reference_saturates_at_the_mjcf_limits(robot: str) -> None:
    """A 5000 N·m/rad joint impedance 0.5 rad from its reference demands ±2500 N·m: the torque
    ramps at 1 N·m per cycle and stops exactly at the MJCF ctrlrange."""
    scene = build_scene(robot=robot)
    model = scene.robot.model
    controller = JointImpedanceController(
        model, stiffness=5000.0, filters=FilterFactors.unfiltered()
    )
    q = HOME_Q.copy()
    qd = np.zeros(7)
    signs = np.array([1.0, -1.0, 1.0, 1.0, -1.0, 1.0, -1.0])
    controller.reset(q, qd, tau=np.zeros(7))
    controller.set_reference(q + 0.5 * signs)
    demand = pin.computeGeneralizedGravity(model, model.createData(), q) + 2500.0 * signs
    limit = mjcf_torque_limits(robot)
    for k in range(1, int(limit.max()) + 20):
        tau = controller.compute(q, qd)
        np.testing.assert_allclose(tau, limited(np.zeros(7), demand, k, limit), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(tau, signs * limit)


def test_gravity_compensation_ramps_at_one_newton_metre_per_cycle() -> None:
    scene = build_scene(robot="iiwa14")
    model = scene.robot.model
    controller = GravityCompensation(model)
    q, qd = HOME_Q.copy(), np.zeros(7)
    controller.reset(q, qd, tau=np.zeros(7))
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q)
    limit = mjcf_torque_limits("iiwa14")
    for k in range(1, 60):
        tau = controller.compute(q, qd)
        np.testing.assert_allclose(tau, limited(np.zeros(7), gravity, k, limit), rtol=0, atol=1e-6)
