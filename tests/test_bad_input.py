"""The bad-input campaign, kept: every case ends in success or one clear line naming the problem,
never an abort, a panic, a traceback, a NaN observation, a hang, or code run from a model file.

Readers are also fuzzed in Rust (env/tests/robust_readers.rs); here the same inputs go through the
CLI and the Python API, with parameter extremes, crafted model folders and interrupts. Bounded:
about a minute on 2 cores.
"""

from __future__ import annotations

import base64
import json
import math
import os
import pickle
import random
import re
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import isobridge
from isobridge import cli
from isobridge.modelio import ModelFileError
from isobridge.policies import load_model

from conftest import ROOT

SHIPPED_PPO = ROOT / "baselines" / "models" / "ppo" / "seed0"
SHIPPED_SAC = ROOT / "baselines" / "models" / "sac" / "seed0"


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """The CLI in-process: any exception it does not turn into an error line fails the test."""
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def assert_one_line_error(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("isobridge: error: "), err
    assert "Traceback" not in err and "panicked" not in err
    assert len(lines[0]) < 600, lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])


def at2(tmp_path: Path, name: str, units: str, header: str, body: str) -> Path:
    p = tmp_path / name
    p.write_text(f"PEER NGA STRONG MOTION DATABASE RECORD\nTEST EVENT\nACCELERATION TIME SERIES IN UNITS OF {units}\n{header}\n{body}\n")
    return p


# -- records --------------------------------------------------------------------------------------
CRAFTED_HEADERS = [
    ("NPTS= 1000000000000, DT= 0.01 SEC", "more values than the file"),  # used to reserve 8 TB: abort
    ("NPTS= 1e20, DT= 0.01 SEC", "more values than the file"),  # used to panic: capacity overflow
    ("NPTS= 4, DT= 1e300 SEC", "DT = 1e300"),  # used to run for ever
    ("NPTS= 4, DT= nan SEC", "DT = `nan`"),
    ("NPTS= 4, DT= -0.01 SEC", "DT = `-0.01`"),
    ("NPTS= 2.5, DT= 0.01 SEC", "NPTS = `2.5`"),
    ("NPTS= -4, DT= 0.01 SEC", "NPTS = `-4`"),
    ("NPTS= 4", "no DT"),
]


@pytest.mark.parametrize("header,needle", CRAFTED_HEADERS)
def test_crafted_at2_headers_give_one_line_naming_file_and_line(tmp_path, capsys, header, needle):
    p = at2(tmp_path, "crafted.AT2", "G", header, " 0.1 0.2 0.3 0.4")
    code, _, err = run_cli(capsys, "simulate", "--record", str(p))
    assert_one_line_error(code, err, f"{p}, line 4", needle)


