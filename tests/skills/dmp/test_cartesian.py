"""Tests of the Cartesian DMP library (skills.dmp): fitting, execution, integrators, files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from skills import spatial as quat
from skills.dmp import CartesianDMP, DMPError, Formulation, PhaseBasis
from skills.dmp.batch import batch_rollout
from skills.dmp.fit import DEFAULT_CUTOFF_HZ
from skills.errors import FileFormatError

DT = 0.01
TILT = quat.multiply(quat.from_rotation_vector([0.0, 0.35, 0.0]), [0.0, 1.0, 0.0, 0.0])
"""A gripper pointing down (π about x) tilted by 20° about y: the grasp attitude."""


def minimum_jerk_demo(
    start: np.ndarray,
    goal: np.ndarray,
    start_q: np.ndarray,
    rotation: np.ndarray,
    duration: float = 1.0,
    dt: float = DT,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Straight minimum-jerk path and a minimum-jerk rotation by ``rotation`` (world frame)."""
    t = dt * np.arange(round(duration / dt) + 1)
    s = quat.minimum_jerk(t / duration)[:, None]
    position = start + s * (goal - start)
    quaternion = quat.multiply(quat.from_rotation_vector(s * rotation), start_q)
    return t, position, quaternion


def random_dmp(seed: int, formulation: Formulation = Formulation.HOFFMANN2009) -> CartesianDMP:
    """A DMP with random weights and a displacement in every dimension."""
    rng = np.random.default_rng(seed)
    scale = 0.05 if formulation is Formulation.HOFFMANN2009 else 0.5
    return CartesianDMP(
        rng.normal(scale=scale, size=(6, 12)),
        [0.4, -0.1, 0.3],
        quat.from_rotation_vector([0.1, -0.2, 0.3]),
        [0.55, 0.05, 0.12],
        quat.from_rotation_vector([0.5, 0.3, -0.2]),
        tau=1.0,
        formulation=formulation,
    )


def overshoot(path: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """Largest travel past ``goal`` along the start-goal direction, relative to the distance."""
    distance = np.linalg.norm(goal - start)
    direction = (goal - start) / distance
    return float(max(0.0, np.max((path - goal) @ direction)) / distance)


def rotation_overshoot(quaternions: np.ndarray, goal: np.ndarray) -> float:
    """Largest rotation past ``goal`` along the initial error axis, relative to that angle."""
    errors = quat.rotation_vector(quat.multiply(goal, quat.conjugate(quaternions)))
    initial = errors[0]
    past = -(errors @ initial) / np.linalg.norm(initial) ** 2
    return float(max(0.0, np.max(past)))


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(quat.angle_between(a, b))


# --- fitting ----------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", list(Formulation))
def test_fit_reproduces_a_representable_trajectory(formulation: Formulation) -> None:
    source = random_dmp(1, formulation)
    t, position, quaternion = source.rollout(DT)
    fitted = CartesianDMP.fit(
        t,
        position,
        quaternion,
        n_basis=source.n_basis,
        cutoff_hz=None,
        formulation=formulation,
        goal_position=source.goal_position,
        goal_quaternion=source.goal_quaternion,
    )
    t2, position2, quaternion2 = fitted.rollout(DT)
    assert fitted.tau == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-12)
    assert np.max(np.linalg.norm(position2 - position, axis=1)) < 1e-6
    assert np.max(quat.angle_between(quaternion2, quaternion)) < 1e-6


def test_fit_handles_irregular_sampling_noise_and_sign_flips() -> None:
    t, position, quaternion = minimum_jerk_demo(
        np.array([0.5, 0.0, 0.4]), np.array([0.6, 0.1, 0.25]), TILT, np.array([0.0, 0.0, 0.5])
    )
    rng = np.random.default_rng(3)
    jittered = t + np.concatenate(([0.0], rng.uniform(-0.003, 0.003, len(t) - 2), [0.0]))
    noisy = position + rng.normal(scale=5e-4, size=position.shape)
    flipped = quaternion * np.where(np.arange(len(t)) % 7 == 3, -1.0, 1.0)[:, None]
    dmp = CartesianDMP.fit(jittered, noisy, flipped, cutoff_hz=5.0, dt=0.005)
    times, p, q = dmp.rollout(0.005)
    reference = np.interp(times, t, position[:, 0])
    assert np.max(np.abs(p[:, 0] - reference)) < 2e-3
    assert np.linalg.norm(p[-1] - position[-1]) < 2e-3
    assert angle_deg(q[-1], quaternion[-1]) < 0.5


