isobridge/SlidingBridge-v0:
  n_timesteps: 150000
  n_envs: 4
  policy: MlpPolicy
  normalize:
    norm_obs: false
    norm_reward: true
  env_kwargs:
    pga_g:
    - 0.2
    - 0.6
    scale: null
    fmax_range:
    - 0.17
    - 0.22
    fmin_range:
    - 0.01
    - 0.06
    df_range: null
    equivalent_delay_range_s:
    - 0.04
    - 0.056
    delay_range_s: null
    servo_freq_range_hz:
    - 6.5
    - 9.5
    servo_damping_range:
    - 0.75
    - 1.05
    suite: train
    reward_weights:
      accel: 0.0
      disp: 1.0
      force: 0.0
      peak_accel: 300
      peak_disp: 100
      command_rate: 300
      termination_per_step: 1.0
  residual: predictor
  residual_scale: 0.1
  zero_init_action: true
  init_log_std: -4.7
  eval_freq: 25000
  eval_seeds:
  - 0
  - 1
  torch_threads: 1
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.0001
  target_entropy: -8.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs:
    net_arch:
    - 64
    - 64
    n_quantiles: 25
    n_critics: 2
