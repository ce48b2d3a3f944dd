"""Calibrate the shake table's actuator to everything the paper reports at once (Table 1, Fig. 6, 48 ms).

The paper's loop "involved time delay and actuator dynamics"; its 48 ms was measured with white noise.
Each candidate actuator runs the paper's law as the shake table's computer ran it: sampled at the
control period from the *measured* deck acceleration, the command held over the period
(``isobridge.PaperLaw`` on the env's observations). Targets, all at once:

- Table 1, Q22 = 100.62, within 15 %: Pacoima 0.177 g / 0.875 in / 560 lb (deck acceleration as the
  accelerometer read it, relative displacement, force as the load cells read it); Hachinohe (a
  stand-in record) 0.134 g / 582 lb and the artificial motion (a new realization) 0.175 g / 558 lb
  (their displacements follow each motion's long-period content and are not targets);
- the white-noise identification (``identify_actuator.py``'s test: commands of std
  ``IDENTIFICATION_STD`` of the force limit, the table at rest) at 48 +- 3 ms: linear chains by their
  closed-form phase slope (the same number, ``isobridge.env.equivalent_delay_s``), chains with a
  valve overlap by simulating the test;
- Fig. 6 on Pacoima: Q22 = 100.62 stable (a quiet tail), 167.59 "unstable oscillations before
  stabilizing again" (worse than 100.62 during the shaking, a quiet end), 217.88 unstable (a tail
  that does not die out, or saturation).

The candidates come in hypothesis classes (``CLASSES``): the slow linear loop behind a transport delay
(the former calibration, the computer at 10 ms), the ideal actuator on computers of 10, 5 and 2 ms, a
fast linear loop whose load cells read through a low-pass filter (the filter set for 48 ms) at 10 and
5 ms, and the same fast loop through a servo valve with an overlap (amplitude-dependent: slow for
small errors). The report gives each class's best candidate and what it fails.

Writes ``experiments/results/paper/actuator_calibration.{csv,md}``. Usage:
    python experiments/paper/calibrate_actuator.py [--quick] [--check] [--out DIR]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from scipy import signal

import isobridge
from isobridge import _core
from isobridge.env import equivalent_delay_s
from isobridge.params import ACTUATORS, G, INCH, LBF, actuator_fields, make_params, params_json

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper import PACOIMA, PAPER, hachinohe_stand_in  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import GM, ROOT, write_csv  # noqa: E402

TARGET_DELAY_S, DELAY_TOL_S = 0.048, 0.003
TABLE1_TOL = 0.15
Q22 = tuple(isobridge.PAPER_Q22[1:])  # the three tested gains (exported by the core)
# Fig. 6 thresholds on the RMS deck acceleration over the last 5 s of the 10 s free-vibration tail.
QUIET_G = 0.005      # "stable": the tail has died out
SUSTAINED_G = 0.05   # "unstable": the tail keeps oscillating (or the force limit is reached)
#: The white-noise test's command std, of the force limit: 0.08 (1.96 kN, 440 lb) is as
#: identify_actuator.py runs it. A valve's small-signal slowness shows only where the commands stay
#: within its overlap; the test's amplitude is not in the paper, so the valve class is identified at
#: this amplitude and at IDENTIFICATION_SMALL_STD (0.02: 490 N, a test that keeps below the
#: bearings' breakaway friction (fmax - df) W = 1.33 kN three sigma out), and must give 48 +- 3 ms at one of them.
IDENTIFICATION_STD = 0.08
IDENTIFICATION_SMALL_STD = 0.02
IDENTIFICATION_S = 200.0

#: The actuator fields a candidate sets (the rest: the defaults).
FIELDS = ("control_dt_s", "physics_dt_s", "delay_s", "servo_freq_hz", "servo_damping_ratio", "valve_overlap_n", "valve_leak_ratio",
          "load_cell_filter_hz", "spring_through_actuator", "accel_filter_hz", "actuator_lag_s", "wen_map")


def _cand(control: float, **kw: float) -> dict[str, float]:
    c = {"control_dt_s": control, "physics_dt_s": 0.00025 if control < 0.01 or kw.get("servo_freq_hz", 0) > 40 else 0.0005, "delay_s": 0.0,
         "servo_freq_hz": 0.0, "servo_damping_ratio": 0.9, "valve_overlap_n": 0.0, "valve_leak_ratio": 1.0, "load_cell_filter_hz": 0.0,
         "spring_through_actuator": 1.0, "accel_filter_hz": 0.0, "actuator_lag_s": 0.0, "wen_map": 1.0}
    c.update(kw)
    return c


def delay_for(c: dict[str, float]) -> dict[str, float] | None:
    """``c`` with the transport delay that makes its closed-form identified delay 48 ms (None: no room)."""
    rest = equivalent_delay_s(make_params(dict(c, delay_s=0.0)))
    if rest > TARGET_DELAY_S:
        return None
    return dict(c, delay_s=round(TARGET_DELAY_S - rest, 4))


def load_cell_for(c: dict[str, float]) -> dict[str, float] | None:
    """``c`` with the load cells' filter (Hz) that makes its closed-form identified delay 48 ms (bisection)."""
    ident = lambda fc: equivalent_delay_s(make_params(dict(c, load_cell_filter_hz=fc)))  # noqa: E731
    lo, hi = 3.0, 100.0  # the identified delay falls with the cut-off above about 2.5 Hz (below, the band sees the filter's flat -180 deg)
    if ident(hi) > TARGET_DELAY_S or ident(lo) < TARGET_DELAY_S:
        return None
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ident(mid) > TARGET_DELAY_S else (lo, mid)
    return dict(c, load_cell_filter_hz=round(math.sqrt(lo * hi), 3))