@pytest.mark.parametrize("duration", [1.0, 4.5])
def test_a_noisy_demonstration_settles_at_a_moved_goal_because_the_fit_filters(
    duration: float,
) -> None:
    """0.5 mm of white position noise sampled at 1 kHz (a sensor's, not a hand's): fitted with
    the default 10 Hz zero-phase low-pass, the DMP settles within 1 mm of a goal moved 40 cm
    within 2 τ; fitted unfiltered, the twice-differentiated noise winds the forcing term up and
    the same rollout is still far off at 2 τ. A 4.5 s demonstration is as long as the committed
    grasp and place ones."""
    t, position, quaternion = minimum_jerk_demo(
        np.array([0.5, 0.0, 0.4]),
        np.array([0.6, 0.1, 0.25]),
        TILT,
        np.array([0.0, 0.0, 0.5]),
        duration=duration,
        dt=1e-3,
    )
    clean = CartesianDMP.fit(t, position, quaternion)
    for seed in range(3):
        noisy = position + np.random.default_rng(seed).normal(scale=5e-4, size=position.shape)
        errors = {}
        for cutoff in (DEFAULT_CUTOFF_HZ, None):
            dmp = CartesianDMP.fit(t, noisy, quaternion, cutoff_hz=cutoff)
            goal = dmp.goal_position + np.array([0.4, 0.0, 0.0])
            times, p, q = dmp.rollout(1e-3, goal_position=goal, duration=3.0 * dmp.tau)
            error = np.linalg.norm(p - goal, axis=1)
            errors[cutoff] = float(np.max(error[times >= 2.0 * dmp.tau - 1e-9]))
            if cutoff is not None:
                assert angle_deg(q[-1], quaternion[-1]) < 0.5
                assert np.linalg.norm(dmp.goal_position - position[-1]) < 1e-3
                _, reproduced, _ = dmp.rollout(1e-3)
                _, reference, _ = clean.rollout(1e-3)
                assert np.max(np.linalg.norm(reproduced - reference, axis=1)) < 2e-3
        assert errors[DEFAULT_CUTOFF_HZ] < 1e-3, errors
        assert errors[None] > 5e-3, errors


def test_the_default_filter_leaves_a_smooth_demonstration_nearly_as_it_is() -> None:
    """A smooth (minimum-jerk, 1 s) demonstration fitted with and without the default filter:
    the two DMPs' rollouts, to the demonstrated goal and to one moved 40 cm, differ by less than
    0.2 mm (0.12 mm measured) and 0.05° over 2 τ."""
    t, position, quaternion = minimum_jerk_demo(
        np.array([0.5, 0.0, 0.4]), np.array([0.6, 0.1, 0.25]), TILT, np.array([0.0, 0.0, 0.5])
    )
    filtered = CartesianDMP.fit(t, position, quaternion)
    raw = CartesianDMP.fit(t, position, quaternion, cutoff_hz=None)
    for shift in (0.0, 0.4):
        goal = raw.goal_position + np.array([shift, 0.0, 0.0])
        _, p, q = filtered.rollout(DT, goal_position=goal, duration=2.0)
        _, p_raw, q_raw = raw.rollout(DT, goal_position=goal, duration=2.0)
        assert np.max(np.linalg.norm(p - p_raw, axis=1)) < 2e-4
        assert np.max(angle_deg(q, q_raw)) < 0.05