def test_crafted_npts_in_a_fresh_process_exits_2_not_134(tmp_path):
    p = at2(tmp_path, "crafted.AT2", "G", "NPTS= 1000000000000, DT= 0.01 SEC", " 0.1")
    r = subprocess.run([sys.executable, "-m", "isobridge.cli", "simulate", "--record", str(p)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and str(p) in r.stderr, r.stderr


def test_units_in_the_header_are_honoured_and_implausible_peaks_refused(tmp_path, capsys):
    cm = at2(tmp_path, "cm.AT2", "CM/SEC/SEC", "NPTS= 4, DT= 0.01 SEC", " 100.0 450.0 -20.0 3.0")
    assert isobridge.read_at2(cm).pga_g == pytest.approx(4.5 / 9.80665)
    g = at2(tmp_path, "g.AT2", "G", "NPTS= 4, DT= 0.01 SEC", " 100.0 450.0 -20.0 3.0")
    code, _, err = run_cli(capsys, "simulate", "--record", str(g))
    assert_one_line_error(code, err, f"{g}, line 5", "450", "units")
    assert isobridge.read_at2(g, max_pga_g=None).pga_g == pytest.approx(450)
    assert run_cli(capsys, "simulate", "--record", str(g), "--max-pga", "1000", "--set", "tail_s=0.1")[0] == 0
    vel = at2(tmp_path, "v.AT2", "CM/S", "NPTS= 4, DT= 0.01 SEC", " 1 2 3 4")
    code, _, err = run_cli(capsys, "simulate", "--record", str(vel))
    assert_one_line_error(code, err, "velocity")
    # A CSV of cm/s^2 values taken for g is refused; with its unit it reads right.
    csv = tmp_path / "cm.csv"
    csv.write_text("time,accel\n0,10\n0.01,980\n0.02,-50\n")
    code, _, err = run_cli(capsys, "simulate", "--record", str(csv))
    assert_one_line_error(code, err, f"{csv}, line 3", "980")
    assert isobridge.read_table(csv, unit="cm/s2").pga_g == pytest.approx(9.8 / 9.80665)


def test_carriage_return_only_and_bad_first_rows(tmp_path, capsys):
    mac = tmp_path / "mac.AT2"
    mac.write_bytes(b"A\rB\rACCELERATION IN UNITS OF G\rNPTS= 3, DT= 0.01 SEC\r 0.1 0.2\r 0.3\r")
    assert isobridge.read_at2(mac).accel.size == 3
    for row, bad in (("0,nan", "nan"), ("0.00,0.3O", "0.3O")):
        p = tmp_path / "bad.csv"
        p.write_text(f"{row}\n0.01,0.2\n0.02,0.1\n")
        code, _, err = run_cli(capsys, "simulate", "--record", str(p))
        assert_one_line_error(code, err, f"{p}, line 1", bad)
    huge = tmp_path / "huge.csv"
    huge.write_text("0," + "7" * 2_000_000 + "x\n")
    code, _, err = run_cli(capsys, "simulate", "--record", str(huge))
    assert_one_line_error(code, err, "characters")
    binary = tmp_path / "bin.AT2"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe" * 50)
    code, _, err = run_cli(capsys, "simulate", "--record", str(binary))
    assert_one_line_error(code, err, str(binary), "UTF-8")


def test_mutated_records_through_the_cli(tmp_path, capsys, pacoima):
    """A seeded mutator over a real record's head: accepted, or one line naming the file."""
    lines = pacoima.read_text().splitlines()
    body = lines[4:24]
    n = sum(len(b.split()) for b in body)
    base = "\n".join(lines[:3] + [f"NPTS= {n}, DT= .0100 SEC"] + body) + "\n"
    rng = random.Random(11)
    junk = ["", "x", "-", "nan", "inf", "1e999", "NPTS=", "DT=", "\r", "\x00", "é", "UNITS OF CM/S", "9" * 50]
    outcomes = {0: 0, 2: 0}
    for i in range(60):
        s = list(base)
        for _ in range(rng.randint(1, 4)):
            at = rng.randrange(len(s) + 1)
            op = rng.randrange(3)
            if op == 0:
                del s[at:at + rng.randint(1, 20)]
            elif op == 1:
                s[at:at] = list(rng.choice(junk))
            else:
                s = s[:at]
        p = tmp_path / f"m{i}.AT2"
        p.write_text("".join(s), encoding="utf-8")
        code, _, err = run_cli(capsys, "simulate", "--record", str(p), "--set", "tail_s=0.1", "--json")
        if code != 0:
            assert_one_line_error(code, err, str(p))
        outcomes[code] += 1
    assert outcomes[0] > 0 and outcomes[2] > 0, outcomes


# -- runaway work ---------------------------------------------------------------------------------
@pytest.mark.parametrize("args,needle", [
    (("--set", "control_dt_s=1e9"), "control_dt_s"),
    (("--set", "physics_dt_s=1e-9"), "physics_dt_s"),
    # 3,620 s at 1 us: 3.6e9 substeps, about 7 minutes of one core (measured): over the bound.
    (("--set", "physics_dt_s=1e-6", "--set", "control_dt_s=0.001", "--set", "tail_s=3600"), "physics steps"),
])
def test_settings_that_would_run_for_hours_are_refused_quickly(capsys, args, needle):
    t = time.perf_counter()
    code, _, err = run_cli(capsys, "simulate", "--record", "artificial", *args)
    assert_one_line_error(code, err, needle)
    assert time.perf_counter() - t < 30


def test_one_column_dt_is_bounded(tmp_path, capsys):
    p = tmp_path / "one.txt"
    p.write_text("0.1\n0.2\n")
    code, _, err = run_cli(capsys, "simulate", "--record", str(p), "--dt", "1e300")
    assert_one_line_error(code, err, "dt = 1e300")


def test_ctrl_c_stops_a_long_simulate_within_a_second(tmp_path):
    # 20,000 s of record: about half a minute of compute in one Rust call.
    p = tmp_path / "long.txt"
    p.write_text("\n".join(f"{0.1 * math.sin(0.05 * i):.5f}" for i in range(2_000_000)) + "\n")
    # The CLI as from a terminal, whatever launched this suite: a shell running it in the background
    # hands SIGINT down ignored, and Python then keeps ignoring it (as it should under nohup), which
    # made this test wait for the whole run. So the child takes Ctrl-C as an interactive Python does.
    terminal = "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); runpy.run_module('isobridge.cli', run_name='__main__')"
    proc = subprocess.Popen([sys.executable, "-c", terminal, "simulate", "--record", str(p), "--dt", "0.01"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(4.0)
    assert proc.poll() is None, "finished before the interrupt; the test needs a longer record"
    t = time.perf_counter()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert time.perf_counter() - t < 1.5
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err


def test_long_history_is_refused_not_allocated():
    env = gym.make("isobridge/SlidingBridge-v1", suite=[isobridge.synthetic(0, duration_s=40.0)], record_history=True,
                   params={"physics_dt_s": 1e-6, "control_dt_s": 1e-6, "tail_s": 0.0}, n_pending=0)
    with pytest.raises(ValueError, match="history of .* GB"):
        env.reset(seed=0)


# -- parameter extremes ---------------------------------------------------------------------------
EXTREMES = [0.0, -1.0, math.nan, math.inf, -math.inf, 1e308, 1e-308, 1e-25, 1e9]


@pytest.mark.parametrize("name", sorted(isobridge.default_params()))
def test_every_parameter_at_its_extremes(name):
    """Each value is refused naming the field, or the env runs with finite observations."""
    motion = isobridge.synthetic(0, duration_s=1.0, rise_s=0.2, strong_end_s=0.6)
    for v in EXTREMES:
        try:
            env = gym.make("isobridge/SlidingBridge-v1", suite=[motion], params={name: v, "tail_s": 0.2} if name != "tail_s" else {name: v})
            obs, _ = env.reset(seed=0)
        except ValueError as e:
            assert name in str(e), (name, v, str(e))
            continue
        assert np.isfinite(obs).all(), (name, v)
        for _ in range(5):
            obs, r, term, trunc, info = env.step(np.array([0.5], np.float32))
            assert np.isfinite(obs).all() and np.isfinite(r), (name, v)
            if term or trunc:
                break


@pytest.mark.parametrize("bad", ["weight_n=1e-308", "fmax=1e308", "period_s=1e-308", "damping_ratio=1e308", "physics_dt_s=1e-25", "physics_dt_s=1e-12"])
def test_cli_parameter_extremes_are_one_line(capsys, bad):
    code, _, err = run_cli(capsys, "simulate", "--record", "artificial", "--set", bad)
    assert_one_line_error(code, err, bad.split("=")[0])


def test_env_configuration_errors_come_at_make():
    for kw, needle in ((dict(reward_weights={"accel": math.nan}), "reward weight `accel`"),
                       (dict(actuator="slow-loop", params={"physics_dt_s": 1e-6, "control_dt_s": 1e-6}), "control_dt_s"),  # 56 ms of past commands
                       (dict(n_pending=10**6), "n_pending")):
        with pytest.raises(ValueError, match=needle):
            gym.make("isobridge/SlidingBridge-v1", **kw)


# -- model folders --------------------------------------------------------------------------------
class _Marker:
    """Unpickling this creates a file: proof that code ran."""

    def __init__(self, path: str):
        self.path = path

    def __reduce__(self):
        return (open, (self.path, "w"))


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("tb"))
    return dst


def _rewrite_data(zip_path: Path, edit) -> None:
    with zipfile.ZipFile(zip_path) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    data = json.loads(entries["data"])
    edit(data)
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as z:
        for n, b in entries.items():
            z.writestr(n, b)


def test_shipped_models_load_without_unpickling(monkeypatch):
    import cloudpickle

    def refuse(*a, **k):
        raise AssertionError("something was unpickled")

    monkeypatch.setattr(pickle, "loads", refuse)
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(cloudpickle, "loads", refuse)
    for d in (SHIPPED_PPO, SHIPPED_SAC):
        pol = load_model(d)
        assert np.isfinite(pol(np.zeros(pol.obs_dim, np.float32))).all()


@pytest.mark.parametrize("key", ["evil", "observation_space", "policy_kwargs", "lr_schedule"])
def test_a_pickled_payload_in_model_zip_never_runs(tmp_path, capsys, key):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    marker = tmp_path / "pwned"
    payload = base64.b64encode(pickle.dumps(_Marker(str(marker)))).decode()

    def edit(data):
        entry = data.get(key, {}) if isinstance(data.get(key), dict) else {}
        data[key] = {**entry, ":serialized:": payload}

    _rewrite_data(d / "model.zip", edit)
    code, _, err = run_cli(capsys, "evaluate", "--controller", str(d), "--record", "artificial", "--set", "tail_s=0.1")
    assert not marker.exists(), "a pickled payload ran"
    if key == "evil":  # an entry isobridge cannot rebuild from plain values is refused
        assert_one_line_error(code, err, "model.zip", "data.evil", "pickled")
    else:  # the known entries are rebuilt from the plain JSON beside them: the payload is ignored
        assert code == 0, err


def test_a_pickled_normalization_is_refused_and_never_runs(tmp_path, capsys):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    (d / "normalization.json").unlink()
    marker = tmp_path / "pwned"
    (d / "vecnormalize.pkl").write_bytes(pickle.dumps(_Marker(str(marker))))
    code, _, err = run_cli(capsys, "evaluate", "--controller", str(d), "--record", "artificial")
    assert_one_line_error(code, err, "vecnormalize.pkl", "convert-model")
    assert not marker.exists()


CORRUPT_FILES = [
    ("normalization.json", b"", "not valid JSON"),
    ("normalization.json", b"\x00\x01garbage", "not valid JSON"),
    ("normalization.json", b'{"format": "isobridge-normalization/1", "obs_mean": [0.1', "not valid JSON"),
    ("normalization.json", b'{"format": "isobridge-normalization/1", "norm_obs": true, "clip_obs": 10, "epsilon": 1e-8, "count": 1,'
                           b' "obs_mean": [0, 0], "obs_var": [1, 1]}', "statistics for 2 observations"),
    ("normalization.json", b'{"format": "isobridge-normalization/1", "norm_obs": true, "clip_obs": 10, "epsilon": 1e-8, "count": 1,'
                           b' "obs_mean": [NaN], "obs_var": [1]}', "NaN"),
    ("normalization.json", b"[]", "JSON object"),
    ("meta.json", b"[]", "JSON object"),
    ("meta.json", b'{"algo": ["ppo"]}', "`algo`"),
    ("meta.json", b"\xff\xfe{}", "not UTF-8"),
    ("meta.json", b'{"algo": "ppo", "seed": "zero"}', "`seed`"),
    ("meta.json", b'{"algo": "ppo", "residual": {"controller": "predictor", "beta": 1, "scale": "big"}}', "residual.scale"),
    ("meta.json", b'{"algo": "ppo", "residual": [1]}', "residual"),
    ("model.zip", b"", "not a zip"),
    ("model.zip", b"PK\x03\x04 truncated", "not a zip"),
    ("model.zip", b"garbage" * 100, "not a zip"),
]


@pytest.mark.parametrize("name,content,needle", CORRUPT_FILES, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(CORRUPT_FILES)])
def test_corrupt_model_folders_name_the_file(tmp_path, capsys, name, content, needle):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    (d / name).write_bytes(content)
    with pytest.raises(ModelFileError, match=None) as e:
        load_model(d)
    assert name in str(e.value) and needle in str(e.value), str(e.value)
    code, _, err = run_cli(capsys, "evaluate", "--controller", str(d), "--record", "artificial")
    assert_one_line_error(code, err, name)


def test_a_truncated_model_zip_is_named(tmp_path):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    raw = (d / "model.zip").read_bytes()
    (d / "model.zip").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError, match="model.zip"):
        load_model(d)


def test_a_zip_without_weights_is_named(tmp_path):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    with zipfile.ZipFile(d / "model.zip", "w") as z:
        z.writestr("data", "{}")
    with pytest.raises(ModelFileError, match="not an SB3 model"):
        load_model(d)


def test_convert_model_is_the_explicit_trust_step(tmp_path, capsys):
    """A folder with the old pickled normalization loads once converted, to the same actions."""
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    d = _copy(SHIPPED_PPO, tmp_path / "m")
    new = load_model(d)
    norm = json.loads((d / "normalization.json").read_text())
    venv = VecNormalize(DummyVecEnv([lambda: gym.make("isobridge/SlidingBridge-v1")]), norm_obs=True)
    venv.obs_rms = RunningMeanStd(shape=(len(norm["obs_mean"]),))
    venv.obs_rms.mean, venv.obs_rms.var, venv.obs_rms.count = np.array(norm["obs_mean"]), np.array(norm["obs_var"]), norm["count"]
    venv.clip_obs, venv.epsilon = norm["clip_obs"], norm["epsilon"]
    (d / "normalization.json").unlink()
    venv.save(str(d / "vecnormalize.pkl"))
    code, out, err = run_cli(capsys, "convert-model", str(d))
    assert code == 0, err
    assert not (d / "vecnormalize.pkl").exists() and (d / "normalization.json").is_file()
    obs = np.random.default_rng(0).normal(size=(50, new.obs_dim)).astype(np.float32)
    assert np.array_equal(load_model(d)(obs), new(obs))


# -- training output ------------------------------------------------------------------------------
def test_train_out_is_never_overwritten_silently_nor_mixed(tmp_path, capsys):
    import yaml

    from isobridge import ENV_ID
    from isobridge.training import load_hyperparams, train

    hp = load_hyperparams("ppo")
    hp.pop("_source")
    hp.update(n_envs=2, n_steps=64, batch_size=64, n_epochs=1, eval_freq=10**6, eval_seeds=[0])
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 0.0})
    cfg = tmp_path / "ppo.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    out = tmp_path / "run"
    train("ppo", seed=0, timesteps=128, config=cfg, out_dir=out, progress_bar=False, tensorboard=False)
    assert (out / "normalization.json").is_file()
    with pytest.raises(ValueError, match="--overwrite"):
        train("ppo", seed=0, timesteps=128, config=cfg, out_dir=out, progress_bar=False, tensorboard=False)
    code, _, err = run_cli(capsys, "train", "--algo", "ppo", "--timesteps", "128", "--config", str(cfg), "--out", str(out), "--no-progress")
    assert_one_line_error(code, err, "--overwrite")
    # A rerun without normalization replaces the run whole: no stale statistics left to be applied.
    hp["normalize"] = False
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    meta = train("ppo", seed=1, timesteps=128, config=cfg, out_dir=out, progress_bar=False, tensorboard=False, overwrite=True)
    assert meta["seed"] == 1 and not meta["normalize_obs"]
    assert not (out / "normalization.json").exists() and not (out / "final_normalization.json").exists()
    assert json.loads((out / "meta.json").read_text())["seed"] == 1
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name or ".old-" in p.name]
    load_model(out)
    # A folder that is not a run is never replaced.
    other = tmp_path / "documents"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    with pytest.raises(ValueError, match="not a run folder isobridge wrote"):
        train("ppo", seed=0, timesteps=128, config=cfg, out_dir=other, progress_bar=False, tensorboard=False, overwrite=True)
    assert (other / "thesis.tex").read_text() == "precious"


