"""hybrid_env.evaluation: Wilson intervals, path metrics, episode metrics and episode records."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from hybrid_env.envs.monitor import LimitAudit
from hybrid_env.evaluation import (
    EpisodeRecord,
    EpisodeRecordError,
    aggregate,
    episode_metrics,
    finite_median,
    limit_violations,
    mean_squared_jerk,
    median_mean,
    path_length,
    wilson_interval,
)

ROOT = Path(__file__).resolve().parents[2]
AUDIT = ("peak_speed_ratio", "environment_over_limit")
"""The fields of the safety audit, which records before it lack."""
RECORD: dict[str, Any] = {
    "strategy": "hybrid",
    "robot": "iiwa14",
    "perception": "position_only",
    "condition": "uniform16",
    "seed": 3,
    "success": True,
    "position_error": 0.0012,
    "orientation_error": 0.004,
    "duration": 21.5,
    "compute_time": 6.25,
    "peak_force_environment": 41.0,
    "peak_force_block": 22.0,
    "peak_force_person": 0.0,
    "peak_force_self": 0.0,
    "path_length": 3.1,
    "mean_squared_jerk": 12.5,
    "decisions": 9,
    "tree_status": "success",
    "tree_reason": "assembled",
    "ticks": 12,
    "blocks_placed": 1,
    "blocks": 1,
    "perception_bias": [0.04, -0.032, 0.0],
    "checkpoint": None,
    "robot_model": "realistic",
    "perception_noise": 0.005,
    "site_yaw": 0.1,
    "patch_seeds": True,
    "peak_speed_ratio": 0.41,
    "environment_over_limit": 0.0,
    "trajectory": {"positions": [[0.0, 0.1, 0.2]], "kinds": ["reach"], "quaternions": []},
}
"""A journal line of a successful episode that kept its trajectory, as the benchmark writes it."""


@pytest.mark.parametrize(
    ("successes", "n", "low", "high"),
    [(5, 10, 0.2366, 0.7634), (1, 20, 0.0089, 0.2361), (19, 20, 0.7639, 0.9911)],
)
def test_wilson_interval_matches_published_values(
    successes: int, n: int, low: float, high: float
) -> None:
    interval = wilson_interval(successes, n)
    assert interval == pytest.approx((low, high), abs=1e-4)
    assert all(type(bound) is float for bound in interval)


def test_wilson_bounds_are_exact_at_none_and_all() -> None:
    assert wilson_interval(10, 10) == (pytest.approx(0.7225, abs=1e-4), 1.0)
    assert wilson_interval(10, 10)[1] == 1.0  # the hand-written formula gave 0.9999999999999999
    assert wilson_interval(60, 60)[1] == 1.0
    assert wilson_interval(100, 100) == (pytest.approx(0.963, abs=5e-4), 1.0)
    assert wilson_interval(0, 10) == (0.0, pytest.approx(0.2775, abs=1e-4))
    assert wilson_interval(0, 100)[0] == 0.0
    assert wilson_interval(0, 0) == (0.0, 1.0)


def test_path_length_and_jerk_of_known_paths() -> None:
    t = np.arange(0.0, 1.0, 0.01)
    line = np.stack([t, 0 * t, 0 * t], axis=1)
    assert path_length(line) == pytest.approx(t[-1])
    cubic = np.stack([t**3, 0 * t, 0 * t], axis=1)
    assert mean_squared_jerk(cubic) == pytest.approx(36.0)
    assert mean_squared_jerk(line) == pytest.approx(0.0, abs=1e-12)
    assert path_length(line[:1]) == 0.0 and mean_squared_jerk(line[:3]) == 0.0


def test_episode_metrics_of_a_result() -> None:
    t = np.arange(0.0, 1.0, 0.01)
    positions = [np.array([value, 0.0, 0.0]) for value in t]
    run = SimpleNamespace(status="success", reason="done", ticks=7, log=("a", "b", "c"))
    result = SimpleNamespace(
        success=np.True_,
        position_error=0.002,
        orientation_error=0.01,
        duration=20.0,
        compute_time=4.0,
        peak_forces={
            "peak_force_environment": np.float64(55.0),
            "peak_force_block": 20.0,
            "peak_force_person": 0.0,
            "peak_force_self": 0.0,
        },
        run=run,
        trajectory=SimpleNamespace(positions=positions),
        blocks_placed=1,
        limit_audit=LimitAudit(0.5, 6, 0.002),
    )
    metrics = episode_metrics(result)  # type: ignore[arg-type]
    assert list(metrics) == [*list(RECORD)[5:21], "peak_speed_ratio", "environment_over_limit"]
    assert metrics["peak_speed_ratio"] == 0.5 and metrics["environment_over_limit"] == 0.002
    assert metrics["success"] is True and metrics["decisions"] == 3 and metrics["ticks"] == 7
    assert metrics["path_length"] == pytest.approx(t[-1])
    assert type(metrics["peak_force_environment"]) is float


def test_medians_and_means_skip_non_finite_values() -> None:
    assert median_mean([1.0, math.nan, 3.0, math.inf]) == (2.0, 2.0)
    assert finite_median([1.0, math.nan, 5.0, 6.0]) == 5.0
    assert all(math.isnan(value) for value in median_mean([math.nan]))
    assert math.isnan(finite_median([]))


def test_a_record_round_trips_its_json_exactly() -> None:
    record = EpisodeRecord.from_json(RECORD)
    assert record.perception_bias == (0.04, -0.032, 0.0)
    assert record.key == ("hybrid", "iiwa14", "realistic", "position_only", "uniform16", 3)
    later = ("robot_model", "perception_noise", "site_yaw", "patch_seeds", *AUDIT)
    earlier = EpisodeRecord.from_json({k: v for k, v in RECORD.items() if k not in later})
    assert earlier.key[2] == "ideal"
    assert (earlier.perception_noise, earlier.site_yaw, earlier.patch_seeds) == (0.0, 0.0, False)
    data = record.to_json()
    assert data == RECORD and list(data) == list(RECORD)
    assert json.dumps(data) == json.dumps(RECORD)
    failed = {k: v for k, v in RECORD.items() if k != "trajectory"}
    failed |= {"success": False, "position_error": math.nan, "error": "RuntimeError: boom"}
    again = EpisodeRecord.from_json(failed).to_json()
    assert json.dumps(again) == json.dumps(failed)


def test_committed_results_before_the_contact_categories_are_refused_and_rerun_ones_load() -> None:
    """``learned_bias.json`` holds one summed ``peak_contact_force``: every episode is refused
    with the message that says so (its figures cannot be split into the categories); the rerun
    ``patch3.json`` has the categories and loads."""
    document = json.loads((ROOT / "docs" / "results" / "learned_bias.json").read_text())
    assert document["episodes"]
    for episode in document["episodes"]:
        with pytest.raises(EpisodeRecordError, match=r"'peak_contact_force'.*again"):
            EpisodeRecord.from_json(episode)
    rerun = json.loads((ROOT / "docs" / "results" / "patch3.json").read_text())
    records = [EpisodeRecord.from_json(episode) for episode in rerun["episodes"]]
    assert len(records) == 40 and sum(record.success for record in records) == 37


def test_a_record_with_a_missing_or_unknown_field_is_refused() -> None:
    with pytest.raises(EpisodeRecordError, match=r"lacks the fields \['ticks'\]"):
        EpisodeRecord.from_json({k: v for k, v in RECORD.items() if k != "ticks"})
    with pytest.raises(EpisodeRecordError, match=r"unknown episode record fields \['colour'\]"):
        EpisodeRecord.from_json(RECORD | {"colour": "red"})
    # a journal line written before the contact categories: refused, saying why
    old = {k: v for k, v in RECORD.items() if not k.startswith("peak_force")}
    with pytest.raises(EpisodeRecordError, match=r"'peak_contact_force'.*run the episodes again"):
        EpisodeRecord.from_json(old | {"peak_contact_force": 41.0})


def test_a_cell_aggregates_its_records() -> None:
    failed = EpisodeRecord.from_json(RECORD | {"success": False, "peak_force_self": 200.0})
    gripping = RECORD | {"peak_force_block": 400.0}
    errored = RECORD | {"position_error": math.nan, "error": "E: x"}
    cell = aggregate([RECORD, failed.to_json(), errored, gripping], setup={"configurations": []})
    assert cell["episodes"] == 4 and cell["successes"] == 3 and cell["errors"] == 1
    assert cell["success_ci95"] == list(wilson_interval(3, 4))
    assert cell["position_error_mm_median"] == pytest.approx(1.2)
    # a self-collision counts as a collision, a hard grip on the block does not
    assert cell["collisions"] == 1 and cell["peak_force_self_n_max"] == 200.0
    assert cell["peak_force_block_n_max"] == 400.0 and cell["peak_force_block_n_median"] == 22.0
    assert cell["peak_force_environment_n_max"] == 41.0 and cell["peak_force_person_n_max"] == 0
    assert cell["compute_per_decision_ms_median"] == pytest.approx(1000.0 * 6.25 / 9)
    empty = aggregate([], setup={})
    assert empty["episodes"] == 0 and math.isnan(empty["success_rate"])
    assert empty["success_ci95"] == [0.0, 1.0]


def test_the_safety_audit_of_a_cell() -> None:
    """An episode breaks a limit with a joint above its speed limit, any self-collision, or
    robot–environment force above 150 N for longer than 10 ms; 10 ms itself is a transient.
    Records without the audit (before it, or an episode that raised) are not audited."""
    before = {k: v for k, v in RECORD.items() if k not in AUDIT}
    within = RECORD | {"peak_speed_ratio": 0.62, "environment_over_limit": 0.010}
    fast = within | {"peak_speed_ratio": 1.05}
    pressing = within | {"environment_over_limit": 0.011}
    touching_itself = within | {"peak_force_self": 3.0}
    assert limit_violations(within) == []
    assert limit_violations(fast) == ["joint speed 1.05 × its limit"]
    assert limit_violations(pressing) == ["environment > 150 N for 11 ms"]
    assert limit_violations(touching_itself) == ["self-collision 3 N"]
    assert limit_violations(before) is None
    failed = EpisodeRecord.from_json(before).to_json()
    assert math.isnan(failed["peak_speed_ratio"]) and limit_violations(failed) is None
    cell = aggregate([within, fast, pressing, touching_itself, before, RECORD], setup={})
    assert cell["audited"] == 5 and cell["limit_violations"] == 3
    assert cell["peak_speed_ratio_max"] == 1.05
    assert cell["environment_over_limit_ms_max"] == pytest.approx(11.0)
