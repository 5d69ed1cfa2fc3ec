"""The published findings, episode by episode: exact perception lets planning-only assemble,
the hybrid assembles with position-only perception, one and three blocks (planning-only's
lost orientation: the quick strategy grid in tests/benchmarks/test_compare_strategies.py)."""

import numpy as np
import pytest

from hybrid_env.strategies import StrategyError, run_episode


@pytest.mark.slow
def test_hybrid_assembles_with_position_only_perception_and_16cm_offsets():
    """One episode, looked into: its leaves, contacts and errors. The quick strategy grid
    (tests/benchmarks/test_compare_strategies.py) runs 8 more hybrid episodes and shows that
    planning-only told only the positions ends with the wrong orientation."""
    result = run_episode(
        "hybrid", perception="position_only", pick_offset=0.16, place_offset=0.16, seed=0
    )
    assert result.success, result.run.reason
    assert result.position_error < 0.005 and np.degrees(result.orientation_error) < 5.0
    kinds = set(result.trajectory.kinds)
    assert {"plan", "dmp"} <= kinds
    # impedance control keeps the contacts of a clean assembly gentle; the arm never hits itself
    assert max(result.peak_forces.values()) < 100.0 and result.peak_forces["peak_force_self"] == 0


@pytest.mark.slow
def test_planning_only_succeeds_with_exact_perception():
    result = run_episode(
        "planning_only", perception="exact", pick_offset=0.16, place_offset=0.16, seed=0
    )
    assert result.success, result.run.reason


@pytest.mark.slow
def test_hybrid_builds_a_three_block_patch():
    result = run_episode(
        "hybrid",
        perception="position_only",
        pick_offset=0.08,
        place_offset=0.08,
        seed=3,
        n_blocks=3,
    )
    assert result.success and result.blocks_placed == 3, result.run.reason
    # every block (the worst one counts) in its slot; later ones dropped the last centimetres
    assert result.position_error < 0.005 and np.degrees(result.orientation_error) < 5.0
    assert max(result.peak_forces.values()) < 100.0


@pytest.mark.slow
def test_dmp_only_assembles_at_the_demonstrated_layout():
    result = run_episode("dmp_only", perception="position_only", seed=0)
    assert result.success, result.run.reason
    assert result.position_error < 0.005 and np.degrees(result.orientation_error) < 5.0
    # one DMP drives the whole assembly: no planned segment
    assert "plan" not in set(result.trajectory.kinds)


def test_dmp_only_refuses_several_blocks():
    with pytest.raises(StrategyError, match="dmp_only places one block"):
        run_episode("dmp_only", n_blocks=2)


def test_unknown_strategy_names_the_accepted_ones():
    with pytest.raises(StrategyError, match="planning_only, dmp_only, hybrid"):
        run_episode("learned")


class Push:
    """A person's push: a constant force (N, world) on an arm link during a time window (s)."""

    def __init__(self, body: str, force: np.ndarray, start: float, duration: float) -> None:
        self.body, self.force = body, force
        self.start, self.end = start, start + duration
        self.applied = 0.0

    def __call__(self, model, data) -> None:
        body = model.body(self.body).id
        if self.start <= data.time < self.end:
            data.xfrc_applied[body, :3] = self.force
            self.applied = max(self.applied, float(np.linalg.norm(self.force)))
        else:
            data.xfrc_applied[body, :3] = 0.0


@pytest.mark.slow
def test_a_20_newton_push_during_a_reach_is_absorbed_and_the_assembly_succeeds():
    # reach(grasp) runs from about 0.4 s to 3.4 s of the episode
    push = Push("robot/link4", np.array([0.0, 20.0, 0.0]), start=1.5, duration=0.5)
    result = run_episode(
        "hybrid", perception="position_only", pick_offset=0.1, seed=2, on_step=push
    )
    assert push.applied == pytest.approx(20.0)
    assert result.success, result.run.reason
    # the impedance-controlled arm meets nothing hard: contacts stay those of grasping and placing
    assert max(result.peak_forces.values()) < 60.0


@pytest.mark.slow
def test_a_hand_actuated_gripper_waits_for_the_operator_and_the_assembly_succeeds():
    alone = run_episode("hybrid", pick_offset=0.1, place_offset=0.1, seed=1)
    helped = run_episode("hybrid", pick_offset=0.1, place_offset=0.1, seed=1, human_gripper=True)
    assert alone.success and helped.success, helped.run.reason
    signals = [r.reason for r in helped.run.log if r.leaf.startswith("gripper(")]
    assert len(signals) == 3 and all("operator's signal" in reason for reason in signals)
    # three gripper commands, each waiting 0.5 to 2 s for the operator
    assert 1.5 <= helped.duration - alone.duration <= 6.5
