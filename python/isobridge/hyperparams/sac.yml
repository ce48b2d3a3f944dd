# SAC on the sliding bridge, in rl-baselines3-zoo's layout: the zoo reads the section named after the
# env id (every key there is one the zoo knows: its own, or an argument of SAC), and
#   python -m rl_zoo3.train --algo sac --env isobridge/SlidingBridge-v1 --gym-packages isobridge --conf-file <this file>
# trains it. `isobridge train --algo sac` reads the same section plus the `isobridge` section below,
# which the zoo ignores (its keys are documented in isobridge/training.py).
# These are design ZC of the design study (experiments/results/designs/DESIGNS.md).
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  # As far as SAC goes in PPO's wall time (5 M PPO steps): 600 k steps in 16-20 min measured beside a second run (500-610 steps/s).
  n_timesteps: 600000
  n_envs: 4
  policy: MlpPolicy
  # The observations are already O(1); running statistics of at-rest episode starts blow them up to
  # the clip early on (design K), so only the reward is normalized.
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  # A correction to the tuned predictor, bounded to 10 % of the force limit: an early, saturated SAC
  # actor then adds at most 0.11 W instead of 1.1 W (design ZB, unbounded, never came back below 2.2 x passive).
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
  policy_kwargs:
    net_arch: [64, 64]

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
isobridge/SlidingBridge-v0:
  # As far as SAC goes in PPO's wall time (5 M PPO steps): 600 k steps in 16-20 min measured beside a second run (500-610 steps/s).
  n_timesteps: 600000
  n_envs: 4
  policy: MlpPolicy
  # The observations are already O(1); running statistics of at-rest episode starts blow them up to
  # the clip early on (design K), so only the reward is normalized.
  normalize: {norm_obs: false, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  # A correction to the tuned predictor, bounded to 10 % of the force limit: an early, saturated SAC
  # actor then adds at most 0.11 W instead of 1.1 W (design ZB, unbounded, never came back below 2.2 x passive).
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
  policy_kwargs:
    net_arch: [64, 64]

# isobridge train's own keys (the zoo has no equivalent; a zoo run starts at SB3's initialization and
# validates with its own EvalCallback):
isobridge:
  zero_init_action: true
  # SB3's SAC ignores log_std_init without gSDE: start the policy's std at 0.1 % of the force limit
  # (exp(-4.7) = 0.009 of the 10 % correction range).
  init_log_std: -4.7
  eval_freq: 25000
  eval_seeds: [0, 1]
  torch_threads: 1
