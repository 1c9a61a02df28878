env_id: cricket_gym/CricketGaitTune-v0
seed: 0
command: .venv/bin/cricket-gym train --env cricket_gym/CricketGaitTune-v0 --seed 0
  --run-dir runs/gait_tune --no-progress
hyperparameters:
  cricket_gym/CricketGaitTune-v0:
    n_envs: 2
    n_timesteps: 3000
    policy: MlpPolicy
    policy_kwargs:
      net_arch:
      - 32
      - 32
      log_std_init: -1.0
    normalize:
      norm_obs: true
    n_steps: 64
    batch_size: 64
    n_epochs: 10
    gamma: 0.95
    learning_rate: 0.0003
  cricket_gym:
    cricket_gym/CricketGaitTune-v0:
      env_kwargs:
        rise:
        - 0.6
        - 1.0
        domain_randomization: true
      eval_freq: 1000
      n_eval_episodes: 3
      save_freq: 1000
