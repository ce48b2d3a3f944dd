# TQC (sb3-contrib) on the sliding bridge, in rl-baselines3-zoo's layout: the zoo reads the section named after the
# env id (every key there is one the zoo knows: its own, or an argument of TQC), and
#   python -m rl_zoo3.train --algo tqc --env isobridge/SlidingBridge-v1 --gym-packages isobridge --conf-file <this file>
# trains it. `isobridge train --algo tqc` reads the same section plus the `isobridge` section below,
# which the zoo ignores (its keys are documented in isobridge/training.py).
# SAC's design (sac.yml, design ZC of experiments/results/designs/DESIGNS.md) with TQC's critics:
# truncated mixtures of quantiles, which damp the overestimation that SAC's twin critics only bound.
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  # As far as TQC goes in PPO's wall time (12-15 min per seed): 120-195 steps/s measured beside other runs.
  n_timesteps: 150000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor, scale: 0.1}
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.0001
  target_entropy: -8.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs:
    net_arch: [64, 64]
    n_quantiles: 25
    n_critics: 2

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
isobridge/SlidingBridge-v0:
  # As far as TQC goes in PPO's wall time (12-15 min per seed): 120-195 steps/s measured beside other runs.
  n_timesteps: 150000
  n_envs: 4
  policy: MlpPolicy
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  env_wrapper:
    - isobridge.wrappers.ResidualAction: {base: predictor, scale: 0.1}
  buffer_size: 200000
  learning_starts: 1000
  batch_size: 256
  learning_rate: 0.0003
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.0001
  target_entropy: -8.0
  top_quantiles_to_drop_per_net: 2
  policy_kwargs:
    net_arch: [64, 64]
    n_quantiles: 25
    n_critics: 2

# isobridge train's own keys (the zoo has no equivalent; a zoo run starts at SB3's initialization and
# validates with its own EvalCallback):
isobridge:
  zero_init_action: true
  init_log_std: -4.7
  eval_freq: 25000
  eval_seeds: [0, 1]
  torch_threads: 1
