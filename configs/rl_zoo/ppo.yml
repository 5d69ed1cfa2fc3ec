# RL Baselines3 Zoo hyperparameters for PPO on both envs, keyed by env id.
#   python -m rl_zoo3.train --algo ppo --env hybrid_env/IiwaBlockAssemblyOptions-v0 \
#       --gym-packages hybrid_env --conf-file configs/rl_zoo/ppo.yml --vec-env subproc
# The options entry is configs/train/ppo_options.yaml as the zoo spells it (tests/test_rl_zoo.py
# checks that they agree): max_episode_steps goes to gymnasium.make with the env arguments,
# observation_keys become a FilterObservation wrapper, budget.timesteps is n_timesteps.

hybrid_env/IiwaBlockAssemblyOptions-v0:
  n_envs: 2
  n_timesteps: 6000
  policy: MultiInputPolicy
  env_kwargs:
    max_episode_steps: 14                      # the hand-written sequence takes 9
    robot: iiwa14
    perception: position_only
    perception_bias: [0.04, -0.032, 0.0]       # m, world; the uncorrected hybrid misses the grasp
    pick_offset: 0.16
    place_offset: 0.16
    parameterised: true
    options: [reach(grasp), reach(assembly), fine(grasp), fine(place), gripper(open),
              gripper(close), move(up)]
    correction_scale: [0.05, 0.05, 0.0, 0.0]   # dx, dy (m); no dz, no dyaw
    corrected_options: [fine(grasp)]           # the place corrects itself (in-hand correction)
    mask_unavailable: true                     # choose among the options that may start
    max_option_time: 10.0                      # s simulated; a successful option takes < 8 s
    reward_type: stage
  env_wrapper:
    - gymnasium.wrappers.FilterObservation:
        filter_keys: [stage]
  policy_kwargs:
    net_arch: [64, 64]
    log_std_init: -1.0                         # σ = 0.37: corrections explored ±1.8 cm
  n_steps: 48                                  # per env: 96 env steps per update
  batch_size: 48
  n_epochs: 10
  learning_rate: 0.001
  gamma: 0.95
  gae_lambda: 0.7                              # the stage reward carries the credit
  ent_coef: 0.0

# No training config of ours: the work cell of configs/train/sac_her_lowlevel.yaml with the
# dense reward (PPO has no hindsight replay to learn from the sparse one), its gamma and network,
# and SB3's PPO defaults otherwise.
hybrid_env/IiwaBlockAssembly-v0:
  n_envs: 2
  n_timesteps: 1000000
  policy: MultiInputPolicy
  env_kwargs:
    robot: iiwa14
    perception: position_only
    perception_bias: [0.04, -0.032, 0.0]
    pick_offset: 0.16
    place_offset: 0.16
    reward_type: dense
  policy_kwargs:
    net_arch: [256, 256]
  gamma: 0.98
