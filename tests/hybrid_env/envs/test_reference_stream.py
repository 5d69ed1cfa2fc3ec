"""The low-level env's physics steps along a sampled reference (``follow_reference``): the same
simulation to the bit as setting each sample and stepping, controller, guard and safety
controller left as those calls leave them; a reach along its planned path the same streamed as
step by step; samples the guard holds back, bad samples and bad records left to the caller."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.collision import WorkCellChecker
from hybrid_env.control.errors import TargetError
from hybrid_env.control.reference_stream import ReferenceStream
from hybrid_env.envs.assembly import IiwaBlockAssemblyEnv
from hybrid_env.fine import tcp_pose
from hybrid_env.reach import follow_trajectory
from hybrid_env.robot import ARM_JOINTS
from hybrid_env.scene import HOME_Q
from hybrid_env.teaching.recording import start_at
from skills.configurations import ConfigurationStore
from skills.planning import JointSpacePlanner, PlannerSettings

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
REPO = Path(__file__).resolve().parents[3]
PROBE = (
    "import json\n"
    "from hybrid_env.envs.stream_kernel import stream_kernel\n"
    "stats = stream_kernel().stats\n"
    "print(json.dumps([sum(stats.cache_hits.values()), sum(stats.cache_misses.values())]))\n"
)
STEPS = 240
MOVE = np.array([0.03, -0.02, 0.02])
"""The stream's straight TCP move (m, world) over :data:`STEPS` ms."""
STIFFER = [1000.0, 1000.0, 900.0, 70.0, 70.0, 60.0]
"""New stiffness targets (N/m, N·m/rad) that the gain filters approach during a stream."""


def make(**kwargs: Any) -> IiwaBlockAssemblyEnv:
    env = gym.make(ENV_ID, **kwargs).unwrapped
    assert isinstance(env, IiwaBlockAssemblyEnv)
    env.reset(seed=4)
    return env


def straight_stream(
    env: IiwaBlockAssemblyEnv, move: np.ndarray = MOVE, turn: float = 0.15
) -> ReferenceStream:
    """A straight move by ``move`` (m) with a turn about world z (rad) in :data:`STEPS` ms,
    from the TCP pose now."""
    position, quaternion = tcp_pose(env)
    share = np.linspace(0.0, 1.0, STEPS)[:, None]
    half = 0.5 * turn * share[:, 0]
    about_z = np.stack([np.cos(half), 0 * half, 0 * half, np.sin(half)], axis=1)
    w, x, y, z = quaternion
    quats = np.stack(
        [
            about_z[:, 0] * w - about_z[:, 3] * z,
            about_z[:, 0] * x - about_z[:, 3] * y,
            about_z[:, 0] * y + about_z[:, 3] * x,
            about_z[:, 0] * z + about_z[:, 3] * w,
        ],
        axis=1,
    )
    twists = np.zeros((STEPS, 6))
    twists[:, :3] = move / (STEPS * env.model.opt.timestep)
    twists[:, 5] = turn / (STEPS * env.model.opt.timestep)
    nullspace = np.repeat(env.data.qpos[env.scene.arm_qpos][None], STEPS, axis=0)
    return ReferenceStream(position + share * move, quats, twists, nullspace)


def step_by_step(env: IiwaBlockAssemblyEnv, stream: ReferenceStream, k: int) -> None:
    """What a skill does at each step without a stream."""
    env.set_reference(stream.positions[k], stream.quaternions[k], stream.twists[k])
    env.controller.set_nullspace(configuration=stream.nullspace[k])
    env.physics_step()


def follow_in_blocks(env: IiwaBlockAssemblyEnv, stream: ReferenceStream, block: int) -> int:
    """Follow the whole stream in blocks of ``block`` steps, a sample the stream leaves set
    step by step; returns how many samples were left."""
    q, qd = np.empty((len(stream), 7)), np.empty((len(stream), 7))
    k = left = 0
    while k < len(stream):
        rows = slice(k, min(k + block, len(stream)))
        done = env.follow_reference(stream, k, (q[rows], qd[rows]))
        if not done:
            step_by_step(env, stream, k)
            done, left = 1, left + 1
        k += done
    return left


def assert_same_state(one: IiwaBlockAssemblyEnv, other: IiwaBlockAssemblyEnv) -> None:
    """The simulation, the controller, the guard and the safety controller alike, bit for bit."""
    for name in ("qpos", "qvel", "ctrl", "qacc_warmstart", "act"):
        assert np.array_equal(getattr(one.data, name), getattr(other.data, name)), name
    assert one.data.time == other.data.time
    for name in ("stiffness", "position", "twist", "nullspace_configuration", "quaternion"):
        assert np.array_equal(one.controller.target(name), other.controller.target(name)), name
        assert np.array_equal(one.controller.current(name), other.controller.current(name)), name
    assert one.controller.last_torque.tolist() == other.controller.last_torque.tolist()
    for name in ("limiting", "limited_for", "exceeded"):
        assert getattr(one.guard, name) == getattr(other.guard, name), name
    assert np.array_equal(one.guard.pressing_wrench, other.guard.pressing_wrench)
    assert one.safety.reason == other.safety.reason
    assert one.peak_forces == other.peak_forces
    assert one.limit_audit == other.limit_audit


