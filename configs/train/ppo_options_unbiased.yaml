# ppo_options without the perception bias: the learned_options policy for the strategy
# comparison, whose episodes have none (a policy corrects the bias it was trained with). With
# nothing to correct it learns the order of the options only: a learned grasp correction is
# only about 1 cm precise after 30 minutes, and 1 cm off where none is needed costs placements.
# python -m scripts.train --config configs/train/ppo_options_unbiased.yaml
version: 1
kind: training
name: ppo_options_unbiased
algorithm: ppo
env: hybrid_env/IiwaBlockAssemblyOptions-v0
env_kwargs:
  robot: iiwa14
  perception: position_only
  perception_bias: [0.0, 0.0, 0.0]
  pick_offset: 0.16
  place_offset: 0.16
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