def test_reproduction_improves_with_more_basis_functions() -> None:
    t = DT * np.arange(201)
    s = t / t[-1]
    position = np.stack((0.1 * np.sin(3 * s), 0.05 * s**2, 0.2 * quat.minimum_jerk(s)), axis=1)
    quaternion = quat.from_rotation_vector(np.outer(np.sin(2 * s), [0.2, 0.1, 0.4]))
    errors = []
    for n_basis in (3, 8, 20):
        _, p, _ = CartesianDMP.fit(t, position, quaternion, n_basis=n_basis).rollout(DT)
        errors.append(np.mean(np.linalg.norm(p - position, axis=1)))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 2e-4 < errors[0]


# --- execution --------------------------------------------------------------------------------


def test_a_long_demonstration_ending_in_motion_drifts_unless_held_at_rest() -> None:
    # 50 s to 0.5 m away, ending at 2 cm/s (an operator's hand that has not yet stopped)
    duration = 50.0
    t = DT * np.arange(round(duration / DT) + 1)
    s = quat.minimum_jerk(t / duration)[:, None]
    position = np.array([0.5, 0.0, 0.0]) * s
    position[:, 1] = 0.02 * np.clip(t - (duration - 2.0), 0.0, None)
    quaternion = np.repeat(np.array([[0.0, 1.0, 0.0, 0.0]]), len(t), axis=0)
    end_speed = np.linalg.norm(position[-1] - position[-2]) / DT
    assert end_speed > 0.015
    drifting = CartesianDMP.fit(t, position, quaternion, 150)
    held = CartesianDMP.fit(t, position, quaternion, 150, end_hold=10.0)
    assert held.tau == pytest.approx(duration + 10.0)

    def worst_after_tau(dmp: CartesianDMP) -> float:
        times, p, _ = dmp.rollout(0.02, duration=1.5 * dmp.tau)
        return float(np.max(np.linalg.norm(p[times >= duration] - dmp.goal_position, axis=1)))

    assert worst_after_tau(drifting) > 0.1
    assert worst_after_tau(held) < 0.002
    with pytest.raises(DMPError, match="end_hold must be a finite number >= 0"):
        CartesianDMP.fit(t, position, quaternion, 60, end_hold=-1.0)


def test_step_without_feedback_matches_rollout() -> None:
    dmp = random_dmp(2)
    goal_p, goal_q = np.array([0.3, 0.2, 0.2]), quat.from_rotation_vector([0.0, 0.4, 1.0])
    t, position, quaternion = dmp.rollout(DT, goal_position=goal_p, goal_quaternion=goal_q)
    state = dmp.begin(goal_position=goal_p, goal_quaternion=goal_q)
    positions, quaternions = [state.position], [state.quaternion]
    for _ in range(len(t) - 1):
        state = dmp.step(state, DT)
        positions.append(state.position)
        quaternions.append(state.quaternion)
    assert state.time == pytest.approx(t[-1])
    assert np.max(np.abs(np.array(positions) - position)) < 1e-12
    assert np.max(quat.angle_between(np.array(quaternions), quaternion)) < 1e-12


def test_goal_change_converges_without_overshoot() -> None:
    start, goal = np.array([0.5, 0.0, 0.4]), np.array([0.6, 0.1, 0.25])
    t, position, quaternion = minimum_jerk_demo(start, goal, TILT, np.array([0.0, 0.0, 0.6]))
    dmp = CartesianDMP.fit(t, position, quaternion)
    new_goal = goal + np.array([0.12, -0.2, 0.05])
    new_goal_q = quat.multiply(quat.from_rotation_vector([0.3, 0.0, 0.2]), quaternion[-1])
    _, p, q = dmp.rollout(DT, goal_position=new_goal, goal_quaternion=new_goal_q, duration=2.0)
    assert np.linalg.norm(p[-1] - new_goal) < 1e-3
    assert angle_deg(q[-1], new_goal_q) < 0.5
    assert overshoot(p, start, new_goal) < 0.05
    assert rotation_overshoot(q, new_goal_q) < 0.05


