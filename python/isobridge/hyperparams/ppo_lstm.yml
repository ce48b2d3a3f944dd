# RecurrentPPO (sb3-contrib) on the sliding bridge, in rl-baselines3-zoo's layout: the zoo reads the section named after the
# env id (every key there is one the zoo knows: its own, or an argument of RecurrentPPO), and
#   python -m rl_zoo3.train --algo ppo_lstm --env isobridge/SlidingBridge-v1 --gym-packages isobridge --conf-file <this file>
# trains it. `isobridge train --algo ppo_lstm` reads the same section plus the `isobridge` section below,
# which the zoo ignores (its keys are documented in isobridge/training.py).
# PPO's design (ppo.yml, design ZA) with an LSTM in front of the policy and the value function: the
# actuator's servo state (the force's rate) and its drawn loop frequency and damping are not observed,
# and a memory can estimate them from the commands and the measured force.
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  # About PPO's wall time and more: 1 M steps in 16-21 min measured beside a second run (800-1,050 steps/s, 6-7x PPO's frame time).
  n_timesteps: 1000000
  n_envs: 16
  policy: MlpLstmPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor}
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
    # activation_fn: SB3's default for this policy, tanh
    lstm_hidden_size: 64
    n_lstm_layers: 1
    log_std_init: -7.0

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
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
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor}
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
    # activation_fn: SB3's default for this policy, tanh
    lstm_hidden_size: 64
    n_lstm_layers: 1
    log_std_init: -7.0

# isobridge train's own keys (the zoo has no equivalent; a zoo run starts at SB3's initialization and
# validates with its own EvalCallback):
isobridge:
  zero_init_action: true
  eval_freq: 50000
  eval_seeds: [0, 1]
  torch_threads: 1
