"""``learned_options`` in the strategy benchmark: the committed PPO policy against the hybrid."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from benchmarks.compare_strategies.cli import main
from benchmarks.compare_strategies.grid import GridError, run_grid
from hybrid_env.training.config import load_config

ROOT = Path(__file__).resolve().parents[3]
POLICY = ROOT / "configs" / "policies" / "ppo_options.zip"
TRAINING_BIAS = (0.04, -0.032, 0.0)
"""The perception bias (m) the committed policy was trained under (its sidecar's config)."""
ONE_CELL = {
    "robots": ("iiwa14",),
    "perceptions": ("position_only",),
    "conditions": ("uniform16",),
    "seeds": (0,),
    "progress": False,
    "figures": False,
}


def _low_level_checkpoint(folder: Path) -> Path:
    """A checkpoint file pair whose sidecar holds the SAC low-level config (the zip is empty:
    the benchmark refuses it from the sidecar alone)."""
    config = load_config(ROOT / "configs" / "train" / "sac_her_lowlevel.yaml")
    sidecar = {"version": 1, "kind": "training_checkpoint", "num_timesteps": 0}
    sidecar |= {"sim_seconds": 0.0, "wall_seconds": 0.0, "config": config.raw, "curve": []}
    (folder / "sac.json").write_text(json.dumps(sidecar))
    (folder / "sac.zip").write_bytes(b"")
    return folder / "sac.zip"


def test_the_committed_policy_was_trained_under_the_bias_it_is_tested_with() -> None:
    sidecar = json.loads(POLICY.with_suffix(".json").read_text())
    assert tuple(sidecar["config"]["env_kwargs"]["perception_bias"]) == TRAINING_BIAS
    assert sidecar["curve"][-1]["successes"] >= 0.9 * sidecar["curve"][-1]["episodes"]
    assert sidecar["wall_seconds"] <= 30 * 60


def test_bad_learned_options_grids_are_refused_before_any_episode(tmp_path: Path) -> None:
    output = tmp_path / "out.json"
    with pytest.raises(GridError, match=r"learned_options needs --checkpoint PATH\.zip"):
        run_grid(output, strategies=("learned_options",), **ONE_CELL)
    sac = _low_level_checkpoint(tmp_path)
    with pytest.raises(GridError, match=r"a policy of hybrid_env/IiwaBlockAssembly-v0; learned"):
        run_grid(output, strategies=("learned_options",), checkpoint=sac, **ONE_CELL)
    with pytest.raises(GridError, match="learned_options places one block"):
        run_grid(output, strategies=("learned_options",), checkpoint=POLICY, blocks=2, **ONE_CELL)
    with pytest.raises(GridError, match=r"perception bias must be three finite numbers"):
        run_grid(output, strategies=("hybrid",), perception_bias=(0.0, math.nan, 0.0), **ONE_CELL)
    assert not output.exists()


def test_a_bad_bias_on_the_command_line_names_the_accepted_form(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stopped:
        main(["--json", str(tmp_path / "out.json"), "--bias", "0.04,0.01"])
    assert stopped.value.code == 2
    expected = "expected 3 comma-separated finite numbers X,Y,Z (m), got '0.04,0.01'"
    assert expected in capsys.readouterr().err


@pytest.mark.slow
def test_the_learned_policy_corrects_a_calibration_bias_that_the_hybrid_meets_by_contact(
    tmp_path: Path,
) -> None:
    output = tmp_path / "bias.json"
    grid = {"strategies": ("hybrid", "learned_options"), "perception_bias": TRAINING_BIAS}
    document = run_grid(output, checkpoint=POLICY, workers=2, **grid, **ONE_CELL)
    cells = {cell["strategy"]: cell for cell in document["cells"]}
    # the hybrid grasps where the biased perception puts the block (5.1 cm off): its pads land
    # on the block, the grasp feels it, re-centres and the tree retries (the first wave's
    # hybrid, without contact sensing and recovery, missed it: 0/1)
    assert cells["hybrid"]["successes"] == 1
    learned = cells["learned_options"]
    assert learned["successes"] == 1
    assert learned["position_error_mm_median"] < 5.0
    assert learned["orientation_error_deg_median"] < 5.0
    assert learned["peak_force_environment_n_max"] < 150.0
    assert learned["peak_force_self_n_max"] == 0.0
    assert learned["setup"]["training_env_steps"] == 2234
    assert learned["setup"]["configurations"] == ["grasp", "assembly"]
    episode = next(e for e in document["episodes"] if e["strategy"] == "learned_options")
    assert episode["checkpoint"] == str(POLICY) and episode["perception_bias"] == [0.04, -0.032, 0]
    # the journal holds episodes under this bias: a run under another one is refused
    with pytest.raises(GridError, match=r"perception bias \(0\.04, -0\.032, 0\.0\)"):
        run_grid(output, strategies=("hybrid",), **ONE_CELL)
