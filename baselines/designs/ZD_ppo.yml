# Design ZD_ppo: ZA with the correction bounded to 10 % of the force limit (residual_scale 0.1), the std rescaled to the same 0.1 % of the limit.
isobridge/SlidingBridge-v0:
  batch_size: 512
  clip_range: 0.2
  ent_coef: 0.0
  env_kwargs:
    delay_range_s:
    - 0.04
    - 0.056
    df_range:
    - 0.16
    - 0.19
    fmax_range:
    - 0.17
    - 0.22
    pga_g:
    - 0.2
    - 0.6
    reward_weights:
      accel: 0.0
      disp: 1.0
      force: 0.0
      peak_accel: 300.0
      peak_disp: 100.0
      command_rate: 300.0
      termination_per_step: 1.0
    suite: train
  eval_freq: 50000
  eval_seeds:
  - 0
  - 1
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: 0.0001
  max_grad_norm: 0.5
  n_envs: 16
  n_epochs: 10
  n_steps: 512
  n_timesteps: 1000000
  normalize:
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    activation_fn: tanh
    log_std_init: -4.7
    net_arch:
    - 64
    - 64
  residual: predictor
  torch_threads: 1
  zero_init_action: true
  residual_scale: 0.1
