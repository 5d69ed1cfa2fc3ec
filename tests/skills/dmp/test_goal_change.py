"""The response of the position DMP to a goal change, pinned to the documented formulation.

With the default ``Formulation.HOFFMANN2009`` (skills/dmp/position.py) the forcing input is
``u = K f(x) - K (g - y₀) x`` and the transformation system ``τ² v̇ = K (g - y) - D τ v + u``.
Subtracting the rollout to the demonstrated goal ``g`` from the rollout to ``g + Δ`` (same start,
same weights, hence the same ``f(x)``) leaves, per dimension, the deviation ``d = Δ r`` with

    τ² r̈ = K ((1 - x) - r) - D τ ṙ,        r(0) = ṙ(0) = 0,        x = exp(-α_x t / τ):

the critically damped response to ``Δ (1 - x)``. It does not depend on the demonstration, so a
dimension that barely moved is shifted by ``Δ r``, never scaled or mirrored (the classic
``IJSPEERT2013`` scaling multiplies its shape by ``(g - y₀) / (g_demo - y₀_demo)``). Without the
offset term ``- K (g - y₀) x`` the deviation would be the plain step response to ``Δ``.

The reference profile ``r`` is computed here from those equations with the documented
semi-implicit Euler scheme (``v[k+1] = v[k] + h a[k]``, ``y[k+1] = y[k] + h v[k+1]``) and the
documented defaults α = 25, β = α / 4, α_x = ln 100, and checked against the closed-form
continuous solution. Units: metres, seconds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from skills import spatial
from skills.dmp import CartesianDMP, Formulation
from skills.dmp.batch import batch_rollout

ALPHA = 25.0
"""Documented default damping gain α (skills/dmp/position.py ``DEFAULT_ALPHA``)."""

STIFFNESS = ALPHA * ALPHA / 4.0
"""K = α β with the critically damped β = α / 4."""

ALPHA_X = math.log(100.0)
"""Documented default canonical decay (the phase is 0.01 at t = τ)."""

DT = 0.001
"""Sampling and integration step (s)."""

DURATION = 1.0
"""Duration τ (s) of the demonstration."""

GOAL_SHIFT = np.array([0.1, -0.15, 0.05])
"""Δ (m, world): x along the demonstrated motion, y against the 1 mm the demonstration moved in
y (a sign change), z against the demonstrated descent."""

START = np.array([0.5, 0.0, 0.4])
GOAL = np.array([0.7, 0.001, 0.3])
"""Demonstrated start and goal (m): y barely moves (1 mm) but swings 4 cm out on the way."""

BUMP = 0.04
"""Height (m) of the demonstration's sideways swing in y."""


def demonstration() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times (s), positions (m) and attitudes (w-x-y-z) of a known demonstration: the gripper
    points down and turns a little (the classic scaling needs every dimension to move)."""
    t = DT * np.arange(round(DURATION / DT) + 1)
    s = t / DURATION
    path = START + spatial.minimum_jerk(s)[:, None] * (GOAL - START)
    path[:, 1] += BUMP * np.sin(np.pi * s) ** 2
    turn = spatial.from_rotation_vector(np.outer(s, [0.01, 0.02, 0.03]))
    quaternion = spatial.multiply(turn, np.array([0.0, 1.0, 0.0, 0.0]))
    return t, path, quaternion


def fitted(formulation: Formulation = Formulation.HOFFMANN2009) -> CartesianDMP:
    """The DMP fitted unfiltered (``cutoff_hz=None``): its start and goal are then exactly the
    demonstration's ``START`` and ``GOAL``, to which the profiles below are pinned to 1e-9 m."""
    t, path, quaternion = demonstration()
    return CartesianDMP.fit(
        t,
        path,
        quaternion,
        n_basis=30,
        cutoff_hz=None,
        alpha=ALPHA,
        alpha_x=ALPHA_X,
        formulation=formulation,
    )


def discrete_profile(n_samples: int, tau: float = DURATION) -> np.ndarray:
    """``r[k]``: the semi-implicit Euler response to ``1 - x`` from rest, ``n_samples`` samples."""
    damping = ALPHA
    r, w = 0.0, 0.0
    out = np.zeros(n_samples)
    for k in range(n_samples - 1):
        x = math.exp(-ALPHA_X * k * DT / tau)
        w += DT * (STIFFNESS * ((1.0 - x) - r) - damping * tau * w) / tau**2
        r += DT * w
        out[k + 1] = r
    return out


def continuous_profile(t: np.ndarray, tau: float = DURATION) -> np.ndarray:
    """Closed form of ``τ² r̈ + α τ ṙ + K r = K (1 - exp(-α_x t / τ))`` from rest.

    With ω = α / (2 τ) (critical damping: K / τ² = ω²) and λ = α_x / τ:
    ``r = 1 - c e^{-λt} + (A + B t) e^{-ωt}``, ``c = ω² / (ω - λ)²``, ``A = c - 1``,
    ``B = ω A - c λ``.
    """
    omega, lam = ALPHA / (2.0 * tau), ALPHA_X / tau
    c = omega**2 / (omega - lam) ** 2
    a = c - 1.0
    b = omega * a - c * lam
    return 1.0 - c * np.exp(-lam * t) + (a + b * t) * np.exp(-omega * t)


def step_profile(t: np.ndarray, tau: float = DURATION) -> np.ndarray:
    """Critically damped step response ``1 - (1 + ωt) e^{-ωt}``: the deviation without the
    offset term (what a goal change would do if ``- K (g - y₀) x`` were missing)."""
    omega = ALPHA / (2.0 * tau)
    return 1.0 - (1.0 + omega * t) * np.exp(-omega * t)