def test_goal_change_at_run_time_converges_without_overshoot() -> None:
    start, goal = np.array([0.5, 0.0, 0.4]), np.array([0.6, 0.1, 0.25])
    t, position, quaternion = minimum_jerk_demo(start, goal, TILT, np.array([0.0, 0.0, 0.6]))
    dmp = CartesianDMP.fit(t, position, quaternion)
    new_goal = goal + np.array([0.0, 0.15, 0.0])
    state = dmp.begin()
    path = [state.position]
    for k in range(200):
        if k == 30:
            state = state.with_goal(position=new_goal)
        state = dmp.step(state, DT)
        path.append(state.position)
    assert np.linalg.norm(state.position - new_goal) < 1e-3
    assert angle_deg(state.quaternion, quaternion[-1]) < 0.5
    assert overshoot(np.array(path), start, new_goal) < 0.05


def test_default_formulation_keeps_the_shape_where_classic_scaling_distorts_it() -> None:
    """Why HOFFMANN2009 is the default: a hooked approach that barely moves sideways.

    The demonstration swings 3 cm out in y and returns to +5 mm. Moving the goal 10 cm in y
    scales the classic forcing term by 21 (and mirrors it for -10 cm); the default formulation
    adds a monotone offset and keeps the hook.
    """
    t = DT * np.arange(101)
    s = t / t[-1]
    position = np.stack(
        (0.5 + 0.02 * quat.minimum_jerk(s), 0.03 * np.sin(np.pi * s) ** 2 * (1 - s) * 4 + 0.005 * s,
         0.35 - 0.15 * quat.minimum_jerk(s)),
        axis=1,
    )  # fmt: skip
    quaternion = quat.multiply(quat.from_rotation_vector(np.outer(s, [0.01, 0.02, 0.03])), TILT)
    deviation = {}
    for formulation in Formulation:
        dmp = CartesianDMP.fit(t, position, quaternion, formulation=formulation)
        _, reproduced, _ = dmp.rollout(DT)
        for shift in (0.1, -0.1):
            goal = dmp.goal_position + np.array([0.0, shift, 0.0])
            _, p, _ = dmp.rollout(DT, goal_position=goal)
            deviation[formulation, shift] = (p[:, 1] - reproduced[:, 1]) / shift
    for shift in (0.1, -0.1):
        hoffmann = deviation[Formulation.HOFFMANN2009, shift]
        assert np.all(np.diff(hoffmann) >= -1e-9)
        assert hoffmann.min() >= -1e-9 and hoffmann.max() <= 1.0 + 1e-9
        assert np.max(np.abs(deviation[Formulation.IJSPEERT2013, shift])) > 3.0


def test_grasp_with_goal_moved_40_cm_keeps_the_demonstrated_orientation() -> None:
    """The thesis' finding: a perceived goal 40 cm off along x, position only, no orientation."""
    start, goal = np.array([0.45, 0.2, 0.35]), np.array([0.47, 0.21, 0.2])
    t, position, quaternion = minimum_jerk_demo(
        start, goal, TILT, np.array([0.0, 0.25, 0.3]), duration=2.0
    )
    dmp = CartesianDMP.fit(t, position, quaternion)
    perceived = goal + np.array([0.4, 0.0, 0.0])
    _, p, q = dmp.rollout(DT, goal_position=perceived, duration=4.0)
    _, _, q_demonstrated_goal = dmp.rollout(DT, duration=4.0)
    assert np.linalg.norm(p[-1] - perceived) < 1e-3
    assert angle_deg(q[-1], quaternion[-1]) < 2.0
    assert np.max(angle_deg(q, q_demonstrated_goal)) < 1e-9


@pytest.mark.parametrize("formulation", list(Formulation))
def test_doubling_tau_runs_the_same_path_at_half_the_speed(formulation: Formulation) -> None:
    dmp = random_dmp(4, formulation)
    t, p, q = dmp.rollout(DT)
    t2, p2, q2 = dmp.rollout(2 * DT, tau=2.0)
    np.testing.assert_allclose(t2, 2 * t, atol=1e-12)
    assert np.max(np.abs(p2 - p)) < 1e-12
    assert np.max(quat.angle_between(q2, q)) < 1e-12
    fine = DT / 10
    _, p_fast, _ = dmp.rollout(fine)
    t3, p3, _ = dmp.rollout(fine, tau=2.0)
    assert t3[-1] == pytest.approx(2.0)
    assert np.max(np.linalg.norm(p3[::2] - p_fast, axis=1)) < 1e-3
    speed = np.max(np.linalg.norm(np.diff(p_fast, axis=0), axis=1)) / fine
    slow_speed = np.max(np.linalg.norm(np.diff(p3, axis=0), axis=1)) / fine
    assert slow_speed / speed == pytest.approx(0.5, rel=0.02)


