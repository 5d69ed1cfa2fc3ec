"""The low-level env with the compiled impedance controller and safety monitoring (the default)
against the numpy reference implementations: seeded episodes give the same observations, rewards
and infos to 1e-9 (random actions in both impedance modes, episodes ending in a safety stop) and
to 1e-6 through a scripted grasp with contacts."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import hybrid_env  # noqa: F401  (registers the env ids)
from hybrid_env.envs.arguments import EnvSpecError
from hybrid_env.envs.oracle import ScriptedOracle

ENV_ID = "hybrid_env/IiwaBlockAssembly-v0"
TOLERANCE = 1e-9
CONTACT_TOLERANCE = 1e-6
"""Tolerance through a grasp: the two laws' last-bit rounding differences (1e-12) grow in
contact-rich stretches (the gripper's pads are stiff: a 2 ms contact time constant), to
2.7e-8 by step 201 of the scripted pick; a wrong term would differ by millimetres."""


def assert_same(reference: Any, compiled: Any, where: str, tolerance: float = TOLERANCE) -> None:
    """Numbers and arrays within ``tolerance`` (absolute, or relative above 1), the rest
    equal, recursively through dicts."""
    if isinstance(reference, dict):
        assert reference.keys() == compiled.keys(), where
        for key in reference:
            assert_same(reference[key], compiled[key], f"{where}[{key!r}]", tolerance)
    elif isinstance(reference, tuple | list):
        assert len(reference) == len(compiled), where
        for k, (ref, got) in enumerate(zip(reference, compiled, strict=True)):
            assert_same(ref, got, f"{where}[{k}]", tolerance)
    elif isinstance(reference, np.ndarray | float | np.floating) and np.issubdtype(
        np.asarray(reference).dtype, np.floating
    ):
        ref, got = np.asarray(reference, dtype=float), np.asarray(compiled, dtype=float)
        gap = np.abs(ref - got) / np.maximum(1.0, np.abs(ref))
        assert gap.max(initial=0.0) <= tolerance, f"{where}: gap {gap.max():.3g}"
    else:
        assert np.array_equal(reference, compiled), where


def run_pair(
    steps: int, policy: str, scale: float = 0.5, tolerance: float = TOLERANCE, **kwargs: Any
) -> tuple[int, int]:
    """Step a numpy-controller env and a compiled-controller env side by side, their results
    within ``tolerance``; returns the number of steps compared and how many of them had the
    robot touching the block."""
    envs = [
        gym.make(ENV_ID, controller_implementation=name, **kwargs).unwrapped
        for name in ("numpy", "compiled")
    ]
    assert envs[0].controller.implementation == "numpy"
    assert envs[1].controller.implementation == "compiled"
    resets = [env.reset(seed=5) for env in envs]
    assert_same(resets[0], resets[1], "reset")
    envs[0].action_space.seed(9)
    oracle = ScriptedOracle(envs[0]) if policy == "oracle" else None
    compared = touching = 0
    for step in range(steps):
        action = oracle.act() if oracle is not None else envs[0].action_space.sample() * scale
        results = [env.step(action) for env in envs]
        assert_same(
            {"obs": results[0][0], "reward": results[0][1], "info": results[0][4]},
            {"obs": results[1][0], "reward": results[1][1], "info": results[1][4]},
            f"step {step}",
            tolerance,
        )
        assert results[0][2:4] == results[1][2:4], f"step {step}"
        compared += 1
        touching += results[0][4]["peak_force_block"] > 0.0
        if results[0][2] or results[0][3]:
            break
    for env in envs:
        env.close()
    return compared, touching


@pytest.mark.parametrize("impedance_mode", ["fixed", "variable"])
def test_random_actions_same_episode_as_numpy_controller(impedance_mode: str) -> None:
    assert run_pair(20, "random", impedance_mode=impedance_mode)[0] == 20


@pytest.mark.parametrize(
    ("safety", "steps", "monitor"),
    [("collaborative", 2, "Cartesian velocity"), ("default", 53, "axis velocity")],
)
def test_same_safety_stop_as_numpy_monitors(safety: str, steps: int, monitor: str) -> None:
    """Full-scale random actions: the same monitor stops the robot at the same step, with the
    same reason (value, limit and time), in both implementations."""
    envs = [
        gym.make(ENV_ID, safety=safety, controller_implementation=name).unwrapped
        for name in ("numpy", "compiled")
    ]
    for env in envs:
        env.reset(seed=5)
    envs[0].action_space.seed(9)
    for step in range(steps):
        action = envs[0].action_space.sample()
        results = [env.step(action) for env in envs]
        assert_same(results[0], results[1], f"step {step}")
    reason = results[0][4]["safety_stop"]
    assert results[0][2] and monitor in reason, reason
    assert results[1][4]["safety_stop"] == reason
    for env in envs:
        env.close()


@pytest.mark.slow
def test_scripted_pick_with_contacts_same_episode_as_numpy_controller() -> None:
    """The oracle reaches the block and grasps it: robot-block contacts in many of the steps
    (the safety controller is off, as in the oracle's own test)."""
    compared, touching = run_pair(
        240, "oracle", tolerance=CONTACT_TOLERANCE, block_seed=1, safety="off"
    )
    assert compared == 240
    assert touching >= 40, touching


def test_unknown_controller_implementation_is_refused() -> None:
    with pytest.raises(EnvSpecError, match=r"controller_implementation 'cython'.*compiled"):
        gym.make(ENV_ID, controller_implementation="cython")
