# ppo_options_unbiased over the full offset range of the strategy benchmark, with perception
# noise: the feeder and the assembly site each moved by x in [-16, +40] cm and y in [-16, +16] cm
# (every goal-offset condition of benchmarks.compare_strategies, +40 cm along x included), and
# position-only perception with 2 mm (std) of Gaussian error per object and episode. No bias,
# no correction: the policy learns the order of the options, the fine skills feel their way
# in. The learned_options policy of the strategy comparison.
# python -m scripts.train --config configs/train/ppo_options_full.yaml
version: 1
kind: training
name: ppo_options_full
algorithm: ppo
env: hybrid_env/IiwaBlockAssemblyOptions-v0
env_kwargs:
  robot: iiwa14
  perception: position_only
  perception_bias: [0.0, 0.0, 0.0]
  perception_noise: 0.002                    # m, std
  pick_offset: [[-0.16, 0.40], [-0.16, 0.16]]
  place_offset: [[-0.16, 0.40], [-0.16, 0.16]]
  parameterised: true
  options: [reach(grasp), reach(assembly), fine(grasp), fine(place), gripper(open),
            gripper(close), move(up)]
  correction_scale: [0.05, 0.05, 0.0, 0.0]   # dx, dy (m); no dz, no dyaw
  corrected_options: []                      # no calibration error: nothing to correct
  mask_unavailable: true                     # choose among the options that may start
  max_option_time: 10.0                      # s simulated; a successful option takes < 8 s
  reward_type: stage
max_episode_steps: 14      # the hand-written sequence takes 9
observation_keys: [stage]
n_envs: 2
vec_env: subproc
seed: 0
budget:
  timesteps: 6000
  wall_clock_s: 1680        # leaves time for the last evaluation within 30 minutes
policy:
  net_arch: [64, 64]
  log_std_init: -1.0        # σ = 0.37: corrections explored ±1.8 cm around their mean
hyperparameters:
  n_steps: 48               # per env: 96 env steps per update
  batch_size: 48
  n_epochs: 10
  learning_rate: 0.001
  gamma: 0.95
  gae_lambda: 0.7           # the stage reward carries the credit: short advantage horizons
  ent_coef: 0.0
evaluation:
  every_steps: 768
  episodes: 10
  seed: 10000
  n_envs: 2
checkpoint:
  every_steps: 512
output: runs