def test_phase_stopping_holds_the_phase_while_the_robot_lags() -> None:
    dmp = random_dmp(5)
    free = dmp.begin()
    held = dmp.begin(position_error_gain=200.0, orientation_error_gain=20.0)
    for _ in range(40):
        free = dmp.step(free, DT)
        held = dmp.step(
            held, DT, actual_position=dmp.start_position, actual_quaternion=dmp.start_quaternion
        )
    assert free.phase == pytest.approx(np.exp(-dmp.alpha_x * 0.4), rel=1e-12)
    assert held.phase > free.phase + 0.1
    assert np.linalg.norm(held.position - dmp.start_position) < np.linalg.norm(
        free.position - dmp.start_position
    )


def test_a_lag_slows_the_run_at_once_and_a_blocked_run_does_not_coast_past_its_goal() -> None:
    """Phase stopping scales the whole system: the scaled velocity ``τ_eff v`` carries over, so
    a lag that doubles ``τ_eff`` halves the reference's speed in the same step; and a descent
    whose robot meets a wall 3 cm above the goal keeps its reference within 1 mm of the goal
    (carrying ``v`` over let it coast 2.2 mm past the goal here, 3.5 cm in the DMP-only episode
    whose held block caught on a slot's edge)."""
    t = 0.01 * np.arange(101)
    descent = np.array([0.5, 0.0, 0.2]) + quat.minimum_jerk(t)[:, None] * np.array([0, 0, -0.2])
    down = np.repeat(np.array([[0.0, 1.0, 0.0, 0.0]]), len(t), axis=0)
    dmp = CartesianDMP.fit(t, descent, down, n_basis=15)
    moving = dmp.begin(position_error_gain=20.0)
    while moving.time < 0.3:
        moving = dmp.step(moving, 1e-3, actual_position=moving.position)
    lagging = dmp.step(moving, 1e-5, actual_position=moving.position + np.array([0.05, 0, 0]))
    assert lagging.slowdown == pytest.approx(2.0)
    np.testing.assert_allclose(lagging.velocity, moving.velocity / 2.0, rtol=1e-3)
    run, lowest = dmp.begin(position_error_gain=20.0), np.inf
    while run.time < 3.0:
        blocked = run.position.copy()
        blocked[2] = max(blocked[2], 0.03)
        run = dmp.step(run, 1e-3, actual_position=blocked)
        lowest = min(lowest, float(run.position[2]))
    assert -0.001 < lowest < 0.0 and abs(run.position[2]) < 1e-4


# --- integrators ------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", list(Formulation))
def test_torch_and_numpy_integrators_agree(formulation: Formulation) -> None:
    dmp = random_dmp(6, formulation)
    rng = np.random.default_rng(7)
    weights = dmp.weights[None] + rng.normal(scale=0.01, size=(3, 6, dmp.n_basis))
    goals = dmp.goal_position + rng.normal(scale=0.05, size=(3, 3))
    _, positions, quaternions = batch_rollout(
        dmp, torch.tensor(weights), DT, goal_position=torch.tensor(goals), tau=1.3
    )
    for b in range(3):
        dmp.weights = weights[b]
        _, p, q = dmp.rollout(DT, goal_position=goals[b], tau=1.3)
        assert np.max(np.abs(positions[b].numpy() - p)) < 1e-9
        assert np.max(np.abs(quaternions[b].numpy() - q)) < 1e-9
    _, p32, q32 = batch_rollout(dmp, torch.tensor(weights, dtype=torch.float32), DT)
    assert p32.dtype == torch.float32
    dmp.weights = weights[2]
    _, p, q = dmp.rollout(DT)
    assert np.max(np.abs(p32[2].numpy() - p)) < 1e-4
    assert np.max(np.abs(q32[2].numpy() - q)) < 1e-4


