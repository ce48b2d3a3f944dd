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
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

import isobridge
from isobridge.params import G, INCH, LBF

ROOT = Path(__file__).resolve().parents[2]
GM = ROOT.parent / "shared" / "ground_motions"

PACOIMA = "RSN77_SFERN_PUL164.AT2"
# The paper's Table 2 (analytical, no delay) and Table 1 (experimental, hybrid Q22 = 100.62).
# None: not given in the paper (the Pacoima passive-displacement and low-friction cells are not
# legible in the shared copy of the paper).
PAPER = {
    "Pacoima Dam S16E 50%": {"table_accel_g": 0.540, "table_disp_in": 4.640, "hybrid": (0.166, 0.965), "passive": (0.254, None),
                             "low": (None, None), "low_friction": (0.12, 0.11), "exp": (0.177, 0.875, 560.0)},
    "Hachinohe EW 100%": {"table_accel_g": 0.195, "table_disp_in": 3.740, "hybrid": (0.129, 0.812), "passive": (0.180, 0.180),
                          "low": (0.140, 1.396), "low_friction": (0.09, 0.08), "exp": (0.134, 0.766, 582.0)},
    "Artificial motion": {"table_accel_g": 0.416, "table_disp_in": 3.488, "hybrid": (0.183, 1.549), "passive": (0.230, 0.640),
                          "low": (0.181, 3.265), "low_friction": (0.07, 0.06), "exp": (0.175, 1.400, 558.0)},
}
Q22_PAPER = (100.62, 167.59, 217.88)
# The measured 48 ms, modelled two ways: a pure delay, and a shorter pure delay plus a first-order lag
# whose low-frequency phase lag makes up the rest (a lag T delays slow signals by about T).
ACTUATORS = {"pure 48 ms delay": {"delay_s": 0.048, "actuator_lag_s": 0.0},
             "18 ms delay + 30 ms lag": {"delay_s": 0.018, "actuator_lag_s": 0.030}}


def band_share(m: isobridge.Motion, lo: float, hi: float) -> float:
    f = np.fft.rfftfreq(m.accel.size, m.dt)
    p = np.abs(np.fft.rfft(m.accel)) ** 2
    return float(p[(f >= lo) & (f <= hi)].sum() / p[1:].sum())


def hachinohe_stand_in() -> tuple[isobridge.Motion, str]:
    """Of the shared far-field records, the one with the largest share of power in Hachinohe's
    0.25-2 Hz band (Hachinohe 1968 was recorded far from the Tokachi-Oki rupture, so near-fault pulse
    records, marked as such in MANIFEST.csv, are not candidates)."""
    with open(GM / "MANIFEST.csv", newline="") as fh:
        manifest = list(csv.DictReader(fh))
    best = None
    for entry in manifest:
        if entry["file"] == PACOIMA or "nearfield" in entry["source"]:
            continue
        m = isobridge.read_at2(GM / entry["file"])
        f = GM / entry["file"]
        share = band_share(m, 0.25, 2.0)
        if best is None or share > best[0]:
            best = (share, m, f.name)
    if best is None:
        raise SystemExit(f"no far-field record in {GM / 'MANIFEST.csv'} to stand in for Hachinohe")
    why = (f"`{best[2]}`: of the shared far-field records (Pacoima and the near-fault pulse records excluded) it has the "
           f"largest share of its power in the 0.25-2 Hz band the paper gives for Hachinohe EW ({best[0]:.0%}); scaled to the "
           f"table's 0.195 g.")
    return best[1], why


def table_disp_in(m: isobridge.Motion) -> float:
    """Peak table displacement from trapezoidal double integration of the record, inches."""
    v = np.concatenate([[0.0], np.cumsum(0.5 * (m.accel[1:] + m.accel[:-1]) * m.dt)])
    d = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * m.dt)])
    return float(np.abs(d).max() / INCH)


def run(m: isobridge.Motion, controller: str, q22: float = 100.62, history: bool = False, **params: float) -> dict[str, Any]:
    return isobridge.simulate(m, controller, q22=q22, params=params, history=history)


def row(motion: str, system: str, m: isobridge.Motion, r: dict[str, Any]) -> dict[str, Any]:
    return {"motion": motion, "system": system, "table_accel_g": round(m.pga_g, 4), "table_disp_in": round(table_disp_in(m), 3),
            "deck_accel_g": round(r["peak_abs_accel_g"], 4), "deck_rel_disp_in": round(r["peak_rel_disp_in"], 3),
            "residual_disp_in": round(r["residual_disp_in"], 3), "peak_force_lb": round(r["peak_force_n"] / LBF, 1)}


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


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
        r = run(m, "passive", fmax=mid, df=mid - 0.01, delay_s=0.0)
        if r["peak_abs_accel_g"] > target_g:
            hi = mid
        else:
            lo = mid
    fmax = 0.5 * (lo + hi)
    return fmax, run(m, "passive", fmax=fmax, df=fmax - 0.01, delay_s=0.0)


