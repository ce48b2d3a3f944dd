"""Training, model loading, the named baselines, the splits and the comparison benchmark."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("stable_baselines3")

import isobridge  # noqa: E402
from isobridge.registry import BASELINE_NAMES, baseline, controller, tuned  # noqa: E402
from isobridge.env import NO_RANDOMIZATION  # noqa: E402
from isobridge.controllers import StiffnessPredictor  # noqa: E402
from isobridge.policies import load_model  # noqa: E402
from isobridge.sb3 import ResidualActionVecEnv, make_vec_env  # noqa: E402
from isobridge.splits import SPLITS, TEST_EVENTS, VALIDATION_EVENTS, event_of, split_ids, split_motions  # noqa: E402
from isobridge.training import load_hyperparams  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "isobridge/SlidingBridge-v1"


def cli(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=timeout, cwd=ROOT)


# -- splits ---------------------------------------------------------------------------------------
def test_splits_are_disjoint_by_earthquake_and_cover_both_suites():
    events = {s: {event_of(suite, r) for suite, r, _ in split_ids(s)} for s in SPLITS}
    assert events["test"] == TEST_EVENTS and events["validation"] == VALIDATION_EVENTS
    assert not events["train"] & (TEST_EVENTS | VALIDATION_EVENTS)
    ids = [set(split_ids(s)) for s in SPLITS]
    assert sum(map(len, ids)) == 100 and len(set.union(*ids)) == 100  # every FEMA record in exactly one split
    for s in SPLITS:  # both components of a station stay together
        pairs = {(suite, r) for suite, r, _ in split_ids(s)}
        assert len(split_ids(s)) == 2 * len(pairs)
    assert len(split_motions("test")) == 26 and len(split_motions("validation")) == 14
    train = split_motions("train")
    assert len(train) == 60 + 24 and sum(m.name.startswith("synthetic:train:") for m in train) == 24


def test_named_suites_reach_the_splits():
    env = isobridge.env.SlidingBridgeEnv(suite="validation")
    assert len(env.motions) == 14
    with pytest.raises(ValueError, match="train"):
        isobridge.suites.suite("training")


# -- baselines ------------------------------------------------------------------------------------
def test_every_baseline_name_resolves_and_tuned_values_come_from_the_grid():
    for name in BASELINE_NAMES:
        assert baseline(name).name == name
    t = tuned()
    assert t["paper_retuned_q22"] in [r["q22"] for r in t["paper_grid"]]
    assert t["predictor_beta"] in [r["beta"] for r in t["predictor_grid"]]
    best = min((r for r in t["predictor_grid"] if r["admissible"]), key=lambda r: r["j1"])
    assert best["beta"] == t["predictor_beta"]
    with pytest.raises(ValueError, match="unknown controller|neither"):
        controller("magic")
    with pytest.raises(ValueError, match="q22"):
        baseline("passive", q22=50)


def test_predictor_cancels_the_predicted_spring_force():
    p = isobridge.default_params()
    law = StiffnessPredictor(0.5)
    obs = np.zeros((1, 12), np.float32)
    obs[0, 1] = 0.1  # x = 0.1 stroke = 30 mm, at rest, no acceleration
    m = p["weight_n"] / 9.80665
    k = m * (2 * np.pi / p["period_s"]) ** 2
    incline = p["weight_n"] * np.sin(np.radians(p["incline_deg"]))  # cancelled: about -0.0087 of the limit
    assert incline / p["force_limit_n"] == pytest.approx(-0.0087, abs=2e-4)
    assert law(obs)[0, 0] == pytest.approx((0.5 * k * 0.03 + incline) / p["force_limit_n"], rel=1e-5)
    obs[0, 2] = 0.1  # + 0.05 m/s: the prediction moves x by v * tau (tau = the observed equivalent delay, hold included)
    obs[0, 5] = 0.48
    x_hat = 0.03 + 0.05 * 0.048
    assert law(obs)[0, 0] == pytest.approx((0.5 * (k * x_hat + law.c * 0.05) + incline) / p["force_limit_n"], rel=1e-5)


def test_residual_wrapper_with_zero_correction_is_its_base():
    motions = [isobridge.synthetic(s, duration_s=2.0, rise_s=0.3, strong_end_s=1.2) for s in range(2)]
    kw = dict(suite=motions, params={"tail_s": 0.5})
    base = StiffnessPredictor(0.8)
    wrapped = ResidualActionVecEnv(make_vec_env(2, seed=0, **kw), base)
    plain = make_vec_env(2, seed=0, **kw)
    ow, op = wrapped.reset(), plain.reset()
    moved = 0.0
    for _ in range(300):  # through the autoresets
        wrapped.step_async(np.zeros((2, 1), np.float32))
        plain.step_async(base(op))
        ow, rw, dw, _ = wrapped.step_wait()
        op, rp, dp, _ = plain.step_wait()
        np.testing.assert_array_equal(ow, op)
        np.testing.assert_array_equal(rw, rp)
        moved = max(moved, float(np.abs(base(op)).max()))
    assert moved > 0.01  # the base really acted
    # and a correction is added to the base, then clipped to the force limit
    wrapped.step_async(np.full((2, 1), 5.0, np.float32))
    obs, *_ = wrapped.step_wait()
    assert np.all(obs[:, 6] == 1.0)  # observation 6: the command issued one step ago


# -- hyperparameters ------------------------------------------------------------------------------
def test_shipped_hyperparameters_load():
    from isobridge.policies import ALGOS, SEARCH_ALGOS

    for algo in ALGOS + SEARCH_ALGOS:
        hp = load_hyperparams(algo)
        assert hp["n_timesteps"] >= 1 and hp["env_kwargs"]["suite"] == "train"


def test_bad_hyperparameter_files_are_named(tmp_path):
    f = tmp_path / "h.yml"
    f.write_text("other-env: {n_timesteps: 10, n_envs: 1}\n")
    with pytest.raises(ValueError, match=r"h\.yml.*no section for env id"):
        load_hyperparams("ppo", f)
    # The zoo's string form is read, never evaluated: code in it is refused.
    f.write_text(f"{ENV_ID}: {{n_timesteps: 10, n_envs: 1, policy_kwargs: 'dict(net_arch=[8], activation_fn=nn.ReLU)'}}\n")
    assert load_hyperparams("ppo", f)["policy_kwargs"] == {"net_arch": [8], "activation_fn": "relu"}
    for bad in ("__import__('os').system('true')", "dict(net_arch=[8], activation_fn=os.system)", "dict(**x)", "dict(net_arch=f())"):
        f.write_text(yaml.safe_dump({ENV_ID: {"n_timesteps": 10, "n_envs": 1, "policy_kwargs": bad}}))
        with pytest.raises(ValueError, match="policy_kwargs.*read, not evaluated"):
            load_hyperparams("ppo", f)
    f.write_text(yaml.safe_dump({ENV_ID: {"n_timesteps": 10, "n_envs": 1}, "isobridge": {"n_steps": 64}}))
    with pytest.raises(ValueError, match="'isobridge': unknown key `n_steps`"):
        load_hyperparams("ppo", f)
    f.write_text(yaml.safe_dump({ENV_ID: {"n_timesteps": 10, "n_envs": 1, "eval_freq": 5}, "isobridge": {"eval_freq": 9}}))
    with pytest.raises(ValueError, match="`eval_freq` is given in both"):
        load_hyperparams("ppo", f)
    f.write_text(yaml.safe_dump({ENV_ID: {"n_timesteps": 10, "n_envs": 1, "env_wrapper": "gymnasium.wrappers.ClipAction"}}))
    with pytest.raises(ValueError, match="env_wrapper.*may hold only isobridge.wrappers.ResidualAction"):
        load_hyperparams("ppo", f)
    f.write_text(f"{ENV_ID}: {{n_timesteps: -3, n_envs: 1}}\n")
    with pytest.raises(ValueError, match="n_timesteps"):
        load_hyperparams("ppo", f)
    f.write_text(f"{ENV_ID}: [unclosed\n")
    with pytest.raises(ValueError, match="not valid YAML"):
        load_hyperparams("ppo", f)
    with pytest.raises(ValueError, match="no such file"):
        load_hyperparams("ppo", tmp_path / "missing.yml")
    r = cli("train", "--algo", "ppo", "--config", str(tmp_path / "missing.yml"))
    assert r.returncode == 2 and "no such file" in r.stderr and "Traceback" not in r.stderr


# -- a short training run, end to end -------------------------------------------------------------
@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    hp = load_hyperparams("ppo")
    hp.pop("_source")
    hp.update(n_envs=4, n_steps=256, batch_size=256, n_epochs=2, eval_freq=1024, eval_seeds=[0], residual="predictor")
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 1.0})
    cfg = out / "ppo.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    r = cli("train", "--algo", "ppo", "--seed", "3", "--timesteps", "2048", "--config", str(cfg), "--out", str(out / "m"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "kept the checkpoint" in r.stdout
    return out / "m"


def test_short_training_writes_everything(short_run):
    for name in ("model.zip", "normalization.json", "final_model.zip", "final_normalization.json", "config.yml", "cmdline.txt",
                 "meta.json", "curve.csv", "curve.png"):
        assert (short_run / name).is_file(), name
    assert list((short_run / "tb").rglob("events.out.tfevents.*"))
    meta = json.loads((short_run / "meta.json").read_text())
    assert meta["algo"] == "ppo" and meta["seed"] == 3 and meta["env_seed"] == 30000
    assert meta["timesteps_done"] >= 2048 and meta["residual"]["controller"] == "predictor"
    assert meta["git_revision"] and meta["kept_checkpoint"]["timesteps"] > 0
    assert "train --algo ppo" in (short_run / "cmdline.txt").read_text()
    doc = yaml.safe_load((short_run / "config.yml").read_text())
    cfg = doc[ENV_ID]
    assert cfg["n_timesteps"] == 2048 and cfg["n_envs"] == 4
    # the shipped files' layout: the zoo's keys under the env id, isobridge's own beside them
    assert cfg["env_wrapper"] == [{"isobridge.wrappers.ResidualAction": {"base": "predictor", "scale": 1.0}}]
    assert "eval_freq" in doc["isobridge"] and "eval_freq" not in cfg and "residual" not in cfg
    again = load_hyperparams("ppo", short_run / "config.yml")
    assert again["residual"] == "predictor" and again["n_envs"] == 4
    curve = (short_run / "curve.csv").read_text().splitlines()
    assert curve[0].startswith("timesteps,wall_s,train_ep_return_mean") and len(curve) >= 3


def test_a_loaded_feed_forward_policy_acts_as_sb3s_predict():
    """LearnedPolicy steps SB3's deterministic predict without its per-call mode walk: the same
    actions bit for bit, one row or a batch, for every shipped PPO, SAC and TQC model, also after
    the policy was put back in training mode."""
    from isobridge.policies import LearnedPolicy, load_model

    rng = np.random.default_rng(0)
    models = [m for m in map(load_model, sorted(str(d) for d in (ROOT / "baselines" / "models").glob("*/seed*")))
              if isinstance(m, LearnedPolicy) and not m.recurrent]
    assert {m.meta["algo"] for m in models} >= {"ppo", "sac", "tqc"}
    for m in models:
        m.model.policy.set_training_mode(True)
        for shape in [(m.obs_dim,), (1, m.obs_dim), (7, m.obs_dim)]:
            obs = (3 * rng.normal(size=shape)).astype(np.float32)
            got = m.predict(obs)[0]
            want, _ = m.model.predict(m.normalize(obs), deterministic=True)
            want = np.asarray(want, dtype=np.float32)
            if m.base is not None:
                want = np.clip(np.asarray(m.base(obs), dtype=np.float32).reshape(want.shape) + m.residual_scale * want, -1.0, 1.0)
            assert got.shape == want.shape and np.array_equal(got, want), (m.path, shape)
            assert not m.model.policy.training


def test_saved_model_loads_and_evaluates_like_the_cli(short_run, pacoima):
    pol = load_model(short_run)
    assert pol.n_pending == 1 and pol.base is not None  # the table's transport delay, at most 2 ms, is within one 5 ms period
    assert load_model(short_run / "model.zip").obs_dim == pol.obs_dim
    a = pol(np.zeros((3, pol.obs_dim), np.float32))
    assert a.shape == (3, 1) and np.all(np.abs(a) <= 1)
    r = cli("evaluate", "--controller", str(short_run), "--record", str(pacoima), "--pga", "0.3", "--set", "tail_s=1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    s = cli("simulate", "--record", str(pacoima), "--pga", "0.3", "--set", "tail_s=1", "--json")
    assert set(out) >= set(json.loads(s.stdout)) - {"q22", "r"}
    assert out["delay_s"] == pytest.approx(0.0005) and out["equivalent_delay_s"] == pytest.approx(0.048, abs=5e-4) and out["params"]["fmax"] == 0.22
    with pytest.raises(ValueError, match="takes 7 observations"):
        pol(np.zeros((1, 6), np.float32))


def _train_briefly_from_base(tmp_path, algo, timesteps, **updates):
    """Train ``algo`` for a few steps; check it started exactly at its base (zero_init_action: before
    any update the policy is the tuned predictor) and return its loaded folder and hyperparameters."""
    from isobridge.training import train

    hp = load_hyperparams(algo)
    hp.pop("_source")
    hp.update(eval_freq=10**9, eval_seeds=[0], **updates)
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 0.0})
    cfg = tmp_path / "c.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    meta = train(algo, seed=1, timesteps=timesteps, config=cfg, out_dir=tmp_path / "m", progress_bar=False, tensorboard=False)
    assert meta["algo"] == algo and meta["timesteps_done"] >= timesteps and (tmp_path / "m" / "model.zip").is_file()
    curve = (tmp_path / "m" / "curve.csv").read_text().splitlines()
    start = dict(zip(curve[0].split(","), curve[1].split(",")))
    kwargs = {k: v for k, v in hp["env_kwargs"].items() if k != "suite"}
    base = isobridge.evaluate(StiffnessPredictor(tuned()["predictor_beta"]), suite="validation", seeds=[0], env_kwargs=kwargs, progress=False)
    passive = isobridge.evaluate("passive", suite="validation", seeds=[0], env_kwargs=kwargs, progress=False)
    ratio = (base.peak_abs_accel_g.to_numpy() / passive.peak_abs_accel_g.to_numpy()).mean()
    assert float(start["val_peak_accel_ratio"]) == pytest.approx(ratio, rel=1e-9)
    pol = load_model(tmp_path / "m")
    assert pol.base is not None
    return pol, meta


@pytest.mark.parametrize("algo", ["td3", "sac", "tqc"])
def test_off_policy_algorithms_train_briefly_and_start_at_their_base(tmp_path, algo):
    pol, meta = _train_briefly_from_base(tmp_path, algo, 300, n_envs=2, learning_starts=100, batch_size=64)
    assert not pol.recurrent
    assert ("sb3_contrib" in meta["versions"]) == (algo == "tqc")


def test_recurrent_ppo_carries_its_state(tmp_path, pacoima):
    pol, meta = _train_briefly_from_base(tmp_path, "ppo_lstm", 512, n_envs=2, n_steps=128, batch_size=128, n_epochs=1)
    assert pol.recurrent and meta["versions"]["sb3_contrib"]
    obs = np.random.default_rng(0).uniform(-1, 1, (3, pol.obs_dim)).astype(np.float32)
    a1, s1 = pol.predict(obs, episode_start=np.ones(3, bool))
    a2, s2 = pol.predict(obs, state=s1, episode_start=np.zeros(3, bool))
    assert a1.shape == (3, 1) and np.all(np.abs(a1) <= 1)
    # the LSTM's state moves on from step to step, and a new episode starts it afresh
    assert not np.array_equal(s1[0], s2[0])
    a3, s3 = pol.predict(obs, state=s2, episode_start=np.ones(3, bool))
    np.testing.assert_array_equal(a3, a1)
    np.testing.assert_array_equal(s3[0], s1[0])
    with pytest.raises(TypeError, match="recurrent"):
        pol(obs)
    r = cli("evaluate", "--controller", str(tmp_path / "m"), "--record", str(pacoima), "--pga", "0.3", "--set", "tail_s=0", "--json")
    assert r.returncode == 0, r.stderr
    assert np.isfinite(json.loads(r.stdout)["peak_abs_accel_g"])


def test_missing_model_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="no model.zip"):
        load_model(tmp_path)
    r = cli("evaluate", "--controller", str(tmp_path / "nothing"), "--record", "artificial")
    assert r.returncode == 2 and "neither a known name" in r.stderr


# -- the evaluate CLI on the baselines ------------------------------------------------------------
def test_evaluate_cli_passive_equals_simulate(pacoima):
    args = ("--record", str(pacoima), "--pga", "0.4", "--set", "tail_s=2", "--json")
    e = json.loads(cli("evaluate", "--controller", "passive", *args).stdout)
    s = json.loads(cli("simulate", "--controller", "passive", *args).stdout)
    assert set(e) == set(s)
    for k in ("peak_abs_accel_g", "peak_rel_disp_m", "rms_abs_accel_g", "residual_disp_m"):
        assert e[k] == pytest.approx(s[k], rel=1e-12), k
    # `paper` is the law as the table's computer ran it (sampled), `simulate` runs it in the physics loop.
    p = json.loads(cli("evaluate", "--controller", "paper", "--q22", "50", *args).stdout)
    m = isobridge.read_at2(pacoima).scaled_to_pga(0.4)
    ref = isobridge.evaluate(isobridge.PaperLaw(50), suite=[m], env_kwargs=dict(pga_g=None, params={"tail_s": 2}, **NO_RANDOMIZATION), progress=False)
    assert p["peak_abs_accel_g"] == ref.peak_abs_accel_g[0] and p["q22"] == 50
    sp = json.loads(cli("simulate", "--controller", "paper", "--q22", "50", *args).stdout)
    assert p["peak_abs_accel_g"] != sp["peak_abs_accel_g"] and p["peak_abs_accel_g"] == pytest.approx(sp["peak_abs_accel_g"], rel=0.2)
    ideal = json.loads(cli("evaluate", "--controller", "paper-ideal", *args).stdout)
    assert ideal["delay_s"] == 0 and ideal["peak_abs_accel_g"] < e["peak_abs_accel_g"]
    lf = json.loads(cli("evaluate", "--controller", "passive-lowfriction", *args).stdout)
    assert lf["params"]["fmax"] == 0.12 and lf["params"]["df"] == 0.11


def test_evaluate_cli_errors():
    r = cli("evaluate", "--controller", "passive", "--record", "artificial", "--q22", "5")
    assert r.returncode == 2 and "q22" in r.stderr
    r = cli("evaluate", "--controller", "passive", "--record", "artificial", "--set", "fmax=-1")
    assert r.returncode == 2 and "fmax" in r.stderr


def test_randomize_draws_friction_and_delay_from_the_seed():
    a = json.loads(cli("evaluate", "--controller", "passive", "--record", "artificial", "--set", "tail_s=0", "--randomize", "--seed", "4", "--json").stdout)
    b = json.loads(cli("evaluate", "--controller", "passive", "--record", "artificial", "--set", "tail_s=0", "--randomize", "--seed", "4", "--json").stdout)
    assert a == b and 0.17 <= a["params"]["fmax"] <= 0.22 and 0.045 <= a["equivalent_delay_s"] <= 0.050
    assert a["delay_s"] != 0.0005 and 0.0005 <= a["delay_s"] <= 0.002 and 0.01 <= a["params"]["fmax"] - a["params"]["df"] <= 0.06
    assert 85 <= a["params"]["servo_freq_hz"] <= 125
    c = json.loads(cli("evaluate", "--controller", "passive", "--record", "artificial", "--set", "tail_s=0", "--randomize", "--seed", "4",
                       "--actuator", "slow-loop", "--json").stdout)
    assert 0.040 <= c["equivalent_delay_s"] <= 0.056 and 6.5 <= c["params"]["servo_freq_hz"] <= 9.5


# -- the shipped models ---------------------------------------------------------------------------
SHIPPED = sorted((ROOT / "baselines" / "models").glob("*/seed*/model.zip"))


def test_ppo_and_sac_ship_three_seeds_each():
    algos = [p.parent.parent.name for p in SHIPPED]
    assert algos.count("ppo") >= 3 and algos.count("sac") >= 3


@pytest.mark.parametrize("path", SHIPPED, ids=[f"{p.parent.parent.name}-{p.parent.name}" for p in SHIPPED])
def test_every_shipped_model_loads_and_evaluates(path):
    d = path.parent
    meta = json.loads((d / "meta.json").read_text())
    assert meta["algo"] == d.parent.name and f"seed{meta['seed']}" == d.name
    for f in ("config.yml", "cmdline.txt", "curve.csv", "curve.png"):
        assert (d / f).is_file(), f
    assert not list(d.glob("*.pkl")), "a shipped model must not need unpickling"
    assert (d / "normalization.json").is_file() == bool(meta["normalize_obs"])
    pol = load_model(d)
    motion = isobridge.synthetic(1, duration_s=3.0, rise_s=0.5, strong_end_s=2.0)
    df = isobridge.evaluate(pol, suite=[motion], seeds=[0], env_kwargs={"n_pending": pol.n_pending, "params": {"tail_s": 1.0}}, progress=False)
    assert np.isfinite(df.peak_abs_accel_g).all() and not df.diverged.any()


# -- the comparison benchmark ---------------------------------------------------------------------
SUMMARY_COLUMNS = {"controller", "kind", "models", "episodes", "peak_abs_accel_g", "rms_abs_accel_g", "peak_rel_disp_m",
                   "abs_residual_mm", "peak_force_pct_w", "saturated_pct", "J1", "J2", "J3", "worst_J1", "worst_J1_record",
                   "J1_win_pct", "stroke_exceeded", "stop_contacts", "admissible", "J1_episode_std", "J1_vs_predictor"}


def test_compare_quick_writes_the_documented_tables(tmp_path):
    import pandas as pd

    r = subprocess.run([sys.executable, str(ROOT / "experiments/comparison/comparison.py"), "--quick", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    s = pd.read_csv(tmp_path / "summary.csv")
    assert SUMMARY_COLUMNS <= set(s.columns)
    assert {c + "_std" for c in ("J1", "peak_abs_accel_g")} <= set(s.columns)
    assert set(BASELINE_NAMES) <= set(s.controller)
    assert s.set_index("controller").loc["passive", "J1"] == pytest.approx(1.0)
    if SHIPPED:
        assert {"ppo", "sac", "cma"} <= set(s.controller)
    for f in ("episodes.csv", "per_model.csv", "per_record.csv", "summary.md", "floor.csv", "bars.png", "time_history.png", "RESULTS.md"):
        assert (tmp_path / f).is_file(), f
    text = (tmp_path / "RESULTS.md").read_text()
    assert "## Who wins where" in text and "**predictor**" in text
    # the target is decided from the numbers, and the floor is reported under every actuator preset
    assert "The target is **met**" in text or "The target is **missed**" in text
    floors = pd.read_csv(tmp_path / "floor.csv")
    from isobridge.params import ACTUATORS, DEFAULT_ACTUATOR

    assert list(dict.fromkeys(floors.actuator)) == [DEFAULT_ACTUATOR] + [a for a in ACTUATORS if a != DEFAULT_ACTUATOR]
    assert set(floors.controller) >= {"passive", "predictor"} and "passive-lowfriction" not in set(floors.controller)
    p = floors.set_index(["actuator", "controller"])
    for a in ACTUATORS:
        assert p.loc[(a, "passive"), "J1"] == pytest.approx(1.0) and p.loc[(a, "passive"), "floor_reached"] == pytest.approx(0.0)
    # each is a different actuator: the predictor's J1 moves
    assert len({p.loc[(a, "predictor"), "J1"] for a in ACTUATORS}) == len(ACTUATORS)


@pytest.mark.parametrize("name", ["predictor", "paper", "paper-retuned"])
def test_residual_bases_come_from_the_registry_and_freeze_their_constants(name):
    from isobridge.policies import residual_base

    c = baseline(name).controller
    spec = {"controller": name, **c.spec(), "scale": 0.5}
    rebuilt = residual_base(spec)
    obs = np.random.default_rng(0).uniform(-0.5, 0.5, (8, 12)).astype(np.float32)
    assert np.array_equal(rebuilt(obs), c(obs))
    # The former stored form still loads.
    assert isinstance(residual_base({"controller": "predictor", "beta": 1.0}), StiffnessPredictor)
    with pytest.raises(ValueError, match="classical law"):
        residual_base({"controller": "x", "law": "magic"})
