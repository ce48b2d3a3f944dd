"""The RL tools next to SB3, unchanged: rl-baselines3-zoo trains the shipped files, gymnasium's
``make_vec`` takes its keyword arguments, long records train in windows."""

from __future__ import annotations

import inspect
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import yaml

import isobridge
from isobridge import ENV_ID
from isobridge.policies import ALGOS, algo_class
from isobridge.registry import baseline
from isobridge.wrappers import ResidualAction

from conftest import ROOT

HYPERPARAMS = ROOT / "python" / "isobridge" / "hyperparams"
#: What rl-baselines3-zoo's ExperimentManager reads itself; every other key goes to the algorithm.
ZOO_KEYS = {"n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "env_wrapper", "vec_env_wrapper", "callback",
            "frame_stack", "monitor_kwargs", "noise_type", "noise_std"}


@pytest.mark.parametrize("algo", ALGOS)
def test_the_zoo_reads_only_keys_it_knows(algo):
    doc = yaml.safe_load((HYPERPARAMS / f"{algo}.yml").read_text())
    section = doc[ENV_ID]
    takes = set(inspect.signature(algo_class(algo).__init__).parameters)
    assert set(section) <= ZOO_KEYS | takes, set(section) - ZOO_KEYS - takes
    pk = section.get("policy_kwargs", {})
    assert isinstance(pk, dict) and "activation_fn" not in pk  # a name the zoo would pass on as a string


def test_rl_zoo3_trains_the_shipped_ppo_file(tmp_path):
    """The issue's command, as a user types it, with a one-update budget."""
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "isobridge",
           "--conf-file", str(HYPERPARAMS / "ppo.yml"), "-n", "8192", "--eval-freq", "-1", "--num-threads", "1", "--seed", "0",
           "-f", str(tmp_path / "logs")]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    run = tmp_path / "logs" / "ppo" / "isobridge-SlidingBridge-v1_1"
    assert (run / "isobridge-SlidingBridge-v1.zip").is_file() and (run / "isobridge-SlidingBridge-v1" / "vecnormalize.pkl").is_file()
    assert "total_timesteps | 8192" in " ".join(r.stdout.split())
    cfg = yaml.load((run / "isobridge-SlidingBridge-v1" / "config.yml").read_text(), Loader=yaml.UnsafeLoader)
    assert dict(cfg)["env_wrapper"] == [{"isobridge.wrappers.ResidualAction": {"base": "predictor"}}]


def test_residual_wrapper_on_the_single_env_is_the_base_law_at_zero_action():
    motions = [isobridge.synthetic(3, duration_s=2.0, rise_s=0.3, strong_end_s=1.2)]
    kw = dict(suite=motions, params={"tail_s": 0.5})
    wrapped = ResidualAction(gym.make(ENV_ID, **kw), base="predictor")
    plain = gym.make(ENV_ID, **kw)
    law = baseline("predictor").controller
    ow, _ = wrapped.reset(seed=4)
    op, _ = plain.reset(seed=4)
    done = False
    while not done:
        ow, rw, tw, uw, _ = wrapped.step(np.zeros(1, np.float32))
        op, rp, tp, up, _ = plain.step(np.asarray(law(op[None, :]), np.float32).reshape(1))
        np.testing.assert_array_equal(ow, op)
        assert rw == rp
        done = tw or uw
    with pytest.raises(ValueError, match="residual"):
        ResidualAction(gym.make(ENV_ID, **kw), base="no-such-law")


