# Design U: R with stop_at_stroke off in training: R learned to push the deck past the stroke, which ended the episode and its costs. Its first run stopped on a core bug it exposed (a diverging step leaked infinities into the metrics; fixed); this is the rerun: the policy drove the deck metres past the stroke, where nothing physical stops it.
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
      disp: 10.0
      force: 0.0
      accel_high: 1.0
      accel_high_ref_g: 0.2
      accel_high_power: 8.0
      termination_per_step: 0.02
      command_rate: 300.0
    suite: train
    stop_at_stroke: false
  eval_freq: 50000
  eval_seeds:
  - 0
  - 1
  gae_lambda: 0.9
  gamma: 0.9
  learning_rate: 3.0e-05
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
    log_std_init: -3.0
    net_arch:
    - 64
    - 64
  torch_threads: 1
  use_sde: true
  sde_sample_freq: 50
  zero_init_action: true
