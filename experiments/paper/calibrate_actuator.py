"""Calibrate the shake table's actuator and accelerometers to the experiment (Table 1, Fig. 6).

The paper's loop "involved time delay and actuator dynamics"; its 48 ms was measured with white noise.
This script fits the actuator chain (transport delay, servo loop frequency and damping, the spring
path) and the accelerometer filter under that identification constraint: for every candidate the
transport delay is set so that the chain's equivalent delay (``isobridge.env.equivalent_delay_s``:
the phase slope over 0.5-5 Hz that ``identify_actuator.py`` measures through the gym API) is 48 ms.

Each candidate runs the paper's law as the shake table's computer ran it: sampled at the control
period from the *measured* (filtered) deck acceleration, the command held over the period
(``isobridge.PaperLaw`` on the env's observations). Targets:

- Table 1, experimental columns, Q22 = 100.62: Pacoima 0.177 g / 0.875 in / 560 lb; Hachinohe (a
  stand-in record) and the artificial motion (a new realization) 0.134 g / 582 lb and 0.175 g /
  558 lb (their displacements follow each motion's long-period content and are not fitted). The
  experiment's accelerations were read by an accelerometer, so the model's *measured* peak is
  compared with them; the force is the load cells' (unfiltered).
- Fig. 6 on Pacoima: Q22 = 100.62 stable (a quiet tail), 167.59 "unstable oscillations before
  stabilizing again" (worse than 100.62 during the shaking, a quiet end), 217.88 unstable (a tail
  that does not die out, or saturation).

Writes ``experiments/results/paper/actuator_calibration.{csv,md}``. Usage:
    python experiments/paper/calibrate_actuator.py [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

import isobridge
from isobridge import _core
from isobridge.env import equivalent_delay_s
from isobridge.params import G, INCH, LBF, make_params, params_json

sys.path.insert(0, str(Path(__file__).resolve().parent))
from paper import PACOIMA, PAPER, hachinohe_stand_in  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import GM, ROOT, write_csv  # noqa: E402

TARGET_DELAY_S = 0.048
Q22 = tuple(isobridge.PAPER_Q22[1:])  # the three tested gains (exported by the core)
# Fig. 6 thresholds on the RMS deck acceleration over the last 5 s of the 10 s free-vibration tail.
QUIET_G = 0.005      # "stable": the tail has died out
SUSTAINED_G = 0.05   # "unstable": the tail keeps oscillating (or the force limit is reached)

GRID = {
    "servo_freq_hz": (5.0, 6.0, 6.5, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 14.0, 20.0),
    "servo_damping_ratio": (0.5, 0.7, 0.9, 1.0, 1.2, 1.4),
    "spring_through_actuator": (0.0, 1.0),
    "accel_filter_hz": (0.0, 5.0, 10.0, 20.0, 40.0),
}
QUICK_GRID = {"servo_freq_hz": (6.0, 9.0), "servo_damping_ratio": (0.7, 1.0), "spring_through_actuator": (0.0, 1.0),
              "accel_filter_hz": (0.0, 10.0)}


def candidates(grid: dict[str, Sequence[float]], target: float = TARGET_DELAY_S) -> list[dict[str, float]]:
    """Every grid point whose loop leaves room for a transport delay, with that delay set so that the
    equivalent delay is ``target``."""
    out = []
    for values in itertools.product(*grid.values()):
        c = dict(zip(grid, values), delay_s=0.0)
        rest = equivalent_delay_s(make_params(c))
        if rest <= target:
            c["delay_s"] = round(target - rest, 4)
            out.append(c)
    return out


def run_sampled_law(rows: list[tuple[dict[str, float], isobridge.Motion, float]]) -> list[dict[str, Any]]:
    """Episodes (params, motion, Q22) with the paper's law sampled at the control period on the
    measured signals (``isobridge.PaperLaw`` on the observations), all in one Rust batch."""
    cfg = json.loads(_core.default_config_json())
    cfg["obs"]["n_pending"] = 0
    cfg["stop_at_stroke"] = False
    cfg_json = json.dumps(cfg)
    n = len(rows)
    batch = _core.Batch(n, _core.OBS_MEASURED)
    laws = {}
    for i, (p, m, q) in enumerate(rows):
        batch.set(i, params_json(make_params(p)), m.record, _core.passive_controller_json(), cfg_json, 0)
        laws.setdefault(q, isobridge.PaperLaw(q22=q))
    q_of = np.array([q for _, _, q in rows])
    groups = {q: np.flatnonzero(q_of == q) for q in laws}
    obs = np.zeros((n, _core.OBS_MEASURED), np.float32)
    rew, flags, sig = np.zeros(n), np.zeros((4, n), bool), np.zeros((n, _core.N_SIGNALS))
    done = np.zeros(n, bool)
    act = np.zeros(n)
    batch.observe(obs)
    while not done.all():
        for q, idx in groups.items():
            act[idx] = laws[q](obs[idx])[:, 0]
        act[done] = 0.0
        batch.step(act, done, obs, rew, flags, sig)
        done |= flags[0] | flags[1]
    out = []
    for i, (p, m, q) in enumerate(rows):
        r = json.loads(batch.metrics_json(i))
        out.append({"accel_g": r["peak_abs_accel"] / G, "accel_measured_g": r["peak_abs_accel_measured"] / G,
                    "disp_in": r["peak_rel_disp"] / INCH, "force_lb": r["peak_force"] / LBF,
                    "tail_rms_g": r["tail_rms_abs_accel"] / G, "saturated": r["saturated_fraction"], "diverged": r["diverged"]})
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


def evaluate_candidates(cands: list[dict[str, float]], ms: dict[str, isobridge.Motion]) -> list[dict[str, Any]]:
    """Table 1 and Fig. 6 for every candidate; the fit error is the RMS of the relative errors
    against the experiment (Pacoima: measured accel, disp, force; the other two: accel, force)."""
    pac = ms["Pacoima Dam S16E 50%"]
    rows = [(c, pac, q) for c in cands for q in Q22]
    others = [k for k in ms if not k.startswith("Pacoima")]
    rows += [(c, ms[k], Q22[0]) for c in cands for k in others]
    res = run_sampled_law(rows)
    n = len(cands)
    out = []
    for i, c in enumerate(cands):
        r100, r167, r217 = res[3 * i: 3 * i + 3]
        pat = fig6_pattern(r100, r167, r217)
        ea, ed, ef = PAPER["Pacoima Dam S16E 50%"]["exp"]
        errs = [r100["accel_measured_g"] / ea - 1, r100["disp_in"] / ed - 1, r100["force_lb"] / ef - 1]
        row = {**c, "pac_accel_g": r100["accel_g"], "pac_accel_measured_g": r100["accel_measured_g"], "pac_disp_in": r100["disp_in"],
               "pac_force_lb": r100["force_lb"]}
        for k, name in enumerate(others):
            r = res[3 * n + len(others) * i + k]
            oa, _, of = PAPER[name]["exp"]
            errs += [r["accel_measured_g"] / oa - 1, r["force_lb"] / of - 1]
            tag = name.split()[0].lower()
            row.update({f"{tag}_accel_measured_g": r["accel_measured_g"], f"{tag}_force_lb": r["force_lb"]})
        row.update({f"tail_{int(q)}_g": r["tail_rms_g"] for q, r in zip(Q22, (r100, r167, r217))})
        row["accel_167_measured_g"] = r167["accel_measured_g"]
        row["saturated_217"] = r217["saturated"]
        row.update(pat)
        row["fig6_ok"] = all(pat.values())
        row["table1_error"] = math.sqrt(sum(e * e for e in errs) / len(errs))
        row["pacoima_error"] = math.sqrt(sum(e * e for e in errs[:3]) / 3)
        out.append(row)
    return out


def best(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The lowest Table 1 error among the candidates that show Fig. 6's pattern (any, if none does)."""
    ok = [r for r in rows if r["fig6_ok"]] or rows
    return min(ok, key=lambda r: r["table1_error"])


