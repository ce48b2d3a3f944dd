"""The paper's numbers, through the public Python API (the Rust tests check the same physics)."""

from __future__ import annotations

import pytest

import isobridge


def run(pacoima, controller="passive", **params):
    return isobridge.simulate(str(pacoima), controller, q22=100.62, pga_g=0.540, params=params)


def test_table2_pacoima(pacoima):
    hybrid = run(pacoima, "paper", delay_s=0.0)
    passive = run(pacoima, delay_s=0.0)
    low = run(pacoima, delay_s=0.0, fmax=0.12, df=0.11)
    assert hybrid["peak_abs_accel_g"] == pytest.approx(0.166, rel=0.10)
    assert hybrid["peak_rel_disp_in"] == pytest.approx(0.965, rel=0.10)
    assert passive["peak_abs_accel_g"] == pytest.approx(0.254, rel=0.10)
    assert low["peak_abs_accel_g"] == pytest.approx(hybrid["peak_abs_accel_g"], rel=0.10)
    assert low["peak_rel_disp_in"] > hybrid["peak_rel_disp_in"]
    assert hybrid["peak_force_over_weight"] < 0.12
    for r in (hybrid, passive, low):
        assert r["energy_balance_error"] < 0.01 and not r["diverged"]


def test_delay_48ms_instability(pacoima):
    stable = run(pacoima, "paper")
    unstable = isobridge.simulate(str(pacoima), "paper", q22=217.88, pga_g=0.540)
    assert stable["delay_s"] == pytest.approx(0.048)
    assert stable["saturated_fraction"] == 0.0 and stable["peak_force_over_weight"] < 0.3
    assert unstable["saturated_fraction"] > 0.5


def test_energy_terms_balance(pacoima):
    r = run(pacoima, "paper")
    lhs = r["energy_stored_j"] + r["energy_friction_j"] + r["energy_damping_j"]
    rhs = r["energy_input_j"] + r["energy_control_j"]
    assert lhs == pytest.approx(rhs, rel=0.01)
    assert r["energy_control_j"] != 0
