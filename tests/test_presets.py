"""The named actuators: the same parameter set wherever a preset is named (the core, make_params,
gym.make, make_vec, the CLI), single fields on top, the draws of each preset, and bad names refused."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import isobridge
from isobridge.draws import ACTUATOR_RANGES, PRESET, describe
from isobridge.params import ACTUATORS, DEFAULT_ACTUATOR, actuator_fields, default_params, make_params

ACTUATOR_FIELDS = ("delay_s", "servo_freq_hz", "servo_damping_ratio", "actuator_lag_s", "valve_overlap_n", "valve_leak_ratio",
                   "load_cell_filter_hz", "spring_through_actuator", "accel_filter_hz", "control_dt_s", "physics_dt_s", "wen_map")


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=300)


def test_the_presets_and_the_default():
    assert list(ACTUATORS) == ["table", "slow-loop", "pure-delay", "ideal"]
    assert set(ACTUATOR_RANGES) == set(ACTUATORS)
    assert make_params(actuator=DEFAULT_ACTUATOR) == default_params()
    for name in ACTUATORS:
        fields = actuator_fields(name)
        assert set(fields) == set(ACTUATOR_FIELDS), name
        p = make_params(actuator=name)
        assert all(p[k] == v for k, v in fields.items()), name
        assert ACTUATORS[name]["summary"]
    t = make_params(actuator="table")
    assert (t["control_dt_s"], t["servo_freq_hz"], t["load_cell_filter_hz"]) == (0.005, 100.0, 6.007)
    # The white-noise identification of the table's chain is the paper's 48 ms.
    assert isobridge.env.equivalent_delay_s(t) == pytest.approx(0.048, abs=5e-4)


def test_single_fields_go_on_top_of_a_preset():
    p = make_params({"servo_freq_hz": 90.0}, actuator="table", fmax=0.2)
    assert (p["servo_freq_hz"], p["fmax"], p["load_cell_filter_hz"]) == (90.0, 0.2, 6.007)
    with pytest.raises(ValueError, match="unknown actuator 'fast'.*table, slow-loop, pure-delay, ideal"):
        make_params(actuator="fast")


def test_gym_make_and_make_vec_take_a_preset():
    env = gym.make(isobridge.ENV_ID, actuator="table", suite="validation")
    base = env.unwrapped.base_params
    assert all(base[k] == v for k, v in actuator_fields("table").items())
    obs, info = env.reset(seed=3)
    lo, hi = ACTUATOR_RANGES["table"]["servo_freq_range_hz"]
    assert lo <= info["servo_freq_hz"] <= hi and 0.0005 <= info["delay_s"] <= 0.002
    for _ in range(50):
        obs, r, term, trunc, info = env.step(np.array([0.1], np.float32))
        assert np.isfinite(obs).all() and np.isfinite(r)
    env.close()
    # The default env is the default preset, its draws the default preset's.
    plain = gym.make(isobridge.ENV_ID)
    assert plain.unwrapped.base_params == default_params() and plain.unwrapped.actuator == DEFAULT_ACTUATOR
    plain.close()
    venv = gym.make_vec(isobridge.ENV_ID, 3, vectorization_mode="vector_entry_point", actuator="pure-delay", suite="validation")
    obs, info = venv.reset(seed=0)
    assert (info["servo_freq_hz"] == 0.0).all() and np.isfinite(obs).all()
    assert ((info["equivalent_delay_s"] >= 0.040 - 1e-9) & (info["equivalent_delay_s"] <= 0.056 + 1e-4)).all()
    venv.close()
    with pytest.raises(ValueError, match="unknown actuator"):
        gym.make(isobridge.ENV_ID, actuator="tabel")
    with pytest.raises(ValueError, match="servo_freq_range_hz"):
        gym.make(isobridge.ENV_ID, actuator="table", servo_freq_range_hz="presets")


def test_a_parameter_set_on_a_preset_fixes_its_draw():
    env = gym.make(isobridge.ENV_ID, actuator="table", params={"servo_freq_hz": 110.0}, suite="validation")
    _, info = env.reset(seed=1)
    assert info["servo_freq_hz"] == 110.0 and env.unwrapped.fixed == {"servo_freq_hz": 110.0}
    env.close()
    # The preset's own value is not "set": it is drawn around, as under the default.
    env = gym.make(isobridge.ENV_ID, actuator="table", suite="validation")
    assert env.unwrapped.fixed == {}
    env.close()


def test_describe_reads_the_actuators_draws():
    assert "servo loop frequency 85-125 Hz" in describe(actuator="table")
    assert "identified actuator delay (48 ms measured) 40-56 ms" in describe(actuator="slow-loop")
    assert describe() == describe(actuator="table")  # the default
    assert "servo" not in describe(actuator="ideal") and "delay" not in describe(actuator="ideal")
    assert describe({"servo_freq_range_hz": PRESET}, actuator="slow-loop") == describe(actuator="slow-loop")


def test_the_cli_names_the_presets():
    r = cli("params", "--actuator", "table", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == make_params(actuator="table")
    r = cli("params", "--actuator", "fast")
    assert r.returncode == 2 and "invalid choice" in r.stderr and "table" in r.stderr
    r = cli("simulate", "--record", "artificial", "--controller", "paper", "--actuator", "table", "--set", "tail_s=1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["params"]["load_cell_filter_hz"] == 6.007 and out["params"]["tail_s"] == 1.0
    assert out["equivalent_delay_s"] == pytest.approx(0.048, abs=5e-4)
    r = cli("evaluate", "--controller", "paper", "--record", "artificial", "--actuator", "ideal", "--set", "tail_s=1", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["params"]["servo_freq_hz"] == 0.0 and out["params"]["delay_s"] == 0.0
    for sub in ("bench", "evaluate", "simulate"):
        assert "--actuator" in cli(sub, "--help").stdout, sub


@pytest.mark.filterwarnings("ignore:.*SlidingBridge-v0 is out of date:DeprecationWarning")
def test_v0_stays_registered_as_the_slow_loop():
    """Published numbers stay reproducible: -v0 is -v1 with the slow loop, bit for bit, single and vector."""
    assert list(isobridge.env.ENV_IDS) == [isobridge.ENV_ID, "isobridge/SlidingBridge-v0"] and isobridge.ENV_ID.endswith("-v1")
    old = gym.make("isobridge/SlidingBridge-v0", suite="validation")
    new = gym.make(isobridge.ENV_ID, actuator="slow-loop", suite="validation")
    assert old.unwrapped.base_params == new.unwrapped.base_params and old.unwrapped.base_params["control_dt_s"] == 0.01
    o1, i1 = old.reset(seed=4)
    o2, i2 = new.reset(seed=4)
    assert np.array_equal(o1, o2) and i1["servo_freq_hz"] == i2["servo_freq_hz"] < 10
    for _ in range(50):
        a = np.array([0.05], np.float32)
        assert np.array_equal(old.step(a)[0], new.step(a)[0])
    v = gym.make_vec("isobridge/SlidingBridge-v0", num_envs=2, suite="validation")
    assert np.array_equal(v.reset(seed=4)[0][0], o1)
    # A user's actuator still wins over -v0's default.
    assert gym.make("isobridge/SlidingBridge-v0", actuator="table").unwrapped.base_params["control_dt_s"] == 0.005
