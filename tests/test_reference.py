"""The NumPy reference reproduces the Rust physics (an independent implementation of the model)."""

from __future__ import annotations

import json

import numpy as np

import isobridge
from isobridge import _core
from isobridge.params import make_params, params_json
from isobridge.reference import NumpyBridgeBatch


def test_numpy_reference_matches_rust_episode():
    cases = [dict(delay_s=0.0), dict(delay_s=1e-4), dict(delay_s=0.048), dict(delay_s=0.0483, fmax=0.18, df=0.17),
             dict(delay_s=0.02, actuator_lag_s=0.01), dict(delay_s=0.0, incline_deg=0.3)]
    gains = [0.0, 1360.7, 1360.7, 1360.7, 1360.7, 1360.7]
    motions = [isobridge.artificial(i) for i in range(len(cases))]
    ps = [make_params(dict(c, tail_s=0.5)) for c in cases]
    ref = NumpyBridgeBatch(ps, motions, gains)
    cfg = json.dumps(json.loads(_core.default_config_json()))
    eps = [_core.Episode(params_json(p), m.name, m.dt, m.accel, g, cfg, 0) for p, m, g in zip(ps, motions, gains)]
    rng = np.random.default_rng(0)
    ob = np.zeros(11, np.float32)
    for _ in range(400):
        a = rng.uniform(-0.3, 0.3, len(cases))
        o, r = ref.step(a)
        for i, e in enumerate(eps):
            rr = e.step(float(a[i]))[0]
            e.observe(ob)
            np.testing.assert_allclose(ob, o[i], rtol=1e-6, atol=1e-7)
            assert abs(rr - r[i]) <= 1e-9 * max(abs(rr), 1e-12)
