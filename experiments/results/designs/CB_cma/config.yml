isobridge/SlidingBridge-v0:
  n_timesteps: 50000000
  n_envs: 32
  seeds_per_generation: 2
  popsize: 16
  sigma0: 0.003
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
  eval_freq: 5000000
  eval_seeds:
  - 0
  - 1
