# PPO hyperparameters for `cricket-gym train`, in rl-baselines3-zoo's format: one entry per env
# id with the zoo's keys (n_envs, n_timesteps, policy, policy_kwargs as a mapping, normalize)
# and PPO's keyword arguments, so that the zoo can use this file too
# (`python -m rl_zoo3.train --algo ppo --env <id> --gym-packages cricket_gym -conf
# configs/train/ppo.yml`). What the zoo has no key for (the environment's keyword arguments,
# evaluation and checkpoint periods) is under `cricket_gym:`, which the zoo ignores (it reads
# only the entry of the env id it trains; there these keys would reach PPO and fail).
# Checkpoints are written at every multiple of save_freq steps of the run and, between
# rollouts, once checkpoint_every_s seconds of wall time have passed since the last one (0:
# off), so a kill loses at most that much work.
# cricket_gym/train.py validates every key and never evaluates a string.
#
# ASSUMPTION: the values start from the zoo's PPO settings for MuJoCo locomotion (Ant,
# HalfCheetah: n_steps 512, batch 64-256, gamma 0.98-0.99, gae_lambda 0.92-0.95, a small
# initial log std for residual control), scaled to 2 CPUs; n_timesteps is what the pretrained
# policies were trained for (training/pretrained/README.md).

cricket_gym/CricketStairs-v0:
  n_envs: 2
  n_timesteps: 300000
  policy: MlpPolicy
  normalize: true
  n_steps: 512
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 3.0e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: {net_arch: [64, 64], log_std_init: -2.0}

cricket_gym/CricketGaitTune-v0:
  n_envs: 2
  n_timesteps: 3000
  policy: MlpPolicy
  normalize: true
  n_steps: 64
  batch_size: 64
  n_epochs: 10
  gamma: 0.95
  learning_rate: 3.0e-4
  policy_kwargs: {net_arch: [32, 32], log_std_init: -1.0}

cricket_gym/CricketModeSwitch-v0:
  n_envs: 2
  n_timesteps: 6000
  policy: MlpPolicy
  normalize: true
  n_steps: 128
  batch_size: 64
  n_epochs: 10
  gamma: 0.98
  learning_rate: 3.0e-4
  ent_coef: 0.01
  policy_kwargs: {net_arch: [32, 32]}

cricket_gym:
  cricket_gym/CricketStairs-v0:
    # training draws rises around the benchmark's 1 h_t (0.6-1.4, so that 1 h_t is inside
    # the range, not at its edge) and randomises the robot as the benchmark does
    # (cricket-gym bench)
    env_kwargs: {rise: [0.6, 1.4], domain_randomization: true}
    eval_freq: 25000
    n_eval_episodes: 3
    save_freq: 25000
    checkpoint_every_s: 300
  cricket_gym/CricketGaitTune-v0:
    env_kwargs: {rise: [0.6, 1.0], domain_randomization: true}
    eval_freq: 1000
    n_eval_episodes: 3
    save_freq: 1000
    checkpoint_every_s: 300
  cricket_gym/CricketModeSwitch-v0:
    eval_freq: 2000
    n_eval_episodes: 3
    save_freq: 2000
    checkpoint_every_s: 300
