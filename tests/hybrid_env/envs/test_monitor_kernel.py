"""The simulation monitor's compiled per-step work against numpy: the peak robot contact forces
per category of a grasp with many contacts, MuJoCo's bad-state warnings, torque saturation."""

from __future__ import annotations

import gymnasium as gym
import mujoco
import numpy as np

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


def test_peak_forces_equal_numpy_over_a_grasp() -> None:
    """Every physics step of the oracle's reach and grasp: the monitor's peaks (the kernel's)
    are numpy's exactly, per env step and accumulated, with robot-block contacts in many of
    the steps."""
    env = gym.make("hybrid_env/IiwaBlockAssembly-v0", block_seed=1, safety="off").unwrapped
    env.reset(seed=5)
    oracle = ScriptedOracle(env)
    categories = ContactCategories(env.scene)
    monitor = env._monitor
    kernel_after_substep = monitor.after_substep
    step, episode = np.zeros(4), np.zeros(4)
    touched = []

    def after_substep() -> None:
        kernel_after_substep()
        peaks = categories.peak_forces(env.data)
        np.maximum(step, peaks, out=step)
        np.maximum(episode, peaks, out=episode)
        assert np.array_equal(monitor.step_peaks, step)
        assert np.array_equal(monitor.episode_peaks, episode)
        touched.append(peaks[1] > 0.0)

    monitor.after_substep = after_substep  # type: ignore[method-assign]
    for _ in range(240):
        step[:] = 0.0
        env.step(oracle.act())
    assert len(touched) == 240 * env.n_substeps
    assert sum(touched) >= 500, sum(touched)
    assert not monitor.unstable
    env.close()


def test_bad_state_warnings_and_nan_forces() -> None:
    substep_facts, _ = monitor_kernels()
    warnings = np.zeros(8, dtype=np.int32)
    geom = np.array([[0, 1], [2, 3], [3, 4]], dtype=np.int32)
    address = np.array([0, -1, 2], dtype=np.int32)
    force = np.array([-12.5, 1.0, 40.0, 2.0])
    robot = np.array([False, True, False, True, False])
    category = np.array([0, 3, 1, 3, 2])
    step, episode = np.zeros(4), np.array([0.0, 0.0, 50.0, 0.0])
    contacts = (geom, address, force, robot, category)
    assert not substep_facts(warnings, BAD_STATE, *contacts, step, episode)
    # contact 0: robot geom 1 on geom 0 (environment), 12.5 N; contact 1 excluded (address -1);
    # contact 2: robot geom 3 on geom 4 (person), 40 N, below the episode's 50 N
    assert step.tolist() == [12.5, 0.0, 40.0, 0.0]
    assert episode.tolist() == [12.5, 0.0, 50.0, 0.0]
    for index in BAD_STATE:
        warnings[:] = 0
        warnings[index] = 1
        assert substep_facts(warnings, BAD_STATE, *contacts, step, episode)
    force[0] = np.nan
    substep_facts(warnings, BAD_STATE, *contacts, step, episode)
    assert np.isnan(step[0]) and np.isnan(episode[0])
    force[0] = 99.0
    substep_facts(warnings, BAD_STATE, *contacts, step, episode)
    assert np.isnan(step[0]), "a NaN peak stays NaN, as with numpy.maximum"


def test_torque_reached() -> None:
    _, torque_reached = monitor_kernels()
    limit = np.array([320.0, 320.0, 176.0])
    assert not torque_reached(np.array([319.9, -319.9, 175.0]), limit)
    assert torque_reached(np.array([0.0, -320.0, 0.0]), limit)
    assert torque_reached(np.array([0.0, 0.0, 176.0]), limit)
    assert not torque_reached(np.array([np.nan, 0.0, 0.0]), limit)
