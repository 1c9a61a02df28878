# PPO hyperparameters for `cricket-gym train`, in rl-baselines3-zoo's format (keyed by env id;
# also usable as `python -m rl_zoo3.train --algo ppo --env <id> --gym-packages cricket_gym
# -conf configs/train/ppo.yml`). policy_kwargs is a mapping (never eval'ed); activation_fn is
# one of tanh, relu, elu, leaky_relu, gelu. cricket_gym/train.py validates every key.
#
# ASSUMPTION: the values start from the zoo's PPO settings for MuJoCo locomotion (Ant, HalfCheetah:
# n_steps 512, batch 64-256, gamma 0.98-0.99, gae_lambda 0.92-0.95, small initial log std for
# residual control), scaled to 2 CPUs; n_timesteps is what was trained for the pretrained
# policies (see training/pretrained/README.md).

cricket_gym/CricketStairs-v0:
  n_envs: 2
  n_timesteps: 50000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {rise: [1.0, 4.0]}
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0, activation_fn: tanh}
  eval_freq: 10000
  n_eval_episodes: 3
  save_freq: 10000

cricket_gym/CricketGaitTune-v0:
  n_envs: 2
  n_timesteps: 3000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs: {rise: [1.0, 4.0]}
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.95
  learning_rate: 3.0e-4
  policy_kwargs: {net_arch: [32, 32], log_std_init: -1.0}
  eval_freq: 1000
  n_eval_episodes: 3
  save_freq: 1000

cricket_gym/CricketModeSwitch-v0:
  n_envs: 2
  n_timesteps: 6000
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  gamma: 0.98
  learning_rate: 3.0e-4
  ent_coef: 0.01
  policy_kwargs: {net_arch: [32, 32]}
  eval_freq: 2000
  n_eval_episodes: 3
  save_freq: 2000