@pytest.mark.parametrize("robot", ["iiwa14", "iiwa7"])
def test_following_a_stream_is_setting_each_sample_and_stepping(robot: str) -> None:
    """A 15 cm/s move with a turn while the stiffness moves to new targets (the gain filters
    run in the compiled steps), in blocks of 10 and of 37 steps, against the calls."""
    envs = [make(robot=robot) for _ in range(3)]
    stream = straight_stream(envs[0])
    for env in envs:
        env.controller.set_stiffness(STIFFER)
    for k in range(STEPS):
        step_by_step(envs[0], stream, k)
    assert follow_in_blocks(envs[1], stream, 10) == 0
    assert follow_in_blocks(envs[2], stream, 37) == 0
    moved = tcp_pose(envs[0])[0] - stream.positions[0]
    assert np.linalg.norm(moved - MOVE) < 0.01, "the TCP followed the stream"
    assert envs[0].controller.current("stiffness").tolist() != [800.0] * 3 + [60.0] * 3
    for env in envs[1:]:
        assert_same_state(envs[0], env)
    for env in envs:
        env.close()


def test_a_safety_stop_in_a_stream_ends_it_after_that_step() -> None:
    """A 6 cm move with a turn of 0.3 rad in 240 ms at a higher stiffness drives joint 4 past
    its speed monitor's limit at 190 ms: the stream stops after that step, the braking runs
    step by step (the stream runs nothing while the robot is stopped), all as the calls do."""
    envs = [make(), make()]
    stream = straight_stream(envs[0], np.array([0.06, -0.05, 0.04]), 0.3)
    for env in envs:
        env.controller.set_stiffness([1200.0, 1200.0, 900.0, 80.0, 80.0, 60.0])
    for k in range(STEPS):
        step_by_step(envs[0], stream, k)
    assert follow_in_blocks(envs[1], stream, 10) == 50
    assert "axis velocity monitoring): joint4" in str(envs[1].safety.reason)
    assert_same_state(*envs)
    for env in envs:
        env.close()


def test_the_records_are_the_joints_after_each_step() -> None:
    env, other = make(), make()
    stream = straight_stream(env)
    q, qd = np.empty((25, 7)), np.empty((25, 7))
    assert env.follow_reference(stream, 0, (q, qd)) == 25
    for k in range(25):
        step_by_step(other, stream, k)
        assert np.array_equal(q[k], other.data.qpos[other.scene.arm_qpos])
        assert np.array_equal(qd[k], other.data.qvel[other.scene.arm_dof])
    env.close()
    other.close()


def test_a_sample_the_guard_holds_back_is_left_to_set_reference() -> None:
    """Sample 12 jumps 30 cm ahead of the TCP: the stream runs 12 steps and stops; setting
    that sample through the guard holds it back (the guard's lead limit is 5 cm)."""
    env, other = make(), make()
    stream = straight_stream(env)
    stream.positions[12:] += np.array([0.3, 0.0, 0.0])
    q, qd = np.empty((40, 7)), np.empty((40, 7))
    assert env.follow_reference(stream, 0, (q, qd)) == 12
    assert not env.guard.limiting
    for k in range(12):
        step_by_step(other, stream, k)
    assert_same_state(env, other)
    assert env.follow_reference(stream, 12, (q, qd)) == 0, "the held sample stops at once"
    env.set_reference(stream.positions[12], stream.quaternions[12], stream.twists[12])
    assert [limit.constraint for limit in env.guard.limitations] == ["lead"]
    env.close()
    other.close()


@pytest.mark.parametrize(
    ("array", "value"),
    [("positions", np.nan), ("quaternions", np.inf), ("twists", np.nan), ("nullspace", np.nan)],
)
def test_a_sample_that_is_not_a_finite_pose_is_left_to_the_guard(array: str, value: float) -> None:
    env = make()
    stream = straight_stream(env)
    getattr(stream, array)[7, 1] = value
    q, qd = np.empty((20, 7)), np.empty((20, 7))
    assert env.follow_reference(stream, 0, (q, qd)) == 7
    with pytest.raises(TargetError, match="finite"):
        env.set_reference(stream.positions[7], stream.quaternions[7], stream.twists[7])
        env.controller.set_nullspace(configuration=stream.nullspace[7])
    env.close()


