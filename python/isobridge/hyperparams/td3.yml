# TD3 on the sliding bridge, in rl-baselines3-zoo's layout: the zoo reads the section named after the
# env id (every key there is one the zoo knows: its own, or an argument of TD3), and
#   python -m rl_zoo3.train --algo td3 --env isobridge/SlidingBridge-v1 --gym-packages isobridge --conf-file <this file>
# trains it. `isobridge train --algo td3` reads the same section plus the `isobridge` section below,
# which the zoo ignores (its keys are documented in isobridge/training.py).
# Not part of the shipped set; the same choices as the SAC settings (see sac.yml).
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  n_timesteps: 100000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor}
  # Exploration at 0.1 % of the force limit.
  noise_type: normal
  noise_std: 0.001
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [64, 64]

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
isobridge/SlidingBridge-v0:
  n_timesteps: 100000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor}
  # Exploration at 0.1 % of the force limit.
  noise_type: normal
  noise_std: 0.001
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs:
    net_arch: [64, 64]

# isobridge train's own keys (the zoo has no equivalent; a zoo run starts at SB3's initialization and
# validates with its own EvalCallback):
isobridge:
  zero_init_action: true
  eval_freq: 10000
  eval_seeds: [0, 1]
  torch_threads: 1