# -- found by a review after the first round --------------------------------------------------------
def test_special_files_are_refused_not_read(tmp_path, capsys):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    for p in (str(fifo), "/dev/zero", str(tmp_path)):
        t = time.perf_counter()
        code, _, err = run_cli(capsys, "simulate", "--record", p, "--dt", "0.01") if p != str(tmp_path) else run_cli(capsys, "simulate", "--record", p)
        assert code == 2 and ("not a regular file" in err or "no such file" in err.lower() or "not a" in err), err
        assert time.perf_counter() - t < 5
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    (d / "meta.json").unlink()
    (d / "meta.json").symlink_to("/dev/zero")
    with pytest.raises(ModelFileError, match="not a regular file"):
        load_model(d)


@pytest.mark.parametrize("args,needle", [
    (("bench", "--controller", "passive", "--seeds", "0-1000000000000"), "at most 10000 seeds"),
    (("compare", "--suite", "artificial", "--pga", "0"), "--pga must be > 0"),
    (("simulate", "--record", "artificial", "--max-pga", "-1"), "--max-pga must be > 0"),
])
def test_cli_arguments_that_used_to_trace_back(capsys, args, needle):
    code, _, err = run_cli(capsys, *args)
    assert_one_line_error(code, err, needle)


def test_a_failing_user_controller_is_one_line(capsys):
    code, _, err = run_cli(capsys, "evaluate", "--controller", "os:system", "--record", "artificial", "--set", "tail_s=0.1")
    assert code == 1 and err.count("\n") == 1 and "Traceback" not in err and "ISOBRIDGE_DEBUG" in err, err