def test_bad_streams_and_records_are_refused_with_what_is_accepted() -> None:
    env = make()
    stream = straight_stream(env)
    with pytest.raises(TargetError, match=r"quaternions must have shape \(T, 4\)"):
        ReferenceStream(
            stream.positions, stream.quaternions[:, :3], stream.twists, stream.nullspace
        )
    with pytest.raises(TargetError, match="twists has 239 samples, the positions 240"):
        ReferenceStream(stream.positions, stream.quaternions, stream.twists[1:], stream.nullspace)
    q, qd = np.empty((20, 7)), np.empty((20, 7))
    with pytest.raises(TargetError, match="samples 230 to 249 are not all in the stream of 240"):
        env.follow_reference(stream, 230, (q, qd))
    with pytest.raises(TargetError, match=r"must be an integer index, got 2\.0"):
        env.follow_reference(stream, 2.0, (q, qd))  # type: ignore[arg-type]
    with pytest.raises(TargetError, match=r"C-contiguous float64 array of shape \(20, 7\)"):
        env.follow_reference(stream, 0, (q, qd[:, ::2]))
    with pytest.raises(TargetError, match="C-contiguous float64"):
        env.follow_reference(stream, 0, (q.astype(np.float32), qd))
    six = ReferenceStream(
        stream.positions, stream.quaternions, stream.twists, stream.nullspace[:, :6]
    )
    with pytest.raises(TargetError, match="have 6 joints, the arm 7"):
        env.follow_reference(six, 0, (q, qd))
    assert env.data.time == 0.0, "nothing ran"
    env.close()


def test_where_the_compiled_loop_does_not_apply_nothing_runs() -> None:
    """A realistic robot (its drive in the loop), and a ``set_reference`` replaced on the
    instance (the stream would bypass it)."""
    realistic, replaced = make(robot_model="realistic"), make()
    replaced.set_reference = replaced.set_reference  # type: ignore[method-assign]
    for env in (realistic, replaced):
        stream = straight_stream(env)
        q, qd = np.empty((20, 7)), np.empty((20, 7))
        assert env.follow_reference(stream, 0, (q, qd)) == 0
        assert env.data.time == 0.0
        env.close()


def test_a_streamed_reach_is_the_step_by_step_reach() -> None:
    """A planned reach from home to the stored grasp configuration, followed with streams (the
    default), with ``follow_reference`` replaced by one that runs nothing, and with a
    ``physics_step`` replaced on the instance (a recording: it runs at every step)."""
    envs = [make(), make(), make()]
    limits = envs[0].scene.robot.limits
    store = ConfigurationStore(
        REPO / "configs" / "configurations" / "iiwa14.yaml",
        "iiwa14",
        ARM_JOINTS,
        limits.lower,
        limits.upper,
    )
    planner = JointSpacePlanner(
        limits.lower,
        limits.upper,
        limits.velocity,
        WorkCellChecker(envs[0].scene),
        PlannerSettings(time_limit=1.0),
    )
    result = planner.plan(HOME_Q, store.get("grasp"))
    planner.close()
    assert result.trajectory is not None, result.reason
    envs[1].follow_reference = lambda *_: 0  # type: ignore[method-assign]
    recorded: list[float] = []
    step = envs[2].physics_step

    def recording() -> None:
        step()
        recorded.append(float(envs[2].data.time))

    envs[2].physics_step = recording  # type: ignore[method-assign]
    outcomes = []
    for env in envs:
        start_at(env, HOME_Q)
        outcomes.append(follow_trajectory(env, result.trajectory))
    streamed = outcomes[0]
    assert streamed.success, streamed.reason
    for stepped, env in zip(outcomes[1:], envs[1:], strict=True):
        assert streamed.reason == stepped.reason
        assert streamed.duration == stepped.duration
        assert np.array_equal(streamed.joint_path, stepped.joint_path)
        assert streamed.peak_velocity_ratio == stepped.peak_velocity_ratio
        assert_same_state(envs[0], env)
    assert len(recorded) == len(streamed.joint_path), "the recording saw every step"
    for env in envs:
        env.close()


def test_a_second_process_loads_the_stream_kernel_from_the_cache() -> None:
    env = make()
    stream = straight_stream(env)
    assert env.follow_reference(stream, 0, (np.empty((3, 7)), np.empty((3, 7)))) == 3
    env.close()
    environ = {**os.environ, "PYTHONPATH": str(REPO)}
    result = subprocess.run(
        [sys.executable, "-c", PROBE], env=environ, capture_output=True, text=True, check=True
    )
    assert json.loads(result.stdout.strip().splitlines()[-1]) == [1, 0], result.stderr
