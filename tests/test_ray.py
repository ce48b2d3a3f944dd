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
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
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


@pytest.mark.parametrize("controller", ["predictor", "baselines/models/ppo/seed0", "baselines/models/ppo_lstm/seed0"])
def test_sharded_evaluation_equals_the_local_run_number_for_number(local_ray, controller):
    from conftest import ROOT

    c = controller if "/" not in controller else str(ROOT / controller)
    kw = dict(suite="validation", seeds=[0, 1], progress=False, n_envs=16)  # two waves: 28 episodes
    local = isobridge.evaluate(c, **kw)
    sharded = isobridge.evaluate(c, executor="ray", **kw)
    pd.testing.assert_frame_equal(local, sharded, check_exact=True)
    with pytest.raises(ValueError, match="executor must be one of"):
        isobridge.evaluate(c, executor="dask", **kw)


def test_bench_on_ray_prints_the_local_numbers(local_ray):
    from isobridge.benchmark import bench
    from isobridge.cluster import shards

    local = bench("paper-retuned", split="validation", seeds=[0], progress=False)
    remote = bench("paper-retuned", split="validation", seeds=[0], progress=False, executor="ray")
    assert dict(local) == dict(remote)
    parts = shards(28, 16, 4)  # every episode once, each shard inside one wave
    assert sorted(i for p in parts for i in p) == list(range(28)) and all(len({i // 16 for i in p}) == 1 for p in parts)


def test_a_two_trial_tune_writes_the_tuning_tables(local_ray, tmp_path):
    import json

    from isobridge import tuning
    from isobridge.benchmark import score
    from isobridge.controllers import StiffnessPredictor
    from isobridge.registry import LOW_FRICTION

    # one setting of each law that is admissible on the validation split (tuning.md): the choice is it
    t = tuning.tune_classical(seeds=[0], q22_grid=[5.0], beta_grid=[0.1])
    paths = tuning.write_classical(t, str(tmp_path))
    assert sorted(p.rsplit("/", 1)[1] for p in paths) == ["tuning.json", "tuning.md"]
    assert json.loads((tmp_path / "tuning.json").read_text())["predictor_beta"] == 0.1
    md = (tmp_path / "tuning.md").read_text()
    assert "| predictor, beta | 0.1 |" in md and "| paper, Q22 | 5 |" in md
    # a trial's numbers are the local evaluation's
    kw = dict(suite="validation", seeds=[0], progress=False)
    passive, low = isobridge.evaluate("passive", **kw), isobridge.evaluate("passive", options=LOW_FRICTION, **kw)
    s = score(isobridge.evaluate(StiffnessPredictor(0.1), **kw), passive, low)
    assert t["predictor_grid"][0]["j1"] == s["j1"] and t["predictor_grid"][0]["mean_peak_disp_m"] == s["mean_peak_disp_m"]


def _cli(*args, cwd=None):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=900, cwd=cwd)


def test_cli_bench_ray_and_tune_designs(tmp_path):
    import json

    import yaml

    from conftest import ROOT

    base = ["bench", "--controller", "predictor", "--split", "validation", "--seeds", "0", "--json", "--no-progress"]
    a, b = _cli(*base), _cli(*base, "--ray")
    assert a.returncode == 0 and b.returncode == 0, b.stderr[-2000:]
    assert json.loads(a.stdout) == json.loads(b.stdout)
    # two designs, one trial each, tiny budgets; the runs and DESIGNS.md come back to --runs
    designs = []
    for name in ("ZE_ppo", "CA_cma"):
        doc = yaml.safe_load((ROOT / "baselines" / "designs" / f"{name}.yml").read_text())
        hp = doc["isobridge/SlidingBridge-v0"]  # the design study ran on -v0 (its files train it again, on slow-loop)
        hp.update(n_envs=2, eval_seeds=[0])
        if name.endswith("ppo"):
            hp.update(n_steps=64, batch_size=64, n_epochs=1)
        else:  # the search honours its budget in whole generations: a small one (4 candidates, 2 episodes)
            hp.update(popsize=4, seeds_per_generation=1, eval_freq=1000)
        hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 1.0}, window_s=5.0)
        f = tmp_path / f"T{name}.yml"
        f.write_text(f"# Design T{name}: {name} shrunk for a test.\n" + yaml.safe_dump(doc))
        designs.append(str(f))
    r = _cli("tune", "designs", *designs, "--timesteps", "8000", "--runs", str(tmp_path / "runs"))
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("TZE_ppo", "TCA_cma"):
        run = tmp_path / "runs" / name
        assert (run / "meta.json").is_file() and (run / "curve.csv").is_file()
        assert json.loads((run / "meta.json").read_text())["algo"] == name.rsplit("_", 1)[1]
    table = (tmp_path / "runs" / "DESIGNS.md").read_text()
    assert "| TZE_ppo | ZE_ppo shrunk for a test. |" in table and "| TCA_cma |" in table and "not run" not in table
    bad = _cli("tune", "designs", str(ROOT / "baselines" / "designs" / "ZA_ppo.yml"), "--runs", str(tmp_path / "runs"))
    assert bad.returncode == 2 and "ZA_ppo.yml: env_kwargs" in bad.stderr and "Traceback" not in bad.stderr


def test_bench_against_a_head_node_at_its_address(tmp_path):
    """`ray start --head` as a user starts it, `bench --ray HOST:PORT` against it: the local numbers.
    A HOST:PORT where no head answers is refused at once (Ray itself retries for minutes)."""
    import json
    import os
    import shutil
    import signal
    import socket
    import subprocess
    import sys
    import time

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    ray_cli = shutil.which("ray", path=os.path.dirname(sys.executable))
    head = subprocess.Popen([ray_cli, "start", "--head", "--block", "--port", str(port), "--num-cpus", "2", "--include-dashboard", "false",
                             "--disable-usage-stats", "--node-ip-address", "127.0.0.1"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        address = f"127.0.0.1:{port}"
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                socket.create_connection(address.rsplit(":", 1), timeout=1).close()  # type: ignore[arg-type]
                break
            except OSError:
                time.sleep(0.5)
        time.sleep(2)
        base = ["bench", "--controller", "paper", "--split", "validation", "--seeds", "0", "--json", "--no-progress"]
        there = _cli(*base, "--ray", address)
        assert there.returncode == 0, there.stderr[-2000:]
        assert json.loads(there.stdout) == json.loads(_cli(*base).stdout)
    finally:
        os.killpg(head.pid, signal.SIGTERM)
        head.wait(timeout=60)
        current = "/tmp/ray/ray_current_cluster"  # so that a later plain ray.init() does not look for this head
        if os.path.isfile(current) and open(current).read().strip().endswith(f":{port}"):
            os.remove(current)
    t = time.time()
    refused = _cli("bench", "--controller", "paper", "--split", "validation", "--seeds", "0", "--ray", f"127.0.0.1:{port}")
    assert refused.returncode == 2 and "no Ray head answers there" in refused.stderr and time.time() - t < 60
