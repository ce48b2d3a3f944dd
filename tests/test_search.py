"""Direct policy search (isobridge.search): the family, the population wave, a short run, loading."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import isobridge
from isobridge import ENV_ID, _core
from isobridge.modelio import ModelFileError
from isobridge.policies import load_model
from isobridge.registry import baseline
from isobridge.search import MlpFamily, SearchPolicy, _Population
from isobridge.training import load_hyperparams, train

from conftest import ROOT

D = _core.OBS_MEASURED + 6


def _obs(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=0.3, size=(n, D)).astype(np.float32)


def test_zero_weights_are_exactly_the_base_law():
    spec = {"controller": "predictor", **baseline("predictor").controller.spec(), "scale": 1.0}
    pol = SearchPolicy(np.zeros(D + 1), spec)
    obs = _obs(200)
    assert np.array_equal(pol(obs), baseline("predictor").controller(obs))
    assert np.array_equal(SearchPolicy(np.zeros(D + 1), None)(obs), np.zeros((200, 1), np.float32))


def test_the_population_gives_each_candidate_its_own_rows():
    rng = np.random.default_rng(1)
    w = rng.normal(scale=0.5, size=(4, D + 1))
    base = baseline("predictor").controller
    obs = _obs(4 * 3, 2)
    got = _Population(w, 3, base)(obs)
    for c in range(4):
        want = SearchPolicy(w[c], {"controller": "predictor", **base.spec()})(obs[3 * c:3 * c + 3])
        assert np.allclose(got[3 * c:3 * c + 3], want, rtol=0, atol=1e-7)


def test_a_short_search_writes_a_folder_that_loads_and_benches(tmp_path, capsys):
    hp = load_hyperparams("cma")
    hp.pop("_source")
    hp.update(n_timesteps=200_000, n_envs=2, seeds_per_generation=1, popsize=4, eval_seeds=[0])
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 0.0})
    cfg = tmp_path / "cma.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    out = tmp_path / "run"
    meta = train("cma", seed=0, config=cfg, out_dir=out, progress_bar=False)
    # Whole generations within the budget: never more steps than it gives.
    assert meta["algo"] == "cma" and meta["generations"] >= 1 and 0 < meta["timesteps_done"] <= 200_000
    for f in ("policy.json", "final_policy.json", "meta.json", "config.yml", "cmdline.txt", "curve.csv", "curve.png"):
        assert (out / f).is_file(), f
    pol = load_model(out)
    assert isinstance(pol, SearchPolicy) and pol.n_pending == 1 and pol.base is not None  # the table's delay: within one period
    kept = json.loads((out / "policy.json").read_text())["weights"]
    assert np.array_equal(pol.weights, kept)
    # Scored like any controller: the same validation numbers the run recorded for its kept policy.
    r = isobridge.bench(str(out), split="validation", seeds=[0], params={"tail_s": 0.0}, progress=False)
    assert r["j1"] == pytest.approx(meta["kept_checkpoint"]["val_peak_accel_ratio"], rel=1e-12)


@pytest.mark.parametrize("content,needle", [(b"{}", "not a search policy"), (b"[", "not valid JSON"),
                                             (b'{"format": "isobridge-search-policy/1", "family": "linear-residual", "weights": [1, 2]}', "weights must be"),
                                             (b'{"format": "isobridge-search-policy/1", "family": "linear-residual", "weights": ["x"]}', "list of numbers")])
def test_a_corrupt_search_policy_names_its_file(tmp_path, content, needle):
    d = tmp_path / "m"
    d.mkdir()
    (d / "policy.json").write_bytes(content)
    with pytest.raises(ModelFileError, match=needle) as e:
        load_model(d)
    assert "policy.json" in str(e.value)


def test_the_mlp_family_starts_at_its_base_and_acts_per_row():
    spec = {"controller": "predictor", **baseline("predictor").controller.spec(), "scale": 1.0}
    fam = MlpFamily(5)
    x0, spread = fam.start(D, 0.003, 0.1, np.random.default_rng(0))
    assert x0.size == fam.size(D) == 5 * (D + 2) + 1 and fam.n_obs(x0.size) == D
    assert np.any(x0 != 0) and np.all(x0[5 * D:] == 0)  # random hidden weights, zero output layer
    assert np.all(spread[: 5 * D + 5] == 0.1) and np.all(spread[5 * D + 5:] == 0.003)
    obs = _obs(50)
    assert np.array_equal(SearchPolicy(x0, spec, family=fam)(obs), baseline("predictor").controller(obs))
    # by hand: v . tanh(W o + b) + c
    w = np.random.default_rng(3).normal(size=(3, fam.size(D)))
    o = _obs(3 * 4, 4)
    got = _Population(w, 4, None, fam)(o)
    for c in range(3):
        W, b = w[c, : 5 * D].reshape(5, D), w[c, 5 * D: 5 * D + 5]
        v, k = w[c, 5 * D + 5: 5 * D + 10], w[c, -1]
        want = np.clip(np.tanh(o[4 * c:4 * c + 4].astype(np.float64) @ W.T + b) @ v + k, -1, 1)[:, None]
        assert np.allclose(got[4 * c:4 * c + 4], want, rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="weights must be"):
        SearchPolicy(np.zeros(fam.size(D) + 1), None, family=fam)


def test_a_short_mlp_search_loads_as_its_family(tmp_path):
    hp = load_hyperparams("cma")
    hp.pop("_source")
    hp.update(n_timesteps=200_000, n_envs=2, seeds_per_generation=1, popsize=4, eval_seeds=[0], family="mlp-residual", hidden=3, hidden_sigma=0.2)
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 0.0})
    cfg = tmp_path / "cma.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    meta = train("cma", seed=2, config=cfg, out_dir=tmp_path / "run", progress_bar=False)
    assert meta["family"] == "mlp-residual" and meta["hidden"] == 3
    pol = load_model(tmp_path / "run")
    assert pol.family.hidden == 3 and pol.weights.size == 3 * (_core.OBS_MEASURED + pol.n_pending + 2) + 1
    r = isobridge.bench(str(tmp_path / "run"), split="validation", seeds=[0], params={"tail_s": 0.0}, progress=False)
    assert r["j1"] == pytest.approx(meta["kept_checkpoint"]["val_peak_accel_ratio"], rel=1e-12)
    d = json.loads((tmp_path / "run" / "policy.json").read_text())
    d["hidden"] = 0
    (tmp_path / "run" / "policy.json").write_text(json.dumps(d))
    with pytest.raises(ModelFileError, match=r"policy\.json: `hidden` must be"):
        load_model(tmp_path / "run")


@pytest.mark.parametrize("change,needle", [({"family": "tree"}, "`family` must be one of"), ({"hidden": 4}, "`hidden` is for the mlp"),
                                           ({"family": "mlp-residual"}, "`hidden` must be"), ({"hidden_sigma": 0.1}, "`hidden_sigma` is for"),
                                           ({"family": "mlp-residual", "hidden": 4, "hidden_sigma": 2}, "`hidden_sigma` must be")])
def test_bad_family_settings_are_named(tmp_path, change, needle):
    hp = load_hyperparams("cma")
    hp.pop("_source")
    hp.update(change)
    cfg = tmp_path / "bad.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    with pytest.raises(ValueError, match=needle):
        train("cma", config=cfg, out_dir=tmp_path / "run", progress_bar=False)


def test_search_config_errors_name_the_file(tmp_path):
    hp = load_hyperparams("cma")
    hp.pop("_source")
    hp["learning_rate"] = 0.1
    cfg = tmp_path / "bad.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    with pytest.raises(ValueError, match="bad.yml: `learning_rate` is not a key of the search"):
        train("cma", config=cfg, out_dir=tmp_path / "run", progress_bar=False)
    assert not (tmp_path / "run").exists()


def test_shipped_cma_config_is_the_documented_one():
    hp = load_hyperparams("cma")
    assert hp["residual"] == "predictor" and hp["popsize"] >= 8 and (ROOT / "python/isobridge/hyperparams/cma.yml").is_file()
