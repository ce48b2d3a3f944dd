# CMA-ES direct policy search (isobridge.search) on the sliding bridge: every key is the search's own.
# n_timesteps: env steps simulated in all (candidates and the per-generation baselines); n_envs:
# episodes each candidate meets per generation (records x seeds_per_generation, fresh every
# generation, the same for every candidate: the ranking is paired).
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  n_timesteps: 150000000  # 14-16 min measured alone on 2 cores
  n_envs: 32
  seeds_per_generation: 2
  popsize: 16
  # The classical law's own command is about 1 % of the force limit: start the search on that scale.
  sigma0: 0.003
  env_kwargs:
    suite: train
  # A linear correction to the tuned delay-compensated classical law, starting exactly at it.
  residual: predictor
  eval_freq: 10000000
  eval_seeds: [0, 1]

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
isobridge/SlidingBridge-v0:
  n_timesteps: 150000000  # 14-16 min measured alone on 2 cores
  n_envs: 32
  seeds_per_generation: 2
  popsize: 16
  # The classical law's own command is about 1 % of the force limit: start the search on that scale.
  sigma0: 0.003
  env_kwargs:
    suite: train
  # A linear correction to the tuned delay-compensated classical law, starting exactly at it.
  residual: predictor
  eval_freq: 10000000
  eval_seeds: [0, 1]
