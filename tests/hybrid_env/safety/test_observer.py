"""The momentum observer: a known push on the elbow is estimated within 5 % of J^T F, free
motion gives a zero estimate within noise, and the realistic robot's fine skills feel it through
a filter that quiets the encoder noise and follows a push on the hand."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv

PUSH = np.array([0.0, 50.0, 0.0])
"""The push on the elbow (N, world), applied at link 4's centre of mass."""
TIME_CONSTANTS = 10
"""How long the push lasts before the comparison, in observer time constants."""


@pytest.fixture(scope="module")
def env() -> Iterator[IiwaBlockAssemblyEnv]:
    environment = IiwaBlockAssemblyEnv(robot="iiwa14")
    yield environment
    environment.close()


def _run(env: IiwaBlockAssemblyEnv, seconds: float) -> None:
    for _ in range(round(seconds / env.model.opt.timestep)):
        env.physics_step()


def test_elbow_push_is_estimated(env: IiwaBlockAssemblyEnv) -> None:
    env.reset(seed=0)
    estimate = env.safety.estimate
    assert estimate is not None
    body = env.model.body("robot/link4").id
    _run(env, 0.2)
    env.data.xfrc_applied[body, :3] = PUSH
    gain = 100.0
    _run(env, TIME_CONSTANTS / gain)
    env.data.xfrc_applied[body] = 0.0
    jac = np.zeros((3, env.model.nv))
    mujoco.mj_jacBodyCom(env.model, env.data, jac, None, body)
    expected = jac[:, env.scene.arm_dof].T @ PUSH
    error = np.linalg.norm(estimate.tau_ext - expected) / np.linalg.norm(expected)
    assert error < 0.05
    assert env.safety.stop is None  # 50 N on the elbow stays below the collision thresholds


def test_free_motion_estimate_is_zero(env: IiwaBlockAssemblyEnv) -> None:
    env.reset(seed=1)
    estimate = env.safety.estimate
    assert estimate is not None
    peak = 0.0
    action = np.zeros(7)
    for k in range(12):
        action[:3] = np.sin(0.3 * k + np.arange(3))
        env.step(action)
        peak = max(peak, float(np.max(np.abs(estimate.tau_ext))))
    assert peak < 0.05
    assert np.linalg.norm(estimate.wrench[:3]) < 0.5


def test_ideal_robot_skills_feel_the_unfiltered_estimate(env: IiwaBlockAssemblyEnv) -> None:
    env.reset(seed=2)
    estimate = env.safety.estimate
    assert estimate is not None
    env.data.xfrc_applied[env.model.site_bodyid[env.scene.tcp_site], :3] = [0.0, 0.0, 10.0]
    _run(env, 0.05)
    env.data.xfrc_applied[:] = 0.0
    assert not estimate.filtered
    np.testing.assert_array_equal(estimate.filtered_wrench, estimate.wrench)
    assert estimate.wrench[2] > 5.0


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_realistic_robot_contact_sense_filter(robot: str) -> None:
    """The encoder noise makes the raw estimate several newtons at rest; the 20 ms filter the
    skills read leaves a fraction of a newton and follows a 10 N push on the hand within 2 %."""
    env = IiwaBlockAssemblyEnv(robot=robot, robot_model="realistic")
    try:
        env.reset(seed=3)
        estimate = env.safety.estimate
        assert estimate is not None and estimate.filtered
        _run(env, 0.3)
        raw, felt = [], []
        for _ in range(1000):
            env.physics_step()
            raw.append(estimate.wrench[2])
            felt.append(estimate.filtered_wrench[2])
        assert np.std(raw) > 1.5  # 2.5-2.8 N measured
        assert np.std(felt) < 0.3  # 0.14-0.15 N measured
        baseline = float(np.mean(felt[-200:]))
        env.data.xfrc_applied[env.model.site_bodyid[env.scene.tcp_site], :3] = [0.0, 0.0, 10.0]
        pushed = []
        for _ in range(200):
            env.physics_step()
            pushed.append(estimate.filtered_wrench[2] - baseline)
        assert 2.0 < pushed[19] < 5.0  # the filter's lag: 3.2-3.4 N after 20 ms
        assert abs(np.mean(pushed[-50:]) - 10.0) < 0.2
        assert env.safety.stop is None
    finally:
        env.close()
