"""The online DMP step on Python floats against the DMP's array functions, to the bit.

:meth:`CartesianDMP.step` runs at every 1 ms physics step of a fine skill, so it works on
Python floats; the transformation system's array functions (:mod:`skills.dmp.position`), the
basis (:class:`PhaseBasis`) and the argument checks define what it computes. These tests
compute the same step with those array functions and require the same numbers exactly.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skills import spatial as quat
from skills.dmp import CartesianDMP, CartesianDMPState, DMPError, Formulation, PhaseBasis
from skills.dmp import position as transformation
from skills.dmp.arguments import (
    check_position,
    check_quaternion,
    position_floats,
    quaternion_floats,
)


def _unit(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _array_step(
    dmp: CartesianDMP,
    state: CartesianDMPState,
    dt: float,
    actual_position: np.ndarray | None,
    actual_quaternion: np.ndarray | None,
) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """The step with the DMP's array functions: phase, position, velocity, quaternion,
    angular velocity, slowdown."""
    reference = quat.conjugate_tuple(quat.quaternion_tuple(state.quaternion))
    goal = quat.quaternion_tuple(state.goal_quaternion)
    start = quat.conjugate_tuple(quat.quaternion_tuple(state.start_quaternion))
    slowdown = 1.0
    if actual_position is not None and state.position_error_gain > 0.0:
        lag = np.linalg.norm(check_position("p", actual_position) - state.position)
        slowdown += state.position_error_gain * float(lag)
    if actual_quaternion is not None and state.orientation_error_gain > 0.0:
        actual = quat.quaternion_tuple(check_quaternion("q", actual_quaternion))
        lag_rotation = quat.rotation_vector_tuple(quat.multiply_tuple(actual, reference))
        slowdown += state.orientation_error_gain * math.hypot(*lag_rotation)
    tau = state.tau * slowdown
    start_rotation = quat.rotation_vector_tuple(quat.multiply_tuple(goal, start))
    rotation = quat.rotation_vector_tuple(quat.multiply_tuple(goal, reference))
    start_error = np.array([*(state.goal_position - state.start_position), *start_rotation])
    error = np.array([*(state.goal_position - state.position), *rotation])
    forcing = dmp.weights @ dmp.basis(state.phase)
    scale = transformation.forcing_scale(dmp.formulation, dmp.gains, start_error)
    offset = transformation.forcing_offset(dmp.formulation, dmp.gains, start_error)
    inputs = scale * forcing - offset * state.phase
    velocity = np.concatenate((state.velocity, state.angular_velocity)) * (
        state.slowdown / slowdown
    )
    velocity = velocity + dt * transformation.acceleration(dmp.gains, tau, error, velocity, inputs)
    half_turn = quat.vector_tuple(0.5 * dt * velocity[3:])
    attitude = quat.multiply_tuple(
        quat.exp_tuple(half_turn), quat.quaternion_tuple(state.quaternion)
    )
    return (
        state.phase * dmp.canonical.decay(dt, tau),
        state.position + dt * velocity[:3],
        velocity[:3],
        np.array(attitude) / math.hypot(*attitude),
        velocity[3:],
        slowdown,
    )


@pytest.mark.parametrize("formulation", list(Formulation))
def test_the_online_step_is_the_array_functions_step_to_the_bit(
    formulation: Formulation,
) -> None:
    rng = np.random.default_rng(7)
    for _ in range(12):
        dmp = CartesianDMP(
            0.1 * rng.normal(size=(6, int(rng.integers(1, 40)))),
            rng.normal(size=3),
            _unit(rng),
            rng.normal(size=3),
            _unit(rng),
            float(rng.uniform(0.5, 3.0)),
            formulation=formulation,
        )
        state = dmp.begin(
            position_error_gain=float(rng.uniform(0.0, 30.0)),
            orientation_error_gain=float(rng.uniform(0.0, 3.0)),
        )
        for k in range(150):
            actual_p = state.position + 0.01 * rng.normal(size=3) if k % 3 else None
            actual_q = (
                quat.normalise(state.quaternion + 0.01 * rng.normal(size=4)) if k % 2 else None
            )
            expected = _array_step(dmp, state, 0.001, actual_p, actual_q)
            state = dmp.step(state, 0.001, actual_p, actual_q)
            got = (
                state.phase,
                state.position,
                state.velocity,
                state.quaternion,
                state.angular_velocity,
                state.slowdown,
            )
            for name, a, b in zip(
                ("phase", "p", "v", "q", "w", "slowdown"), expected, got, strict=True
            ):
                assert np.array_equal(a, b), (name, k, a, b)


def test_the_basis_at_one_phase_is_the_batch_basis_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    for n_basis in (1, 2, 7, 15, 40, 130):
        basis = PhaseBasis(n_basis)
        phases = np.concatenate(([1.0, 0.0, 1e-300], rng.uniform(0.0, 1.0, 200)))
        batch = basis(phases)
        for phase, row in zip(phases.tolist(), batch, strict=True):
            assert np.array_equal(basis.at(phase), row), (n_basis, phase)


def test_pose_floats_are_the_checked_arrays_and_refuse_what_they_refuse() -> None:
    rng = np.random.default_rng(5)
    for _ in range(2000):
        p = rng.normal(size=3)
        q = _unit(rng) * (1.0 + rng.uniform(-9e-7, 9e-7))
        assert position_floats("p", p) == tuple(check_position("p", p).tolist())
        assert quaternion_floats("q", q) == tuple(check_quaternion("q", q).tolist())
    assert quaternion_floats("q", [1, 0, 0, 0]) == (1.0, 0.0, 0.0, 0.0)
    with pytest.raises(DMPError, match=r"actual_position must be finite \(m, world frame\)"):
        position_floats("actual_position", np.array([0.0, np.nan, 0.0]))
    with pytest.raises(DMPError, match=r"must have shape \(3\) \(m, world frame\), got \(4,\)"):
        position_floats("actual_position", np.zeros(4))
    with pytest.raises(
        DMPError, match=r"unit quaternions \(w, x, y, z\) within 1e-06; entry \(\) has norm"
    ):
        quaternion_floats("actual_quaternion", np.array([1.0, 0.01, 0.0, 0.0]))
    with pytest.raises(DMPError, match="actual_quaternion must be finite"):
        quaternion_floats("actual_quaternion", np.array([np.inf, 0.0, 0.0, 0.0]))
