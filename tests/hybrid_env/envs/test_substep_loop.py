"""The compiled loop over an env step's physics steps (:mod:`hybrid_env.envs.substeps`) against
the env's per-step hooks: the same seeded actions through both give the same simulation state,
observations, rewards and infos to the last bit, on both robots, over random actions, a scripted
grasp with robot-block contacts, safety stops (the rest of the step brakes through the hooks),
an unstable simulation and a DMP that steps the physics itself at 1 kHz; it applies to the
default env only."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.envs.oracle import ScriptedOracle
from hybrid_env.envs.substep_kernel import substep_kernel
from hybrid_env.fine import DMPFollower, tcp_pose
from hybrid_env.resources import config_path
from hybrid_env.scene import TABLE_TOP
from skills.dmp import CartesianDMP

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
REPO = Path(__file__).resolve().parents[3]
PROBE = (
    "import json\n"
    "from hybrid_env.envs.substep_kernel import substep_kernel\n"
    "stats = substep_kernel().stats\n"
    "print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]))\n"
)
SATURATION_SCALE = {"iiwa14": 0.2, "iiwa7": 0.4}
"""The share of the torque limits at which the first test's monitors count a saturation."""


def assert_equal(hooks: Any, compiled: Any, where: str) -> None:
    """Equal to the last bit (NaN equal to NaN), recursively through dicts and sequences."""
    if isinstance(hooks, dict):
        assert hooks.keys() == compiled.keys(), where
        for key in hooks:
            assert_equal(hooks[key], compiled[key], f"{where}[{key!r}]")
    elif isinstance(hooks, tuple | list):
        assert len(hooks) == len(compiled), where
        for k, (one, other) in enumerate(zip(hooks, compiled, strict=True)):
            assert_equal(one, other, f"{where}[{k}]")
    elif isinstance(hooks, np.ndarray | float | np.floating):
        assert np.array_equal(hooks, compiled, equal_nan=True), where
    else:
        assert hooks == compiled, where


def make_pair(**kwargs: Any) -> tuple[IiwaBlockAssemblyEnv, IiwaBlockAssemblyEnv]:
    """An env stepping through its hooks (one replaced on the instance by itself, which keeps
    the compiled loop out) and one running the compiled loop."""
    hooks, compiled = (gym.make(ENV_ID, **kwargs).unwrapped for _ in range(2))
    hooks.after_substep = hooks.after_substep  # type: ignore[method-assign]
    return hooks, compiled


def state(env: IiwaBlockAssemblyEnv) -> dict[str, Any]:
    """What the two envs must agree on besides what a step returns."""
    data = env.data
    estimate = env.safety.estimate
    return {
        "time": data.time,
        "qpos": data.qpos.copy(),
        "qvel": data.qvel.copy(),
        "ctrl": data.ctrl.copy(),
        "qacc_warmstart": data.qacc_warmstart.copy(),
        "last_torque": env.controller.last_torque.copy(),
        "error": env.controller.error,
        "sensed": (env.loop.sensed.q.copy(), env.loop.sensed.qd.copy()),
        "sensed_torque": env.loop.sensed.torque.copy(),
        "tau_ext": None if estimate is None else estimate.tau_ext.copy(),
        "stop": env.safety.stop,
        "saturated": env._monitor.saturated,
        "peaks": env.peak_forces,
        "audit": env.limit_audit,
        "unstable": env.sim_unstable,
    }


def step_pair(
    envs: tuple[IiwaBlockAssemblyEnv, IiwaBlockAssemblyEnv], action: np.ndarray, where: str
) -> tuple[Any, ...]:
    """One step of both with the same action, compared; returns the hooks env's result."""
    assert not envs[0]._substeps._applies() and envs[1]._substeps._applies(), where
    results = [env.step(action.copy()) for env in envs]
    assert_equal(results[0], results[1], where)
    assert_equal(state(envs[0]), state(envs[1]), where)
    return results[0]


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
@pytest.mark.parametrize("impedance_mode", ["fixed", "variable"])
def test_random_and_extreme_actions_and_safety_stops(robot: str, impedance_mode: str) -> None:
    """Random actions, then extreme ones until the safety controller stops the robot (the rest
    of that step brakes through the hooks), then new episodes: 300 steps, every one equal, with
    saturated torques (against a lowered threshold) in some."""
    envs = make_pair(robot=robot, impedance_mode=impedance_mode)
    assert envs[1]._substeps.compiled
    for env in envs:  # the monitor's saturation threshold lowered: some flags to compare
        env._monitor._torque_limit *= SATURATION_SCALE[robot]
    rng = np.random.default_rng(11)
    seed = 3
    assert_equal(envs[0].reset(seed=seed), envs[1].reset(seed=seed), "reset")
    stops, saturated, in_episode = [], 0, 0
    for step in range(300):
        extreme = in_episode >= 30
        size = envs[0].action_space.shape[0]
        action = rng.choice([-1.0, 1.0], size) if extreme else rng.uniform(-0.5, 0.5, size)
        _, _, terminated, truncated, info = step_pair(envs, action, f"step {step}")
        saturated += info["controller_saturated"]
        in_episode += 1
        if terminated or truncated:
            stops.append(info["safety_stop"])
            assert not envs[1]._substeps._applies(), "a stopped robot brakes through the hooks"
            seed += 1
            assert_equal(envs[0].reset(seed=seed), envs[1].reset(seed=seed), f"reset {seed}")
            in_episode = 0
    assert len(stops) >= 2 and all(stops), stops
    assert 0 < saturated < 300, saturated
    for env in envs:
        env.close()


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_scripted_grasp_with_contacts(robot: str) -> None:
    """The scripted oracle's reach and grasp: robot-block contacts in many steps, the peak
    forces per step and per episode equal."""
    envs = make_pair(robot=robot, block_seed=1, safety="off")
    assert_equal(envs[0].reset(seed=5), envs[1].reset(seed=5), "reset")
    oracle = ScriptedOracle(envs[0])
    touching = 0
    for step in range(240):
        info = step_pair(envs, oracle.act(), f"step {step}")[4]
        touching += info["peak_force_block"] > 0.0
    assert touching >= 20, touching
    for env in envs:
        env.close()


