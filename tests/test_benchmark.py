"""The benchmark's arithmetic (isobridge.benchmark) and its front doors: bench(), `isobridge bench`, evaluate()."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import isobridge
from isobridge.registry import REGISTRY, tuned
from isobridge.benchmark import paired_ratio, parse_seeds, score, select_best, with_j
from isobridge.controllers import StiffnessPredictor

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "baselines" / "models" / "ppo" / "seed0"
ZERO = '''import numpy as np


class Zero:
    def __call__(self, obs):
        return np.zeros((len(obs), 1), np.float32)


def make_hold():
    class Hold:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros((len(obs), 1), np.float32), None
    return Hold()
'''


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=600, cwd=cwd)


def test_bench_passive_is_one_exactly():
    r = isobridge.bench("passive", split="validation", seeds=[0], progress=False)
    assert (r["j1"], r["j2"], r["j3"]) == (1.0, 1.0, 1.0)
    assert r["episodes"] == 14 and r["admissible"] and r["disp_limit_m"] > r["mean_peak_disp_m"]
    for k in ("j1", "j2", "j3", "mean_peak_disp_m", "disp_limit_m", "admissible", "episodes", "params"):
        assert k in r, k
    assert (r.episodes_table.J1 == 1.0).all()


def test_user_controller_commanding_zero_scores_as_passive(tmp_path, monkeypatch):
    (tmp_path / "user_ctrl.py").write_text(ZERO)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    passive = isobridge.bench("passive", split="validation", seeds=[1], progress=False)
    for spec in ("user_ctrl:Zero", "user_ctrl:make_hold"):  # a class, and a factory giving a predict()
        r = isobridge.bench(spec, split="validation", seeds=[1], progress=False)
        for k in ("j1", "j2", "j3", "mean_peak_disp_m", "disp_limit_m"):
            assert r[k] == passive[k], (spec, k)
    out = cli("bench", "--controller", "user_ctrl:Zero", "--split", "validation", "--seeds", "1", "--json", "--no-progress", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["j1"] == 1.0
    # The same SPEC through `isobridge evaluate`: one episode, as passive.
    args = ("--record", "artificial", "--set", "tail_s=1", "--json")
    e = json.loads(cli("evaluate", "--controller", "user_ctrl:Zero", *args, cwd=tmp_path).stdout)
    p = json.loads(cli("evaluate", "--controller", "passive", *args, cwd=tmp_path).stdout)
    assert e["peak_abs_accel_g"] == p["peak_abs_accel_g"] and e["controller"] == "user_ctrl:Zero"


def test_name_callable_and_model_agree_through_bench_evaluate_and_cli():
    beta = float(tuned()["predictor_beta"])
    named = isobridge.bench("predictor", split="validation", seeds=[0], progress=False)
    obj = isobridge.bench(StiffnessPredictor(beta), split="validation", seeds=[0], progress=False)
    cli_out = json.loads(cli("bench", "--controller", "predictor", "--split", "validation", "--seeds", "0", "--json", "--no-progress").stdout)
    assert named["j1"] == obj["j1"] == cli_out["j1"] and named["j3"] == cli_out["j3"]
    df = isobridge.evaluate("predictor", suite="validation", seeds=[0], progress=False)
    p = isobridge.evaluate("passive", suite="validation", seeds=[0], progress=False)
    assert float(paired_ratio(df, p, "peak_abs_accel_g").mean()) == named["j1"]
    # A trained-model folder (with its normalization and its n_pending).
    m = isobridge.bench(str(MODEL), split="validation", seeds=[0], progress=False)
    m_cli = json.loads(cli("bench", "--controller", str(MODEL), "--split", "validation", "--seeds", "0", "--json", "--no-progress").stdout)
    # (the median: an episode whose deck strikes its stop scores its impact, many times passive's peak)
    assert m["j1"] == m_cli["j1"] and 0.5 < float(m.episodes_table.J1.median()) < 1.2


def test_pairing_is_by_record_and_seed_whatever_the_row_order():
    p = isobridge.evaluate("passive", suite="validation", seeds=[0, 1], progress=False)
    low = isobridge.evaluate("passive-lowfriction", suite="validation", seeds=[0, 1], progress=False)
    shuffled = low.sample(frac=1.0, random_state=3)
    assert not shuffled.index.equals(low.index)
    a, b = with_j(low, p), with_j(shuffled, p)
    pd.testing.assert_series_equal(a.J1.sort_index(), b.J1.sort_index())
    s1, s2 = score(low, p, low), score(shuffled, p.sample(frac=1.0, random_state=5), low)
    assert s1.keys() == s2.keys()
    for k in s1:  # the same numbers (means summed in another order: to the last bits)
        assert s1[k] == pytest.approx(s2[k], rel=1e-12), k
    with pytest.raises(ValueError, match="not among the baseline's episodes"):
        paired_ratio(low, p[p.seed == 0], "peak_abs_accel_g")
    with pytest.raises(ValueError, match="more than once"):
        paired_ratio(pd.concat([low, low]), p, "peak_abs_accel_g")


def test_select_best_and_admissibility():
    rows = [{"q": 1, "j1": 0.8, "admissible": False, "mean_peak_disp_m": 0.2, "disp_limit_m": 0.1},
            {"q": 2, "j1": 0.9, "admissible": True, "mean_peak_disp_m": 0.05, "disp_limit_m": 0.1},
            {"q": 3, "j1": 0.95, "admissible": True, "mean_peak_disp_m": 0.04, "disp_limit_m": 0.1}]
    assert select_best(rows)["q"] == 2
    with pytest.raises(ValueError, match="low-friction"):
        select_best(rows[:1])
    assert select_best(rows[:1], strict=False)["q"] == 1


def test_registry_feeds_names_and_bad_specs_are_named():
    assert set(REGISTRY) >= {"passive", "passive-lowfriction", "paper", "paper-ideal", "paper-retuned", "predictor"}
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4] and parse_seeds("0,2,5") == [0, 2, 5] and parse_seeds("3") == [3]
    for bad in ("4-1", "a", "1,1", ""):
        with pytest.raises(ValueError, match="seeds"):
            parse_seeds(bad)
    for spec, needle in (("no_such_module_xyz:Ctrl", "cannot import"), ("numpy:no_such_attr", "no attribute"), ("magic", "neither a known name")):
        r = cli("bench", "--controller", spec, "--seeds", "0", "--no-progress")
        assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr, r.stderr
    r = cli("bench", "--controller", "passive", "--seeds", "9-1")
    assert r.returncode == 2 and "seeds" in r.stderr
    with pytest.raises(ValueError, match="split"):
        isobridge.bench("passive", split="moon")
    assert np.isfinite(isobridge.bench("paper-ideal", split="validation", seeds=[0], progress=False)["j1"])


def test_the_friction_reversal_floor_is_fmax_over_the_passive_peak():
    p = isobridge.bench("passive", split="validation", seeds=[0], progress=False)
    ep = p.episodes_table
    assert np.allclose(ep.J1_floor, ep.fmax / ep.peak_abs_accel_g, rtol=1e-12)
    assert p["floor_reached"] == 0.0 and 0 < p["j1_floor"] < 1
    q = isobridge.bench("predictor", split="validation", seeds=[0], progress=False)
    # Paired: the same episodes have the same floor, whoever controls them.
    assert np.allclose(q.episodes_table.J1_floor.to_numpy(), ep.J1_floor.to_numpy(), rtol=1e-12)
    want = (1 - q.episodes_table.J1.mean()) / (1 - ep.J1_floor.mean())
    assert q["floor_reached"] == pytest.approx(want, rel=1e-12)
    # Finite even where some passive decks barely slide (floor near 1): the ratio of the means.
    # (the predictor strikes its stop in one of these episodes, so its J1 is far above passive's here)
    assert np.isfinite(q["floor_reached"]) and (q["floor_reached"] > 0) == (q["j1"] < 1)
