# TD3 on the sliding bridge (rl-baselines3-zoo layout: one section per env id).
# isobridge keys (n_timesteps, n_envs, normalize, env_kwargs, eval_*, torch_threads, noise) are
# documented in isobridge/training.py; every other key is a TD3 argument.
isobridge/SlidingBridge-v0:
  n_timesteps: 100000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    pga_g: [0.2, 0.6]
    fmax_range: [0.17, 0.22]
    df_range: [0.16, 0.19]
    delay_range_s: [0.040, 0.056]
    # Peak terms carry the benchmark's criteria (see SlidingBridge-v0's Rewards); the dense terms are
    # kept small, as with them dominant PPO lowered RMS acceleration and raised the peaks (design B/D in
    # baselines/README.md). A stroke exceedance still ends the episode, at a small per-step charge.
    reward_weights: {accel: 0.1, disp: 0.3, peak_accel: 300, peak_disp: 30, termination_per_step: 0.02}
  # Learn a correction on top of the tuned delay-compensated classical law (designs C-F).
  residual: predictor
  eval_freq: 20000
  eval_seeds: [0, 1]
  torch_threads: 1
  noise: {type: normal, sigma: 0.05}
  buffer_size: 200000
  learning_starts: 5000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [64, 64]
