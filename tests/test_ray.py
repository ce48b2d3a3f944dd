"""On a local Ray instance (2 CPUs): RLlib trains on the plain env id in remote env runners and with
the Rust engine through isobridge.rllib.config; evaluation sharded over Ray equals the local run
number for number; a two-trial Ray Tune run writes the tuning tables."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import isobridge
from isobridge import ENV_ID

ray = pytest.importorskip("ray")

# Ray and RLlib warn about their own internals (deprecations, CartPole debugging envs at import).
pytestmark = pytest.mark.filterwarnings("ignore")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    yield
    ray.shutdown()


def _one_iteration(cfg):
    algo = cfg.training(train_batch_size_per_learner=400, minibatch_size=200, num_epochs=1).build_algo()
    try:
        result = algo.train()
        kinds = algo.env_runner_group.foreach_env_runner(lambda r: type(r.env.unwrapped).__name__, local_env_runner=False)
    finally:
        algo.stop()
    return result, kinds


def test_rllib_ppo_on_the_plain_id_in_a_remote_runner(local_ray):
    from ray.rllib.algorithms.ppo import PPOConfig

    cfg = (PPOConfig().environment(ENV_ID, env_config={"max_episode_steps": 100})
           .env_runners(num_env_runners=1, num_envs_per_env_runner=2))
    result, kinds = _one_iteration(cfg)
    assert kinds == ["SyncVectorEnv"]
    assert result["env_runners"]["num_env_steps_sampled_lifetime"] >= 400
    assert result["env_runners"]["num_episodes_lifetime"] >= 4  # 100-step episodes: two rows, 400 steps
    assert np.isfinite(result["env_runners"]["episode_return_mean"])


def test_rllib_config_helper_steps_the_rust_engine(local_ray):
    import isobridge.rllib

    cfg = isobridge.rllib.config("PPO", env_config={"max_episode_steps": 100}, num_env_runners=1, num_envs_per_env_runner=4)
    result, kinds = _one_iteration(cfg)
    assert kinds == ["SlidingBridgeVectorEnv"]
    assert result["env_runners"]["num_episodes_lifetime"] >= 4
    with pytest.raises(ValueError, match="unknown reward weight"):
        isobridge.rllib.config("PPO", env_config={"reward_weights": {"nope": 1.0}})
    with pytest.raises(ValueError, match="`algo` must be one of"):
        isobridge.rllib.config("NoSuchAlgo")


@pytest.mark.parametrize("order", ["isobridge first", "ray first"])
def test_the_id_is_in_rays_registry_whichever_is_imported_first(order):
    import subprocess
    import sys

    imports = ["import isobridge", "import ray.tune.registry as r"]
    code = "; ".join(imports if order == "isobridge first" else imports[::-1]) + \
        f"; print(r._global_registry.contains(r.ENV_CREATOR, {ENV_ID!r}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "True", out.stderr[-2000:]
    light = subprocess.run([sys.executable, "-c", "import sys, isobridge; print('ray' in sys.modules)"], capture_output=True, text=True)
    assert light.stdout.strip() == "False"  # importing isobridge never imports Ray