@pytest.mark.parametrize("payload", [b"", pickle.dumps({"norm_obs": True}), pickle.dumps([1, 2]), b"garbage"])
def test_convert_model_on_bad_pickles_names_the_file_and_keeps_it(tmp_path, capsys, payload):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    (d / "normalization.json").unlink()
    (d / "vecnormalize.pkl").write_bytes(payload)
    code, _, err = run_cli(capsys, "convert-model", str(d))
    assert_one_line_error(code, err, "vecnormalize.pkl")
    assert (d / "vecnormalize.pkl").read_bytes() == payload and not (d / "normalization.json").exists()


def test_model_files_that_would_eat_time_or_memory(tmp_path):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    (d / "meta.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ModelFileError, match="meta.json: JSON nested too deeply"):
        load_model(d)
    d = _copy(SHIPPED_PPO, tmp_path / "m2")

    def wide(data):
        data["policy_kwargs"]["net_arch"] = [4096, 4096]

    _rewrite_data(d / "model.zip", wide)
    t = time.perf_counter()
    with pytest.raises(ModelFileError, match="net_arch"):
        load_model(d)
    assert time.perf_counter() - t < 5
    d = _copy(SHIPPED_PPO, tmp_path / "m3")
    with zipfile.ZipFile(d / "model.zip", "a", compression=zipfile.ZIP_DEFLATED) as z:
        z.writestr("bomb", b"\0" * (1100 << 20))
    with pytest.raises(ModelFileError, match="uncompressed"):
        load_model(d)


@pytest.mark.parametrize("edit,needle", [
    (lambda data: data["observation_space"].update(_shape=[3]), "takes 3 observations"),
    (lambda data: data["observation_space"].update(low="[nan nan nan nan nan nan nan nan nan nan nan nan]"), "NaN"),
    (lambda data: data["action_space"].update(high="[1e39]"), "action_space"),
    (lambda data: data["action_space"].update(high="[2.]"), "action space is"),
])
def test_model_spaces_that_are_not_this_envs_name_the_zip(tmp_path, edit, needle):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    _rewrite_data(d / "model.zip", edit)
    with pytest.raises(ModelFileError, match=needle) as e:
        load_model(d)
    assert "model.zip" in str(e.value)


def test_old_form_residual_is_checked_naming_meta(tmp_path):
    d = _copy(SHIPPED_PPO, tmp_path / "m")
    meta = json.loads((d / "meta.json").read_text())
    for beta in (float("nan"), 1e308):
        meta["residual"] = {"controller": "predictor", "beta": beta, "scale": 1.0}
        (d / "meta.json").write_text(json.dumps(meta))
        with pytest.raises(ValueError, match="meta.json: residual.beta"):
            load_model(d)


def test_train_out_paths_that_would_fail_after_training(tmp_path, monkeypatch):
    from isobridge.training import train

    monkeypatch.chdir(tmp_path)
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    for out, needle in ((".", "current folder"), ("", "empty"), ("sub/..", "current folder"), ("link", "symbolic link")):
        with pytest.raises(ValueError, match=needle):
            train("ppo", timesteps=64, out_dir=out, progress_bar=False, tensorboard=False, overwrite=True)
    assert not [p for p in tmp_path.iterdir() if ".partial-" in p.name]


def test_python_api_misuse_is_a_value_error_naming_it():
    motion = isobridge.synthetic(0, duration_s=1.0, rise_s=0.2, strong_end_s=0.6)
    make = lambda **kw: gym.make("isobridge/SlidingBridge-v1", suite=[motion], **kw)  # noqa: E731
    for kw, needle in ((dict(params=[1, 2]), "parameters must be a mapping"), (dict(reward_weights=[1]), "`reward_weights` must be a mapping"),
                       (dict(pga_g=None, scale=(-1e308, 1e308)), "`scale`"), (dict(reward_weights={"termination_per_step": 1e308}), "termination_per_step"),
                       (dict(inloop_q22=1e308), "inloop_q22")):
        with pytest.raises(ValueError, match=needle):
            make(**kw).reset(seed=0)
    env = make()
    for opts, needle in (({"fmax": None}, "options['fmax']"), ({"scale": -1e308}, "scale factor"), ({"pga_g": "0.3"}, "options['pga_g']")):
        with pytest.raises(ValueError, match=re.escape(needle)):
            env.reset(seed=0, options=opts)
    with pytest.raises(ValueError, match="synthetic parameter `dt_s`"):
        isobridge.synthetic(0, dt_s=math.nan)
    with pytest.raises(ValueError, match="seed"):
        isobridge.simulate("artificial", seed=None)
