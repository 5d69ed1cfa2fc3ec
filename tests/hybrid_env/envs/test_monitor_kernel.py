"""The simulation monitor's compiled per-step work against numpy: the peak robot contact forces
per category of a grasp with many contacts, the audit against the safety limits (joint speed ÷
limit, stretches of robot–environment force above 150 N), MuJoCo's bad-state warnings, torque
saturation."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.monitor_kernel import monitor_kernels
from hybrid_env.envs.oracle import ScriptedOracle
from hybrid_env.scene.contacts import ContactCategories

BAD_STATE = np.array(
    [
        int(mujoco.mjtWarning.mjWARN_BADQACC),
        int(mujoco.mjtWarning.mjWARN_BADQPOS),
        int(mujoco.mjtWarning.mjWARN_BADQVEL),
    ]
)


def test_peak_forces_and_audit_equal_numpy_over_a_grasp() -> None:
    """Every physics step of the oracle's reach and grasp: the monitor's peaks (the kernel's)
    are numpy's exactly, per env step and accumulated, with robot-block contacts in many of
    the steps; its largest joint speed ÷ limit is numpy's running maximum, on the joint where
    numpy finds it."""
    env = gym.make("hybrid_env/IiwaBlockAssembly-v0", block_seed=1, safety="off").unwrapped
    env.reset(seed=5)
    oracle = ScriptedOracle(env)
    categories = ContactCategories(env.scene)
    monitor = env._monitor
    kernel_after_substep = monitor.after_substep
    step, episode = np.zeros(4), np.zeros(4)
    limits = env.scene.robot.limits.velocity
    speed = np.zeros(7)
    touched = []

    def after_substep() -> None:
        kernel_after_substep()
        peaks = categories.peak_forces(env.data)
        np.maximum(step, peaks, out=step)
        np.maximum(episode, peaks, out=episode)
        assert np.array_equal(monitor.step_peaks, step)
        assert np.array_equal(monitor.episode_peaks, episode)
        np.maximum(speed, np.abs(env.data.qvel[env.scene.arm_dof]) / limits, out=speed)
        assert np.array_equal(monitor.speed_ratio, speed)
        touched.append(peaks[1] > 0.0)

    monitor.after_substep = after_substep  # type: ignore[method-assign]
    for _ in range(240):
        step[:] = 0.0
        env.step(oracle.act())
    assert len(touched) == 240 * env.n_substeps
    assert sum(touched) >= 500, sum(touched)
    assert not monitor.unstable
    audit = env.limit_audit
    assert audit.peak_speed_ratio == speed.max() and audit.speed_joint == np.argmax(speed) + 1
    assert audit.peak_speed_ratio > 0.5, "the reach turns joints at speed (safety off: unbounded)"
    assert audit.environment_over_limit == 0.0, "a grasp presses nothing above 150 N"
    env.reset(seed=6)
    assert env.limit_audit.peak_speed_ratio == 0.0, "a reset forgets the audit"
    env.close()


def _contacts(environment: float) -> tuple[np.ndarray, ...]:
    """One robot–environment contact of ``environment`` N and one robot–block contact of
    300 N (a hard grip, never audited), as MuJoCo's arrays: geom pairs, efc addresses, forces,
    robot flags, categories."""
    geom = np.array([[0, 1], [1, 2]], dtype=np.int32)
    address = np.array([0, 1], dtype=np.int32)
    force = np.array([environment, 300.0])
    return geom, address, force, np.array([False, True, False]), np.array([0, 3, 1])


def test_the_audit_times_stretches_above_150_n_and_keeps_the_longest() -> None:
    """1 ms steps of robot–environment force: 200 N for 4 steps, 120 N, 151 N for 12 steps,
    150 N (not above), 400 N for 2: the longest stretch is 12 ms, the current one 2 ms; a
    300 N grip on a block never counts. Joint speeds: the largest |q̇| / limit per joint."""
    substep_facts, _ = monitor_kernels()
    warnings = np.zeros(8, dtype=np.int32)
    step, episode = np.zeros(4), np.zeros(4)
    qvel = np.array([0.0, 1.0, -3.0])
    dof = np.array([1, 2], dtype=np.int64)
    limit = np.array([2.0, 2.5])
    ratio = np.zeros(2)
    stretch = np.array([0.001, 150.0, 0.0, 0.0])
    forces = [200.0] * 4 + [120.0] + [151.0] * 12 + [150.0] + [400.0] * 2
    for force in forces:
        audit = (qvel, dof, limit, ratio, stretch)
        substep_facts(warnings, BAD_STATE, *_contacts(force), step, episode, *audit)
    assert stretch[2] == pytest.approx(0.002) and stretch[3] == pytest.approx(0.012)
    assert ratio.tolist() == [0.5, 1.2]
    assert episode.tolist() == [400.0, 300.0, 0.0, 0.0]


def test_bad_state_warnings_and_nan_forces() -> None:
    substep_facts, _ = monitor_kernels()
    warnings = np.zeros(8, dtype=np.int32)
    geom = np.array([[0, 1], [2, 3], [3, 4]], dtype=np.int32)
    address = np.array([0, -1, 2], dtype=np.int32)
    force = np.array([-12.5, 1.0, 40.0, 2.0])
    robot = np.array([False, True, False, True, False])
    category = np.array([0, 3, 1, 3, 2])
    step, episode = np.zeros(4), np.array([0.0, 0.0, 50.0, 0.0])
    audit = (np.zeros(2), np.array([0], dtype=np.int64), np.ones(1), np.zeros(1), np.zeros(4))
    contacts = (geom, address, force, robot, category)
    assert not substep_facts(warnings, BAD_STATE, *contacts, step, episode, *audit)
    # contact 0: robot geom 1 on geom 0 (environment), 12.5 N; contact 1 excluded (address -1);
    # contact 2: robot geom 3 on geom 4 (person), 40 N, below the episode's 50 N
    assert step.tolist() == [12.5, 0.0, 40.0, 0.0]
    assert episode.tolist() == [12.5, 0.0, 50.0, 0.0]
    for index in BAD_STATE:
        warnings[:] = 0
        warnings[index] = 1
        assert substep_facts(warnings, BAD_STATE, *contacts, step, episode, *audit)
    force[0] = np.nan
    substep_facts(warnings, BAD_STATE, *contacts, step, episode, *audit)
    assert np.isnan(step[0]) and np.isnan(episode[0])
    force[0] = 99.0
    substep_facts(warnings, BAD_STATE, *contacts, step, episode, *audit)
    assert np.isnan(step[0]), "a NaN peak stays NaN, as with numpy.maximum"


def test_torque_reached() -> None:
    _, torque_reached = monitor_kernels()
    limit = np.array([320.0, 320.0, 176.0])
    assert not torque_reached(np.array([319.9, -319.9, 175.0]), limit)
    assert torque_reached(np.array([0.0, -320.0, 0.0]), limit)
    assert torque_reached(np.array([0.0, 0.0, 176.0]), limit)
    assert not torque_reached(np.array([np.nan, 0.0, 0.0]), limit)
