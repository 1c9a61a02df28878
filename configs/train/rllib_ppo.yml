# PPO hyperparameters for `cricket-gym train --engine rllib` (Ray RLlib, the `distributed`
# extra), one entry per env id. RLlib PPO's `training()` arguments under their RLlib names
# (train_batch_size, minibatch_size, num_epochs, lr, gamma, lambda_, clip_param,
# vf_clip_param, vf_loss_coeff, entropy_coeff, kl_coeff, use_kl_loss, grad_clip); `model:`
# takes RLlib's DefaultModelConfig keys fcnet_hiddens, fcnet_activation, vf_share_layers,
# free_log_std. Ours: timesteps (environment steps of the run), num_env_runners (0: sample
# in the driver), envs_per_runner (simulations in each runner's native vector environment),
# normalize_obs (RLlib's MeanStdFilter), env_kwargs, checkpoint_every_iters,
# checkpoint_every_s (0: off). --num-env-runners and --envs-per-runner override the file.
# cricket_gym/rllib.py validates every key.
#
# ASSUMPTION: the values mirror configs/train/ppo.yml's stable-baselines3 settings (the same
# batch per update, minibatch, epochs, learning rate, gamma, lambda, clip, network), so the
# two engines train the same PPO; RLlib's own defaults (256x256 shared network, lr 5e-5) are
# not used.

cricket_gym/CricketStairs-v0:
  timesteps: 300000
  num_env_runners: 1
  envs_per_runner: 2
  normalize_obs: true
  env_kwargs: {rise: [0.6, 1.4], domain_randomization: true}
  train_batch_size: 1024
  minibatch_size: 256
  num_epochs: 5
  lr: 3.0e-4
  gamma: 0.99
  lambda_: 0.95
  clip_param: 0.2
  vf_clip_param: 10.0
  entropy_coeff: 0.0
  grad_clip: 0.5
  model: {fcnet_hiddens: [64, 64], fcnet_activation: tanh, vf_share_layers: false}
  checkpoint_every_iters: 25
  checkpoint_every_s: 300

cricket_gym/CricketGaitTune-v0:
  timesteps: 3000
  num_env_runners: 1
  envs_per_runner: 2
  normalize_obs: true
  env_kwargs: {rise: [0.6, 1.0], domain_randomization: true}
  train_batch_size: 128
  minibatch_size: 64
  num_epochs: 10
  lr: 3.0e-4
  gamma: 0.95
  lambda_: 0.95
  model: {fcnet_hiddens: [32, 32], fcnet_activation: tanh, vf_share_layers: false}
  checkpoint_every_iters: 8
  checkpoint_every_s: 300

cricket_gym/CricketModeSwitch-v0:
  timesteps: 6000
  num_env_runners: 1
  envs_per_runner: 2
  normalize_obs: true
  train_batch_size: 256
  minibatch_size: 64
  num_epochs: 10
  lr: 3.0e-4
  gamma: 0.98
  lambda_: 0.95
  entropy_coeff: 0.01
  model: {fcnet_hiddens: [32, 32], fcnet_activation: tanh, vf_share_layers: false}
  checkpoint_every_iters: 8
  checkpoint_every_s: 300
