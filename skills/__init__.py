"""Robot-agnostic skill library: DMPs, joint-space planning, named configurations,
demonstrations and behaviour-tree nodes. Imports neither ``hybrid_env`` nor ``optimisation``
and never imports mujoco."""