def _grid(**axes: Sequence[float]) -> list[dict[str, float]]:
    return [dict(zip(axes, v)) for v in itertools.product(*axes.values())]


def classes(quick: bool) -> dict[str, list[dict[str, float]]]:
    """The hypothesis classes and their candidates (the transport delay or the load cells' filter set for 48 ms)."""
    pick = (lambda xs, n=2: xs[:: max(1, len(xs) // n)][:n]) if quick else (lambda xs, n=0: xs)
    out: dict[str, list[dict[str, float]]] = {}
    slow = [delay_for(_cand(0.01, **g)) for g in _grid(servo_freq_hz=pick((5.0, 6.5, 8.0, 9.0, 10.0, 12.0, 14.0, 20.0)),
                                                        servo_damping_ratio=pick((0.5, 0.7, 0.9, 1.2)),
                                                        spring_through_actuator=(1.0,) if quick else (0.0, 1.0),
                                                        accel_filter_hz=(0.0,) if quick else (0.0, 10.0, 20.0))]
    out["slow linear loop behind a transport delay, 10 ms computer"] = [c for c in slow if c]
    out["ideal actuator (no delay, no loop)"] = [_cand(t, spring_through_actuator=0.0) for t in ((0.01, 0.005) if quick else (0.01, 0.005, 0.002))]
    for t in (0.01, 0.005):
        fast = [load_cell_for(_cand(t, **g)) for g in _grid(delay_s=pick((0.0005, 0.001, 0.002)), servo_freq_hz=pick((80.0, 100.0, 120.0, 150.0)),
                                                            servo_damping_ratio=pick((0.5, 0.6, 0.7, 0.8)))]
        out[f"fast linear loop, load cells filtered for 48 ms, {t * 1000:g} ms computer"] = [c for c in fast if c]
    valve = [dict(_cand(0.005, **g)) for g in _grid(delay_s=(0.001,), servo_freq_hz=pick((100.0, 120.0)), servo_damping_ratio=pick((0.6, 0.7)),
                                                     valve_overlap_n=pick((300.0, 1000.0, 3000.0)), valve_leak_ratio=pick((0.03, 0.1, 0.3)),
                                                     load_cell_filter_hz=pick((0.0, 6.0, 10.0)))]
    out["fast loop through an overlapped valve (amplitude-dependent), 5 ms computer"] = valve
    return out


def _run(rows: list[tuple[dict[str, float], Any, Callable[[np.ndarray], np.ndarray] | None, np.ndarray | None]],
         history: bool = False) -> list[dict[str, Any]]:
    """Episodes (params, motion, policy or None, command sequence or None), all in one Rust batch:
    a policy on the observations, or a fixed command sequence (a white-noise test); the metrics,
    and with ``history`` the time histories."""
    cfg = json.loads(_core.default_config_json())
    cfg["obs"]["n_pending"] = 0
    cfg["stop_at_stroke"] = False
    cfg["record_history"] = history
    n = len(rows)
    batch = _core.Batch(n, _core.OBS_MEASURED)
    for i, (p, m, _, _) in enumerate(rows):
        batch.set(i, params_json(make_params(p)), m.record, _core.passive_controller_json(), json.dumps(cfg), 0)
    groups: dict[int, list[int]] = {}
    for i, (_, _, pol, _) in enumerate(rows):
        if pol is not None:
            groups.setdefault(id(pol), []).append(i)
    policies = {id(r[2]): r[2] for r in rows if r[2] is not None}
    seqs = [(i, r[3]) for i, r in enumerate(rows) if r[3] is not None]
    obs = np.zeros((n, _core.OBS_MEASURED), np.float32)
    rew, flags, sig = np.zeros(n), np.zeros((4, n), bool), np.zeros((n, _core.N_SIGNALS))
    done = np.zeros(n, bool)
    act = np.zeros(n)
    force_log = {i: [] for i, _ in seqs}
    k = 0
    batch.observe(obs)
    while not done.all():
        for key, idx in groups.items():
            act[idx] = policies[key](obs[idx])[:, 0]  # type: ignore[misc]
        for i, seq in seqs:
            if not done[i]:
                force_log[i].append(float(obs[i, 4]))
                act[i] = seq[k] if k < seq.size else 0.0
        act[done] = 0.0
        batch.step(act, done, obs, rew, flags, sig)
        done |= flags[0] | flags[1]
        k += 1
    out = []
    for i, (p, m, _, seq) in enumerate(rows):
        r = json.loads(batch.metrics_json(i))
        row = {"accel_g": r["peak_abs_accel"] / G, "accel_measured_g": r["peak_abs_accel_measured"] / G,
               "disp_in": r["peak_rel_disp"] / INCH, "force_lb": r["peak_force_measured"] / LBF,
               "tail_rms_g": r["tail_rms_abs_accel"] / G, "saturated": r["saturated_fraction"], "diverged": r["diverged"]}
        if seq is not None:
            row["force_reading"] = np.array(force_log[i])
        if history:
            row["history"] = batch.history(i)
        out.append(row)
    return out


def run_sampled_law(rows: list[tuple[dict[str, float], Any, float]]) -> list[dict[str, Any]]:
    """Episodes (params over the defaults, motion, Q22) with the paper's law sampled at the control
    period on the measured signals, all in one Rust batch."""
    laws: dict[float, isobridge.PaperLaw] = {}
    return _run([(p, m, laws.setdefault(q, isobridge.PaperLaw(q22=q)), None) for p, m, q in rows])


def identified_delays(cands: list[dict[str, float]], std: float, seconds: float = IDENTIFICATION_S, seed: int = 0) -> list[float]:
    """The white-noise test of ``identify_actuator.py`` (band-limited commands, the table at rest, the
    H1 phase slope of the load cells' force over the command, 0.5-5 Hz), simulated for each candidate."""
    rows = []
    for c in cands:
        p = make_params(c)
        dt = p["control_dt_s"]
        n = int(round(seconds / dt))
        quiet = isobridge.Motion("quiet table", dt, np.zeros(n + 1))
        rng = np.random.default_rng(seed)
        a = signal.sosfilt(signal.butter(4, 20.0, fs=1.0 / dt, output="sos"), rng.standard_normal(n))
        rows.append((dict(c, tail_s=0.0), quiet, None, a * (std / a.std())))
    res = _run(rows)
    out = []
    for c, (p, _, _, cmd), r in zip(cands, rows, res):
        pp = make_params(p)
        dt, limit = pp["control_dt_s"], pp["force_limit_n"]
        force = r["force_reading"][: cmd.size] * limit
        # What the computer sends: the action plus, with a virtual spring, its -k x (small here: the deck sticks).
        nper = int(round(10.24 / dt))
        f, pxx = signal.welch(cmd * limit, fs=1.0 / dt, nperseg=nper)
        _, pxy = signal.csd(cmd * limit, force, fs=1.0 / dt, nperseg=nper)
        band = (f >= 0.5) & (f <= 5.0)
        phase = np.unwrap(np.angle(pxy / pxx))
        out.append(float(-np.polyfit(2 * math.pi * f[band], phase[band], 1)[0]))
    return out


def motions(quick: bool) -> dict[str, isobridge.Motion]:
    hach, _ = hachinohe_stand_in()
    ms = {"Pacoima Dam S16E 50%": isobridge.read_at2(GM / PACOIMA).scaled_to_pga(0.540),
          "Hachinohe EW 100%": hach.scaled_to_pga(0.195), "Artificial motion": isobridge.artificial(0)}
    if quick:
        ms = {k: isobridge.Motion(m.name, m.dt, m.accel[: int(8 / m.dt)]) for k, m in ms.items()}
    return ms


def fig6_pattern(r100: dict[str, Any], r167: dict[str, Any], r217: dict[str, Any]) -> dict[str, bool]:
    return {"stable_100": r100["tail_rms_g"] < QUIET_G and r100["saturated"] == 0.0,
            "bursts_167": r167["tail_rms_g"] < QUIET_G and r167["accel_measured_g"] > r100["accel_measured_g"],
            "unstable_217": r217["tail_rms_g"] > SUSTAINED_G or r217["saturated"] > 0.01 or r217["diverged"]}


def evaluate(cls: dict[str, list[dict[str, float]]], ms: dict[str, isobridge.Motion]) -> list[dict[str, Any]]:
    """Table 1, Fig. 6 and the identification for every candidate of every class."""
    laws = {q: isobridge.PaperLaw(q22=q) for q in Q22}
    pac = ms["Pacoima Dam S16E 50%"]
    others = [k for k in ms if not k.startswith("Pacoima")]
    flat = [(name, c) for name, cs in cls.items() for c in cs]
    rows = [(c, pac, laws[q], None) for _, c in flat for q in Q22] + [(c, ms[k], laws[Q22[0]], None) for _, c in flat for k in others]
    res = _run(rows)
    n = len(flat)
    valved = [i for i, (_, c) in enumerate(flat) if c["valve_overlap_n"] > 0]
    simulated = {}
    if valved:
        big = identified_delays([flat[i][1] for i in valved], IDENTIFICATION_STD)
        small = identified_delays([flat[i][1] for i in valved], IDENTIFICATION_SMALL_STD)
        simulated = {i: (b, s) for i, b, s in zip(valved, big, small)}
    out = []
    for i, (name, c) in enumerate(flat):
        r100, r167, r217 = res[3 * i: 3 * i + 3]
        pat = fig6_pattern(r100, r167, r217)
        ea, ed, ef = PAPER["Pacoima Dam S16E 50%"]["exp"]
        errs = {"pacoima_accel": r100["accel_measured_g"] / ea - 1, "pacoima_disp": r100["disp_in"] / ed - 1, "pacoima_force": r100["force_lb"] / ef - 1}
        row: dict[str, Any] = {"class": name, **{k: c[k] for k in FIELDS}, "pac_accel_measured_g": r100["accel_measured_g"], "pac_accel_g": r100["accel_g"],
                               "pac_disp_in": r100["disp_in"], "pac_force_lb": r100["force_lb"]}
        for k, other in enumerate(others):
            r = res[3 * n + len(others) * i + k]
            oa, _, of = PAPER[other]["exp"]
            tag = other.split()[0].lower()
            errs[f"{tag}_accel"], errs[f"{tag}_force"] = r["accel_measured_g"] / oa - 1, r["force_lb"] / of - 1
            row.update({f"{tag}_accel_measured_g": r["accel_measured_g"], f"{tag}_force_lb": r["force_lb"]})
        if i in simulated:
            row["identified_ms"], row["identified_small_ms"] = 1000 * simulated[i][0], 1000 * simulated[i][1]
            ident_ok = any(abs(d / 1000 - TARGET_DELAY_S) <= DELAY_TOL_S for d in (row["identified_ms"], row["identified_small_ms"]))
        else:
            row["identified_ms"] = row["identified_small_ms"] = 1000 * equivalent_delay_s(make_params(c))
            ident_ok = abs(row["identified_ms"] / 1000 - TARGET_DELAY_S) <= DELAY_TOL_S
        row.update({f"tail_{int(q)}_g": r["tail_rms_g"] for q, r in zip(Q22, (r100, r167, r217))})
        row["accel_167_measured_g"] = r167["accel_measured_g"]
        row["saturated_217"] = r217["saturated"]
        row.update(pat)
        row["fig6_ok"] = all(pat.values())
        row["identified_ok"] = ident_ok
        row.update({f"err_{k}": v for k, v in errs.items()})
        row["table1_worst"] = max(abs(v) for v in errs.values())
        row["table1_ok"] = row["table1_worst"] <= TABLE1_TOL
        row["table1_rms"] = math.sqrt(sum(v * v for v in errs.values()) / len(errs))
        row["misses"] = misses(row)
        out.append(row)
    return out


def misses(row: dict[str, Any]) -> str:
    """What a candidate fails, in words ('' if nothing)."""
    m = [f"{k[4:].replace('_', ' ')} {row[k]:+.0%}" for k in row if k.startswith("err_") and abs(row[k]) > TABLE1_TOL]
    if not row["identified_ok"]:
        m.append(f"identified {row['identified_ms']:.1f} ms" + (f" / {row['identified_small_ms']:.1f} ms (small test)"
                                                                  if row["valve_overlap_n"] > 0 else ""))
    for k, words in (("stable_100", "100.62 not quiet"), ("bursts_167", "no settling bursts at 167.59"), ("unstable_217", "217.88 stable")):
        if not row[k]:
            m.append(words)
    return "; ".join(m)


def score(row: dict[str, Any]) -> tuple[int, float, float]:
    """Fewer missed targets first, then the smaller worst Table 1 error (to the percent), then the
    smaller RMS of all of Table 1's errors."""
    errs = [v for k, v in row.items() if k.startswith("err_")]
    return (int(not row["table1_ok"]) + int(not row["identified_ok"]) + int(not row["fig6_ok"]), round(100 * row["table1_worst"]),
            math.sqrt(sum(e * e for e in errs) / len(errs)))


def best(rows: list[dict[str, Any]]) -> dict[str, Any]:
    return min(rows, key=score)


def markdown(rows: list[dict[str, Any]], chosen: dict[str, Any], bursts_of: Callable[[dict[str, Any]], dict[str, float]]) -> str:
    by_class = dict.fromkeys(r["class"] for r in rows)
    lines = ["# Actuator calibration: Table 1, Fig. 6 and the 48 ms at once", "",
             f"Generated by `experiments/paper/calibrate_actuator.py`: {len(rows)} candidate actuators in {len(by_class)} hypothesis classes, "
             "each running the paper's law sampled at the control period on the measured signals. Targets: Table 1 within "
             f"{TABLE1_TOL:.0%} (Pacoima: measured peak acceleration, displacement, load-cell force; Hachinohe stand-in and artificial motion: "
             f"acceleration and force), the white-noise identification at {1000 * TARGET_DELAY_S:.0f} +- {1000 * DELAY_TOL_S:.0f} ms, and Fig. 6 "
             f"(tail RMS < {QUIET_G} g at Q22 = 100.62 and 167.59 with 167.59 worse than 100.62 during shaking, and > {SUSTAINED_G} g or saturation "
             "at 217.88).", "",
             "## Each class's best candidate and what it misses", "",
             "| class | candidates meeting all | best: actuator | Pacoima accel (g) / disp (in) / force (lb) | Hachinohe accel / force | artificial accel / force "
             f"| identified (ms) | tail RMS 100.62 / 167.59 / 217.88 (g) | bursts above {BURST_HZ:g} Hz, 100.62 / 167.59 (g) | misses |", "|" + "---|" * 10]
    for name in by_class:
        sub = [r for r in rows if r["class"] == name]
        b = best(sub)
        n_ok = sum(1 for r in sub if score(r)[0] == 0)
        lines.append(f"| {name} | {n_ok} of {len(sub)} | {describe(b)} | {b['pac_accel_measured_g']:.3f} / {b['pac_disp_in']:.3f} / {b['pac_force_lb']:.0f} | "
                     f"{b['hachinohe_accel_measured_g']:.3f} / {b['hachinohe_force_lb']:.0f} | {b['artificial_accel_measured_g']:.3f} / "
                     f"{b['artificial_force_lb']:.0f} | {ident_cell(b)} | {b['tail_100_g']:.4f} / {b['tail_167_g']:.4f} / {b['tail_217_g']:.4f} | "
                     f"{burst_cell(bursts_of(b))} | {b['misses'] or 'none'} |")
    bc = bursts_of(chosen)
    lines += ["", "Experiment (Table 1): Pacoima 0.177 g / 0.875 in / 560 lb; Hachinohe 0.134 g / 582 lb; artificial 0.175 g / 558 lb. "
              f"Bursts: the deck acceleration above {BURST_HZ:g} Hz on Pacoima, the RMS of its largest {BURST_WINDOW_S:g} s window while shaking "
              "(Fig. 6: oscillations after stick events at 167.59).", "",
              "## The choice", "", f"Chosen (fewest missed targets, then the smallest worst Table 1 error): {describe(chosen)}; worst Table 1 error "
              f"{chosen['table1_worst']:.0%}; misses: {chosen['misses'] or 'none'}.", "",
              f"Fig. 6's bursts, Pacoima: the deck acceleration above {BURST_HZ:g} Hz while shaking, RMS, at Q22 = 100.62 / 167.59: "
              f"{bc['hf_100_g']:.4f} / {bc['hf_167_g']:.4f} g; its largest {BURST_WINDOW_S:g} s window {bc['hf_max_100_g']:.4f} / "
              f"{bc['hf_max_167_g']:.4f} g (at {bc['hf_max_167_t_s']:.1f} s); the last 5 s of the tail {bc['tail_100_g']:.4f} / "
              f"{bc['tail_167_g']:.4f} g.", "",
              "## The 12 best of all", "",
              "| class | actuator | worst Table 1 error | identified (ms) | Fig. 6 | misses |", "|---|---|---|---|---|---|"]
    for r in sorted(rows, key=score)[:12]:
        lines.append(f"| {r['class']} | {describe(r)} | {r['table1_worst']:.0%} | {ident_cell(r)} | {'yes' if r['fig6_ok'] else 'no'} | {r['misses'] or 'none'} |")
    return "\n".join(lines) + "\n"


def ident_cell(r: dict[str, Any]) -> str:
    if r["valve_overlap_n"] > 0:
        return f"{r['identified_ms']:.1f} (std {IDENTIFICATION_STD:g}) / {r['identified_small_ms']:.1f} (std {IDENTIFICATION_SMALL_STD:g})"
    return f"{r['identified_ms']:.1f}"


def describe(r: dict[str, Any]) -> str:
    parts = [f"computer {1000 * r['control_dt_s']:g} ms", f"delay {1000 * r['delay_s']:.1f} ms"]
    if r["servo_freq_hz"] > 0:
        parts.append(f"loop {r['servo_freq_hz']:g} Hz / {r['servo_damping_ratio']:g}")
    else:
        parts.append("no loop")
    if r["valve_overlap_n"] > 0:
        parts.append(f"valve overlap {r['valve_overlap_n']:g} N, leak {r['valve_leak_ratio']:g}")
    if r["load_cell_filter_hz"] > 0:
        parts.append(f"load cells {r['load_cell_filter_hz']:.2f} Hz")
    if r["accel_filter_hz"] > 0:
        parts.append(f"accelerometers {r['accel_filter_hz']:g} Hz")
    parts.append("virtual spring" if r["spring_through_actuator"] == 1 else "physical spring")
    return ", ".join(parts)


BURST_HZ, BURST_WINDOW_S = 30.0, 0.5


def burst_cell(b: dict[str, float]) -> str:
    return f"{b['hf_max_100_g']:.4f} / {b['hf_max_167_g']:.4f}"


def bursts(c: dict[str, float], pac: isobridge.Motion) -> dict[str, float]:
    """Fig. 6's oscillations after stick events: the deck acceleration's content above ``BURST_HZ``
    while shaking (its RMS, and that of its largest ``BURST_WINDOW_S`` window) at 100.62 and 167.59,
    and the tail's RMS."""
    res = _run([(c, pac, isobridge.PaperLaw(q22=q), None) for q in Q22[:2]], history=True)
    out = {}
    for q, r in zip(("100", "167"), res):
        h = r["history"]
        t, a = np.asarray(h["time"]), np.asarray(h["abs_accel"]) / G
        fs = 1.0 / (t[1] - t[0])
        hf = signal.sosfiltfilt(signal.butter(4, BURST_HZ, "highpass", fs=fs, output="sos"), a)
        shaking = t <= pac.duration
        out[f"hf_{q}_g"] = float(np.sqrt(np.mean(hf[shaking] ** 2)))
        win = max(1, int(round(BURST_WINDOW_S * fs)))
        rms = np.sqrt(np.convolve(hf[shaking] ** 2, np.ones(win) / win, mode="valid"))
        out[f"hf_max_{q}_g"] = float(rms.max())
        out[f"hf_max_{q}_t_s"] = float(t[int(rms.argmax()) + win // 2])
        out[f"tail_{q}_g"] = r["tail_rms_g"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a few candidates of each class on 8 s of each motion (for the tests)")
    ap.add_argument("--check", action="store_true", help="fail unless the `table` preset is the fit's choice")
    ap.add_argument("--out", default=str(ROOT / "experiments/results/paper"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ms = motions(args.quick)
    rows = evaluate(classes(args.quick), ms)
    chosen = best(rows)
    if args.check:
        preset = actuator_fields("table")
        off = {k: (preset[k], chosen[k]) for k in FIELDS if k in preset and not math.isclose(preset[k], chosen[k], abs_tol=1e-9)}
        if off:
            print(f"the `table` preset differs from the calibration (preset, fit): {off}", file=sys.stderr)
            return 1
        print("the `table` preset is the calibration's choice")
        return 0
    write_csv(out / "actuator_calibration.csv", rows)
    seen: dict[tuple[float, ...], dict[str, float]] = {}  # the chosen is also its class's best: run it once

    def bursts_of(r: dict[str, Any]) -> dict[str, float]:
        key = tuple(r[k] for k in FIELDS)
        if key not in seen:
            seen[key] = bursts(dict(zip(FIELDS, key)), ms["Pacoima Dam S16E 50%"])
        return seen[key]

    md = markdown(rows, chosen, bursts_of)
    (out / "actuator_calibration.md").write_text(md)
    print(md)
    print("presets:", ", ".join(ACTUATORS))
    return 0


if __name__ == "__main__":
    sys.exit(main())
