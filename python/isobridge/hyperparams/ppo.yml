# PPO on the sliding bridge (rl-baselines3-zoo layout: one section per env id).
# isobridge keys (n_timesteps, n_envs, normalize, env_kwargs, eval_*, torch_threads) are documented in
# isobridge/training.py; every other key is a PPO argument.
isobridge/SlidingBridge-v0:
  n_timesteps: 300000
  n_envs: 16
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    pga_g: [0.2, 0.6]
    fmax_range: [0.17, 0.22]
    df_range: [0.16, 0.19]
    delay_range_s: [0.040, 0.056]
    # Peak terms carry the benchmark's criteria (see SlidingBridge-v0's Rewards); the dense terms are
    # kept small, as with them dominant PPO lowered RMS acceleration and raised the peaks (design B/D in
    # baselines/README.md). A stroke exceedance still ends the episode, at a small per-step charge.
    reward_weights: {accel: 0.1, disp: 0.3, peak_accel: 300, peak_disp: 30, termination_per_step: 0.02}
  # Learn a correction on top of the tuned delay-compensated classical law (designs C-F).
  residual: predictor
  eval_freq: 25000
  eval_seeds: [0, 1]
  torch_threads: 1
  n_steps: 512
  batch_size: 512
  n_epochs: 10
  learning_rate: 0.0001
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: [64, 64]
    activation_fn: tanh
    log_std_init: -4.5