def explanations(t2: list[dict[str, Any]], t1: list[dict[str, Any]], lf: list[dict[str, Any]], motions: dict[str, Any]) -> list[str]:
    """Where the model agrees with the paper and where it does not, and why (numbers from the runs)."""
    get = lambda rows, motion, start: next(r for r in rows if r["motion"] == motion and r.get("system", "").startswith(start))  # noqa: E731
    pac_h, pac_p = get(t2, "Pacoima Dam S16E 50%", "hybrid"), get(t2, "Pacoima Dam S16E 50%", "passive, high")
    pure = [r for r in t1 if "pure" in r["system"]]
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
    split = [r for r in t1 if "lag" in r["system"]]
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
             f"and the force {min(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] for r in pure):.1f}-{max(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] for r in pure):.1f}x. A stick-slip limit cycle under the pure delay (docs/MODEL.md) keeps the deck chattering. "
             "The paper's 48 ms was measured with white noise and includes the hydraulics' dynamics, which filter high frequencies. "
             f"With 18 ms of delay plus a 30 ms lag the force comes within "
             f"{max(abs(r['peak_force_lb'] / PAPER[r['motion']]['exp'][2] - 1) for r in split):.0%} of the experiment's, but the acceleration "
             "remains high and the displacements low. How the real actuator splits its 48 ms is not in the paper.",
             f"- **The low-friction search.** For Pacoima, the fmax that matches the hybrid's acceleration "
             f"({get(lf, 'Pacoima Dam S16E 50%', '')['fmax']:.3f}) is close to the paper's 0.12. It costs "
             f"{pac_lf['passive_disp_in'] / pac_lf['hybrid_disp_in']:.1f}x the hybrid's displacement and "
             + ("a larger permanent offset, as the paper concluded" if bigger_offset else "no larger permanent offset (the paper found a larger one)")
             + ". For the other two motions the matching fmax differs from the paper's (0.09, 0.07) because the motions differ.",
             ""]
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
        t2.append(row(name, "hybrid (Q22 = 100.62)", m, run(m, "paper", delay_s=0.0)))
        t2.append(row(name, "passive, high friction", m, run(m, "passive", delay_s=0.0)))
        t2.append(row(name, f"passive, low friction ({fm}/{dfl})", m, run(m, "passive", delay_s=0.0, fmax=fm, df=dfl)))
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
    md += ["## Table 2: analytical model, hybrid vs passive (no delay)\n", *lines, ""]

    # ---- Table 1: with the measured delay ------------------------------------------------------------
    t1: list[dict[str, Any]] = []
    for name, m in motions.items():
        for act, p in ACTUATORS.items():
            r = run(m, "paper", **p)
            t1.append({**row(name, f"hybrid, {act}", m, r), "saturated_fraction": round(r["saturated_fraction"], 4)})
    write_csv(out / "table1.csv", t1)
    lines = ["| motion | model | deck accel (g) ours / experiment | deck rel. disp (in) ours / experiment | control force (lb) ours / experiment |",
             "|" + "---|" * 5]
    for r in t1:
        ea, ed, ef = PAPER[r["motion"]]["exp"]
        lines.append(f"| {r['motion']} | {r['system']} | {r['deck_accel_g']:.3f} / {ea:.3f}{pct(r['deck_accel_g'], ea)} | "
                     f"{r['deck_rel_disp_in']:.3f} / {ed:.3f}{pct(r['deck_rel_disp_in'], ed)} | {r['peak_force_lb']:.0f} / {ef:.0f}{pct(r['peak_force_lb'], ef)} |")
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

    # ---- Stability: gain x delay map ----------------------------------------------------------------------
    pac = motions["Pacoima Dam S16E 50%"]
    mass = isobridge.default_params()["weight_n"] / G
    ratios = [0.3, 0.9, 1.3] if args.quick else [0.2, 0.4, 0.6, 0.8, 0.9, 1.0, 1.1, 1.2, 1.4, 1.6]
    delays = [0.0, 0.048] if args.quick else [0.0, 0.005, 0.01, 0.02, 0.03, 0.048, 0.06, 0.08, 0.1]
    grid = [(a, d) for a in ratios for d in delays]

    def stab(job: tuple[float, float]) -> dict[str, Any]:
        ratio, delay = job
        q22 = 100.62 * ratio * mass / isobridge.paper_gain_kg(100.62)  # alpha/m is linear in Q22
        r = run(pac, "paper", q22=q22, delay_s=delay)
        return {"alpha": ratio, "delay_s": delay, "stable": int(r["saturated_fraction"] < 0.01 and not r["diverged"]),
                "saturated_fraction": round(r["saturated_fraction"], 4), "peak_force_over_weight": round(r["peak_force_over_weight"], 3),
                "deck_accel_g": round(r["peak_abs_accel_g"], 4)}

    with ThreadPoolExecutor(max_workers=2) as pool:
        smap = list(pool.map(stab, grid))
    write_csv(out / "stability_map.csv", smap)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for s, c, lab in ((1, "tab:green", "stable (saturated < 1 % of the time)"), (0, "tab:red", "unstable (grows to the force limit)")):
        pts = [r for r in smap if r["stable"] == s]
        ax.scatter([r["delay_s"] * 1000 for r in pts], [r["alpha"] for r in pts], c=c, label=lab, s=40)
    ax.plot([0.5, max(delays) * 1000], [1, 1], "k--", lw=1, label="analytical: alpha/m = 1 (neutral delay equation)")
    ax.set_xlabel("actuator delay (ms)")
    ax.set_ylabel("gain alpha / m (dimensionless)")
    ax.set_title("Pacoima 0.54 g: delayed absolute-acceleration feedback")
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(out / "stability_map.png", dpi=120)
    plt.close(fig)
    agree = [(r["stable"] == 1) == (r["alpha"] < 1 or r["delay_s"] == 0) for r in smap]
    n_agree = sum(agree)
    off = [f"alpha/m {r['alpha']}, {r['delay_s'] * 1000:g} ms ({'stable' if r['stable'] else 'unstable'}, saturated {r['saturated_fraction']:.1%})"
           for r, a in zip(smap, agree) if not a]
    md += ["## Stability: gain x delay\n",
           f"`stability_map.csv` / `stability_map.png`: {len(smap)} runs under Pacoima, the paper's law with gain alpha = Q22/(R m) "
           f"(the column `alpha` is the dimensionless alpha/m) "
           f"(alpha/m = 0.6, 1.0, 1.3 for Q22 = 100.62, 167.59, 217.88) and a pure delay. A run counts as stable when the actuator "
           f"saturates less than 1 % of the time. The analytical boundary: with a delay, `m z'' + alpha z''(t - tau) = ...` is a neutral "
           f"delay equation whose high-frequency roots tend to Re(s) = ln(alpha/m)/tau, unstable for alpha/m > 1 at any delay; without "
           f"delay the law is an added mass and stable at any gain. {n_agree} of {len(smap)} runs agree with that boundary"
           + (f"; the others: {'; '.join(off)}." if off else ".")
           + " Points near alpha/m = 1 are marginal: there the growth rate ln(alpha/m)/tau is close to zero and friction decides.", ""]

    # ---- Fig. 6: the three gains with the delay --------------------------------------------------------------
    fig, axes = plt.subplots(len(Q22_PAPER), 2, figsize=(9, 7), sharex=True)
    for k, q in enumerate(Q22_PAPER):
        r = run(pac, "paper", q22=q, history=True)
        h = r["history"]
        axes[k, 0].plot(h["time"], h["abs_accel"] / G, lw=0.6)
        axes[k, 0].set_ylabel(f"Q22 = {q}\ndeck accel. (g)")
        axes[k, 1].plot(h["time"], h["control_force"] / LBF, lw=0.6, color="tab:orange")
        axes[k, 1].set_ylabel("control force (lb)")
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("time (s)")
    fig.suptitle("Pacoima 0.54 g with the 48 ms delay (cf. Fig. 6)")
    fig.tight_layout()
    fig.savefig(out / "fig6_gains_with_delay.png", dpi=110)
    plt.close(fig)

    # ---- Fig. 5: frequency response of deck to table acceleration ------------------------------------------
    # H1 estimate |P_xy| / P_xx (Welch, 5.12 s segments) over the record only: in the free-vibration tail the
    # table is at rest and a ratio of spectra would divide by nothing.
    from scipy.signal import csd, welch

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    fr_rows: list[dict[str, Any]] = []
    for label, ctrl, params in (("passive", "passive", {"delay_s": 0.0}), ("hybrid, no delay", "paper", {"delay_s": 0.0}),
                                ("hybrid, 18 ms + 30 ms lag", "paper", ACTUATORS["18 ms delay + 30 ms lag"])):
        h = run(pac, ctrl, history=True, **params)["history"]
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
    for label, ctrl, params in (("passive", "passive", {"delay_s": 0.0}), ("hybrid, no delay", "paper", {"delay_s": 0.0}),
                                ("hybrid, pure 48 ms delay", "paper", ACTUATORS["pure 48 ms delay"])):
        h = run(pac, ctrl, history=True, **params)["history"]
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
           "- `fig6_gains_with_delay.png`: the three gains with the 48 ms delay (Fig. 6).",
           "- `stability_map.png`: gain x delay, with the analytical boundary.", ""]
    md += explanations(t2, t1, lf, motions)
    (out / "REPRODUCTION.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
