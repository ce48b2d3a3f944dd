# TD3 on the sliding bridge (rl-baselines3-zoo layout: one section per env id).
# isobridge keys (n_timesteps, n_envs, normalize, env_kwargs, eval_*, torch_threads, noise, residual,
# zero_init_action) are documented in isobridge/training.py; every other key is a TD3 argument.
# Not part of the shipped set; the same choices as the SAC settings (see sac.yml).
isobridge/SlidingBridge-v0:
  n_timesteps: 100000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  residual: predictor
  zero_init_action: true
  # Exploration at 0.1 % of the force limit.
  noise: {type: normal, sigma: 0.001}
  eval_freq: 10000
  eval_seeds: [0, 1]
  torch_threads: 1
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [64, 64]
