"""The strategy benchmark: statistics, worker-count independence and resuming from the journal."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
from grid_results import deterministic_cells, deterministic_episodes

from benchmarks.compare_strategies.cli import main
from benchmarks.compare_strategies.grid import GridError, failed_record, run_grid
from benchmarks.compare_strategies.journal import journal_path
from benchmarks.compare_strategies.report import bar_chart
from benchmarks.compare_strategies.variations import Variations
from benchmarks.readme_results import BEGIN, END, ReadmeError, results_table, update_readme
from hybrid_env.evaluation import EpisodeRecord, aggregate

GRID: dict[str, Any] = {
    "strategies": ("planning_only", "hybrid"),
    "robots": ("iiwa14",),
    "perceptions": ("position_only",),
    "conditions": ("none",),
    "seeds": (0, 1),
    "progress": False,
    "figures": False,
}


def _journaled(
    strategy: str, seed: int, success: bool, robot_model: str = "ideal"
) -> EpisodeRecord:
    """A finished episode of the grid cell iiwa14 / position_only / none."""
    return EpisodeRecord(
        strategy=strategy,
        robot="iiwa14",
        robot_model=robot_model,
        perception="position_only",
        condition="none",
        seed=seed,
        success=success,
        position_error=0.001 if success else 0.05,
        orientation_error=0.01 if success else 0.6,
        duration=20.0,
        compute_time=5.0,
        peak_force_environment=40.0,
        peak_force_block=20.0,
        peak_force_person=0.0,
        peak_force_self=0.0,
        path_length=3.0,
        mean_squared_jerk=1.0,
        decisions=10,
        tree_status="success" if success else "failure",
        tree_reason="done",
        ticks=12,
        blocks_placed=int(success),
    )


def test_the_outputs_of_cells_of_all_and_no_successes_are_written(tmp_path: Path) -> None:
    output = tmp_path / "out.json"
    records = [_journaled("hybrid", seed, True) for seed in range(10)]
    records += [_journaled("planning_only", seed, False) for seed in range(10)]
    journal_path(output).write_text("".join(json.dumps(r.to_json()) + "\n" for r in records))
    grid = {key: value for key, value in GRID.items() if key != "figures"}
    document = run_grid(output, workers=1, **grid | {"seeds": range(10)})
    assert document["executed"] == 0
    cells = {cell["strategy"]: cell for cell in json.loads(output.read_text())["cells"]}
    assert cells["hybrid"]["successes"] == 10 and cells["hybrid"]["success_ci95"][1] == 1.0
    assert cells["planning_only"]["successes"] == 0
    assert cells["planning_only"]["success_ci95"][0] == 0.0
    bars = output.with_name("out.bars_none.png")
    assert str(bars) in document["outputs"] and bars.stat().st_size > 0
    assert output.with_suffix(".csv").exists() and output.with_suffix(".md").exists()


def test_the_robot_model_is_a_grid_axis(tmp_path: Path) -> None:
    """Journaled episodes of both robots: one cell per robot model, nothing rerun, the robot
    model in every episode record, the table and the CSV."""
    output = tmp_path / "out.json"
    records = [_journaled("hybrid", seed, True) for seed in range(3)]
    records += [_journaled("hybrid", seed, seed != 1, "realistic") for seed in range(3)]
    journal_path(output).write_text("".join(json.dumps(r.to_json()) + "\n" for r in records))
    grid = GRID | {"strategies": ("hybrid",), "seeds": range(3)}
    document = run_grid(output, workers=1, robot_models=("ideal", "realistic"), **grid)
    assert document["executed"] == 0 and document["grid"]["robot_models"] == ["ideal", "realistic"]
    cells = {cell["robot_model"]: cell for cell in document["cells"]}
    assert cells["ideal"]["successes"] == 3 and cells["realistic"]["successes"] == 2
    assert (
        sorted(e["robot_model"] for e in document["episodes"]) == ["ideal"] * 3 + ["realistic"] * 3
    )
    assert "| hybrid | iiwa14 | realistic |" in output.with_suffix(".md").read_text()
    assert "robot_model" in output.with_suffix(".csv").read_text().splitlines()[0]
    with pytest.raises(GridError, match="unknown robot model \\['real'\\]"):
        run_grid(output, workers=1, robot_models=("real",), **grid)


def test_the_bar_chart_clips_error_bars_at_zero_length(tmp_path: Path) -> None:
    # the bounds the hand-written Wilson formula gave for 10/10 and 0/100
    cells = [
        {"strategy": "hybrid", "success_rate": 1.0, "success_ci95": [0.72, 0.9999999999999999]},
        {"strategy": "planning_only", "success_rate": 0.0, "success_ci95": [3.5e-18, 0.037]},
    ]
    for cell in cells:
        cell |= {"robot": "iiwa14", "robot_model": "ideal", "perception": "exact"}
        cell["condition"] = "none"
        cell["orientation_error_deg_median"] = 1.0
    path = bar_chart(tmp_path / "out.json", "none", cells)
    assert path == tmp_path / "out.bars_none.png" and path.stat().st_size > 0


def test_a_journal_keeps_its_runs_variations_and_refuses_other_ones(tmp_path: Path) -> None:
    """Episodes journaled under 5 mm noise, a 10° site and a patch per seed: a run with the same
    variations reruns nothing and names them in its notes; a run with others is refused with
    what differs; bad variations are refused with what is accepted."""
    output = tmp_path / "out.json"
    noisy = {"perception_noise": 0.005, "site_yaw": math.radians(10.0), "patch_seeds": True}
    records = [replace(_journaled("hybrid", seed, True), **noisy) for seed in range(2)]
    journal_path(output).write_text("".join(json.dumps(r.to_json()) + "\n" for r in records))
    grid = GRID | {"strategies": ("hybrid",)}
    document = run_grid(output, workers=1, **grid, **noisy)
    assert document["executed"] == 0 and document["cells"][0]["successes"] == 2
    assert document["grid"]["perception_noise"] == 0.005 and document["grid"]["patch_seeds"]
    assert "episode variations: perception noise 5.0 mm, site yaw 10.0 deg, patch k in " in (
        " ".join(document["notes"])
    )
    with pytest.raises(GridError, match=r"perception noise 0.005 \(this run: 0.0\), site yaw"):
        run_grid(output, workers=1, **grid)
    for bad, message in (
        ({"perception_noise": -0.001}, "perception noise must be a standard deviation from 0"),
        ({"perception_noise": math.nan}, "perception noise must be a standard deviation"),
        ({"site_yaw": 4.0}, r"site yaw must be an angle from -pi to pi rad, got 4.0"),
    ):
        with pytest.raises(GridError, match=message):
            run_grid(tmp_path / "other.json", workers=1, **grid, **bad)


def test_the_variations_reach_the_episode_only_where_they_apply() -> None:
    variations = Variations.checked((0.01, 0.0, 0.0), 0.005, 0.2, True)
    with pytest.raises(GridError, match="learned_options runs in its training's scene"):
        run_grid("unused.json", strategies=("learned_options",), site_yaw=0.2)
    assert variations.episode_arguments("position_only", 7) == {
        "perception_bias": (0.01, 0.0, 0.0),
        "perception_noise": 0.005,
        "place_yaw": (0.2, 0.2),
        "block_seed": 7,
    }
    # exact perception has no error; the site turns and the patch changes for every perception
    exact = variations.episode_arguments("exact", 7)
    assert exact["perception_bias"] == (0.0, 0.0, 0.0) and "perception_noise" not in exact
    assert exact["place_yaw"] == (0.2, 0.2) and exact["block_seed"] == 7
    # none set: the episode is drawn exactly as before the variations existed
    assert set(Variations().episode_arguments("position_only", 7)) == {"perception_bias"}


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The tiny grid run in one go with two workers (its JSON path under ``"path"``)."""
    output = tmp_path_factory.mktemp("two") / "out.json"
    return run_grid(output, workers=2, **GRID) | {"path": output}


