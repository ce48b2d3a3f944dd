"""Batch evaluation: tidy tables of paired episodes for any controller."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import isobridge

SHORT = [isobridge.synthetic(s, duration_s=1.0, rise_s=0.2, strong_end_s=0.6) for s in range(3)]
KW = dict(params={"tail_s": 0.2})


def test_columns_pairing_and_inloop_equivalence():
    p = isobridge.evaluate("passive", suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False, n_envs=4)
    h = isobridge.evaluate("paper:100.62", suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False)
    assert len(p) == len(h) == 6
    for col in ("controller", "record_index", "seed", "record", "pga_g", "fmax", "df", "delay_s", "equivalent_delay_s", "servo_freq_hz",
                "servo_damping_ratio", "peak_abs_accel_g", "peak_abs_accel_measured_g", "tail_rms_abs_accel_g",
                "rms_abs_accel_g", "peak_rel_disp_m", "residual_disp_m", "peak_force_over_weight", "saturated_fraction",
                "energy_balance_error"):
        assert col in p.columns, col
    assert (p[["record", "pga_g", "fmax", "delay_s"]].to_numpy() == h[["record", "pga_g", "fmax", "delay_s"]].to_numpy()).all()
    # The virtual spring passes through the actuator, so even passive has an actuator force (the spring's).
    assert (p.peak_force_n > 0).all() and (h.peak_force_n > p.peak_force_n).all()
    # The in-loop law over a batch equals isobridge.simulate of the same draw.
    row = h.iloc[0]
    drawn = {k: row[k] for k in ("fmax", "df", "delay_s", "servo_freq_hz", "servo_damping_ratio")}
    ref = isobridge.simulate(SHORT[0], "paper", pga_g=row.pga_g, params={"tail_s": 0.2, **drawn})
    assert row.peak_abs_accel_g == ref["peak_abs_accel_g"]
    # A registered name resolves through the registry: `paper` is the law sampled as on the table.
    named = isobridge.evaluate("paper", suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False)
    law = isobridge.evaluate(isobridge.PaperLaw(100.62), suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False)
    assert np.array_equal(named.peak_abs_accel_g.to_numpy(), law.peak_abs_accel_g.to_numpy()) and (named.controller == "paper").all()
    pred = isobridge.evaluate("predictor", suite=SHORT, seeds=[0], env_kwargs=KW, progress=False)
    assert (pred.controller == "predictor").all() and (pred.peak_force_n > 0).all()


def test_callable_and_model_controllers_and_summary():
    law = isobridge.PaperLaw(100.62)
    a = isobridge.evaluate(law, suite=SHORT, seeds=[0], env_kwargs=KW, progress=False)
    b = isobridge.evaluate(lambda obs: law(obs), suite=SHORT, seeds=[0], env_kwargs=KW, progress=False, name="lambda")
    assert np.array_equal(a.peak_abs_accel_g.to_numpy(), b.peak_abs_accel_g.to_numpy())
    p = isobridge.evaluate("passive", suite=SHORT, seeds=[0], env_kwargs=KW, progress=False)
    s = isobridge.summary(pd.concat([a, p]), baseline=p)
    assert s.loc["passive", ("peak_accel_ratio", "mean")] == 1.0
    assert s.loc["PaperLaw", ("episodes", "n")] == 3


def test_bad_controllers():
    with pytest.raises(ValueError, match="controller"):
        isobridge.evaluate("magic", suite=SHORT, progress=False)
    with pytest.raises(ValueError, match="non-finite"):
        isobridge.evaluate(lambda obs: np.full((len(obs), 1), np.nan), suite=SHORT, env_kwargs=KW, progress=False)
    with pytest.raises(ValueError, match="actions"):
        isobridge.evaluate(lambda obs: np.zeros(1), suite=SHORT, env_kwargs=KW, progress=False)


def test_recurrent_predict_keeps_its_state_across_steps():
    class Counter:
        """A 'recurrent' policy: its state counts the steps of each episode; it commands 0."""

        def __init__(self):
            self.longest = 0
            self.starts = 0

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            n = len(obs)
            state = np.zeros(n, int) if state is None else state
            self.starts += int(np.sum(episode_start))
            state = np.where(episode_start, 0, state) + 1
            self.longest = max(self.longest, int(state.max()))
            return np.zeros((n, 1), np.float32), state

    c = Counter()
    df = isobridge.evaluate(c, suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False, n_envs=4)  # two waves
    assert c.longest == df.steps.max()  # the state travelled through every step of the longest episode
    assert c.starts == 8  # each wave starts its 4 rows once (the second wave: 2 episodes and 2 parked rows)
    p = isobridge.evaluate("passive", suite=SHORT, seeds=[0, 1], env_kwargs=KW, progress=False)
    assert np.array_equal(df.peak_abs_accel_g.to_numpy(), p.peak_abs_accel_g.to_numpy())