def markdown(rows: list[dict[str, Any]], chosen: dict[str, Any], top: int = 12) -> str:
    ok = [r for r in rows if r["fig6_ok"]]
    lines = ["# Actuator calibration (Table 1 and Fig. 6, 48 ms identified delay)", "",
             f"Generated by `experiments/paper/calibrate_actuator.py`: {len(rows)} candidate actuators, each with its transport delay set "
             f"so that the identified (equivalent) delay is {TARGET_DELAY_S * 1000:.0f} ms; the paper's law sampled at the control period "
             "on the measured signals. Fit error: RMS of the relative errors against Table 1's experiment (Pacoima measured peak "
             "accel, displacement, force; Hachinohe stand-in and artificial motion: measured peak accel and force). Fig. 6 pattern: "
             f"tail RMS < {QUIET_G} g at Q22 = 100.62 and 167.59 with 167.59 worse than 100.62 during shaking, and > {SUSTAINED_G} g "
             "(or saturation) at 217.88.", "",
             f"{len(ok)} of {len(rows)} candidates show the Fig. 6 pattern. Chosen (lowest fit error among them): "
             + ", ".join(f"`{k}` = {chosen[k]:g}" for k in ("delay_s", "servo_freq_hz", "servo_damping_ratio", "spring_through_actuator", "accel_filter_hz"))
             + f": fit error {chosen['table1_error']:.1%} (Pacoima alone {chosen['pacoima_error']:.1%}).", "",
             "| delay (ms) | servo (Hz) | damping | spring via actuator | filter (Hz) | Pacoima accel measured / true (g) | disp (in) | force (lb) "
             "| Hachinohe accel (g) / force (lb) | artificial accel (g) / force (lb) | tail RMS 100.62 / 167.59 / 217.88 (g) | Fig. 6 | fit error |",
             "|" + "---|" * 13]
    ranked = sorted(rows, key=lambda r: (not r["fig6_ok"], r["table1_error"]))
    for r in ranked[:top]:
        lines.append(f"| {1000 * r['delay_s']:.1f} | {r['servo_freq_hz']:g} | {r['servo_damping_ratio']:g} | {int(r['spring_through_actuator'])} | "
                     f"{r['accel_filter_hz']:g} | {r['pac_accel_measured_g']:.3f} / {r['pac_accel_g']:.3f} | {r['pac_disp_in']:.3f} | {r['pac_force_lb']:.0f} | "
                     f"{r['hachinohe_accel_measured_g']:.3f} / {r['hachinohe_force_lb']:.0f} | {r['artificial_accel_measured_g']:.3f} / {r['artificial_force_lb']:.0f} | "
                     f"{r['tail_100_g']:.4f} / {r['tail_167_g']:.4f} / {r['tail_217_g']:.4f} | {'yes' if r['fig6_ok'] else 'no'} | {r['table1_error']:.1%} |")
    lines += ["", "Experiment (Table 1): Pacoima 0.177 g / 0.875 in / 560 lb; Hachinohe 0.134 g / 582 lb; artificial 0.175 g / 558 lb.", ""]
    return "\n".join(lines) + "\n"


CALIBRATED = ("delay_s", "servo_freq_hz", "servo_damping_ratio", "spring_through_actuator", "accel_filter_hz")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 x 2 x 2 grid on 8 s of each motion (for the tests)")
    ap.add_argument("--check", action="store_true", help="fail unless the env's defaults are the fit's choice")
    ap.add_argument("--out", default=str(ROOT / "experiments/results/paper"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = evaluate_candidates(candidates(QUICK_GRID if args.quick else GRID), motions(args.quick))
    chosen = best(rows)
    if args.check:
        defaults = isobridge.default_params()
        off = {k: (defaults[k], chosen[k]) for k in CALIBRATED if not math.isclose(defaults[k], chosen[k], abs_tol=1e-9)}
        if off:
            print(f"defaults differ from the calibration (default, fit): {off}", file=sys.stderr)
            return 1
        print("the defaults are the calibration's choice")
        return 0
    write_csv(out / "actuator_calibration.csv", rows)
    md = markdown(rows, chosen)
    (out / "actuator_calibration.md").write_text(md)
    print(md)
    return 0


if __name__ == "__main__":
    sys.exit(main())
