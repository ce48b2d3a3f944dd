"""A hostile user's trial, kept: defaults that never train on test records, drawn parameters that are
fixed when set, configuration files that run no code, files that are never lost, errors that say
whose they are, and bounds checked before any work. Each case was a reproducer."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import isobridge
from isobridge import ENV_ID, cli
from isobridge.splits import split_motions

from conftest import ROOT

SHIPPED_PPO = ROOT / "baselines" / "models" / "ppo" / "seed0"
HYPERPARAMS = ROOT / "python" / "isobridge" / "hyperparams"


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = cli.main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def one_line(code: int, err: str, expect_code: int, *needles: str) -> str:
    lines = err.strip().splitlines()
    assert code == expect_code, err
    assert len(lines) == 1 and lines[0].startswith("isobridge"), err
    assert "Traceback" not in err and len(lines[0]) < 700, lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def subprocess_cli(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          env={**os.environ, **(env or {})})


# -- defaults that respect the split ----------------------------------------------------------------
def test_no_default_draws_a_test_split_record():
    test = {m.name for m in split_motions("test")}
    env = gym.make(ENV_ID)
    assert env.unwrapped.suite_name == "train"
    names = {m.name for m in env.unwrapped.motions}
    assert names and not names & test
    venv = gym.make_vec(ENV_ID, num_envs=2)
    assert not {m.name for m in venv.envs[0].motions} & test
    from isobridge.sb3 import make_vec_env

    sb3 = make_vec_env(2, seed=0)
    assert not {m.name for m in sb3.venv.envs[0].motions} & test
    import inspect

    from isobridge.evaluation import evaluate
    assert inspect.signature(evaluate).parameters["suite"].default == "train"
    for algo in ("ppo", "sac", "td3", "tqc", "ppo_lstm", "cma"):
        from isobridge.training import _resolve

        assert _resolve(algo, None, None)[0]["env_kwargs"]["suite"] == "train", algo


def test_the_zoo_keeps_the_files_env_kwargs_under_the_command_lines():
    from types import SimpleNamespace

    from isobridge.zoo import read_hyperparameters

    mgr = SimpleNamespace(config=str(HYPERPARAMS / "ppo.yml"), env_name=SimpleNamespace(gym_id=ENV_ID), custom_hyperparams=None,
                          env_kwargs={"window_s": 5.0, "params": {"tail_s": 1.0}}, _eval_env_kwargs_args=None, eval_env_kwargs={})
    hp, saved = read_hyperparameters(mgr)
    kw = hp["env_kwargs"]
    assert kw["suite"] == "train" and kw["reward_weights"]["peak_accel"] == 300 and kw["window_s"] == 5.0
    assert mgr.env_kwargs == kw and saved["env_kwargs"] == kw


# -- drawn parameters set by the user ---------------------------------------------------------------
def test_a_drawn_parameter_set_in_params_is_fixed_and_the_other_draws_stay():
    plain = gym.make(ENV_ID)
    fixed = gym.make(ENV_ID, params={"fmax": 0.13, "delay_s": 0.02})
    assert fixed.unwrapped.fixed == {"fmax": 0.13, "delay_s": 0.02}
    for seed in range(4):
        _, a = plain.reset(seed=seed)
        _, b = fixed.reset(seed=seed)
        assert b["fmax"] == 0.13 and b["delay_s"] == 0.02
        assert (a["record"], a["pga_g"], a["servo_freq_hz"], a["servo_damping_ratio"]) == (b["record"], b["pga_g"], b["servo_freq_hz"], b["servo_damping_ratio"])
        assert b["fmax"] - b["df"] == pytest.approx(a["fmax"] - a["df"])  # the same friction at rest drawn
    with pytest.raises(ValueError, match="fmax_range"):
        gym.make(ENV_ID, params={"fmax": 0.13}, fmax_range=(0.15, 0.2))


def test_bench_and_evaluate_fix_what_set_names(capsys):
    r = isobridge.bench("passive", split="validation", seeds=[0, 1], params={"fmax": 0.15, "servo_freq_hz": 8.0}, progress=False)
    assert r["fixed"] == {"fmax": 0.15, "servo_freq_hz": 8.0}  # 8 Hz is the default: fixed all the same
    assert r["episode_draws"]["fmax"] == [0.15, 0.15] and r["episode_draws"]["servo_freq_hz"] == [8.0, 8.0]
    assert r["episode_draws"]["delay_s"][0] < r["episode_draws"]["delay_s"][1], "what was not set is still drawn"
    assert (r["j1"], r["admissible"]) == (1.0, True)
    code, out, err = run_cli(capsys, "evaluate", "--controller", "passive", "--record", "artificial", "--randomize", "--set", "delay_s=0.02",
                             "--set", "tail_s=0.5", "--json")
    assert code == 0, err
    assert json.loads(out)["params"]["delay_s"] == 0.02


# -- configuration files run no code ---------------------------------------------------------------
def test_the_zoo_reads_its_conf_file_as_data(tmp_path):
    marker = tmp_path / "pwned"
    for key, value in (("policy_kwargs", f"__import__('os').system('touch {marker}') or dict(net_arch=[8])"),
                       ("normalize", f"__import__('os').system('touch {marker}') or dict(norm_obs=True)"),
                       ("callback", "os.system")):
        cfg = tmp_path / f"evil_{key}.yml"
        cfg.write_text(f"{ENV_ID}:\n  n_timesteps: 64\n  n_envs: 1\n  policy: MlpPolicy\n  {key}: \"{value}\"\n")
        r = subprocess.run([sys.executable, "-m", "isobridge.zoo", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "isobridge",
                            "--conf-file", str(cfg), "-n", "64", "-f", str(tmp_path / "logs")], capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert r.returncode == 2, r.stdout[-1000:] + r.stderr[-2000:]
        assert r.stderr.strip().splitlines()[-1].startswith("isobridge.zoo: error:") and key in r.stderr, r.stderr[-2000:]
        assert not marker.exists(), f"{key}: a configuration string ran"
    from isobridge.zoo import zoo_hyperparams

    good = tmp_path / "good.yml"
    good.write_text(f"{ENV_ID}:\n  policy_kwargs: \"dict(net_arch=[8, 8], activation_fn=nn.ReLU)\"\n  normalize: \"dict(norm_obs=True, norm_reward=False)\"\n")
    import torch.nn as nn

    hp = zoo_hyperparams(str(good), ENV_ID)
    assert hp["policy_kwargs"] == {"net_arch": [8, 8], "activation_fn": nn.ReLU} and hp["normalize"] == {"norm_obs": True, "norm_reward": False}


def test_a_config_of_nested_aliases_is_one_short_line_at_once(tmp_path, capsys):
    lines = ["a: &a [x, x, x, x, x, x, x, x, x]"] + [f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]"
                                                    for p, c in zip("abcdefgh", "bcdefghi")]
    cfg = tmp_path / "laughs.yml"
    cfg.write_text("\n".join(lines) + f"\n{ENV_ID}:\n  n_timesteps: *i\n  n_envs: 1\n")
    assert cfg.stat().st_size < 700
    t = time.perf_counter()
    code, _, err = run_cli(capsys, "train", "--algo", "ppo", "--config", str(cfg), "--out", str(tmp_path / "run"))
    one_line(code, err, 2, "laughs.yml", "aliases")
    assert time.perf_counter() - t < 5 and not (tmp_path / "run").exists()


# -- no data loss ---------------------------------------------------------------------------------
def test_overwrite_replaces_only_what_isobridge_wrote(tmp_path, capsys):
    d = tmp_path / "notes"
    d.mkdir()
    (d / "config.yml").write_text("mine")
    code, _, err = run_cli(capsys, "train", "--algo", "ppo", "--out", str(d), "--overwrite", "--timesteps", "64")
    one_line(code, err, 2, "not a run folder isobridge wrote")
    assert (d / "config.yml").read_text() == "mine"
    design = tmp_path / "ZZ_ppo.yml"
    design.write_text("# Design ZZ_ppo: the shipped PPO settings.\n" + (HYPERPARAMS / "ppo.yml").read_text())
    runs = tmp_path / "runs"
    (runs / "ZZ_ppo").mkdir(parents=True)
    (runs / "ZZ_ppo" / "data.csv").write_text("mine")
    code, _, err = run_cli(capsys, "tune", "designs", str(design), "--runs", str(runs), "--overwrite", "--timesteps", "64")
    one_line(code, err, 2, "ZZ_ppo", "not a run folder isobridge wrote")
    assert (runs / "ZZ_ppo" / "data.csv").read_text() == "mine"
    (runs / "DESIGNS.md").write_text("my own notes")
    shutil.rmtree(runs / "ZZ_ppo")
    code, _, err = run_cli(capsys, "tune", "designs", str(design), "--runs", str(runs), "--timesteps", "64")
    one_line(code, err, 2, "DESIGNS.md", "not a file isobridge wrote")
    assert (runs / "DESIGNS.md").read_text() == "my own notes"


def _pickled_model(tmp_path: Path, name: str = "m") -> Path:
    from stable_baselines3.common.running_mean_std import RunningMeanStd
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    d = tmp_path / name
    shutil.copytree(SHIPPED_PPO, d, ignore=shutil.ignore_patterns("tb"))
    norm = json.loads((d / "normalization.json").read_text())
    venv = VecNormalize(DummyVecEnv([lambda: gym.make(ENV_ID)]), norm_obs=True)
    venv.obs_rms = RunningMeanStd(shape=(len(norm["obs_mean"]),))
    venv.obs_rms.mean, venv.obs_rms.var, venv.obs_rms.count = np.array(norm["obs_mean"]), np.array(norm["obs_var"]), norm["count"]
    (d / "normalization.json").unlink()
    venv.save(str(d / "vecnormalize.pkl"))
    return d


def test_convert_model_checks_everything_before_it_changes_anything(tmp_path, capsys):
    d = _pickled_model(tmp_path)
    pkl = (d / "vecnormalize.pkl").read_bytes()
    # No model.zip beside the pickle: refused, nothing written, nothing removed.
    (d / "model.zip").rename(d / "elsewhere.zip")
    code, _, err = run_cli(capsys, "convert-model", str(d))
    one_line(code, err, 2, "model.zip")
    assert (d / "vecnormalize.pkl").read_bytes() == pkl and not (d / "normalization.json").exists()
    (d / "elsewhere.zip").rename(d / "model.zip")
    # A normalization.json in use is never replaced.
    (d / "normalization.json").write_text("in use")
    code, _, err = run_cli(capsys, "convert-model", str(d))
    one_line(code, err, 2, "normalization.json", "never replaced")
    assert (d / "normalization.json").read_text() == "in use" and (d / "vecnormalize.pkl").read_bytes() == pkl
    # Nor written through a link to a file elsewhere.
    outside = tmp_path / "outside.json"
    outside.write_text("keep")
    (d / "normalization.json").unlink()
    (d / "normalization.json").symlink_to(outside)
    code, _, err = run_cli(capsys, "convert-model", str(d))
    one_line(code, err, 2, "normalization.json")
    assert outside.read_text() == "keep" and (d / "vecnormalize.pkl").exists()
    # A model that then fails to load leaves the folder as it was.
    (d / "normalization.json").unlink()
    meta = json.loads((d / "meta.json").read_text())
    (d / "meta.json").write_text(json.dumps(dict(meta, algo="sac")))
    code, _, err = run_cli(capsys, "convert-model", str(d))
    assert code == 2 and (d / "vecnormalize.pkl").read_bytes() == pkl and not (d / "normalization.json").exists(), err
    (d / "meta.json").write_text(json.dumps(meta))
    code, out, err = run_cli(capsys, "convert-model", str(d))
    assert code == 0 and (d / "normalization.json").is_file() and not (d / "vecnormalize.pkl").exists(), err


# -- errors that say whose they are ---------------------------------------------------------------
RAISER = '''
class Raiser:
    def __call__(self, obs):
        raise ValueError("boom")


class Mute:
    def __call__(self, obs):
        raise ValueError()
'''


def test_a_user_controller_failing_is_its_own_error_not_bad_input(tmp_path):
    (tmp_path / "raiser.py").write_text(RAISER)
    args = ("evaluate", "--record", "artificial", "--set", "tail_s=0.1", "--controller")
    r = subprocess_cli(*args, "raiser:Raiser", cwd=tmp_path)
    assert r.returncode == 1 and "controller 'raiser:Raiser' raised ValueError: boom" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    r = subprocess_cli(*args, "raiser:Mute", cwd=tmp_path)
    assert r.returncode == 1 and "raised ValueError: (no message)" in r.stderr, r.stderr
    r = subprocess_cli(*args, "raiser:Raiser", cwd=tmp_path, env={"ISOBRIDGE_DEBUG": "1"})
    assert r.returncode != 0 and "Traceback" in r.stderr and "boom" in r.stderr
    r = subprocess_cli(*args, "builtins:exit", cwd=tmp_path)
    assert r.returncode == 1 and "builtins:exit" in r.stderr and "SystemExit" in r.stderr, (r.returncode, r.stderr)


def test_bench_all_says_where_its_models_are(tmp_path, capsys, monkeypatch):
    code, _, err = run_cli(capsys, "bench", "--all", "--models", str(tmp_path / "nonexistent"))
    one_line(code, err, 2, "--models", "no such folder")
    code, _, err = run_cli(capsys, "bench", "--all", "--models", str(tmp_path))
    one_line(code, err, 2, "no trained models")
    code, _, err = run_cli(capsys, "bench", "--controller", "passive", "--models", str(tmp_path))
    one_line(code, err, 2, "--all")
    monkeypatch.chdir(tmp_path)  # outside the repository: the shipped models of the checkout are found
    assert cli._models_root(None) == str(ROOT / "baselines" / "models")


def test_bench_takes_the_law_in_the_loop_as_evaluate_does():
    r = isobridge.bench("paper:150", split="validation", seeds=[0], progress=False)
    assert r["controller"] == "paper:150" and r["in_loop"] and not r["ranked"] and r["episodes"] == 14
    df = isobridge.evaluate("paper:150", suite="validation", seeds=[0], progress=False)
    assert np.allclose(r.episodes_table.sort_values(["record", "seed"]).peak_abs_accel_g.to_numpy(),
                       df.sort_values(["record", "seed"]).peak_abs_accel_g.to_numpy())


# -- bounds and early checks ----------------------------------------------------------------------
def test_bounds_named_at_once(tmp_path, capsys):
    t = time.perf_counter()
    with pytest.raises(ValueError, match="num_envs"):
        gym.make_vec(ENV_ID, num_envs=10**12)
    with pytest.raises(ValueError, match="window_s"):
        gym.make(ENV_ID, window_s=1e308)
    with pytest.raises(ValueError, match="reset options must be a mapping"):
        gym.make(ENV_ID).reset(options=[1, 2])
    assert time.perf_counter() - t < 10
    afile = tmp_path / "a_file"
    afile.write_text("")
    code, _, err = run_cli(capsys, "tune", "classical", "--out", str(afile), "--q22", "0", "--beta", "0", "--seeds", "0")
    one_line(code, err, 2, "a_file", "not a folder")
    code, _, err = run_cli(capsys, "tune", "designs", str(HYPERPARAMS / "ppo.yml"), "--runs", str(afile))
    one_line(code, err, 2, "a_file", "not a folder")
    t = time.perf_counter()
    code, _, err = run_cli(capsys, "bench", "--controller", "passive", "--ray", "ray://127.0.0.1:1")
    one_line(code, err, 2, "ray://127.0.0.1:1")
    assert time.perf_counter() - t < 15


def test_a_bad_design_fails_before_any_trial_in_one_line(tmp_path, capsys):
    text = (HYPERPARAMS / "ppo.yml").read_text()
    assert "learning_rate: 0.0001" in text
    bad = tmp_path / "BAD_ppo.yml"
    bad.write_text(text.replace("learning_rate: 0.0001", "learning_rate: fast"))
    t = time.perf_counter()
    code, _, err = run_cli(capsys, "tune", "designs", str(bad), "--runs", str(tmp_path / "runs"), "--timesteps", "64")
    one_line(code, err, 2, "BAD_ppo.yml")
    assert time.perf_counter() - t < 60 and not (tmp_path / "runs").exists()


def test_the_zoo_bad_env_kwargs_is_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "isobridge.zoo", "--algo", "ppo", "--env", ENV_ID, "--gym-packages", "isobridge",
                        "--conf-file", str(HYPERPARAMS / "ppo.yml"), "-n", "64", "-f", str(tmp_path / "logs"), "--env-kwargs", "window_s:-1"],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    last = r.stderr.strip().splitlines()[-1]
    assert r.returncode == 2 and last.startswith("isobridge.zoo: error:") and "window_s" in last and "Traceback" not in r.stderr, r.stderr[-2000:]


def test_an_oversized_normalization_is_named(tmp_path):
    from isobridge.modelio import ModelFileError
    from isobridge.policies import load_model

    d = tmp_path / "m"
    shutil.copytree(SHIPPED_PPO, d, ignore=shutil.ignore_patterns("tb"))
    norm = json.loads((d / "normalization.json").read_text())
    n = len(norm["obs_mean"])
    for edit in ({"obs_mean": [0.0] * (n + 500), "obs_var": [1.0] * (n + 500)}, {"obs_mean": [1e300] * n}, {"clip_obs": 1e300}):
        (d / "normalization.json").write_text(json.dumps(dict(norm, **edit)))
        with pytest.raises(ModelFileError, match="normalization.json"):
            load_model(d)(np.zeros((2, n), np.float32))


def test_a_closed_pipe_is_quiet():
    r = subprocess.run(["bash", "-c", f"set -o pipefail; {sys.executable} -m isobridge.cli params --json | true"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "", (r.returncode, r.stderr)


def test_cma_honours_its_budget(tmp_path, capsys):
    code, _, err = run_cli(capsys, "train", "--algo", "cma", "--timesteps", "2000", "--out", str(tmp_path / "run"), "--no-progress")
    one_line(code, err, 2, "2,000", "one generation")
    assert not (tmp_path / "run").exists() and not list(tmp_path.iterdir())


def test_ctrl_c_on_tune_takes_its_ray_down(tmp_path):
    import tempfile

    ray_tmp = Path(tempfile.mkdtemp(prefix="rt", dir="/tmp"))  # short: Ray's socket paths must stay under 108 bytes
    env = {**os.environ, "RAY_TMPDIR": str(ray_tmp), "TMPDIR": str(ray_tmp)}
    # A grid that outlasts the wait below by far (a 2 x 2 grid on one seed could finish before Ctrl-C came).
    p = subprocess.Popen([sys.executable, "-m", "isobridge.cli", "tune", "classical", "--q22", "0,5,10,20,40,80", "--beta", "0,0.1,0.3,0.5", "--seeds", "0,1,2,3",
                          "--out", str(tmp_path / "out")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)

    def ours() -> list[str]:
        ps = subprocess.run(["ps", "-ww", "-eo", "pid,args"], capture_output=True, text=True).stdout.splitlines()
        return [line for line in ps if str(ray_tmp) in line and "ps -ww -eo" not in line]

    deadline = time.time() + 120
    while time.time() < deadline and not [line for line in ours() if "raylet" in line or "ray::" in line or "default_worker" in line]:
        time.sleep(0.5)
    time.sleep(3)
    assert p.poll() is None, "the grid ended before Ctrl-C: make it longer"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, (p.returncode, err[-2000:])
    deadline = time.time() + 30
    while time.time() < deadline and ours():
        time.sleep(0.5)
    left = ours()
    shutil.rmtree(ray_tmp, ignore_errors=True)
    assert not left, left
