"""benchmarks.skill_steps: its rows are derived from what it timed (no timing asserted)."""

from __future__ import annotations

import pytest

from benchmarks.skill_steps import CALLS, call_costs, episode_cost


def test_call_costs_time_every_call_and_derive_the_ratio() -> None:
    costs = call_costs("iiwa7", 20, 2)
    assert set(costs) == {f"{name}_us" for name in CALLS} | {"physics_step_over_mj_step"}
    assert all(costs[f"{name}_us"] > 0.0 for name in CALLS)
    assert costs["physics_step_over_mj_step"] == pytest.approx(
        costs["physics_step_us"] / costs["mj_step_us"], rel=1e-12
    )


def test_an_episode_row_is_its_simulated_time_over_its_wall_clock() -> None:
    row = episode_cost("hybrid", "iiwa14", 1)
    assert row["success"] is True
    assert 5.0 < row["simulated_s"] < 60.0
    assert row["physics_steps_per_wall_s"] == pytest.approx(
        row["simulated_s"] / 0.001 / row["wall_s"], rel=1e-12
    )
