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
from isobridge.search import LinearPolicy, _Population
from isobridge.training import load_hyperparams, train

from conftest import ROOT

D = _core.OBS_MEASURED + 6


def _obs(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).normal(scale=0.3, size=(n, D)).astype(np.float32)


def test_zero_weights_are_exactly_the_base_law():
    spec = {"controller": "predictor", **baseline("predictor").controller.spec(), "scale": 1.0}
    pol = LinearPolicy(np.zeros(D + 1), spec)
    obs = _obs(200)
    assert np.array_equal(pol(obs), baseline("predictor").controller(obs))
    assert np.array_equal(LinearPolicy(np.zeros(D + 1), None)(obs), np.zeros((200, 1), np.float32))


def test_the_population_gives_each_candidate_its_own_rows():
    rng = np.random.default_rng(1)
    w = rng.normal(scale=0.5, size=(4, D + 1))
    base = baseline("predictor").controller
    obs = _obs(4 * 3, 2)
    got = _Population(w, 3, base)(obs)
    for c in range(4):
        want = LinearPolicy(w[c], {"controller": "predictor", **base.spec()})(obs[3 * c:3 * c + 3])
        assert np.allclose(got[3 * c:3 * c + 3], want, rtol=0, atol=1e-7)


def test_a_short_search_writes_a_folder_that_loads_and_benches(tmp_path, capsys):
    hp = load_hyperparams("cma")
    hp.pop("_source")
    hp.update(n_timesteps=1, n_envs=2, seeds_per_generation=1, popsize=4, eval_seeds=[0])
    hp["env_kwargs"] = dict(hp["env_kwargs"], params={"tail_s": 0.0})
    cfg = tmp_path / "cma.yml"
    cfg.write_text(yaml.safe_dump({ENV_ID: hp}))
    out = tmp_path / "run"
    meta = train("cma", seed=0, config=cfg, out_dir=out, progress_bar=False)
    assert meta["algo"] == "cma" and meta["generations"] == 1 and meta["timesteps_done"] > 0
    for f in ("policy.json", "final_policy.json", "meta.json", "config.yml", "cmdline.txt", "curve.csv", "curve.png"):
        assert (out / f).is_file(), f
    pol = load_model(out)
    assert isinstance(pol, LinearPolicy) and pol.n_pending == 6 and pol.base is not None
    kept = json.loads((out / "policy.json").read_text())["weights"]
    assert np.array_equal(pol.weights, kept)
    # Scored like any controller: the same validation numbers the run recorded for its kept policy.
    r = isobridge.bench(str(out), split="validation", seeds=[0], params={"tail_s": 0.0}, progress=False)
    assert r["j1"] == pytest.approx(meta["kept_checkpoint"]["val_peak_accel_ratio"], rel=1e-12)


@pytest.mark.parametrize("content,needle", [(b"{}", "not a linear-residual"), (b"[", "not valid JSON"),
                                             (b'{"format": "isobridge-search-policy/1", "family": "linear-residual", "weights": [1, 2]}', "weights must be"),
                                             (b'{"format": "isobridge-search-policy/1", "family": "linear-residual", "weights": ["x"]}', "list of numbers")])
def test_a_corrupt_search_policy_names_its_file(tmp_path, content, needle):
    d = tmp_path / "m"
    d.mkdir()
    (d / "policy.json").write_bytes(content)
    with pytest.raises(ModelFileError, match=needle) as e:
        load_model(d)
    assert "policy.json" in str(e.value)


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
