# Design E: SAC, residual on the predictor, D reward, ent_coef auto_0.01, target_entropy -4, log_std_init -4, 8 envs.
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
      peak_accel: 100
      peak_disp: 20
      termination_per_step: 0.02
    suite: train
  eval_freq: 25000
  eval_seeds:
  - 0
  - 1
  gamma: 0.99
  gradient_steps: 1
  learning_rate: 0.0003
  learning_starts: 5000
  n_envs: 8
  n_timesteps: 200000
  normalize:
    norm_obs: true
    norm_reward: true
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -4.0
    net_arch:
    - 64
    - 64
  residual: predictor
  target_entropy: -4.0
  tau: 0.005
  torch_threads: 1
  train_freq: 1