def test_batch_rollout_gradients_match_finite_differences() -> None:
    dmp = CartesianDMP.fit(
        *minimum_jerk_demo(
            np.zeros(3), np.array([0.1, 0.05, -0.1]), TILT, np.array([0.0, 0.3, 0.2]), 0.2
        ),
        n_basis=3,
    )
    weights = torch.tensor(dmp.weights[None].repeat(2, axis=0), requires_grad=True)
    weights.data[1] += 0.01

    def trajectories(w: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        _, p, q = batch_rollout(dmp, w, DT)
        return p, q

    assert torch.autograd.gradcheck(trajectories, (weights,), eps=1e-6, atol=1e-7, fast_mode=True)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_batch_rollout_on_cuda_matches_the_cpu() -> None:
    dmp = random_dmp(15)
    weights = torch.tensor(dmp.weights[None].repeat(4, axis=0))
    _, p_cpu, q_cpu = batch_rollout(dmp, weights, DT)
    _, p_gpu, q_gpu = batch_rollout(dmp, weights.cuda(), DT)
    assert p_gpu.device.type == "cuda"
    assert torch.max(torch.abs(p_gpu.cpu() - p_cpu)) < 1e-9
    assert torch.max(torch.abs(q_gpu.cpu() - q_cpu)) < 1e-9


def test_batch_rollout_accepts_flat_weights_and_checks_shapes() -> None:
    dmp = random_dmp(8)
    flat = torch.tensor(dmp.weights.reshape(1, -1))
    _, p, _ = batch_rollout(dmp, flat, DT)
    assert p.shape == (1, 101, 3)
    with pytest.raises(DMPError, match=r"weights must have shape \(B, 6, 12\)"):
        batch_rollout(dmp, torch.zeros(2, 6, 5), DT)
    with pytest.raises(DMPError, match="goal_position must have shape"):
        batch_rollout(dmp, flat, DT, goal_position=torch.zeros(2, 3))
    with pytest.raises(DMPError, match="dtype"):
        batch_rollout(dmp, flat, DT, dtype=torch.float16)


# --- invalid input ----------------------------------------------------------------------------


def test_invalid_demonstrations_raise_precise_errors() -> None:
    t, position, quaternion = minimum_jerk_demo(
        np.zeros(3), np.array([0.1, 0.0, 0.0]), TILT, np.array([0.0, 0.0, 0.2])
    )
    bad = position.copy()
    bad[4, 1] = np.nan
    with pytest.raises(DMPError, match=r"position must be finite \(m\), entry \(4, 1\) is nan"):
        CartesianDMP.fit(t, bad, quaternion)
    backwards = t.copy()
    backwards[10] = backwards[9]
    with pytest.raises(DMPError, match=r"t must increase strictly .* t\[10\]"):
        CartesianDMP.fit(backwards, position, quaternion)
    with pytest.raises(DMPError, match=r"quaternion must be unit .* entry \(0,\) has norm 2"):
        CartesianDMP.fit(t, position, 2 * quaternion)
    with pytest.raises(DMPError, match=r"position must have shape \(N, 3\)|shape \(101, 3\)"):
        CartesianDMP.fit(t, position[:, :2], quaternion)
    with pytest.raises(DMPError, match="at least 3 samples, got 2"):
        CartesianDMP.fit(t[:2], position[:2], quaternion[:2])
    with pytest.raises(DMPError, match="n_basis must be an integer >= 1, got 0"):
        CartesianDMP.fit(t, position, quaternion, n_basis=0)
    with pytest.raises(DMPError, match="formulation must be one of"):
        CartesianDMP.fit(t, position, quaternion, formulation="pastor")
    with pytest.raises(DMPError, match="cutoff_hz must lie below the Nyquist frequency 50 Hz"):
        CartesianDMP.fit(t, position, quaternion, cutoff_hz=60.0)
    with pytest.raises(DMPError, match=r"displacement g - y0, which is 0 in dimension 1"):
        CartesianDMP.fit(t, position, quaternion, formulation=Formulation.IJSPEERT2013)
    with pytest.raises(DMPError, match="design matrix is rank deficient"):
        CartesianDMP.fit(
            t[:3], position[:3], quaternion[:3], n_basis=30, regularisation=0.0, cutoff_hz=None
        )
    with pytest.raises(DMPError, match="needs more than 9 samples, got 3; pass cutoff_hz=None"):
        CartesianDMP.fit(t[:3], position[:3], quaternion[:3])
    with pytest.raises(DMPError, match="filter_order must be an integer >= 1, got 0"):
        CartesianDMP.fit(t, position, quaternion, filter_order=0)
    with pytest.raises(DMPError, match="regularisation must be >= 0"):
        CartesianDMP.fit(t, position, quaternion, regularisation=-1.0)


def test_invalid_execution_arguments_raise_precise_errors() -> None:
    dmp = random_dmp(9)
    with pytest.raises(DMPError, match="tau must be a finite number > 0 s, got 0"):
        dmp.rollout(DT, tau=0.0)
    with pytest.raises(DMPError, match=r"dt must be a finite number > 0 s, got -0\.01"):
        dmp.rollout(-DT)
    with pytest.raises(DMPError, match=r"goal_position must have shape \(3\)"):
        dmp.rollout(DT, goal_position=[0.0, 0.0])
    with pytest.raises(DMPError, match="goal_quaternion must be unit quaternions"):
        dmp.rollout(DT, goal_quaternion=[1.0, 0.1, 0.0, 0.0])
    with pytest.raises(DMPError, match=r"weights must have shape \(6, 12\)"):
        dmp.weights = np.zeros((6, 11))
    with pytest.raises(DMPError, match="position_error_gain must be a finite number >= 0"):
        dmp.begin(position_error_gain=-1.0)
    with pytest.raises(DMPError, match=r"actual_position must be finite"):
        dmp.step(dmp.begin(position_error_gain=1.0), DT, actual_position=[np.nan, 0.0, 0.0])
    with pytest.raises(DMPError, match="overlap must lie in"):
        PhaseBasis(5, overlap=1.0)


def test_weights_setter_accepts_the_flat_layout() -> None:
    dmp = random_dmp(10)
    flat = np.arange(6 * dmp.n_basis, dtype=float)
    dmp.weights = flat
    np.testing.assert_array_equal(dmp.weights, flat.reshape(6, dmp.n_basis))
    np.testing.assert_array_equal(dmp.weights.ravel(), flat)


@pytest.mark.parametrize("formulation", list(Formulation))
def test_with_weights_is_the_field_by_field_copy(formulation: Formulation) -> None:
    dmp = random_dmp(12, formulation)
    weights = np.random.default_rng(13).normal(scale=0.01, size=(6, dmp.n_basis))
    copy = CartesianDMP(
        weights,
        dmp.start_position,
        dmp.start_quaternion,
        dmp.goal_position,
        dmp.goal_quaternion,
        dmp.tau,
        alpha=dmp.alpha,
        beta=dmp.beta,
        alpha_x=dmp.alpha_x,
        formulation=dmp.formulation,
        basis_overlap=dmp.basis_overlap,
    )
    for new in (dmp.with_weights(weights), dmp.with_weights(weights.ravel())):
        assert new.header() == copy.header()
        for name in (
            "weights",
            "start_position",
            "start_quaternion",
            "goal_position",
            "goal_quaternion",
        ):
            assert getattr(new, name).tobytes() == getattr(copy, name).tobytes()
        for got, expected in zip(new.rollout(DT), copy.rollout(DT), strict=True):
            assert got.tobytes() == expected.tobytes()
    np.testing.assert_array_equal(dmp.weights, random_dmp(12, formulation).weights)
    with pytest.raises(DMPError, match=r"weights must have shape \(6, 12\) or \(72,\)"):
        dmp.with_weights(np.zeros((6, 11)))
    with pytest.raises(DMPError, match="weights must be finite"):
        dmp.with_weights(np.full((6, 12), np.nan))


# --- files ------------------------------------------------------------------------------------


@pytest.mark.parametrize("formulation", list(Formulation))
def test_save_load_round_trip(tmp_path: Path, formulation: Formulation) -> None:
    dmp = random_dmp(11, formulation)
    path = tmp_path / "grasp.npz"
    dmp.save(path)
    loaded = CartesianDMP.load(path)
    assert loaded.formulation is formulation
    assert loaded.header() == dmp.header()
    np.testing.assert_array_equal(loaded.weights, dmp.weights)
    for a, b in zip(loaded.rollout(DT), dmp.rollout(DT), strict=True):
        np.testing.assert_array_equal(a, b)
    header = json.loads(str(np.load(path)["header"]))
    assert header["kind"] == "cartesian_dmp"
    assert header["units"] == {"position": "m", "time": "s"}
    assert header["frame"] == "world" and header["quaternion_order"] == "wxyz"


def _rewrite(source: Path, target: Path, **changes: object) -> None:
    """Copy an npz file, replacing header fields (None deletes) or whole arrays."""
    arrays = dict(np.load(source))
    header = json.loads(str(arrays["header"]))
    for name, value in changes.items():
        if name in header:
            if value is None:
                del header[name]
            else:
                header[name] = value
        else:
            arrays[name] = value
    arrays["header"] = np.array(json.dumps(header))
    np.savez(target, **arrays)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"kind": "demonstration"}, "field 'kind' is 'demonstration', expected 'cartesian_dmp'"),
        ({"version": 2}, "field 'version' is 2, expected 1"),
        ({"tau": None}, "missing field 'tau'"),
        ({"frame": "base"}, "field 'frame' is 'base', expected 'world'"),
        ({"quaternion_order": "xyzw"}, "field 'quaternion_order' is 'xyzw', expected 'wxyz'"),
        ({"n_basis": 0}, "field 'n_basis' must be an integer >= 1, got 0"),
        ({"n_basis": 3.0}, r"field 'n_basis' must be an integer >= 1, got 3\.0"),
        ({"alpha": -1}, "field 'alpha' must be a finite number > 0, got -1"),
        ({"tau": float("nan")}, "field 'tau' must be a finite number > 0, got nan"),
        ({"basis_overlap": 1}, "field 'basis_overlap' must be a finite number > 0 and < 1, got 1"),
        ({"formulation": "x"}, "field 'formulation' is 'x'; accepted: hoffmann2009, ijspeert2013"),
        ({"units": {"position": "mm", "time": "s"}}, r"field 'units' must be \{'position': 'm'"),
        ({"weights": np.zeros((6, 3))}, r"array 'weights' has shape \(6, 3\)"),
        ({"goal_quaternion": np.array([2.0, 0, 0, 0])}, "goal_quaternion must be unit"),
    ],
)
def test_load_rejects_invalid_files(
    tmp_path: Path, changes: dict[str, object], message: str
) -> None:
    source, target = tmp_path / "ok.npz", tmp_path / "bad.npz"
    random_dmp(12).save(source)
    _rewrite(source, target, **changes)
    with pytest.raises(FileFormatError, match=message) as info:
        CartesianDMP.load(target)
    assert str(target) in str(info.value)


def test_load_rejects_corrupt_and_foreign_files(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04 not really a zip archive")
    with pytest.raises(FileFormatError, match=r"garbage\.npz"):
        CartesianDMP.load(garbage)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(FileFormatError, match=r"notes\.npz"):
        CartesianDMP.load(text)
    plain = tmp_path / "plain.npy"
    np.save(plain, np.zeros(3))
    with pytest.raises(FileFormatError, match="not an npz archive"):
        CartesianDMP.load(plain)
    headless = tmp_path / "headless.npz"
    np.savez(headless, weights=np.zeros((6, 3)))
    with pytest.raises(FileFormatError, match="missing array 'header'"):
        CartesianDMP.load(headless)