@pytest.mark.slow
def test_results_do_not_depend_on_the_worker_count(
    uninterrupted: dict[str, Any], tmp_path: Path
) -> None:
    serial = run_grid(tmp_path / "out.json", workers=1, **GRID)
    assert serial["executed"] == uninterrupted["executed"] == 4
    assert deterministic_episodes(serial) == deterministic_episodes(uninterrupted)
    assert deterministic_cells(serial) == deterministic_cells(uninterrupted)


@pytest.mark.slow
def test_a_killed_run_resumes_without_rerunning_journaled_episodes(
    uninterrupted: dict[str, Any], tmp_path: Path
) -> None:
    output = tmp_path / "out.json"
    lines = journal_path(uninterrupted["path"]).read_text()
    first, second, third, _ = lines.splitlines(keepends=True)
    # killed while writing the third episode: two whole lines and a torn one
    journal_path(output).write_text(first + second + third[: len(third) // 2])
    argv = ["--json", str(output), "--strategies", "planning_only,hybrid", "--robots", "iiwa14"]
    argv += ["--perceptions", "position_only", "--conditions", "none", "--episodes", "2"]
    with pytest.warns(UserWarning, match=r"line 3: dropped an unfinished last line"):
        resumed = main([*argv, "--workers", "2", "--no-progress"])
    assert resumed["executed"] == 2
    assert deterministic_episodes(resumed) == deterministic_episodes(uninterrupted)
    assert deterministic_cells(resumed) == deterministic_cells(uninterrupted)
    journal = journal_path(output).read_text().splitlines()
    assert len(journal) == 4
    assert all(json.loads(line) for line in journal)
    written = json.loads(output.read_text())
    assert written["executed"] == 2
    assert all(Path(path).exists() for path in written["outputs"])
    assert output.with_suffix(".md").read_text().count("| iiwa14 |") == 2
    again = main([*argv, "--workers", "1", "--no-progress"])
    assert again["executed"] == 0
    assert not any(
        isinstance(v, float) and math.isnan(v) for cell in again["cells"] for v in cell.values()
    )


@pytest.mark.slow
def test_the_quick_run_reproduces_the_published_findings(tmp_path: Path) -> None:
    output = tmp_path / "quick.json"
    argv = ["--quick", "--episodes", "1", "--json", str(output), "--workers", "2"]
    document = main([*argv, "--no-progress"])
    cells = {(c["strategy"], c["perception"], c["condition"]): c for c in document["cells"]}
    assert len(cells) == 8 and document["executed"] == 8
    # the hybrid assembles everywhere, with either perception
    assert all(cells[("hybrid", p, c)]["successes"] == 1 for p, c in _QUICK_CELLS)
    # planning told only the positions ends with the wrong orientation ...
    lost = cells[("planning_only", "position_only", "uniform16")]
    assert lost["successes"] == 0 and lost["orientation_error_deg_median"] > 20.0
    # ... and succeeds when it is told the orientation too
    assert cells[("planning_only", "exact", "none")]["successes"] >= 1
    # every episode is audited against the safety limits and breaks none
    assert all(c["audited"] == 1 and c["limit_violations"] == 0 for c in cells.values())
    assert all(0.05 < c["peak_speed_ratio_max"] < 1.0 for c in cells.values())
    assert any("skips dmp_only" in note for note in document["notes"])
    assert all(Path(path).exists() for path in document["outputs"])


_QUICK_CELLS = [(p, c) for p in ("exact", "position_only") for c in ("none", "uniform16")]


def test_a_crashed_episode_is_a_failure_with_its_error() -> None:
    task = {"strategy": "hybrid", "robot": "iiwa14", "robot_model": "ideal", "perception": "exact"}
    task |= {"condition": "none", "seed": 3, "blocks": 1}
    task |= {"variations": Variations().to_json(), "checkpoint": None}
    record = failed_record(task, RuntimeError("simulator exploded"))
    assert record.success is False and "simulator exploded" in str(record.error)
    good = replace(record, success=True, position_error=0.001, orientation_error=0.01)
    good = replace(good, duration=20.0, compute_time=5.0, peak_force_environment=40.0)
    good = replace(good, peak_force_block=20.0, peak_force_person=0.0, peak_force_self=0.0)
    good = replace(good, path_length=3.0, mean_squared_jerk=1.0, decisions=10, error=None)
    cell = aggregate([good.to_json(), record.to_json()], setup={})
    assert cell["successes"] == 1 and cell["episodes"] == 2 and cell["errors"] == 1
    assert cell["position_error_mm_median"] == pytest.approx(1.0)
    assert cell["peak_force_environment_n_max"] == pytest.approx(40.0)
    assert cell["peak_force_block_n_max"] == pytest.approx(20.0)


@pytest.mark.slow
def test_the_readme_table_is_generated_from_a_run(
    uninterrupted: dict[str, Any], tmp_path: Path
) -> None:
    document = json.loads(Path(uninterrupted["path"]).read_text())
    table = results_table(document)
    rows = [line for line in table.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) == 1 + 2  # the header and one row per strategy
    hybrid = next(row for row in rows if row.startswith("| hybrid |"))
    successes = document["cells"][1]["successes"]
    assert f"| {successes}/2 (" in hybrid
    assert re.search(r"\| 0\.\d\d, \d+ ms, 0 of 2 \|", hybrid), hybrid
    assert "Regenerate: `python -m benchmarks.compare_strategies" in table
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\n\n{BEGIN}\nold\n{END}\n\ntail\n")
    update_readme(readme, table)
    text = readme.read_text()
    assert "old" not in text and text.startswith("# title") and text.endswith("tail\n")
    assert hybrid in text
    readme.write_text("no markers\n")
    with pytest.raises(ReadmeError, match="has no <!-- results:begin -->"):
        update_readme(readme, table)
