"""Reinforcement learning on the work cell's envs with Stable-Baselines3.

- :mod:`~hybrid_env.training.config`: the YAML training config, validated before anything runs;
- :mod:`~hybrid_env.training.activations`: the activation names a policy config may use;
- :mod:`~hybrid_env.training.envs`: seeded, wrapped vectorised envs;
- :mod:`~hybrid_env.training.callbacks`: evaluation success rate, simulated time, wall-clock
  limit, checkpoints, progress bar;
- :mod:`~hybrid_env.training.checkpoints`: checkpoint files (an SB3 zip and a JSON sidecar);
- :mod:`~hybrid_env.training.curves`: learning curves (JSON) and their plot;
- :mod:`~hybrid_env.training.session`: a training run, fresh or resumed;
- :mod:`~hybrid_env.training.strategy`: a trained policy run as an assembly strategy
  (``learned_options``) on seeded episodes.

Nothing here is imported by ``hybrid_env`` itself: importing the package stays light.
"""
