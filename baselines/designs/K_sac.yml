# Design K: H with the J reward and without observation normalization (the observations are already O(1); early running statistics of at-rest starts blow them up to the clip).
isobridge/SlidingBridge-v0:
  batch_size: 256
  buffer_size: 200000
  ent_coef: auto_0.01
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
      disp: 0.3
      force: 0.0
      accel_high: 1.0
      accel_high_ref_g: 0.2
      accel_high_power: 8.0
      termination_per_step: 0.02
    suite: train
  eval_freq: 10000
  eval_seeds:
  - 0
  - 1
  gamma: 0.99
  gradient_steps: 1
  learning_rate: 0.0003
  learning_starts: 5000
  n_envs: 4
  n_timesteps: 200000
  normalize:
    norm_obs: false
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -5.0
    net_arch:
    - 64
    - 64
  residual: predictor
  target_entropy: -4.0
  tau: 0.005
  torch_threads: 1
  train_freq: 1
  use_sde: true
  sde_sample_freq: 8
