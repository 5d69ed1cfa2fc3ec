import os

# headless rendering for every test; must be set before mujoco is first imported
os.environ.setdefault("MUJOCO_GL", "egl")
