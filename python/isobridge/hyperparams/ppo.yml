# PPO on the sliding bridge, in rl-baselines3-zoo's layout: the zoo reads the section named after the
# env id (every key there is one the zoo knows: its own, or an argument of PPO), and
#   python -m rl_zoo3.train --algo ppo --env isobridge/SlidingBridge-v1 --gym-packages isobridge --conf-file <this file>
# trains it. `isobridge train --algo ppo` reads the same section plus the `isobridge` section below,
# which the zoo ignores (its keys are documented in isobridge/training.py).
# These are design ZA of the design study (experiments/results/designs/DESIGNS.md), whose rows say
# why each choice was made.
# The default env (the `table` actuator, its computer at 5 ms): the -v0 values below, carried over
# unchanged (not yet re-tuned at the 5 ms step).
isobridge/SlidingBridge-v1:
  # 5 M env-steps per seed: 12-15 min measured on 2 cores beside a second run (5,600-6,900 steps/s).
  n_timesteps: 5000000
  n_envs: 16
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    # The return carries the benchmark's criteria: each rise of the episode's peak acceleration and
    # displacement is paid (peak_*), plus a light displacement cost and the acceleration jumps the
    # policy's own command changes cause (command_rate). A deck that reaches the stroke strikes its stop
    # and the episode runs on: the impact is paid by the peak terms (termination_per_step charges divergence).
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  # Learn a correction to the tuned delay-compensated classical law, starting exactly at it.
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
    # Exploration at 0.1 % of the force limit: noise of 1 % alone raises the peaks by ~10 %.
    log_std_init: -7.0

# The former env (the `slow-loop` actuator, its computer at 10 ms): the values the shipped models
# under baselines/models/ were trained with.
isobridge/SlidingBridge-v0:
  # 5 M env-steps per seed: 12-15 min measured on 2 cores beside a second run (5,600-6,900 steps/s).
  n_timesteps: 5000000
  n_envs: 16
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs:
    suite: train
    # The episode draws (PGA, friction, actuator) are the env's defaults: isobridge.draws.
    # The return carries the benchmark's criteria: each rise of the episode's peak acceleration and
    # displacement is paid (peak_*), plus a light displacement cost and the acceleration jumps the
    # policy's own command changes cause (command_rate). A deck that reaches the stroke strikes its stop
    # and the episode runs on: the impact is paid by the peak terms (termination_per_step charges divergence).
    reward_weights: {accel: 0.0, disp: 1.0, force: 0.0, peak_accel: 300, peak_disp: 100, command_rate: 300,
                     termination_per_step: 1.0}
  # Learn a correction to the tuned delay-compensated classical law, starting exactly at it.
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
    # Exploration at 0.1 % of the force limit: noise of 1 % alone raises the peaks by ~10 %.
    log_std_init: -7.0

# isobridge train's own keys (the zoo has no equivalent; a zoo run starts at SB3's initialization and
# validates with its own EvalCallback):
isobridge:
  zero_init_action: true
  eval_freq: 50000
  eval_seeds: [0, 1]
  torch_threads: 1
