env_id: cricket_gym/CricketModeSwitch-v0
seed: 0
command: .venv/bin/cricket-gym train --env cricket_gym/CricketModeSwitch-v0 --seed
  0 --run-dir runs/mode_switch --no-progress
hyperparameters:
  cricket_gym/CricketModeSwitch-v0:
    n_envs: 2
    n_timesteps: 6000
    policy: MlpPolicy
    policy_kwargs:
      net_arch:
      - 32
      - 32
    normalize:
      norm_obs: true
    n_steps: 128
    batch_size: 64
    n_epochs: 10
    gamma: 0.98
    learning_rate: 0.0003
    ent_coef: 0.01
  cricket_gym:
    cricket_gym/CricketModeSwitch-v0:
      env_kwargs: {}
      eval_freq: 2000
      n_eval_episodes: 3
      save_freq: 2000
