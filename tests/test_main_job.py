"""The README's main job renders the work cell and writes a summary."""

import json
import os

import imageio.v3 as iio
import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


@pytest.mark.slow
def test_main_job_writes_a_scene_image_and_a_summary(tmp_path):
    from scripts.run_assembly import main

    main(["--out", str(tmp_path), "--width", "320", "--height", "240", "--robot", "iiwa7"])
    image = iio.imread(tmp_path / "scene_front.png")
    assert image.shape == (240, 320, 3) and image.dtype == np.uint8
    # not blank: the table, robot and blocks give a wide spread of colours
    assert image.std() > 20 and len(np.unique(image.reshape(-1, 3), axis=0)) > 500
    facts = json.loads((tmp_path / "model_summary.json").read_text())
    assert facts["robot"] == "iiwa7" and facts["timestep_s"] == 0.001
    # iiwa 7 R800: about 24 kg of arm, plus the ~1 kg gripper
    assert 20.0 < facts["robot_mass_kg"] < 28.0
    assert len(facts["blocks"]) == 3
    assert all(0.08 < b["mass_kg"] < 0.3 for b in facts["blocks"])
