"""The paper's numbers, through the public Python API (the Rust tests check the same physics)."""

from __future__ import annotations

import pytest

import isobridge
from isobridge.registry import IDEAL_ACTUATOR, PURE_DELAY as PURE
from isobridge.env import NO_RANDOMIZATION



def run(pacoima, controller="passive", **params):
    return isobridge.simulate(str(pacoima), controller, q22=100.62, pga_g=0.540, params=params)


def test_table2_pacoima(pacoima):
    hybrid = run(pacoima, "paper", **IDEAL_ACTUATOR)
    passive = run(pacoima, **IDEAL_ACTUATOR)
    low = run(pacoima, **IDEAL_ACTUATOR, fmax=0.12, df=0.11)
    assert hybrid["peak_abs_accel_g"] == pytest.approx(0.166, rel=0.10)
    assert hybrid["peak_rel_disp_in"] == pytest.approx(0.965, rel=0.10)
    assert passive["peak_abs_accel_g"] == pytest.approx(0.254, rel=0.10)
    assert low["peak_abs_accel_g"] == pytest.approx(hybrid["peak_abs_accel_g"], rel=0.10)
    assert low["peak_rel_disp_in"] > hybrid["peak_rel_disp_in"]
    assert hybrid["peak_force_over_weight"] < 0.12
    for r in (hybrid, passive, low):
        assert r["energy_balance_error"] < 0.01 and not r["diverged"]


def test_pure_delay_instability(pacoima):
    stable = run(pacoima, "paper", **PURE)
    unstable = isobridge.simulate(str(pacoima), "paper", q22=217.88, pga_g=0.540, params=PURE)
    assert stable["delay_s"] == pytest.approx(0.048)
    assert stable["saturated_fraction"] == 0.0 and stable["peak_force_over_weight"] < 0.3
    assert unstable["saturated_fraction"] > 0.5
    # The pure delay's limit cycle at 100.62: a tail that does not die out.
    assert stable["tail_rms_abs_accel_g"] > 0.1


def test_fig6_gains_on_the_calibrated_table(pacoima):
    # The paper's law as the table's computer ran it (sampled, measured signals, the calibrated
    # actuator): Q22 = 100.62 stable, 167.59 worse during the shaking but settling, 217.88 not settling.
    m = isobridge.read_at2(pacoima).scaled_to_pga(0.540)
    kw = dict(pga_g=None, stop_at_stroke=False, **NO_RANDOMIZATION)
    r = {q: isobridge.evaluate(isobridge.PaperLaw(q), suite=[m], env_kwargs=kw, progress=False).iloc[0] for q in (100.62, 167.59, 217.88)}
    assert r[100.62].tail_rms_abs_accel_g < 0.005 and r[100.62].saturated_fraction == 0.0
    assert r[167.59].tail_rms_abs_accel_g < 0.005 and r[167.59].peak_abs_accel_measured_g > r[100.62].peak_abs_accel_measured_g
    assert r[217.88].tail_rms_abs_accel_g > 0.05
    # Table 1's displacement and force come within 15 % of the experiment (the acceleration does not: REPRODUCTION.md).
    assert r[100.62].peak_rel_disp_in == pytest.approx(0.875, rel=0.15)
    assert r[100.62].peak_force_n / 4.4482216152605 == pytest.approx(560, rel=0.15)


def test_the_table_actuator_reproduces_table_1_and_fig_6(pacoima, gm_dir):
    # The `table` preset, the law sampled as on the table: Pacoima's three numbers within 15 % of the
    # experiment, Fig. 6's pattern, and the artificial motion's acceleration and force.
    m = isobridge.read_at2(pacoima).scaled_to_pga(0.540)
    kw = dict(pga_g=None, stop_at_stroke=False, actuator="table", **NO_RANDOMIZATION)
    r = {q: isobridge.evaluate(isobridge.PaperLaw(q), suite=[m], env_kwargs=kw, progress=False).iloc[0] for q in (100.62, 167.59, 217.88)}
    lb = 4.4482216152605
    assert r[100.62].peak_abs_accel_measured_g == pytest.approx(0.177, rel=0.15)
    assert r[100.62].peak_rel_disp_in == pytest.approx(0.875, rel=0.15)
    assert r[100.62].peak_force_measured_n / lb == pytest.approx(560, rel=0.15)
    assert r[100.62].peak_force_measured_n < r[100.62].peak_force_n  # the load cells' low-pass
    assert r[100.62].tail_rms_abs_accel_g < 0.005 and r[100.62].saturated_fraction == 0.0
    assert r[167.59].tail_rms_abs_accel_g < 0.005 and r[167.59].peak_abs_accel_measured_g > r[100.62].peak_abs_accel_measured_g
    assert r[217.88].tail_rms_abs_accel_g > 0.05
    a = isobridge.evaluate(isobridge.PaperLaw(100.62), suite=[isobridge.artificial(0)], env_kwargs=kw, progress=False).iloc[0]
    assert a.peak_abs_accel_measured_g == pytest.approx(0.175, rel=0.15) and a.peak_force_measured_n / lb == pytest.approx(558, rel=0.15)


def test_energy_terms_balance(pacoima):
    r = run(pacoima, "paper")
    lhs = r["energy_stored_j"] + r["energy_friction_j"] + r["energy_damping_j"]
    rhs = r["energy_input_j"] + r["energy_control_j"]
    assert lhs == pytest.approx(rhs, rel=0.01)
    assert r["energy_control_j"] != 0
