# The flat baseline: SAC with hindsight experience replay on the low-level impedance env
# (20 Hz reference moves + gripper), the same work cell, perception and offsets as ppo_options.
# python -m scripts.train --config configs/train/sac_her_lowlevel.yaml
version: 1
kind: training
name: sac_her_lowlevel
algorithm: sac
env: hybrid_env/IiwaBlockAssembly-v0
env_kwargs:
  robot: iiwa14
  perception: position_only
  perception_bias: [0.04, -0.032, 0.0]
  pick_offset: 0.16
  place_offset: 0.16
  reward_type: sparse
n_envs: 2
vec_env: subproc
seed: 0
budget:
  timesteps: 1000000        # far more than 30 minutes allow: the wall-clock limit ends it
  wall_clock_s: 1680
policy:
  net_arch: [256, 256]
hyperparameters:
  buffer_size: 300000
  learning_starts: 2000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
her:
  n_sampled_goal: 4
  goal_selection_strategy: future
evaluation:
  every_steps: 20000
  episodes: 10
  seed: 10000
  n_envs: 2
checkpoint:
  every_steps: 50000
  replay_buffer: false
output: runs
