"""The published findings, episode by episode: planning-only loses orientation with a
position-only perception, exact perception rescues it, the hybrid gets both."""

import numpy as np
import pytest

from hybrid_env.strategies import StrategyError, run_episode


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_hybrid_assembles_with_position_only_perception_and_16cm_offsets(seed):
    result = run_episode(
        "hybrid", perception="position_only", pick_offset=0.16, place_offset=0.16, seed=seed
    )
    assert result.success, result.run.reason
    assert result.position_error < 0.005 and np.degrees(result.orientation_error) < 5.0
    kinds = set(result.trajectory.kinds)
    assert {"plan", "dmp"} <= kinds
    # impedance control keeps the contacts of a clean assembly gentle
    assert result.peak_contact_force < 100.0


@pytest.mark.slow
def test_planning_only_fails_on_orientation_with_position_only_perception():
    result = run_episode(
        "planning_only", perception="position_only", pick_offset=0.16, place_offset=0.16, seed=0
    )
    assert not result.success
    failed = [r for r in result.run.log if r.status == "failure"]
    assert failed, result.run.reason


@pytest.mark.slow
def test_planning_only_succeeds_with_exact_perception():
    result = run_episode(
        "planning_only", perception="exact", pick_offset=0.16, place_offset=0.16, seed=0
    )
    assert result.success, result.run.reason


def test_unknown_strategy_names_the_accepted_ones():
    with pytest.raises(StrategyError, match="planning_only, dmp_only, hybrid"):
        run_episode("learned")
