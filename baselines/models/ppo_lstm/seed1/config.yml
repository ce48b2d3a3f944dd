isobridge/SlidingBridge-v0:
  n_timesteps: 1000000
  n_envs: 16
  policy: MlpLstmPolicy
  normalize:
    norm_obs: true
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
  zero_init_action: true
  eval_freq: 50000
  eval_seeds:
  - 0
  - 1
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
    net_arch:
    - 64
    - 64
    activation_fn: tanh
    lstm_hidden_size: 64
    n_lstm_layers: 1
    log_std_init: -7.0
