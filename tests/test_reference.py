"""The NumPy reference reproduces the Rust physics (an independent implementation of the model)."""

from __future__ import annotations

import json

import numpy as np

import isobridge
from isobridge import _core
from isobridge.params import RK4, make_params, params_json
from isobridge.reference import NumpyBridgeBatch, equivalent_delay_s

GAIN = 1360.7
# The actuator as a pure transport delay (no servo loop, physical spring, unfiltered accelerometers).
PURE = dict(servo_freq_hz=0.0, spring_through_actuator=0.0, accel_filter_hz=0.0)


def test_numpy_reference_matches_rust_episode():
    cases = [
        # The pure delay.
        (dict(PURE, delay_s=0.0), 0.0),
        (dict(PURE, delay_s=1e-4), GAIN),
        (dict(PURE, delay_s=0.048), GAIN),
        (dict(PURE, delay_s=0.0483, fmax=0.18, df=0.17), GAIN),
        (dict(PURE, delay_s=0.02, actuator_lag_s=0.01), GAIN),
        (dict(PURE, delay_s=0.0, incline_deg=0.3), GAIN),
        # The default actuator: transport delay, servo loop, virtual spring through the actuator.
        ({}, 0.0),
        ({}, GAIN),
        # Servo loop with an undelayed in-loop gain (and the undelayed virtual spring).
        (dict(delay_s=0.0), GAIN),
        # Servo loop and lag.
        (dict(delay_s=0.02, actuator_lag_s=0.01), GAIN),
        (dict(delay_s=0.0, actuator_lag_s=0.01, spring_through_actuator=0.0), GAIN),
        # Accelerometer filter: delayed law on the filtered state, and undelayed (a state: no algebraic loop).
        (dict(accel_filter_hz=20.0, delay_s=0.015), GAIN),
        (dict(accel_filter_hz=20.0, delay_s=0.0), GAIN),
        (dict(PURE, accel_filter_hz=20.0, delay_s=0.0), GAIN),
        (dict(PURE, accel_filter_hz=30.0, delay_s=1e-4), GAIN),
        # Virtual spring delayed by one physics step (with z''(t_j) evaluated up front).
        (dict(PURE, spring_through_actuator=1.0, delay_s=1e-4), GAIN),
        (dict(PURE, spring_through_actuator=1.0, delay_s=1e-4), 0.0),
    ]
    gains = [g for _, g in cases]
    motions = [isobridge.artificial(i) for i in range(len(cases))]
    ps = [make_params(dict(RK4, **c, tail_s=0.5)) for c, _ in cases]
    obs_cfg = json.loads(_core.default_config_json())["obs"]
    n_pending = obs_cfg["n_pending"]
    ref = NumpyBridgeBatch(ps, motions, gains, n_pending=n_pending, vel_scale=obs_cfg["vel_scale_m_s"], delay_scale=obs_cfg["delay_scale_s"])
    cfg = json.dumps(json.loads(_core.default_config_json()))
    ctrl = lambda g: json.dumps({"kind": "accel_feedback", "gain_kg": g} if g else {"kind": "passive"})  # noqa: E731  (the core's serde enum)
    eps = [_core.Episode(params_json(p), m.record, ctrl(g), cfg, 0) for p, m, g in zip(ps, motions, gains)]
    rng = np.random.default_rng(0)
    ob = np.zeros(6 + n_pending, np.float32)
    for _ in range(400):
        a = rng.uniform(-0.3, 0.3, len(cases))
        o, r = ref.step(a)
        for i, e in enumerate(eps):
            rr = e.step(float(a[i]))[0]
            e.observe(ob)
            np.testing.assert_allclose(ob, o[i], rtol=1e-6, atol=1e-7, err_msg=f"case {i}: {cases[i]}")
            assert abs(rr - r[i]) <= 1e-9 * max(abs(rr), 1e-12), f"case {i}: {cases[i]}"


def test_equivalent_delay_matches_rust():
    for c in [{}, PURE, dict(actuator_lag_s=0.01), dict(servo_freq_hz=30.0, servo_damping_ratio=0.7, delay_s=0.00004), dict(RK4, delay_s=0.00884), dict(delay_s=0.00884)]:
        p = make_params(c)
        assert abs(equivalent_delay_s(p) - _core.equivalent_delay_s(params_json(p))) <= 1e-12
