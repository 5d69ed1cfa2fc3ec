"""The momentum observer: a known push on the elbow is estimated within 5 % of J^T F, free
motion gives a zero estimate within noise."""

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
