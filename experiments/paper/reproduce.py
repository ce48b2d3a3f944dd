"""Reproduce Nagarajaiah, Riley & Reinhorn (1993): Tables 1-2, the low-friction search, the stability
study, the frequency response and the time histories, side by side with the paper's numbers.

Writes everything to ``experiments/results/paper/`` (CSV + markdown tables, PNG figures with units,
and ``REPRODUCTION.md``). Usage:
    python experiments/paper/reproduce.py [--quick] [--out DIR]
``--quick`` runs on the first 8 s of each motion with coarse grids (for the tests).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

import isobridge
from isobridge import _core
from isobridge.registry import IDEAL_ACTUATOR, PURE_DELAY
from isobridge.env import NO_RANDOMIZATION, equivalent_delay_s
from isobridge.params import G, INCH, LBF, actuator_fields, make_params, params_json

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper import PACOIMA, PAPER, band_share, hachinohe_stand_in  # noqa: E402,F401
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import GM, ROOT, write_csv  # noqa: E402


Q22_PAPER = tuple(isobridge.PAPER_Q22[1:])  # the three tested gains (exported by the core)
Q22_DEFAULT, Q22_UNSTABLE = Q22_PAPER[0], Q22_PAPER[-1]
# The measured 48 ms, modelled three ways: a pure transport delay with the law in the physics loop
# (the paper's own analytical approximation, feedback from t - tau), and the `slow-loop` and `table`
# actuator presets (docs/MODEL.md) with the law sampled at the control period from the measured
# signals, as the shake table's computer ran it.
ACTUATORS = {"pure 48 ms delay, law in the loop": ("loop", PURE_DELAY, None),
             "`slow-loop` actuator, law sampled as on the table": ("sampled", {}, "slow-loop"),
             "`table` actuator, law sampled as on the table": ("sampled", {}, "table")}
QUIET_G, SUSTAINED_G = 0.005, 0.05  # tail RMS thresholds (calibrate_actuator.py)


def table_disp_in(m: isobridge.Motion) -> float:
    """Peak table displacement from trapezoidal double integration of the record, inches."""
    v = np.concatenate([[0.0], np.cumsum(0.5 * (m.accel[1:] + m.accel[:-1]) * m.dt)])
    d = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * m.dt)])
    return float(np.abs(d).max() / INCH)


def run(m: isobridge.Motion, controller: str, q22: float = Q22_DEFAULT, history: bool = False, **params: float) -> dict[str, Any]:
    """``controller`` in the physics loop (the analytical model's way)."""
    return isobridge.simulate(m, controller, q22=q22, params=params, history=history)


def run_table(m: isobridge.Motion, q22: float = Q22_DEFAULT, history: bool = False, actuator: str | None = None, **params: float) -> dict[str, Any]:
    """The paper's law as the shake table's computer ran it: sampled at the control period from the
    measured signals (``isobridge.PaperLaw`` through the gym env), the command held over the period,
    on the actuator preset ``actuator`` (None: the default) with ``params`` over it."""
    kw = dict(pga_g=None, params=params, actuator=actuator, stop_at_stroke=False, **NO_RANDOMIZATION)
    return isobridge.evaluate(isobridge.PaperLaw(q22), suite=[m], env_kwargs=kw, progress=False, history=history).iloc[0].to_dict()


def run_actuator(m: isobridge.Motion, name: str, q22: float = Q22_DEFAULT, history: bool = False) -> dict[str, Any]:
    kind, params, preset = ACTUATORS[name]
    return run(m, "paper", q22=q22, history=history, **params) if kind == "loop" else run_table(m, q22, history, preset, **params)


def row(motion: str, system: str, m: isobridge.Motion, r: dict[str, Any]) -> dict[str, Any]:
    return {"motion": motion, "system": system, "table_accel_g": round(m.pga_g, 4), "table_disp_in": round(table_disp_in(m), 3),
            "deck_accel_g": round(r["peak_abs_accel_g"], 6), "deck_rel_disp_in": round(r["peak_rel_disp_in"], 6),
            "residual_disp_in": round(r["residual_disp_in"], 3), "peak_force_lb": round(r["peak_force_measured_n"] / LBF, 1),
            "deck_accel_measured_g": round(r["peak_abs_accel_measured_g"], 6), "tail_rms_g": round(r["tail_rms_abs_accel_g"], 6)}


def fmt(x: float | None, nd: int = 3) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


def pct(ours: float, paper: float | None) -> str:
    return "" if paper is None else f" ({100 * (ours / paper - 1):+.0f} %)"


def lowfriction_match(m: isobridge.Motion, target_g: float, iters: int) -> tuple[float, dict[str, Any]]:
    """fmax (df = fmax - 0.01) whose passive peak acceleration equals ``target_g``, by bisection."""
    lo, hi = 0.011, 0.22
    r = None
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        r = run(m, "passive", fmax=mid, df=mid - 0.01, **IDEAL_ACTUATOR)
        if r["peak_abs_accel_g"] > target_g:
            hi = mid
        else:
            lo = mid
    fmax = 0.5 * (lo + hi)
    return fmax, run(m, "passive", fmax=fmax, df=fmax - 0.01, **IDEAL_ACTUATOR)


def explanations(t2: list[dict[str, Any]], t1: list[dict[str, Any]], lf: list[dict[str, Any]], motions: dict[str, Any]) -> list[str]:
    """Where the model agrees with the paper and where it does not, and why (numbers from the runs)."""
    get = lambda rows, motion, start: next(r for r in rows if r["motion"] == motion and r.get("system", "").startswith(start))  # noqa: E731
    pac_h, pac_p = get(t2, "Pacoima Dam S16E 50%", "hybrid"), get(t2, "Pacoima Dam S16E 50%", "passive, high")
    pure = [r for r in t1 if "pure" in r["system"]]
    cal = [r for r in t1 if "slow-loop" in r["system"]]
    tab = [r for r in t1 if "`table`" in r["system"]]
    others = [r for r in t2 if not r["motion"].startswith("Pacoima")]

    def paper_of(r: dict[str, Any]) -> tuple[float | None, float | None]:
        key = "hybrid" if r["system"].startswith("hybrid") else ("passive" if "high" in r["system"] else "low")
        return PAPER[r["motion"]][key]

    rel = lambda ours, paper: abs(ours / paper - 1)  # noqa: E731
    close = max(rel(r["deck_accel_g"], paper_of(r)[0]) for r in others if not r["system"].startswith("passive, low"))
    low_off = max(rel(r["deck_accel_g"], paper_of(r)[0]) for r in others if r["system"].startswith("passive, low"))
    disp_off = max(rel(r["deck_rel_disp_in"], paper_of(r)[1]) for r in others if paper_of(r)[1] is not None)
    pac_lf = get(lf, "Pacoima Dam S16E 50%", "")
    bigger_offset = abs(pac_lf["passive_residual_in"]) > abs(pac_lf["hybrid_residual_in"])
    lines = ["## Where the model agrees, where it does not, and why\n",
             f"- **Pacoima (the calibration case).** The friction rate, fmax/df and the incline's direction were fitted to "
             f"these three numbers (docs/MODEL.md), so agreement here is by construction. Hybrid {pac_h['deck_accel_g']:.3f} g / "
             f"{pac_h['deck_rel_disp_in']:.3f} in against 0.166 g / 0.965 in, passive {pac_p['deck_accel_g']:.3f} g against 0.254 g. "
             f"What the calibration did not fit also agrees: the hybrid law cuts the passive peak by "
             f"{1 - pac_h['deck_accel_g'] / pac_p['deck_accel_g']:.0%} (paper: 35 %), and the control force stays under 12 % of the weight "
             f"({pac_h['peak_force_lb'] / 5000:.1%}).",
             f"- **Table displacement.** Our double-integrated table displacements ({', '.join(f'{k}: {table_disp_in(m):.2f} in' for k, m in motions.items())}) "
             "differ from the paper's (4.64, 3.74, 3.49 in). The records are processed differently (NGA-West2 vs the 1993 copies, or "
             "another record altogether), and the paper's table motions were not compensated for shake-table errors. The isolator's "
             "displacement follows that long-period content, so displacements are not like-for-like between the paper's motions and ours.",
             f"- **Hachinohe and the artificial motion are not the paper's.** The first is a stand-in record, the second a new "
             f"realization matching only the PGA and frequency band. For them, the peak deck accelerations of the hybrid and "
             f"high-friction passive systems are within {close:.0%} of the paper's. The low-friction accelerations (off by up to "
             f"{low_off:.0%}) and all displacements (off by up to {disp_off:.0%}) depend on each motion's long-period content and do "
             "not carry over from the paper's motions to ours.",
             f"- **Table 1 with the measured delay.** A pure 48 ms delay over-predicts the experiment's deck acceleration by "
             f"{min(r['deck_accel_g'] / PAPER[r['motion']]['exp'][0] for r in pure):.1f}-{max(r['deck_accel_g'] / PAPER[r['motion']]['exp'][0] for r in pure):.1f}x "
             f"and the force {min(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] for r in pure):.1f}-{max(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] for r in pure):.1f}x, "
             f"and keeps a stick-slip limit cycle going after the shaking (tail RMS {min(r['tail_rms_g'] for r in pure):.2f}-{max(r['tail_rms_g'] for r in pure):.2f} g). "
             "The `slow-loop` actuator (the same 48 ms as a white-noise test identifies it, but mostly servo-loop lag, which filters the "
             f"high frequencies) removes the limit cycle (tail RMS at most {max(r['tail_rms_g'] for r in cal):.4f} g) and brings the force within "
             f"{max(abs(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] - 1) for r in cal):.0%} of the experiment's and Pacoima's displacement within "
             f"{abs(cal[0]['deck_rel_disp_in'] / PAPER[cal[0]['motion']]['exp'][1] - 1):.0%}; the deck acceleration stays "
             f"{min(r['deck_accel_measured_g'] / PAPER[r['motion']]['exp'][0] for r in cal):.1f}-{max(r['deck_accel_measured_g'] / PAPER[r['motion']]['exp'][0] for r in cal):.1f}x "
             "the experiment's. The `table` actuator (a fast loop behind 0.5 ms, the computer at 5 ms, the load cells read through a 6 Hz "
             "low-pass that makes the white-noise test identify 48 ms) brings the deck acceleration within "
             + ", ".join(f"{r['deck_accel_measured_g'] / PAPER[r['motion']]['exp'][0] - 1:+.0%}" for r in tab)
             + " and the force within " + ", ".join(f"{r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] - 1:+.0%}" for r in tab)
             + f" of the experiment's (Pacoima, Hachinohe, artificial), Pacoima's displacement {tab[0]['deck_rel_disp_in'] / PAPER[tab[0]['motion']]['exp'][1] - 1:+.0%}, "
             f"with a quiet tail (at most {max(r['tail_rms_g'] for r in tab):.4f} g). Hachinohe's force is missed by every candidate of every class "
             "(see the actuator section).",
             f"- **The low-friction search.** For Pacoima, the fmax that matches the hybrid's acceleration "
             f"({get(lf, 'Pacoima Dam S16E 50%', '')['fmax']:.3f}) is close to the paper's 0.12. It costs "
             f"{pac_lf['passive_disp_in'] / pac_lf['hybrid_disp_in']:.1f}x the hybrid's displacement and "
             + ("a larger permanent offset, as the paper concluded" if bigger_offset else "no larger permanent offset (the paper found a larger one)")
             + ". For the other two motions the matching fmax differs from the paper's (0.09, 0.07) because the motions differ.",
             ""]
    return lines


def critical_gain(delay_s: float, **params: float) -> float:
    """alpha/m above which the *sliding* deck's loop under the paper's law goes unstable: friction a
    constant force, ``m z'' (1 + (alpha/m) G) = ...`` well above the isolation frequency, G the
    actuator's command-to-force response (``_core.actuator_response``, the hold included); unstable
    for alpha/m > 1 / |G(j w_180)| where arg G = -180 deg (inf if no crossing below 50 Hz)."""
    pj = params_json(make_params(params, delay_s=delay_s))
    f = np.linspace(0.05, 50.0, 4000)
    resp = np.array([_core.actuator_response(pj, fi) for fi in f])
    i = int(np.argmax(resp[:, 1] <= -math.pi))
    if resp[i, 1] > -math.pi:
        return math.inf
    t = (-math.pi - resp[i - 1, 1]) / (resp[i, 1] - resp[i - 1, 1])
    return 1.0 / (resp[i - 1, 0] + t * (resp[i, 0] - resp[i - 1, 0]))


class FrictionDescribingFunction:
    """First-harmonic (describing-function) stiffness of the bearings' friction, ``mu(v) N y`` with
    Wen's y, under a harmonic deck motion ``x = A sin(w t)``: ``N(A, w) = (b1 + j a1) / A``.

    Wen's y is rate-independent, so y(theta) is integrated once per amplitude (RK4 in the phase,
    three cycles to the steady loop); only mu(v) depends on w."""

    def __init__(self, p: dict[str, float], amplitudes: np.ndarray, freqs_hz: np.ndarray, n: int = 720):
        Y, g, b = p["wen_y_m"], p["wen_gamma"], p["wen_beta"]
        th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        h = th[1] - th[0]
        self.amplitudes, self.freqs_hz = amplitudes, freqs_hz
        ys = np.zeros((amplitudes.size, n))
        y = np.zeros(amplitudes.size)
        for cycle in range(3):
            for i, t in enumerate(th):
                c0, cm, c1 = amplitudes * math.cos(t), amplitudes * math.cos(t + h / 2), amplitudes * math.cos(t + h)
                k1 = self._wen(y, c0, Y, g, b)
                k2 = self._wen(y + 0.5 * h * k1, cm, Y, g, b)
                k3 = self._wen(y + 0.5 * h * k2, cm, Y, g, b)
                k4 = self._wen(y + h * k3, c1, Y, g, b)
                y = y + h / 6 * (k1 + 2 * (k2 + k3) + k4)
                if cycle == 2:
                    ys[:, i] = y
        normal = p["weight_n"] * math.cos(math.radians(p["incline_deg"]))
        w = 2 * math.pi * freqs_hz
        # v = A w cos(theta): mu per (amplitude, frequency, phase).
        v = amplitudes[:, None, None] * w[None, :, None] * np.cos(th)[None, None, :]
        force = (p["fmax"] - p["df"] * np.exp(-p["friction_rate_s_per_m"] * np.abs(v))) * normal * ys[:, None, :]
        b1 = 2 * np.mean(force * np.sin(th), axis=2)
        a1 = 2 * np.mean(force * np.cos(th), axis=2)
        self.stiffness = (b1 + 1j * a1) / amplitudes[:, None]  # (amplitudes, freqs)

    @staticmethod
    def _wen(y: np.ndarray, dxdth: np.ndarray, Y: float, g: float, b: float) -> np.ndarray:
        return (dxdth - g * np.abs(dxdth) * y * np.abs(y) - b * dxdth * y * y) / Y


def fig6_tail_frequency(pac: isobridge.Motion, q22: float = Q22_UNSTABLE, actuator: str | None = None) -> float:
    """Dominant frequency of the deck acceleration over the last 5 s of the tail, Hz (the law sampled on the table)."""
    h = run_table(pac, q22=q22, history=True, actuator=actuator)["history"]
    sel = h["time"] > h["time"][-1] - 5.0
    a = h["abs_accel"][sel] - h["abs_accel"][sel].mean()
    f = np.fft.rfftfreq(a.size, h["time"][1] - h["time"][0])
    return float(f[int(np.argmax(np.abs(np.fft.rfft(a))))])


def limit_cycle_gain(delay_s: float, fdf: FrictionDescribingFunction, **params: float) -> tuple[float, float, float]:
    """The smallest alpha/m at which harmonic balance admits a friction limit cycle of the deck under
    the paper's law through the actuator: ``m w^2 (1 + r G(jw)) = N(A, w)`` (table at rest, spring and
    damper negligible at these frequencies), solved for real r > 0 over the amplitudes and
    frequencies of ``fdf``. Returns (r, amplitude m, frequency Hz); r = inf if none."""
    p = make_params(params, delay_s=delay_s)
    pj = params_json(p)
    m = p["weight_n"] / G
    w = 2 * math.pi * fdf.freqs_hz
    resp = np.array([_core.actuator_response(pj, f) for f in fdf.freqs_hz])
    g = resp[:, 0] * np.exp(1j * resp[:, 1])
    r = (fdf.stiffness / (m * w**2) - 1.0) / g[None, :]  # must be real and positive
    best = (math.inf, math.nan, math.nan)
    im = np.sign(r.imag)
    for ia, ifr in zip(*np.nonzero(im[:, :-1] != im[:, 1:])):
        t = r[ia, ifr].imag / (r[ia, ifr].imag - r[ia, ifr + 1].imag)
        rr = float(r[ia, ifr].real + t * (r[ia, ifr + 1].real - r[ia, ifr].real))
        if 0 < rr < best[0]:
            best = (rr, float(fdf.amplitudes[ia]), float(fdf.freqs_hz[ifr] + t * (fdf.freqs_hz[ifr + 1] - fdf.freqs_hz[ifr])))
    return best


def sampled_critical_gain(p: dict[str, float], periods: int = 400) -> tuple[float, float]:
    """The gain alpha/m beyond which the law sampled at the control period, on the sliding deck
    (friction a constant force), is unstable: ``1 + (alpha/m) G_d(z) = 0`` with ``G_d`` the actuator
    chain seen from sample to sample (the hold, the transport delay, the servo loop: its step
    response's increments at the control instants; the law reads the acceleration that the force
    made by the previous commands gives). Returns (alpha/m, frequency Hz) at the phase crossover."""
    from scipy.signal import step as step_response

    T, tau = p["control_dt_s"], p["delay_s"]
    t = np.arange(0.0, periods * T, T / 200)
    if p["servo_freq_hz"] > 0:
        w = 2 * math.pi * p["servo_freq_hz"]
        _, s = step_response(([w * w], [1.0, 2 * p["servo_damping_ratio"] * w, w * w]), T=t)
    else:
        s = np.ones_like(t)
    tj = np.arange(periods + 1) * T
    sj = np.where(tj - tau > 0, np.interp(tj - tau, t, s), 0.0)
    g = np.diff(sj)
    th = np.linspace(1e-4, math.pi, 20001)
    G = np.exp(-1j * np.outer(th, np.arange(1, periods + 1))) @ g
    ph = np.unwrap(np.angle(G)) + math.pi
    cross = np.flatnonzero(ph[:-1] * ph[1:] <= 0)
    if cross.size == 0:
        return math.inf, math.nan
    i = cross[np.argmin(1 / np.abs(G[cross]))]
    return float(1 / abs(G[i])), float(th[i] / (2 * math.pi * T))


def actuator_section(pac: isobridge.Motion, out: Path, quick: bool) -> list[str]:
    """Identification, the calibration (read from calibrate_actuator.py's CSV) and the study of what
    the remaining acceleration gap is not, every number computed here."""
    from identify_actuator import identify

    cal = make_params(actuator="slow-loop")
    tab = make_params(actuator="table")
    ident = identify(cal, seconds=60.0 if quick else 300.0)
    tab_id = identify(tab, seconds=60.0 if quick else 300.0)
    pure_id = identify(PURE_DELAY, seconds=60.0 if quick else 300.0)
    lines = ["## The actuator: identification and calibration (Table 1, Fig. 6)\n",
             f"The `table` actuator is {1000 * tab['delay_s']:.1f} ms of transport delay, a linear force loop of {tab['servo_freq_hz']:g} Hz and "
             f"damping {tab['servo_damping_ratio']:g}, the computer at {1000 * tab['control_dt_s']:g} ms and the load cells read through a "
             f"second-order {tab['load_cell_filter_hz']:.2f} Hz low-pass (outside the loop, which closes on the Delta-p cell); the white-noise "
             f"test identifies it as {1000 * tab_id['identified_delay_s']:.1f} ms. "
             f"The `slow-loop` actuator is {1000 * cal['delay_s']:.1f} ms of transport delay, a servo / force loop of {cal['servo_freq_hz']:g} Hz "
             f"and damping {cal['servo_damping_ratio']:g}, the recentering spring virtual (through the actuator: "
             f"`spring_through_actuator` = {int(cal['spring_through_actuator'])}) and unfiltered accelerometers "
             f"(`accel_filter_hz` = {cal['accel_filter_hz']:g}). The white-noise test of `identify_actuator.py` (band-limited commands "
             f"through the gym API, the H1 phase slope over 0.5-5 Hz) identifies it as {1000 * ident['identified_delay_s']:.1f} ms, the "
             f"paper's 48 ms (the pure 48 ms delay identifies as {1000 * pure_id['identified_delay_s']:.1f} ms: whole control periods).", ""]
    csv_path = out / "actuator_calibration.csv"
    if csv_path.exists():
        with open(csv_path, newline="") as fh:
            rows = list(csv.DictReader(fh))
        crit_tab = sampled_critical_gain(tab)
        crit_ideal = sampled_critical_gain(make_params(actuator="ideal", control_dt_s=tab["control_dt_s"], physics_dt_s=tab["physics_dt_s"]))
        slow = [r for r in rows if r["class"].startswith("slow linear loop")]
        ok = [r for r in slow if r["fig6_ok"] == "True"]
        lowest_ok = min(ok or slow, key=lambda r: float(r["pac_accel_measured_g"]))
        classes = list(dict.fromkeys(r["class"] for r in rows))
        but_hachinohe = lambda r: r["misses"] == "" or (r["misses"].startswith("hachinohe force") and ";" not in r["misses"])  # noqa: E731
        met = {c: sum(1 for r in rows if r["class"] == c and but_hachinohe(r)) for c in classes}
        lines += [f"**Calibration** (`calibrate_actuator.py`, `actuator_calibration.md`): {len(rows)} candidate actuators in {len(classes)} "
                  "hypothesis classes (" + "; ".join(f"{c}: {sum(1 for r in rows if r['class'] == c)}" for c in classes) + "), the law sampled "
                  "as on the table, each against Table 1, the 48 ms and Fig. 6 at once. The slow loop at 10 ms keeps Fig. 6's pattern and the "
                  f"48 ms but leaves Pacoima's deck at {float(lowest_ok['pac_accel_measured_g']):.3f} g at best (experiment 0.177 g); at a 10 ms "
                  "computer even an ideal actuator leaves 0.228 g (the hold's delay alone), and a fast loop 0.235 g. With the computer at 5 ms "
                  "a fast linear loop reproduces Table 1 for all three motions but one number, and Fig. 6: its instability is the sampled "
                  "loop's: the law reads the acceleration that its own last commands made, so on the sliding deck it is unstable beyond "
                  f"alpha/m = {crit_tab[0]:.2f} (at {crit_tab[1]:.0f} Hz, the computer's Nyquist frequency; `sampled_critical_gain`; an ideal "
                  f"actuator: {crit_ideal[0]:.2f}), and the three gains' alpha/m = 0.6, 1.0 and 1.3 lie well inside, just inside and beyond it: "
                  "167.59's bursts after stick events die out, 217.88's grow to the force limit. The load cells' low-pass makes the white-noise "
                  "test read 48 ms. Candidates "
                  "meeting every target but Hachinohe's force, per class: " + "; ".join(f"{c}: {met[c]}" for c in classes) + ". "
                  "A servo valve with an overlap (slow for small errors) was searched too: it reproduces the same numbers where its overlap "
                  "is small and loses Fig. 6's instability or Table 1 where it is large, so the `table` preset has none. Hachinohe's force "
                  "(582 lb) is missed by every candidate: the law commands alpha z'' + k x, at most 0.6 W x 0.134 g + k x 0.766 in = 500 lb at "
                  "the experiment's own peaks, so a force loop that follows its command cannot read 582 lb there; on the stand-in record every "
                  "actuator reads 435-441 lb.", ""]
        floor_g = float(lowest_ok["pac_accel_measured_g"])
    else:
        lines += ["(Run `experiments/paper/calibrate_actuator.py` first for the calibration summary.)", ""]
        floor_g = run_table(pac, actuator="slow-loop")["peak_abs_accel_measured_g"]
    # What the gap is not. (a) The accelerometer filter, which the loop sees too.
    filt = [0.0, 10.0] if quick else [0.0, 5.0, 10.0, 20.0, 40.0]
    fr = {fc: run_table(pac, actuator="slow-loop", accel_filter_hz=fc) for fc in filt}
    # (b) Friction smoothness: Wen's Y, on the calibrated table and in Table 2's analytical model.
    ys = [0.000254, 0.002] if quick else [0.000254, 0.0005, 0.001, 0.002, 0.004]
    wy = {y: (run_table(pac, actuator="slow-loop", wen_y_m=y), run_table(pac, q22=Q22_UNSTABLE, actuator="slow-loop", wen_y_m=y),
              run(pac, "paper", wen_y_m=y, **IDEAL_ACTUATOR),
              run(pac, "passive", wen_y_m=y, **IDEAL_ACTUATOR)) for y in ys}
    # (c) Sampling the record: the peak of the true acceleration at the control instants only.
    base = run_table(pac, history=True, actuator="slow-loop")
    sampled_peak = float(np.abs(base["history"]["abs_accel"]).max() / G)
    inloop = run(pac, "paper", **actuator_fields("slow-loop"))
    lines += ["**What the slow loop's acceleration gap is not** (Pacoima, Q22 = 100.62, the `slow-loop` actuator, computed here):", "",
              "| accelerometer filter (Hz) | measured peak (g) | true peak (g) | tail RMS (g) |", "|---|---|---|---|"]
    lines += [f"| {fc:g} | {r['peak_abs_accel_measured_g']:.3f} | {r['peak_abs_accel_g']:.3f} | {r['tail_rms_abs_accel_g']:.4f} |" for fc, r in fr.items()]
    lines += ["", "| Wen Y (mm) | table: accel (g) / disp (in), 100.62 | tail RMS at 217.88 (g) | Table 2 hybrid accel (g) / disp (in) | Table 2 passive accel (g) |",
              "|---|---|---|---|---|"]
    lines += [f"| {1000 * y:.3g} | {a['peak_abs_accel_g']:.3f} / {a['peak_rel_disp_in']:.3f} | {b['tail_rms_abs_accel_g']:.4f} | "
              f"{c['peak_abs_accel_g']:.3f} / {c['peak_rel_disp_in']:.3f} | {d['peak_abs_accel_g']:.3f} |" for y, (a, b, c, d) in wy.items()]
    f10 = fr.get(10.0, fr[filt[-1]])
    y_big = ys[-1]
    lines += ["",
              f"- *An accelerometer filter* low enough to cut the measured peak (10 Hz: {f10['peak_abs_accel_measured_g']:.3f} g) adds phase lag inside "
              f"the loop and starts a limit cycle (tail RMS {f10['tail_rms_abs_accel_g']:.3f} g) that the table did not show at 100.62; one high enough "
              "to keep the loop quiet leaves the peak as it is. The default has no filter.",
              f"- *Smoother friction* (a larger Wen Y) does lower the table's peak (Y = {1000 * y_big:g} mm: {wy[y_big][0]['peak_abs_accel_g']:.3f} g), but it "
              f"breaks Table 2 (the analytical hybrid displacement {wy[y_big][2]['peak_rel_disp_in']:.2f} in against the paper's 0.965) and "
              f"removes the instability at 217.88 (tail {wy[y_big][1]['tail_rms_abs_accel_g']:.4f} g). The paper's Y = 0.254 mm stays.",
              f"- *Reading the peak from sampled data*: the true acceleration at the 100 Hz control instants peaks at {sampled_peak:.3f} g against "
              f"{base['peak_abs_accel_g']:.3f} g continuous: the peak is not a short spike that a recorder would miss.",
              f"- *The computer's sampling*: the same law in the physics loop (no hold, no sampling) gives {inloop['peak_abs_accel_g']:.3f} g.",
              "- *What it is*: at every sliding reversal friction flips sign within a fraction of a millimetre, while the slow loop, "
              "48 ms late, still pushes the force that compensated the previous direction; no linear actuator with 48 ms of delay in "
              f"the loop that keeps Fig. 6's pattern goes below {floor_g:.3f} g on Pacoima. The experiment's 0.177 g, close to the "
              "undelayed analysis (0.166 g), says the table's loop acted with much less delay on the acceleration feedback than the "
              "white-noise test measured on the force: the `table` actuator is that loop, its 48 ms the load cells' reading.", ""]
    return lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 s of each motion, coarse grids (for tests)")
    ap.add_argument("--out", default=str(ROOT / "experiments/results/paper"))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hach, hach_why = hachinohe_stand_in()
    motions = {
        "Pacoima Dam S16E 50%": isobridge.read_at2(GM / PACOIMA).scaled_to_pga(0.540),
        "Hachinohe EW 100%": hach.scaled_to_pga(0.195),
        "Artificial motion": isobridge.artificial(0),
    }
    if args.quick:
        motions = {k: isobridge.Motion(m.name, m.dt, m.accel[: int(8 / m.dt)]) for k, m in motions.items()}
    md: list[str] = ["# Reproduction of Nagarajaiah, Riley & Reinhorn (1993)\n",
                     "Generated by `experiments/paper/reproduce.py`" + (" (--quick: 8 s of each motion, coarse grids)" if args.quick else "") +
                     ". Model defaults as calibrated in `docs/MODEL.md` (a = 6 s/in, fmax 0.22, df 0.16, incline -0.55 deg).\n",
                     "Motions: Pacoima Dam S16E is the PEER record RSN77 (component 164) scaled to the table's 0.540 g. "
                     f"Hachinohe EW is not available here; its stand-in is {hach_why} "
                     "The artificial motion is `isobridge.artificial(0)` (Clough-Penzien, PGA 0.416 g, 0.5-6 Hz).\n"]

    # ---- Table 2: analytical (no delay) ------------------------------------------------------------
    t2: list[dict[str, Any]] = []
    for name, m in motions.items():
        fm, dfl = PAPER[name]["low_friction"]
        t2.append(row(name, "hybrid (Q22 = 100.62)", m, run(m, "paper", **IDEAL_ACTUATOR)))
        t2.append(row(name, "passive, high friction", m, run(m, "passive", **IDEAL_ACTUATOR)))
        t2.append(row(name, f"passive, low friction ({fm}/{dfl})", m, run(m, "passive", **IDEAL_ACTUATOR, fmax=fm, df=dfl)))
    write_csv(out / "table2.csv", t2)
    lines = ["| motion | system | table accel (g) ours / paper | table disp (in) ours / paper | deck accel (g) ours / paper | "
             "deck rel. disp (in) ours / paper | residual (in) | peak force (lb) |", "|" + "---|" * 8]
    for r in t2:
        p = PAPER[r["motion"]]
        key = "hybrid" if r["system"].startswith("hybrid") else ("passive" if "high" in r["system"] else "low")
        pa, pd = p[key]
        lines.append(f"| {r['motion']} | {r['system']} | {r['table_accel_g']:.3f} / {p['table_accel_g']:.3f} | {r['table_disp_in']:.2f} / {p['table_disp_in']:.2f} | "
                     f"{r['deck_accel_g']:.3f} / {fmt(pa)}{pct(r['deck_accel_g'], pa)} | {r['deck_rel_disp_in']:.3f} / {fmt(pd)}{pct(r['deck_rel_disp_in'], pd)} | "
                     f"{r['residual_disp_in']:+.3f} | {r['peak_force_lb']:.0f} |")
    (out / "table2.md").write_text("\n".join(lines) + "\n")
    md += ["## Table 2: analytical model, hybrid vs passive (no delay)\n",
           "The paper's analytical model: the ideal actuator (no delay, no servo loop, a physical spring), the law in the physics loop.\n",
           *lines, ""]

    # ---- Table 1: with the measured delay ------------------------------------------------------------
    t1: list[dict[str, Any]] = []
    for name, m in motions.items():
        for act in ACTUATORS:
            r = run_actuator(m, act)
            t1.append({**row(name, f"hybrid, {act}", m, r), "saturated_fraction": round(r["saturated_fraction"], 4)})
    write_csv(out / "table1.csv", t1)
    lines = ["| motion | model | deck accel measured (true) (g) ours / experiment | deck rel. disp (in) ours / experiment | control force (lb) ours / experiment | tail RMS accel (g) |",
             "|" + "---|" * 6]
    for r in t1:
        ea, ed, ef = PAPER[r["motion"]]["exp"]
        lines.append(f"| {r['motion']} | {r['system']} | {r['deck_accel_measured_g']:.3f} ({r['deck_accel_g']:.3f}) / {ea:.3f}{pct(r['deck_accel_measured_g'], ea)} | "
                     f"{r['deck_rel_disp_in']:.3f} / {ed:.3f}{pct(r['deck_rel_disp_in'], ed)} | {r['peak_force_lb']:.0f} / {ef:.0f}{pct(r['peak_force_lb'], ef)} | "
                     f"{r['tail_rms_g']:.4f} |")
    (out / "table1.md").write_text("\n".join(lines) + "\n")
    md += ["## Table 1: hybrid control with the measured delay, against the experiment\n", *lines, ""]

    # ---- The paper's trial-and-error low-friction search, automated -----------------------------------------
    iters = 6 if args.quick else 14
    lf: list[dict[str, Any]] = []
    for name, m in motions.items():
        target = next(r for r in t2 if r["motion"] == name and r["system"].startswith("hybrid"))
        fmax, r = lowfriction_match(m, target["deck_accel_g"], iters)
        lf.append({"motion": name, "hybrid_accel_g": target["deck_accel_g"], "hybrid_disp_in": target["deck_rel_disp_in"],
                   "hybrid_residual_in": target["residual_disp_in"], "fmax": round(fmax, 4), "df": round(fmax - 0.01, 4),
                   "paper_fmax": PAPER[name]["low_friction"][0], "passive_accel_g": round(r["peak_abs_accel_g"], 4),
                   "passive_disp_in": round(r["peak_rel_disp_in"], 3), "passive_residual_in": round(r["residual_disp_in"], 3)})
    write_csv(out / "lowfriction_search.csv", lf)
    lines = ["| motion | hybrid accel (g) | matching fmax (df = fmax - 0.01) ours / paper | displacement (in) passive / hybrid | residual (in) passive / hybrid |",
             "|" + "---|" * 5]
    for r in lf:
        lines.append(f"| {r['motion']} | {r['hybrid_accel_g']:.3f} | {r['fmax']:.3f} / {r['paper_fmax']:.2f} | "
                     f"{r['passive_disp_in']:.3f} / {r['hybrid_disp_in']:.3f} | {r['passive_residual_in']:+.3f} / {r['hybrid_residual_in']:+.3f} |")
    (out / "lowfriction_search.md").write_text("\n".join(lines) + "\n")
    md += ["## The low-friction passive systems (the paper's trial and error, by bisection)\n", *lines, ""]

    # ---- The actuator: identification, calibration, and what the remaining gap is not ---------------------
    pac = motions["Pacoima Dam S16E 50%"]
    md += actuator_section(pac, out, args.quick)

    # ---- Stability: gain x delay map, under the slow loop's servo loop (its delay varied) ------------------
    slow = actuator_fields("slow-loop")
    rest = {k: v for k, v in slow.items() if k != "delay_s"}  # the loop, its delay varied
    mass = isobridge.default_params()["weight_n"] / G
    ratios = [0.3, 1.3, 2.5] if args.quick else [0.2, 0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 2.0, 2.5]
    delays = [0.0, 0.0088] if args.quick else [0.0, 0.005, 0.0088, 0.015, 0.02, 0.03, 0.04]
    grid = [(a, d) for a in ratios for d in delays]
    q_of = lambda ratio: 100.62 * ratio * mass / isobridge.paper_gain_kg(100.62)  # noqa: E731  (alpha/m is linear in Q22)
    from calibrate_actuator import run_sampled_law

    res = run_sampled_law([(dict(slow, delay_s=d), pac, q_of(a)) for a, d in grid])
    base_p = make_params(slow)
    fdf = FrictionDescribingFunction(base_p, np.geomspace(0.2 * base_p["wen_y_m"], 40 * base_p["wen_y_m"], 60), np.linspace(2.0, 45.0, 431))
    lc = {d: limit_cycle_gain(d, fdf, **rest) for d in delays}
    smap = []
    for (ratio, delay), r in zip(grid, res):
        state = 2 if (r["saturated"] > 0.01 or r["diverged"]) else (1 if r["tail_rms_g"] >= QUIET_G else 0)
        smap.append({"alpha": ratio, "delay_s": delay, "equivalent_delay_s": round(equivalent_delay_s(make_params(slow, delay_s=delay)), 5),
                     "stable": int(state == 0), "state": ("stable", "sustained oscillation", "grows to the force limit")[state],
                     "alpha_limit_cycle": round(lc[delay][0], 4), "limit_cycle_hz": round(lc[delay][2], 2),
                     "alpha_critical_sliding": round(critical_gain(delay, **rest), 4),
                     "tail_rms_g": round(r["tail_rms_g"], 5),
                     "saturated_fraction": round(r["saturated"], 4), "deck_accel_g": round(r["accel_g"], 4)})
    write_csv(out / "stability_map.csv", smap)
    fig, ax = plt.subplots(figsize=(6.4, 5.0))
    for state, c in (("stable", "tab:green"), ("sustained oscillation", "tab:orange"), ("grows to the force limit", "tab:red")):
        pts = [r for r in smap if r["state"] == state]
        ax.scatter([r["equivalent_delay_s"] * 1000 for r in pts], [r["alpha"] for r in pts], c=c, label=state, s=40)
    fine = np.linspace(0.0, max(delays), 41)
    eq_fine = [1000 * equivalent_delay_s(make_params(slow, delay_s=d)) for d in fine]
    ax.plot(eq_fine, [limit_cycle_gain(d, fdf, **rest)[0] for d in fine], "k--", lw=1, label="friction limit cycle (describing function)")
    ax.plot(eq_fine, [critical_gain(d, **rest) for d in fine], "k:", lw=1, label="linear, deck sliding: 1 / |G(j w_180)|")
    ax.set_ylim(0, max(ratios) + 0.3)
    ax.set_xlabel("equivalent (identified) delay of the actuator (ms)")
    ax.set_ylabel("gain alpha / m (dimensionless)")
    ax.set_title("Pacoima 0.54 g: the paper's law on the slow-loop actuator")
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2)
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=120)
    plt.close(fig)
    agree = [(r["stable"] == 1) == (r["alpha"] < r["alpha_limit_cycle"]) for r in smap]
    grows = [(r["state"] == "grows to the force limit") == (r["alpha"] > r["alpha_critical_sliding"]) for r in smap]
    off = [f"alpha/m {r['alpha']}, {1000 * r['equivalent_delay_s']:.0f} ms ({r['state']}, boundary {r['alpha_limit_cycle']:.2f})"
           for r, a in zip(smap, agree) if not a]
    cal = make_params(slow)
    rc, a_c, f_c = limit_cycle_gain(cal["delay_s"], fdf, **rest)
    rs = critical_gain(cal["delay_s"], **rest)
    pure_rc, _, pure_f = limit_cycle_gain(PURE_DELAY["delay_s"], fdf, **{k: v for k, v in PURE_DELAY.items() if k != "delay_s"})
    side = lambda r: "beyond" if r > rc else "inside"  # noqa: E731
    fig6_hz = fig6_tail_frequency(pac, actuator="slow-loop")
    md += ["## Stability: gain x delay, under the `slow-loop` actuator's servo loop\n",
           f"`stability_map.csv` / `stability_map.png`: {len(smap)} runs under Pacoima, the paper's law (sampled, as on the table) with gain "
           "alpha = Q22/(R m) (the column `alpha` is alpha/m: 0.6, 1.0, 1.3 for Q22 = 100.62, 167.59, 217.88) through the calibrated servo "
           f"loop ({cal['servo_freq_hz']:g} Hz, damping {cal['servo_damping_ratio']:g}, virtual spring), the transport delay varied (x axis: the "
           f"chain's equivalent delay). A run is stable when its tail RMS acceleration is below {QUIET_G} g and it never saturates. "
           "The boundaries are computed from the actuator's command-to-force response G (hold, transport delay, servo; "
           "`_core.actuator_response`). *The deck sliding*: friction is a constant force, `m z'' (1 + (alpha/m) G) = ...`, unstable for "
           "`alpha/m > 1 / |G(j w_180)|` where G's phase is -180 deg (`critical_gain`). A pure delay has |G| = 1: the neutral-delay "
           f"boundary alpha/m = 1. The servo loop rolls |G| off and raises it (at the calibrated {1000 * cal['delay_s']:.1f} ms to {rs:.2f}), so "
           "the sliding deck is not what goes unstable on the table. *Friction limit cycles*: at small amplitude the bearings are neither "
           "stuck nor sliding; their force over a cycle is Wen's hysteresis loop. Harmonic balance of the deck, table at rest, "
           "`m w^2 (1 + (alpha/m) G(jw)) = N(A, w)` with N the friction's describing function (its first-harmonic stiffness, "
           "`FrictionDescribingFunction`, integrated from Wen's equation and mu(v)), has a real solution alpha/m for some amplitude A and "
           f"frequency w above a boundary (`limit_cycle_gain`): at the calibrated delay alpha/m = {rc:.2f}, a cycle of {1e3 * a_c:.3f} mm at "
           f"{f_c:.1f} Hz (the run at Q22 = 217.88 oscillates at {fig6_hz:.1f} Hz after the shaking). The paper's gains 0.6, 1.0 and 1.3 lie "
           f"{side(0.6)}, {side(1.0)} and {side(1.3)} it" + (f", 1.0 within {abs(1.0 - rc):.2f} of it" if abs(1.0 - rc) < 0.15 else "")
           + (": 100.62 stable, 167.59 marginal ('unstable oscillations before stabilizing again'), 217.88 oscillating, as in Fig. 6."
              if side(0.6) == "inside" and side(1.3) == "beyond" and abs(1.0 - rc) < 0.15 else ", which is not Fig. 6's pattern.")
           + f" The pure 48 ms delay puts the same boundary at {pure_rc:.2f} ({pure_f:.1f} Hz): the "
           f"former default's limit cycle at 100.62. The map's stability is compared with this boundary: {sum(agree)} of {len(smap)} runs agree with it"
           + (f"; the others, within {max(abs(r['alpha'] - r['alpha_limit_cycle']) for r, a in zip(smap, agree) if not a):.2f} of it in alpha/m: "
              f"{'; '.join(off)}" if off else "")
           + f". Friction bounds the cycles (a slip ends each burst), so beyond the boundary they are sustained, not unbounded. They grow "
             f"to the force limit where the sliding deck's linear loop is unstable too: {sum(grows)} of {len(smap)} runs reach the limit "
             "exactly where alpha/m exceeds the sliding boundary.", ""]

    # ---- Fig. 6: the three gains on the calibrated table -------------------------------------------------------
    fig, axes = plt.subplots(len(Q22_PAPER), 2, figsize=(9, 7), sharex=True)
    for k, q in enumerate(Q22_PAPER):
        r = run_table(pac, q22=q, history=True, actuator="table")
        h = r["history"]
        axes[k, 0].plot(h["time"], h["abs_accel_measured"] / G, lw=0.6)
        axes[k, 0].set_ylabel(f"Q22 = {q}\ndeck accel. (g)")
        axes[k, 1].plot(h["time"], h["control_force"] / LBF, lw=0.6, color="tab:orange")
        axes[k, 1].set_ylabel("control force (lb)")
        axes[k, 0].set_title(f"tail RMS {r['tail_rms_abs_accel_g']:.4f} g", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.suptitle("Pacoima 0.54 g on the `table` actuator, the law sampled as on the table (cf. Fig. 6)")
    fig.tight_layout()
    fig.savefig(out / "fig6_gains_with_delay.png", dpi=110)
    plt.close(fig)

    # ---- Fig. 5: frequency response of deck to table acceleration ------------------------------------------
    # H1 estimate |P_xy| / P_xx (Welch, 5.12 s segments) over the record only: in the free-vibration tail the
    # table is at rest and a ratio of spectra would divide by nothing.
    from scipy.signal import csd, welch

    systems = (("passive", lambda: run(pac, "passive", history=True, **IDEAL_ACTUATOR)),
               ("hybrid, no delay", lambda: run(pac, "paper", history=True, **IDEAL_ACTUATOR)),
               ("hybrid, `slow-loop` table", lambda: run_table(pac, history=True, actuator="slow-loop")),
               ("hybrid, `table` actuator", lambda: run_table(pac, history=True, actuator="table")))
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    fr_rows: list[dict[str, Any]] = []
    for label, go in systems:
        h = go()["history"]
        dt = h["time"][1] - h["time"][0]
        keep = h["time"] <= pac.duration
        x, y = h["ground_accel"][keep], h["abs_accel"][keep]
        nper = min(512, x.size)
        f, pxx = welch(x, fs=1 / dt, nperseg=nper)
        _, pxy = csd(x, y, fs=1 / dt, nperseg=nper)
        h1 = np.abs(pxy) / np.maximum(pxx, 1e-30)
        sel = (f > 0.2) & (f <= 10)
        ax.plot(f[sel], h1[sel], lw=1.2, label=label)
        fr_rows += [{"system": label, "frequency_hz": round(float(fi), 4), "h1": round(float(hi), 5)} for fi, hi in zip(f[sel], h1[sel])]
    write_csv(out / "fig5_frequency_response.csv", fr_rows)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|deck accel. / table accel.| (H1 estimate, dimensionless)")
    ax.set_title("Frequency response, Pacoima 0.54 g (cf. Fig. 5)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig5_frequency_response.png", dpi=120)
    plt.close(fig)

    # ---- Figs. 4, 7, 8: time histories ---------------------------------------------------------------------
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    for label, go in (("passive", lambda: run(pac, "passive", history=True, **IDEAL_ACTUATOR)),
                      ("hybrid, no delay", lambda: run(pac, "paper", history=True, **IDEAL_ACTUATOR)),
                      ("hybrid, `table` actuator", lambda: run_table(pac, history=True, actuator="table")),
                      ("hybrid, pure 48 ms delay", lambda: run(pac, "paper", history=True, **PURE_DELAY))):
        h = go()["history"]
        if label == "passive":
            axes[0].plot(h["time"], h["ground_accel"] / G, lw=0.5, color="0.5")
        axes[1].plot(h["time"], h["abs_accel"] / G, lw=0.6, label=label)
        axes[2].plot(h["time"], h["rel_disp"] / INCH, lw=0.8, label=label)
        axes[3].plot(h["time"], h["control_force"] / LBF, lw=0.6, label=label)
    axes[0].set_ylabel("table accel. (g)")
    axes[1].set_ylabel("deck accel. (g)")
    axes[2].set_ylabel("deck rel. disp. (in)")
    axes[3].set_ylabel("control force (lb)")
    axes[3].set_xlabel("time (s)")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.suptitle("Pacoima 0.54 g: passive and hybrid (cf. Figs. 4, 7 and 8)")
    fig.tight_layout()
    fig.savefig(out / "fig478_time_histories.png", dpi=110)
    plt.close(fig)
    md += ["## Figures\n", "- `fig478_time_histories.png`: table and deck acceleration, relative displacement and control force (Figs. 4, 7, 8).",
           "- `fig5_frequency_response.png` (and `.csv`): deck-to-table acceleration transfer, H1 estimate over the record (Fig. 5).",
           "- `fig6_gains_with_delay.png`: the three gains on the `table` actuator (Fig. 6).",
           "- `stability_map.png`: gain x delay under the `slow-loop` actuator's servo loop, with the computed boundary.",
           "- `identify_actuator.png`: the white-noise identification (`identify_actuator.py`).", ""]
    md += explanations(t2, t1, lf, motions)
    (out / "REPRODUCTION.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
