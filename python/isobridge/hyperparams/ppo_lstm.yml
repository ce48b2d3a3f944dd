# RecurrentPPO (sb3-contrib; rl-baselines3-zoo's ppo_lstm) on the sliding bridge, one section per env id.
# isobridge keys are documented in isobridge/training.py; every other key is a RecurrentPPO argument.
# PPO's design (ppo.yml, design ZA) with an LSTM in front of the policy and the value function: the
# actuator's servo state (the force's rate) and its drawn loop frequency and damping are not observed,
# and a memory can estimate them from the commands and the measured force.
isobridge/SlidingBridge-v0:
  # About PPO's wall time and more: 1 M steps in 16-21 min measured beside a second run (800-1,050 steps/s, 6-7x PPO's frame time).
  n_timesteps: 1000000
  n_envs: 16
  policy: MlpLstmPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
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
    lstm_hidden_size: 64
    n_lstm_layers: 1
    log_std_init: -7.0
