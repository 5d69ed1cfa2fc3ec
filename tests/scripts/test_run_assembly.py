"""The README's main job: the hybrid assembly runs headless and writes its outputs."""

import json

import imageio.v3 as iio
import numpy as np
import pytest


@pytest.mark.slow
def test_main_job_assembles_and_writes_video_plot_and_summary(tmp_path):
    from scripts.run_assembly import main

    code = main(["--out", str(tmp_path), "--width", "160", "--height", "120", "--offset", "0.05"])
    assert code == 0
    report = json.loads((tmp_path / "assembly_summary.json").read_text())
    episode = report["episodes"][0]
    assert report["successes"] == 1 and episode["success"]
    assert episode["position_error_mm"] < 5.0 and episode["orientation_error_deg"] < 5.0
    leaves = [leaf["leaf"] for leaf in episode["leaves"]]
    for name in ("reach(grasp)", "fine(grasp)", "gripper(close)", "reach(assembly)", "fine(place)"):
        assert name in leaves
    frames = iio.imread(tmp_path / "assembly.mp4", index=None)
    # 20 frames per simulated second, about 25 s of assembly
    assert frames.shape[1:] == (120, 160, 3) and len(frames) > 20 * 15
    assert frames[len(frames) // 2].std() > 10
    plot = iio.imread(tmp_path / "tcp_trajectory.png")
    assert plot.ndim == 3 and plot.shape[0] > 300
    image = iio.imread(tmp_path / "scene_front.png")
    assert image.shape == (120, 160, 3) and image.std() > 20
    facts = json.loads((tmp_path / "model_summary.json").read_text())
    # iiwa 14 R820: about 30 kg of arm, plus the ~1 kg gripper
    assert facts["robot"] == "iiwa14" and 28.0 < facts["robot_mass_kg"] < 34.0
    assert np.isclose(facts["timestep_s"], 0.001)
