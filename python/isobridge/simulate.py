"""Run one whole episode with an in-loop controller and report the metrics (SI, plus g / inches)."""

from __future__ import annotations

import json
from typing import Any, Mapping

import numpy as np

import isobridge._core as _core

from .controllers import PAPER_Q22_DEFAULT, paper_gain_kg
from .motions import MAX_PGA_G, Motion, resolve
from .params import G, INCH, check_seed, make_params, params_json

CONTROLLERS = ("passive", "paper")


def simulate(
    motion: Motion | str,
    controller: str = "passive",
    *,
    q22: float = PAPER_Q22_DEFAULT,
    r: float = 1.0,
    params: Mapping[str, float] | None = None,
    pga_g: float | None = None,
    scale: float | None = None,
    seed: int = 0,
    history: bool = False,
    dt: float | None = None,
    unit: str | None = None,
    max_pga_g: float | None = MAX_PGA_G,
) -> dict[str, Any]:
    """Simulate ``motion`` (plus the free-vibration tail) with ``controller`` in the physics loop.

    ``controller`` is ``"passive"`` or ``"paper"`` (eq. 14 with ``q22``, ``r`` in the paper's units).
    ``pga_g`` or ``scale`` rescales the record first. Returns a flat dict of metrics; with
    ``history=True`` also ``"history"``: arrays sampled at the control rate. ``dt`` is the time step of
    a one-column CSV/text record, ``unit`` its acceleration unit (default g; see
    ``isobridge.motions.UNITS``); a file whose peak exceeds ``max_pga_g`` (g, default 5; None: no
    bound) is refused as probable wrong units.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {CONTROLLERS}, got {controller!r}")
    if pga_g is not None and scale is not None:
        raise ValueError("give either pga_g or scale, not both")
    m = resolve(motion, dt=dt, max_pga_g=max_pga_g, unit=unit)
    if pga_g is not None:
        m = m.scaled_to_pga(pga_g)
    elif scale is not None:
        m = m.scaled(scale)
    p = make_params(params)
    gain = paper_gain_kg(q22, r, p["weight_n"]) if controller == "paper" else 0.0
    ctrl_json = _core.paper_controller_json(float(q22), float(r), p["weight_n"]) if controller == "paper" else _core.passive_controller_json()
    seed = check_seed(seed)
    metrics_json, hist = _core.simulate(params_json(p), m.name, m.dt, m.accel, ctrl_json, seed, history)
    out = summarize(json.loads(metrics_json))
    out.update(record=m.name, controller=controller, gain_kg=gain, seed=int(seed), params=p)
    if controller == "paper":
        out.update(q22=float(q22), r=float(r))
    if history:
        out["history"] = {k: np.asarray(v) for k, v in hist.items()}
    return out


def summarize(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Flatten the Rust metrics into the documented keys (SI, with g and inch conveniences)."""
    e = raw["energy"]
    return {
        "peak_abs_accel_g": raw["peak_abs_accel"] / G,
        "rms_abs_accel_g": raw["rms_abs_accel"] / G,
        "peak_abs_accel_measured_g": raw["peak_abs_accel_measured"] / G,
        "tail_rms_abs_accel_g": raw["tail_rms_abs_accel"] / G,
        "peak_abs_accel_m_s2": raw["peak_abs_accel"],
        "rms_abs_accel_m_s2": raw["rms_abs_accel"],
        "peak_rel_disp_m": raw["peak_rel_disp"],
        "peak_rel_disp_in": raw["peak_rel_disp"] / INCH,
        "residual_disp_m": raw["residual_disp"],
        "residual_disp_in": raw["residual_disp"] / INCH,
        "peak_rel_vel_m_s": raw["peak_rel_vel"],
        "peak_force_n": raw["peak_force"],
        "peak_force_measured_n": raw["peak_force_measured"],
        "peak_force_over_weight": raw["peak_force_over_weight"],
        "saturated_fraction": raw["saturated_fraction"],
        "pga_g": raw["pga"] / G,
        "energy_input_j": e["input"],
        "energy_friction_j": e["friction"],
        "energy_damping_j": e["damping"],
        "energy_control_j": e["control"],
        "energy_restraint_j": e["restraint"],
        "energy_stored_j": raw["energy_stored"],
        "energy_balance_error": raw["energy_balance_error"],
        "duration_s": raw["duration"],
        "stroke_exceeded": bool(raw["stroke_exceeded"]),
        "stop_contacts": int(raw["stop_contacts"]),
        "diverged": bool(raw["diverged"]),
        "steps": int(raw["steps"]),
        "delay_s": raw["delay"],
        "equivalent_delay_s": raw["equivalent_delay"],
    }
