# Design ZC_sac: ZB with the correction bounded to 10 % of the force limit (residual_scale 0.1), the std rescaled to the same 0.1 % of the limit: an early saturated SAC actor can then add at most 0.11 W.
isobridge/SlidingBridge-v0:
  batch_size: 256
  buffer_size: 200000
  ent_coef: auto_0.0001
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
  eval_freq: 10000
  eval_seeds:
  - 0
  - 1
  gradient_steps: 1
  learning_rate: 0.0003
  learning_starts: 1000
  n_envs: 4
  n_timesteps: 200000
  normalize:
    norm_obs: false
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    net_arch:
    - 64
    - 64
  residual: predictor
  target_entropy: -8.0
  tau: 0.005
  torch_threads: 1
  train_freq: 1
  zero_init_action: true
  init_log_std: -4.7
  residual_scale: 0.1
