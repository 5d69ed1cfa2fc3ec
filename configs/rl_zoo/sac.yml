# RL Baselines3 Zoo hyperparameters for SAC with hindsight experience replay on the low-level
# env, keyed by env id:
#   python -m rl_zoo3.train --algo sac --env hybrid_env/IiwaBlockAssembly-v0 \
#       --gym-packages hybrid_env --conf-file configs/rl_zoo/sac.yml --vec-env subproc
# configs/train/sac_her_lowlevel.yaml as the zoo spells it (tests/test_rl_zoo.py checks that
# they agree). HER samples only from finished episodes: learning_starts (env steps, all envs
# together) must cover one 800-step episode in every env, or the first gradient step fails with
# "Unable to sample before the end of the first episode" (SB3's default is 100).

hybrid_env/IiwaBlockAssembly-v0:
  n_envs: 2
  n_timesteps: 1000000
  policy: MultiInputPolicy
  env_kwargs:
    robot: iiwa14
    perception: position_only
    perception_bias: [0.04, -0.032, 0.0]       # m, world
    pick_offset: 0.16
    place_offset: 0.16
    reward_type: sparse
  policy_kwargs:
    net_arch: [256, 256]
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs:
    n_sampled_goal: 4
    goal_selection_strategy: future
  buffer_size: 300000
  learning_starts: 2000                        # 1000 steps in each of the 2 envs > 800
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
