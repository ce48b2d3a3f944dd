# Design ZE_ppo: the shipped PPO (ZA at 5 M steps, calibrated actuator) with the reward aligned to J1: the peak-acceleration term alone (300) and a token stroke charge (0.001 per step left). experiments/learning/return_noise.py found the shipped reward ranking the lower-J1 search policy below the predictor on every training episode, through its displacement, command-rate and stroke terms; 2 M steps.
isobridge/SlidingBridge-v0:
  n_timesteps: 2000000
  n_envs: 16
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    # Only each rise of the episode's peak acceleration is paid; the displacement is left to model
    # selection (a checkpoint counts only within the low-friction passive system's displacement).
    reward_weights: {accel: 0.0, disp: 0.0, force: 0.0, peak_accel: 300, peak_disp: 0.0, command_rate: 0.0,
                     termination_per_step: 0.001}
  # Learn a correction to the tuned delay-compensated classical law, starting exactly at it.
  residual: predictor
  zero_init_action: true
  eval_freq: 50000
  eval_seeds: [0, 1]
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
    net_arch: [64, 64]
    activation_fn: tanh
    # Exploration at 0.1 % of the force limit: noise of 1 % alone raises the peaks by ~10 %.
    log_std_init: -7.0