def test_make_vec_takes_max_episode_steps_like_the_single_env():
    n, k = 3, 37
    v = gym.make_vec(ENV_ID, num_envs=n, max_episode_steps=k)
    singles = [gym.make(ENV_ID, max_episode_steps=k) for _ in range(n)]
    obs, _ = v.reset(seed=11)
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=11 + i)
        np.testing.assert_array_equal(obs[i], o)
    rng = np.random.default_rng(0)
    ended = 0
    for t in range(2 * k + 2):  # two episodes and the NEXT_STEP resets between them
        a = rng.uniform(-0.2, 0.2, (n, 1)).astype(np.float32)
        obs, rew, term, trunc, info = v.step(a)
        assert np.all(trunc == ((t + 1) % (k + 1) == k)), t
        for i, e in enumerate(singles):
            if t % (k + 1) == k:  # the vector env's autoreset step: the single env resets itself
                o, _ = e.reset()
                np.testing.assert_array_equal(obs[i], o)
                continue
            o, r, te, tr, _ = e.step(a[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r and trunc[i] == tr and term[i] == te
        if trunc.any():
            assert info["_episode_metrics"].sum() == n and info["episode_metrics"]["duration_s"][0] == pytest.approx(k * 0.005)
        ended += int(trunc.sum())
    assert ended == 2 * n
    with pytest.raises(ValueError, match="max_episode_steps"):
        gym.make_vec(ENV_ID, num_envs=2, max_episode_steps=0)


def test_windows_of_long_records_are_drawn_after_everything_else():
    whole = gym.make(ENV_ID, suite="nearfield")
    win = gym.make(ENV_ID, suite="nearfield", window_s=4.0, params={"tail_s": 1.0})
    _, a = whole.reset(seed=5)
    _, b = win.reset(seed=5)
    rec = b["record"]
    assert rec.startswith(a["record"] + " [") and rec.endswith(" s]")
    start, end = (float(x) for x in rec.rsplit("[", 1)[1].rstrip(" s]").split("-"))
    assert end - start == pytest.approx(4.0, abs=0.011)
    for k in ("pga_g", "fmax", "df", "delay_s"):  # the PGA is the whole record's: scaled before the cut
        assert a[k] == b[k]
    steps = 0
    while True:
        *_, term, trunc, _ = win.step(np.zeros(1, np.float32))
        steps += 1
        if term or trunc:
            break
    assert steps == 1000  # 4 s of record + 1 s of tail at 5 ms
    _, c = win.reset(seed=5, options={"window_start_s": 0.0})
    assert c["record"].endswith("[0.00-4.00 s]")
    v = gym.make_vec(ENV_ID, num_envs=2, suite="nearfield", window_s=4.0, params={"tail_s": 1.0})
    _, info = v.reset(seed=5)
    assert info["record"][0] == rec
    with pytest.raises(ValueError, match="window_s"):
        gym.make(ENV_ID, window_s=-1.0)
    with pytest.raises(ValueError, match="window_start_s.*needs"):
        whole.reset(options={"window_start_s": 1.0})


def test_the_delay_channel_is_bounded_by_what_the_env_can_draw():
    env = gym.make(ENV_ID, actuator="slow-loop")
    hi = env.observation_space.high[5]
    assert 0.56 <= hi <= 0.562  # 56 ms (the draws' upper end) plus the rounding slack (0.1 ms), in units of 0.1 s
    seen = max(env.reset(seed=s)[0][5] for s in range(40))
    assert seen <= hi and seen > 0.5
    # The table's: its draws' slowest loop with the load cells (about 50 ms), plus the slack.
    table = gym.make(ENV_ID)
    hi_t = table.observation_space.high[5]
    seen = [table.reset(seed=s)[0][5] for s in range(40)]
    assert max(seen) <= hi_t <= max(seen) + 0.01 and 0.45 < min(seen)
    with pytest.raises(ValueError, match="max_delay_s"):
        env.reset(options={"delay_s": 0.2})
    wide = gym.make(ENV_ID, max_delay_s=0.3)
    o, _ = wide.reset(options={"delay_s": 0.2})
    assert wide.observation_space.contains(o)
    ideal = gym.make(ENV_ID, actuator="slow-loop", params=dict(delay_s=0.0, servo_freq_hz=0.0, spring_through_actuator=0.0), **isobridge.env.NO_RANDOMIZATION)
    assert ideal.observation_space.high[5] == pytest.approx(0.051, abs=1e-6)  # the hold of the 10 ms period: 5 ms


def test_the_zoo_on_the_batch_engine_logs_rollout_curves_on_windows(tmp_path):
    """python -m isobridge.zoo: the zoo's own train, its DummyVecEnv replaced by the batch engine."""
    cmd = [sys.executable, "-m", "isobridge.zoo", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "isobridge",
           "--conf-file", str(HYPERPARAMS / "ppo.yml"), "-n", "16384", "--eval-freq", "-1", "--num-threads", "1", "--seed", "0",
           "-f", str(tmp_path / "logs"), "--env-kwargs", "window_s:1.0", "params:{'tail_s':1.0}"]
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    out = " ".join(r.stdout.split())
    assert "ep_len_mean | 400" in out and "ep_rew_mean" in out  # 1 s windows + 1 s tail at 5 ms: episodes end, curves are logged
    run = tmp_path / "logs" / "ppo" / "isobridge-SlidingBridge-v1_1"
    rows = (run / "0.monitor.csv").read_text().splitlines()
    assert len(rows) > 2 + 16 and rows[1] == "r,l,t"


def test_the_batch_stands_in_for_the_zoo_vecenv_only_for_what_it_has():
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    from isobridge.sb3 import ResidualActionVecEnv
    from isobridge.zoo import batch_vec_env

    kw = dict(suite="artificial", params={"tail_s": 0.5})
    venv = sb3_make_vec_env(ENV_ID, n_envs=3, seed=7, env_kwargs=kw, wrapper_class=ResidualAction, vec_env_cls=batch_vec_env)
    assert isinstance(venv.venv, ResidualActionVecEnv) and venv.num_envs == 3
    obs = venv.reset()
    single = gym.make(ENV_ID, **kw)
    for i in range(3):  # row i seeded seed + i, as the zoo seeds its envs
        np.testing.assert_array_equal(obs[i], single.reset(seed=7 + i)[0])
    with pytest.raises(ValueError, match="ClipAction has no batch equivalent"):
        sb3_make_vec_env(ENV_ID, n_envs=2, env_kwargs=kw, wrapper_class=gym.wrappers.ClipAction, vec_env_cls=batch_vec_env)


def test_training_on_windows_selects_on_whole_validation_episodes(tmp_path):
    from isobridge.controllers import StiffnessPredictor
    from isobridge.registry import tuned
    from isobridge.training import load_hyperparams, train

    hp = load_hyperparams("ppo")
    hp.pop("_source")
    hp.update(n_envs=4, n_steps=128, batch_size=128, n_epochs=1, eval_freq=512, eval_seeds=[0])
    hp["env_kwargs"] = dict(hp["env_kwargs"], window_s=1.0, max_episode_steps=150, params={"tail_s": 0.5})
    cfg = tmp_path / "w.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    train("ppo", seed=0, timesteps=1024, config=cfg, out_dir=tmp_path / "m", progress_bar=False, tensorboard=False)
    curve = (tmp_path / "m" / "curve.csv").read_text().splitlines()
    rows = [dict(zip(curve[0].split(","), line.split(","))) for line in curve[1:]]
    assert int(float(rows[-1]["train_episodes"])) >= 4  # 1 s windows + 0.5 s tail: training episodes end
    kw = {"params": {"tail_s": 0.5}}
    base = isobridge.evaluate(StiffnessPredictor(tuned()["predictor_beta"]), suite="validation", seeds=[0], env_kwargs=kw, progress=False)
    passive = isobridge.evaluate("passive", suite="validation", seeds=[0], env_kwargs=kw, progress=False)
    whole = (base.peak_abs_accel_g.to_numpy() / passive.peak_abs_accel_g.to_numpy()).mean()
    assert float(rows[0]["val_peak_accel_ratio"]) == pytest.approx(whole, rel=1e-9)


def test_sb3s_own_load_with_the_env_accepts_every_shipped_model():
    """SB3's Model.load(path, env=...) compares the saved observation space with the env's: the
    shipped zips carry today's bounds (baselines/refresh_observation_spaces.py), so continuing their
    training with SB3 or the zoo (-i) works. (This unpickles: the shipped files are ours.)"""
    import json

    from isobridge.sb3 import make_vec_env

    folders = sorted(p.parent for p in (ROOT / "baselines" / "models").glob("*/seed*/model.zip"))
    assert len(folders) >= 12
    for folder in folders:
        meta = json.loads((folder / "meta.json").read_text())
        env_kwargs = {k: v for k, v in isobridge.env.env_kwargs_of(meta).items() if k not in ("window_s", "max_episode_steps")}
        venv = make_vec_env(1, seed=0, torch_threads=None, n_pending=meta["n_pending"], **env_kwargs)
        model = algo_class(meta["algo"]).load(str(folder / "model.zip"), env=venv, device="cpu")
        assert model.observation_space == venv.observation_space, folder
