env_id: cricket_gym/CricketStairs-v0
seed: 0
command: .venv/bin/cricket-gym train --env cricket_gym/CricketStairs-v0 --seed 0 --run-dir
  runs/stairs --no-progress
hyperparameters:
  cricket_gym/CricketStairs-v0:
    n_envs: 2
    n_timesteps: 300000
    policy: MlpPolicy
    policy_kwargs:
      net_arch:
      - 64
      - 64
      log_std_init: -2.0
    normalize:
      norm_obs: true
    n_steps: 512
    batch_size: 256
    n_epochs: 5
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 0.0003
    clip_range: 0.2
    ent_coef: 0.0
    max_grad_norm: 0.5
  cricket_gym:
    cricket_gym/CricketStairs-v0:
      env_kwargs:
        rise:
        - 0.6
        - 1.4
        domain_randomization: true
      eval_freq: 25000
      n_eval_episodes: 3
      save_freq: 25000