def test_unstable_simulation_truncates_alike() -> None:
    """A block thrown at 1e11 m/s: MuJoCo's bad-velocity warning, the monitor's instability,
    a truncated step with the last finite observation, in both."""
    envs = make_pair()
    assert_equal(envs[0].reset(seed=2), envs[1].reset(seed=2), "reset")
    action = np.zeros(7)
    for step in range(5):
        step_pair(envs, action, f"step {step}")
    for env in envs:
        dof = env.model.jnt_dofadr[env.model.body_jntadr[env.scene.block_bodies[0]]]
        env.data.qvel[dof] = 1e11
    _, _, terminated, truncated, info = step_pair(envs, action, "unstable step")
    assert truncated and not terminated and info["sim_unstable"]
    for env in envs:
        env.close()


def test_compiled_loop_only_where_exact() -> None:
    """The compiled loop runs for the default env and not where a hook is replaced, the robot
    is realistic or the controller is numpy's (a stopped robot: the first test)."""
    calls: list[int] = []

    def counting(env: IiwaBlockAssemblyEnv) -> None:
        physics_step = env.physics_step

        def step() -> None:
            calls.append(1)
            physics_step()

        env.physics_step = step  # type: ignore[method-assign]

    default = gym.make(ENV_ID).unwrapped
    default.reset(seed=0)
    assert default._substeps._applies()
    default.after_substep = default.after_substep  # type: ignore[method-assign]
    assert not default._substeps._applies()
    for kwargs in ({"robot_model": "realistic"}, {"controller_implementation": "numpy"}):
        env = gym.make(ENV_ID, **kwargs).unwrapped
        env.reset(seed=0)
        assert not env._substeps._applies(), kwargs
        env.close()
    env = gym.make(ENV_ID).unwrapped
    env.reset(seed=0)
    counting(env)
    env.step(np.zeros(7))
    assert len(calls) == env.n_substeps, "a replaced physics_step runs at every physics step"
    default.close()
    env.close()


def test_a_second_process_loads_the_loop_from_the_cache() -> None:
    """The loop calls libmujoco by symbol name, which keeps its machine code cacheable."""
    stats = substep_kernel().stats
    assert sum(stats.cache_hits.values()) + sum(stats.cache_misses.values()) == 1
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    result = subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, check=True
    )
    assert json.loads(result.stdout.strip().splitlines()[-1]) == [1, 0], result.stderr


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_a_skill_at_1_khz_steps_alike(robot: str) -> None:
    """A DMP that drives the reference at every physics step (``physics_step``, one step per
    compiled call) 45 cm down in 1 s to a goal below the table top: a safety stop on joint 6's
    speed in a compiled step, braking through the hooks, contact, the reference guard holding
    the reference back until the skill fails; the same state at every step as through the
    hooks, and the same outcome."""
    envs = make_pair(robot=robot, block_seed=1)
    assert_equal(envs[0].reset(seed=4), envs[1].reset(seed=4), "reset")
    dmp = CartesianDMP.load(config_path("dmps", robot, "grasp.npz"))
    start, _ = tcp_pose(envs[0])
    goal = np.array([start[0] + 0.03, start[1] - 0.02, TABLE_TOP - 0.02])
    followers = [DMPFollower(env, dmp, goal, dmp.goal_quaternion, tau=1.0) for env in envs]
    compiled = 0
    for step in range(3100):
        assert not envs[0]._substeps._applies(), step
        compiled += envs[1]._substeps._applies()
        outcomes = [follower.step(1) for follower in followers]
        assert_equal(state(envs[0]), state(envs[1]), f"step {step}")
        if outcomes[0] is not None:
            break
    outcomes = [asdict(follower.outcome) for follower in followers if follower.outcome]
    assert len(outcomes) == 2 and not outcomes[0]["success"], outcomes
    assert_equal(outcomes[0], outcomes[1], "outcome")
    assert envs[0].peak_forces["peak_force_environment"] > 5.0, envs[0].peak_forces
    assert "reference guard" in outcomes[0]["reason"], outcomes[0]["reason"]
    assert "axis velocity monitoring" in str(envs[1].safety.reason), envs[1].safety.reason
    assert 500 <= compiled < step, (compiled, step)
    for env in envs:
        env.close()