def test_reference_profile_matches_the_continuous_solution() -> None:
    """Guards the test's own reference: the discrete profile is the continuous one to O(h)."""
    t = DT * np.arange(3001)
    discrete = discrete_profile(len(t))
    continuous = continuous_profile(t)
    assert np.max(np.abs(discrete - continuous)) < 5e-3
    # and it is far from the plain step response, which the tests below must tell apart
    assert np.max(np.abs(continuous - step_profile(t))) > 0.2


def test_goal_change_adds_the_documented_offset_profile() -> None:
    dmp = fitted()
    times, original, _ = dmp.rollout(DT, duration=3.0 * DURATION)
    _, moved, _ = dmp.rollout(DT, goal_position=GOAL + GOAL_SHIFT, duration=3.0 * DURATION)
    deviation = moved - original
    profile = discrete_profile(len(times))

    np.testing.assert_array_equal(deviation[0], np.zeros(3))
    # the response to Δ (1 - x) starts with zero acceleration: x[0] = 1
    np.testing.assert_allclose(deviation[1], np.zeros(3), atol=1e-12)
    np.testing.assert_allclose(deviation, np.outer(profile, GOAL_SHIFT), rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        deviation, np.outer(continuous_profile(times), GOAL_SHIFT), rtol=0, atol=1e-3
    )
    np.testing.assert_allclose(deviation[-1], GOAL_SHIFT, rtol=0, atol=1e-5 * 0.15)
    # far from the offset-free step response at the same time
    gap = np.abs(deviation[:, 0] - GOAL_SHIFT[0] * step_profile(times))
    assert gap.max() > 0.2 * GOAL_SHIFT[0]


def test_goal_change_keeps_the_sideways_swing_of_a_dimension_that_barely_moved() -> None:
    """y moved 1 mm in the demonstration; a goal 15 cm the other way shifts the 4 cm swing
    by Δ r(t) and neither mirrors nor amplifies it (the classic scaling does both)."""
    times, path, _ = demonstration()
    shift = np.array([0.0, GOAL_SHIFT[1], 0.0])
    deviation, swing = {}, {}
    for formulation in Formulation:
        dmp = fitted(formulation)
        _, original, _ = dmp.rollout(DT)
        _, moved, _ = dmp.rollout(DT, goal_position=GOAL + shift)
        deviation[formulation] = moved - original
        swing[formulation] = moved[:, 1] - START[1]
        # both fits reproduce the demonstration, swing included
        np.testing.assert_allclose(original, path, atol=1e-3)
    hoffmann = deviation[Formulation.HOFFMANN2009]
    np.testing.assert_allclose(hoffmann[:, 1], shift[1] * discrete_profile(len(times)), atol=1e-9)
    np.testing.assert_allclose(hoffmann[:, [0, 2]], 0.0, atol=1e-12)
    assert np.max(np.abs(hoffmann[:, 1])) <= abs(shift[1]) + 1e-9
    # the demonstrated swing out to +4 cm survives the goal change
    swing_out = swing[Formulation.HOFFMANN2009] - shift[1] * discrete_profile(len(times))
    np.testing.assert_allclose(swing_out, path[:, 1] - START[1], atol=1e-3)
    # the classic scaling multiplies the swing by (0.001 - 0.15) / 0.001 ≈ -149: mirrored to
    # metres on the other side
    assert swing[Formulation.IJSPEERT2013].min() < -100 * BUMP


def test_goal_change_online_follows_the_same_profile() -> None:
    """:meth:`CartesianDMP.step` from :meth:`begin` with a moved goal (no phase stopping)."""
    dmp = fitted()
    n_steps = round(2.0 * DURATION / DT)
    paths = []
    for goal in (GOAL, GOAL + GOAL_SHIFT):
        state = dmp.begin(goal_position=goal)
        path = [state.position]
        for _ in range(n_steps):
            state = dmp.step(state, DT)
            path.append(state.position)
        paths.append(np.array(path))
    deviation = paths[1] - paths[0]
    np.testing.assert_allclose(
        deviation, np.outer(discrete_profile(n_steps + 1), GOAL_SHIFT), rtol=0, atol=1e-8
    )


def test_goal_change_in_the_batch_integrator_follows_the_same_profile() -> None:
    dmp = fitted()
    weights = torch.tensor(np.stack([dmp.weights, dmp.weights]), dtype=torch.float64)
    goals = torch.tensor(np.stack([GOAL, GOAL + GOAL_SHIFT]), dtype=torch.float64)
    _, positions, _ = batch_rollout(dmp, weights, DT, goal_position=goals)
    deviation = (positions[1] - positions[0]).numpy()
    np.testing.assert_allclose(
        deviation, np.outer(discrete_profile(len(deviation)), GOAL_SHIFT), rtol=0, atol=1e-8
    )


@pytest.mark.parametrize("tau", [0.5, 2.0])
def test_goal_change_profile_scales_with_tau(tau: float) -> None:
    """A slower or faster run of the same DMP: the profile is that of ``τ`` (phase ``t / τ``)."""
    dmp = fitted()
    times, original, _ = dmp.rollout(DT, tau=tau)
    _, moved, _ = dmp.rollout(DT, goal_position=GOAL + GOAL_SHIFT, tau=tau)
    profile = discrete_profile(len(times), tau)
    np.testing.assert_allclose(moved - original, np.outer(profile, GOAL_SHIFT), rtol=0, atol=1e-9)
