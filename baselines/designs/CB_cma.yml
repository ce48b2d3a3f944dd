# CB_cma: the shipped search's linear family from scratch, with no classical base: it starts as the passive system (calibrated actuator, 50 M steps).
isobridge/SlidingBridge-v0:
  n_timesteps: 50000000
  n_envs: 32
  seeds_per_generation: 2
  popsize: 16
  sigma0: 0.003
  env_kwargs:
    suite: train
  eval_freq: 5000000
  eval_seeds: [0, 1]
