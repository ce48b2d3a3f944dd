"""The controller comparison benchmark on the test split (``make compare``).

Every controller meets the same episodes: the test split's records (earthquakes never seen in
training or tuning; see ``isobridge.splits``) x randomization seeds, each episode's PGA, friction
and actuator drawn from its seed exactly as in training (the ranges: ``isobridge.draws``). Every contender is sampled at the control period from the measured signals,
as the shake table's computer ran the paper's law; ``paper-ideal`` (the analytical model, in the
physics loop with the ideal actuator) is a reference and is not ranked. Baselines are those of ``isobridge.registry``; learned policies are
every model under ``baselines/models/<algo>/seed<S>/``.

Writes into ``experiments/results/comparison/`` (or ``--out``):

- ``episodes.csv``: one row per controller x episode, every metric;
- ``summary.csv`` / ``summary.md``: per controller, means over the episodes; for learned policies the
  mean over training seeds of the per-seed means, +- the std across training seeds;
- ``per_model.csv``: every trained model on its own;
- ``per_record.csv``: J1 (peak accel / passive) per test record, mean over seeds;
- ``floor.csv``: per model, J1, the friction-reversal floor and the way to it, under every actuator
  preset (``isobridge.params.ACTUATORS``: every ranked contender run again under each);
- ``bars.png``, ``time_history.png``; ``RESULTS.md``: who wins where, from the numbers above, and
  whether the learned-policy target (J1 <= 0.90 x the best classical law's) is met.

J criteria, per episode and then averaged (benchmark style, relative to the passive system on the same
episode): J1 peak |deck accel|, J2 RMS deck accel, J3 peak |displacement|; J4 is the peak force as a
fraction of the weight (not a ratio). "Worst J1" is the largest per-record mean J1. "peak accel /
predictor" is the per-episode ratio to the classical ``predictor`` on the same episode (the base the
learned residual policies start from); for each model, RESULTS.md gives its paired 95 % interval.
Summary columns: ``controller, kind, models, episodes``, the metric means above and their ``_std``
across training seeds, ``J1_episode_std`` (spread over episodes), ``worst_J1(_record)``,
``J1_win_pct`` (episodes with J1 < 1), ``stroke_exceeded`` (episodes in which the deck struck its
displacement restraint at the stroke: every episode runs to its end, the impact paid in its peaks),
``stop_contacts`` (the impacts) and ``admissible`` (:func:`isobridge.benchmark.admissible`: within the
displacement limit, the stop struck no more often than by passive, nothing diverged; for learned
rows, the share of training seeds).

If ``before_restraint/summary.csv`` is there (the last run before the restraint was modelled, when
an episode ended at the stroke and was scored on the stub), RESULTS.md says how the ranking moved.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from typing import Any

import numpy as np
import pandas as pd

import isobridge
from isobridge.registry import BASELINE_NAMES, baseline, controller, tuned
from isobridge.benchmark import admissible, disp_limit, floor_reached, model_dirs as finished_runs, paired_ratio, with_j
from isobridge.draws import NO_RANDOMIZATION, actuator_ranges, describe
from isobridge.env import env_kwargs_of
from isobridge.evaluation import evaluate
from isobridge.params import ACTUATORS, DEFAULT_ACTUATOR, make_params
from isobridge.splits import split_motions

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # experiments/: the shared helper
from common import ROOT  # noqa: E402
MODELS = os.path.join(ROOT, "baselines", "models")
OUT = os.path.join(ROOT, "experiments", "results", "comparison")
SEEDS = (0, 1, 2, 3, 4)
HISTORY_RECORD = "fema:farfield:7:a"  # Kobe, Nishi-Akashi: a test-split record
HISTORY_PGA = 0.5
#: The learned-policy target: J1 at most this times the best classical law's.
TARGET_FACTOR = 0.90

METRICS = {  # column -> (header, scale)
    "peak_abs_accel_g": ("peak accel (g)", 1.0),
    "rms_abs_accel_g": ("RMS accel (g)", 1.0),
    "peak_rel_disp_m": ("peak disp (mm)", 1000.0),
    "abs_residual_mm": ("abs residual (mm)", 1.0),
    "peak_force_pct_w": ("peak force (% W)", 1.0),
    "saturated_pct": ("saturated (% time)", 1.0),
    "J1": ("J1 peak accel / passive", 1.0),
    "J2": ("J2 RMS accel / passive", 1.0),
    "J3": ("J3 peak disp / passive", 1.0),
    "J1_vs_predictor": ("peak accel / predictor", 1.0),
}


def model_dirs(models_root: str) -> dict[str, list[str]]:
    """The finished runs (isobridge.benchmark.model_dirs), grouped by algorithm."""
    out: dict[str, list[str]] = {}
    for d in finished_runs(models_root):
        out.setdefault(os.path.basename(os.path.dirname(d)), []).append(d)
    return out


def trained_on(models_root: str) -> str:
    """Which actuator the models under ``models_root`` were trained on (their meta.json: the
    ``actuator`` of their env arguments, else their env id's default)."""
    acts: dict[str, list[str]] = {}
    for algo, dirs in model_dirs(models_root).items():
        for d in dirs:
            with open(os.path.join(d, "meta.json")) as fh:
                meta = json.load(fh)
            a = env_kwargs_of(meta)["actuator"]
            acts.setdefault(a, []).append(algo)
    if not acts:
        return "no learned models were found"
    return "; ".join(f"the {', '.join(sorted(set(algos)))} models were trained on `{a}` only, at its control period" for a, algos in acts.items())


def add_ratios(df: pd.DataFrame, passive: pd.DataFrame) -> pd.DataFrame:
    """J1-J3 of every controller's episodes against passive, paired by (record, seed) (isobridge.benchmark)."""
    df = pd.concat([with_j(g, passive) for _, g in df.groupby("controller", sort=False)])
    df["abs_residual_mm"] = 1000 * df.residual_disp_m.abs()
    df["peak_force_pct_w"] = 100 * df.peak_force_over_weight
    df["saturated_pct"] = 100 * df.saturated_fraction
    return df


def run_all(seeds: list[int], models_root: str, n_records: int | None, max_models: int | None,
            overrides: dict[str, float] | None = None, names: tuple[str, ...] = BASELINE_NAMES,
            actuator: str | None = None) -> tuple[pd.DataFrame, dict[str, str]]:
    """Every baseline of ``names`` and every model on the test split, on the actuator preset
    ``actuator`` (None: the default); ``overrides``: parameters changed from it for all of them (as
    ``isobridge bench --set`` does)."""
    motions = split_motions("test")
    if n_records is not None:
        motions = motions[:n_records]
    p = make_params(overrides, actuator=actuator) if (overrides or actuator) else None  # in full, for the classical laws; the env gets what was changed
    extra: dict[str, Any] = {"params": dict(overrides)} if overrides else {}
    if actuator is not None:
        extra["actuator"] = actuator
    frames = []
    kinds: dict[str, str] = {}
    for name in names:
        b = baseline(name, params=p)
        frames.append(evaluate(b.controller, suite=motions, seeds=seeds, options=b.options, env_kwargs={**extra, **b.env_kwargs}, progress=False,
                               name=name))
        frames[-1]["group"] = name
        kinds[name] = "baseline"
    for algo, dirs in model_dirs(models_root).items():
        for d in dirs[:max_models]:
            c = controller(d)
            df = evaluate(c.controller, suite=motions, seeds=seeds, env_kwargs={**extra, **c.env_kwargs}, progress=False,
                          name=f"{algo}/{os.path.basename(d)}")
            df["group"] = algo
            frames.append(df)
            kinds[algo] = "learned"
    df = pd.concat(frames, ignore_index=True)
    df = add_ratios(df, df[df.controller == "passive"])
    pred = df[df.controller == "predictor"]
    df["J1_vs_predictor"] = pd.concat([pd.Series(paired_ratio(g, pred, "peak_abs_accel_g"), index=g.index) for _, g in df.groupby("controller", sort=False)])
    df["suite"] = df.record.str.split(":").str[1]
    return df, kinds


def summarize(df: pd.DataFrame, kinds: dict[str, str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per-model means, then per group: baselines as they are, learned as mean +- std over seeds."""
    cols = list(METRICS)
    per_model = df.groupby(["group", "controller"], sort=False)[cols].mean()
    per_model["stroke_exceeded"] = df.groupby(["group", "controller"], sort=False).stroke_exceeded.sum()
    per_model["stop_contacts"] = df.groupby(["group", "controller"], sort=False).stop_contacts.sum()
    # The benchmark's rule, model by model, on the same episodes as the passive baselines.
    passive, low = df[df.controller == "passive"], df[df.controller == "passive-lowfriction"]
    limit = disp_limit(low, passive)
    per_model["admissible"] = df.groupby(["group", "controller"], sort=False).apply(lambda g: float(admissible(g, limit, passive)), include_groups=False)
    per_model["episodes"] = df.groupby(["group", "controller"], sort=False).size()
    per_record = df.groupby(["group", "controller", "record"], sort=False).J1.mean()
    per_model["worst_J1"] = per_record.groupby(["group", "controller"], sort=False).max()
    per_model["worst_J1_record"] = per_record.groupby(["group", "controller"], sort=False).idxmax().map(lambda t: t[2].split(" ")[0])
    per_model["J1_win_pct"] = 100 * df.assign(win=df.J1 < 1).groupby(["group", "controller"], sort=False).win.mean()
    g = df.groupby(["group", "controller"], sort=False)
    per_model["J1_episode_std"] = g.J1.std(ddof=1)
    # paired against the predictor, episode by episode: the mean ratio's 95 % half-width, and how often lower
    per_model["vs_predictor_ci95"] = 1.96 * g.J1_vs_predictor.std(ddof=1) / np.sqrt(g.size())
    per_model["vs_predictor_lower_pct"] = 100 * df.assign(low=df.J1_vs_predictor < 1).groupby(["group", "controller"], sort=False).low.mean()
    rows = []
    for group, sub in per_model.groupby(level="group", sort=False):
        row: dict[str, object] = {"controller": group, "kind": kinds[group], "models": len(sub), "episodes": int(sub.episodes.iloc[0])}
        for c in cols + ["worst_J1", "J1_win_pct", "stroke_exceeded", "stop_contacts", "admissible", "J1_episode_std"]:
            row[c] = float(sub[c].mean())
            row[c + "_std"] = float(sub[c].std(ddof=1)) if len(sub) > 1 else float("nan")
        row["worst_J1_record"] = sub.worst_J1_record.iloc[int(np.argmax(sub.worst_J1.to_numpy()))]
        rows.append(row)
    return pd.DataFrame(rows), per_model.reset_index()


def fmt(v: float, s: float, digits: int) -> str:
    return f"{v:.{digits}f}" + (f" ± {s:.{digits}f}" if not math.isnan(s) else "")


def summary_markdown(summary: pd.DataFrame, n_records: int, seeds: list[int]) -> str:
    heads = ["controller", "models"] + [METRICS[c][0] for c in METRICS] + ["J1 std over episodes", "worst J1 (record)", "episodes J1 < 1 (%)",
                                                                          "stop struck (episodes)", "admissible"]
    lines = [f"Test split: {n_records} records x seeds {seeds}. Learned rows: mean ± std across training seeds; "
             "baselines: means over the episodes.", "",
             "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for _, r in summary.iterrows():
        cells = [str(r.controller), str(r.models)]
        for c, (_, scale) in METRICS.items():
            digits = 3 if c.startswith(("J", "peak_abs", "rms")) else 1
            cells.append(fmt(r[c] * scale, r[c + "_std"] * scale, digits))
        cells.append(f"{r.J1_episode_std:.3f}")
        cells.append(f"{r.worst_J1:.2f} ({r.worst_J1_record})")
        cells.append(fmt(r.J1_win_pct, r.J1_win_pct_std, 0))
        cells.append(fmt(r.stroke_exceeded, r.stroke_exceeded_std, 1))
        cells.append(admissible_cell(r))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def admissible_cell(r: pd.Series) -> str:
    """``yes`` / ``no``, or for several training seeds how many of them are admissible."""
    if r.models == 1:
        return "yes" if r.admissible >= 1.0 else "no"
    return f"{round(r.admissible * r.models):.0f} of {r.models}"


def moved_markdown(summary: pd.DataFrame, before_path: str) -> list[str]:
    """How the ranking moved against the last run before the restraint was modelled (its saved
    summary), controller by controller; [] without that file."""
    if not os.path.isfile(before_path):
        return []
    before = pd.read_csv(before_path).set_index("controller")
    now = summary.set_index("controller")
    unranked = [n for n in now.index if n in BASELINE_NAMES and not baseline(n).ranked]
    rank_now = {n: i + 1 for i, n in enumerate(now.drop(index=unranked).J1.sort_values().index)}
    rank_before = {n: i + 1 for i, n in enumerate(before.drop(index=[n for n in unranked if n in before.index]).J1.sort_values().index)}
    lines = ["| controller | rank before | J1 before | rank now | J1 now | change of J1 | stop struck (episodes) | admissible now |",
             "|---|---|---|---|---|---|---|---|"]
    for name in sorted(rank_now, key=rank_now.get) + unranked:
        if name not in before.index:
            continue
        r = now.loc[name]
        lines.append(f"| {name} | {rank_before.get(name, '(reference)')} | {before.loc[name, 'J1']:.3f} | {rank_now.get(name, '(reference)')} | "
                     f"{r.J1:.3f} | {r.J1 - before.loc[name, 'J1']:+.3f} | {fmt(r.stroke_exceeded, r.stroke_exceeded_std, 1)} | {admissible_cell(r)} |")
    order_before = [n for n in sorted(rank_before, key=rank_before.get) if n in rank_now]
    order_now = sorted(rank_now, key=rank_now.get)
    same = order_before == [n for n in order_now if n in rank_before]
    return ["## How modelling the displacement restraint moved the ranking", "",
            "Before, an episode whose deck reached the stroke ended there and was scored on that stub against the passive system's whole "
            "episode, which made those episodes the best of their controllers. Now the deck strikes a stiff, damped stop there and the "
            "episode goes on (docs/MODEL.md); the impact is in its peaks, and a controller that strikes the stop more often than the "
            "passive system does is not admissible. 'Before' is the saved summary of the last run under the old rule "
            "(`before_restraint/summary.csv`), on the same episodes and models, under the default actuator of then (`slow-loop`, its "
            f"computer at 10 ms): where today's default (`{DEFAULT_ACTUATOR}`) is another, a change of J1 is the restraint's and the "
            "actuator's together (the block per actuator below separates them).", "",
            *retuned_lines(os.path.join(os.path.dirname(before_path), "tuned_baselines.json")),
            f"- The order of the ranked contenders is {'unchanged' if same else 'changed'}: before "
            + ", ".join(order_before) + "; now " + ", ".join(order_now) + ".", "", *lines]


def retuned_lines(before_tuning: str) -> list[str]:
    """One line on how the classical gains moved when they were re-tuned under the new admissibility
    rule (the saved tuning of the old rule against the package's); [] without the saved file."""
    if not os.path.isfile(before_tuning):
        return []
    with open(before_tuning) as f:
        old = json.load(f)
    new = tuned()
    moves = [f"{label} {old[key]:g} -> {new[key]:g}" if old[key] != new[key] else f"{label} {new[key]:g} (unchanged)"
             for key, label in (("paper_retuned_q22", "paper-retuned Q22"), ("predictor_beta", "predictor beta"))]
    return ["- The classical gains were re-tuned on the validation split under the new rule (`tuning.md`; before: "
            "`before_restraint/tuned_baselines.json`): " + ", ".join(moves) + ".", ""]


def by_suite_markdown(df: pd.DataFrame) -> str:
    """J1 per controller and suite of origin (the test split holds far-field and near-field records)."""
    t = df.groupby(["group", "suite"], sort=False).J1.mean().unstack("suite")
    n = df[df.controller == "passive"].groupby("suite").size()
    cols = list(t.columns)
    lines = ["| controller | " + " | ".join(f"J1, {c} ({n[c]} episodes)" for c in cols) + " |", "|" + "---|" * (len(cols) + 1)]
    for g, r in t.iterrows():
        lines.append(f"| {g} | " + " | ".join(f"{r[c]:.3f}" for c in cols) + " |")
    return "\n".join(lines) + "\n"


def plot_bars(summary: pd.DataFrame, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    x = np.arange(len(summary))
    for ax, c in zip(axes, ("J1", "J2", "J3")):
        err = np.nan_to_num(summary[c + "_std"].to_numpy())
        colors = ["tab:orange" if k == "learned" else "tab:blue" for k in summary.kind]
        ax.bar(x, summary[c], yerr=err, color=colors, capsize=3)
        ax.axhline(1.0, color="k", lw=0.7)
        ax.set_xticks(x, summary.controller, rotation=45, ha="right", fontsize=8)
        ax.set_title(METRICS[c][0], fontsize=9)
    fig.suptitle("Test split, relative to the passive system (orange: learned, mean ± std over training seeds)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_history(models_root: str, path: str) -> None:
    """One row per controller: deck acceleration (passive in grey behind) and displacement."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    m = isobridge.resolve(HISTORY_RECORD).scaled_to_pga(HISTORY_PGA)
    fixed = dict(pga_g=None, **NO_RANDOMIZATION)
    runs = []
    named = [(name, baseline(name)) for name in BASELINE_NAMES]
    named += [(f"{algo}/{os.path.basename(dirs[0])}", controller(dirs[0])) for algo, dirs in model_dirs(models_root).items()]
    runs = [(name, c.controller, c.options, dict(fixed, **c.env_kwargs)) for name, c in named]
    hist = {name: evaluate(ctrl, suite=[m], seeds=[0], options=opts, env_kwargs=kw, progress=False, history=True).history[0]
            for name, ctrl, opts, kw in runs}
    t_end = min(30.0, m.duration)
    fig, axes = plt.subplots(len(runs), 2, figsize=(11, 1.6 * len(runs)), sharex=True, squeeze=False)
    ref = hist["passive"]
    for row, (name, *_) in enumerate(runs):
        h = hist[name]
        a_ax, x_ax = axes[row]
        if name != "passive":
            a_ax.plot(ref["time"], ref["abs_accel"] / 9.80665, color="0.75", lw=0.5)
            x_ax.plot(ref["time"], 1000 * ref["rel_disp"], color="0.75", lw=0.6)
        a_ax.plot(h["time"], h["abs_accel"] / 9.80665, lw=0.6, color="tab:blue")
        x_ax.plot(h["time"], 1000 * h["rel_disp"], lw=0.8, color="tab:blue")
        peak = np.abs(h["abs_accel"]).max() / 9.80665
        a_ax.set_ylabel(f"{name}\n(g)", fontsize=7)
        a_ax.text(0.99, 0.9, f"peak {peak:.3f} g", transform=a_ax.transAxes, ha="right", va="top", fontsize=7, bbox=dict(fc="white", ec="none", alpha=0.8))
        x_ax.set_ylabel("mm", fontsize=7)
        a_ax.set_xlim(0, t_end)
    axes[0][0].set_title("deck acceleration (grey: passive)", fontsize=9)
    axes[0][1].set_title("relative displacement (grey: passive)", fontsize=9)
    axes[-1][0].set_xlabel("time (s)")
    axes[-1][1].set_xlabel("time (s)")
    fig.suptitle(f"{m.name} at {HISTORY_PGA} g, default parameters (calibrated actuator, 48 ms identified; paper-ideal: ideal actuator)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def floor_rows(df: pd.DataFrame, actuator: str) -> pd.DataFrame:
    """Per model: mean J1, the mean friction-reversal floor of its episodes and the way down to it
    (``isobridge.benchmark.floor_reached``). The low-friction bearings (their own, lower floor) and the
    in-loop reference are left out."""
    keep = df[~df.controller.isin([n for n in BASELINE_NAMES if not baseline(n).ranked])]
    g = keep.groupby(["group", "controller"], sort=False)
    out = pd.DataFrame({"J1": g.J1.mean(), "J1_floor": g.J1_floor.mean(), "episodes": g.size()}).reset_index()
    out["floor_reached"] = [floor_reached(j, f) for j, f in zip(out.J1, out.J1_floor)]
    out.insert(0, "actuator", actuator)
    return out


def floor_markdown(rows: pd.DataFrame) -> str:
    """One line per controller (learned: mean ± std over training seeds), both actuators side by side."""
    acts = list(dict.fromkeys(rows.actuator))
    heads = ["controller"] + [f"{a}: {h}" for a in acts for h in ("J1", "floor J1", "way to the floor")]
    lines = ["| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for group in dict.fromkeys(rows.group):
        cells = [group]
        for a in acts:
            sub = rows[(rows.group == group) & (rows.actuator == a)]
            if sub.empty:
                cells += ["", "", ""]
                continue
            sd = (lambda c: float(sub[c].std(ddof=1)) if len(sub) > 1 else float("nan"))
            cells += [fmt(float(sub.J1.mean()), sd("J1"), 3), f"{sub.J1_floor.mean():.3f}", fmt(float(sub.floor_reached.mean()), sd("floor_reached"), 2)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _delays() -> str:
    """What the default actuator's draws put between a command and its force."""
    r = actuator_ranges(DEFAULT_ACTUATOR)
    if r.get("equivalent_delay_range_s"):
        lo, hi = r["equivalent_delay_range_s"]  # type: ignore[misc]
        return f"{1000 * lo:g}-{1000 * hi:g} ms of equivalent delay"
    parts = []
    if r.get("delay_range_s"):
        lo, hi = r["delay_range_s"]  # type: ignore[misc]
        parts.append(f"{1000 * lo:g}-{1000 * hi:g} ms of transport delay")
    if r.get("servo_freq_range_hz"):
        lo, hi = r["servo_freq_range_hz"]  # type: ignore[misc]
        parts.append(f"a {lo:g}-{hi:g} Hz force loop")
    return " and ".join(parts) or "no delay"


def target_lines(df: pd.DataFrame, summary: pd.DataFrame, per_model: pd.DataFrame) -> list[str]:
    """The learned-policy target, decided from the numbers: the best shipped learned model's J1 at most
    TARGET_FACTOR x the best classical law's, with a mean peak displacement within the low-friction
    passive system's; and, if missed, by how much and where the friction-reversal floor lies."""
    s = summary.set_index("controller")
    lf = s.loc["passive-lowfriction", "peak_rel_disp_m"]
    classical = [n for n in BASELINE_NAMES if baseline(n).ranked and not baseline(n).in_loop and n != "passive" and s.loc[n, "admissible"] >= 1.0]
    if not classical:
        return ["- No classical law is admissible: the target is undefined."]
    best_c = min(classical, key=lambda n: s.loc[n, "J1"])
    j_c = float(s.loc[best_c, "J1"])
    target = TARGET_FACTOR * j_c
    learned = per_model[~per_model.group.isin(BASELINE_NAMES)]
    ok = learned[learned.admissible >= 1.0]
    head = (f"- **The target**: the best shipped learned policy with J1 <= {TARGET_FACTOR:.2f} x the best classical law's "
            f"(**{best_c}**, J1 {j_c:.3f}, the best admissible one), i.e. J1 <= **{target:.3f}**, admissible (a mean peak displacement "
            f"within the low-friction passive system's {1000 * lf:.1f} mm, the stop struck no more often than by the passive system).")
    if ok.empty:
        return [head, "- No learned model is admissible: the target is **missed**."]
    best = ok.loc[ok.J1.idxmin()]
    met = float(best.J1) <= target
    ep = df[df.controller == best_c]
    below = float((ep.J1_floor > TARGET_FACTOR * ep.J1).mean())
    best_ep = df[df.controller == best.controller]
    out = [head,
           f"- **Best learned model**: **{best.controller}**, J1 {best.J1:.3f} = {best.J1 / j_c:.3f} x {best_c}'s "
           f"(mean peak displacement {1000 * best.peak_rel_disp_m:.1f} mm). The target is **{'met' if met else 'missed'}**"
           + ("." if met else f": its J1 would have to fall a further {100 * (1 - target / best.J1):.1f} % (by {best.J1 - target:.3f}).")]
    if not met:
        out.append(f"- **Why**: the friction-reversal floor (fmax g over the passive peak, per episode) averages {ep.J1_floor.mean():.3f} on these "
                   f"episodes, above the target's {target:.3f}. On {100 * below:.0f} % of the episodes the floor lies above {TARGET_FACTOR:.2f} x "
                   f"{best_c}'s J1 on the same episode, so meeting the target there means going below the floor, which takes cancelling the "
                   f"friction's jump at each velocity reversal through the actuator's {_delays()}. {best_c} goes "
                   f"{floor_reached(j_c, float(ep.J1_floor.mean())):.2f} of the way from passive to the floor, {best.controller} "
                   f"{floor_reached(float(best.J1), float(best_ep.J1_floor.mean())):.2f} (the table below).")
    return out


def verdicts(summary: pd.DataFrame) -> list[str]:
    """Plain statements, each computed from the summary."""
    s = summary.set_index("controller")
    lf_disp = s.loc["passive-lowfriction", "peak_rel_disp_m"]
    in_loop = [n for n in s.index if n in BASELINE_NAMES and baseline(n).in_loop]
    unranked = [n for n in s.index if n in BASELINE_NAMES and not baseline(n).ranked]  # the registry's references
    delayed = s.drop(index=unranked)
    ok = delayed[delayed.admissible >= 1.0]
    win = ok.J1.idxmin()
    out = [f"- **Lowest mean peak deck acceleration with the table's actuator**, admissible (within the displacement limit, the stop "
           f"struck no more often than by the passive system, in every training seed): **{win}** "
           f"(J1 = {ok.loc[win, 'J1']:.3f}). Ranking by J1 (every contender sampled at the control period, through the actuator; "
           f"{', '.join(in_loop)} not ranked: in the physics loop with the ideal actuator): "
           + ", ".join(f"{n} {v:.3f}" for n, v in delayed.J1.sort_values().items()) + ".",
           f"- **With the ideal actuator** (no delay, the law in the physics loop) the paper's law reaches J1 = {s.loc['paper-ideal', 'J1']:.3f}; "
           f"on the table's actuator, {s.loc['paper', 'J1']:.3f}. Low-friction bearings alone: {s.loc['passive-lowfriction', 'J1']:.3f} at "
           f"{s.loc['passive-lowfriction', 'J3']:.2f} times the passive displacement.", ""]
    for name, r in s.iterrows():
        if name == "passive":
            continue
        better_p = r.J1 < 1.0
        better_paper = r.peak_abs_accel_g < s.loc["paper", "peak_abs_accel_g"]
        vs_paper = "" if name == "paper" else f"{'below' if better_paper else 'above'} the delayed paper law's; "
        disp_ok = r.peak_rel_disp_m <= lf_disp
        spread = f" (± {r.J1_std:.3f} across training seeds)" if r.kind == "learned" and not math.isnan(r.J1_std) else ""
        verdict = "meets the aim" if (better_p and better_paper and r.admissible >= 1.0 and name not in in_loop) else "does not meet the aim"
        if r.kind == "learned":
            vs = r.J1_vs_predictor
            verdict += (f"; against the classical `predictor` it starts from, its peaks are {vs:.3f} times as high "
                        f"({'lower' if vs < 1 else 'higher'}), so {'learning added' if vs < 1 else 'learning did not add'} to the classical law")
        if name in in_loop:
            verdict = "is the analytical reference (not a contender: the ideal actuator, no delay, not sampled)"
        if name == "passive-lowfriction":
            verdict = "is the displacement yardstick"
        out.append(f"- **{name}** ({r.kind}): J1 = {r.J1:.3f}{spread}, so its mean peak deck acceleration is "
                   f"{'below' if better_p else 'above'} the passive system's; {vs_paper}"
                   f"mean peak displacement {1000 * r.peak_rel_disp_m:.1f} mm, {'within' if disp_ok else 'beyond'} the low-friction "
                   f"passive system's {1000 * lf_disp:.1f} mm; lower peak than passive in {r.J1_win_pct:.0f} % of episodes; "
                   f"worst record {r.worst_J1_record} (J1 {r.worst_J1:.2f}); the stop struck in {r.stroke_exceeded:.1f} episodes "
                   f"(passive: {s.loc['passive', 'stroke_exceeded']:.0f}; low-friction passive: {s.loc['passive-lowfriction', 'stroke_exceeded']:.0f}); "
                   f"admissible: {admissible_cell(r)}. It {verdict}.")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--models", default=MODELS, help="root of <algo>/seed<S>/ model directories")
    ap.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    ap.add_argument("--quick", action="store_true", help="3 records, 1 seed, one model per algorithm (for the tests)")
    args = ap.parse_args(argv)
    seeds = [0] if args.quick else args.seeds
    n_records = 3 if args.quick else None
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    df, kinds = run_all(seeds, args.models, n_records, 1 if args.quick else None)
    summary, per_model = summarize(df, kinds)
    # The ranked contenders again under every other actuator preset, for the floor table.
    ranked = tuple(n for n in BASELINE_NAMES if not baseline(n).in_loop)
    blocks = [floor_rows(df, DEFAULT_ACTUATOR)]
    for name in (a for a in ACTUATORS if a != DEFAULT_ACTUATOR):
        other, _ = run_all(seeds, args.models, n_records, 0 if args.quick else None, names=ranked, actuator=name)  # quick: the laws alone
        blocks.append(floor_rows(other, name))
    floors = pd.concat(blocks, ignore_index=True)
    floors.to_csv(os.path.join(args.out, "floor.csv"), index=False)
    n_rec = df.record.nunique()
    df.drop(columns=[c for c in ("history",) if c in df]).to_csv(os.path.join(args.out, "episodes.csv"), index=False)
    summary.to_csv(os.path.join(args.out, "summary.csv"), index=False)
    per_model.to_csv(os.path.join(args.out, "per_model.csv"), index=False)
    df.groupby(["controller", "record"], sort=False).J1.mean().unstack(0).to_csv(os.path.join(args.out, "per_record.csv"))
    table = summary_markdown(summary, n_rec, seeds)
    with open(os.path.join(args.out, "summary.md"), "w") as f:
        f.write(table)
    plot_bars(summary, os.path.join(args.out, "bars.png"))
    plot_history(args.models, os.path.join(args.out, "time_history.png"))
    write_results(os.path.join(args.out, "RESULTS.md"), summary, per_model, table, n_rec, seeds, args.models, by_suite_markdown(df),
                  target_lines(df, summary, per_model), floor_markdown(floors))
    print(table)
    print(f"compare: {len(df)} episodes in {time.time() - t0:.0f} s -> {args.out}")
    return 0


def write_results(path: str, summary: pd.DataFrame, per_model: pd.DataFrame, table: str, n_rec: int, seeds: list[int], models_root: str,
                  suites: str, target: list[str], floors: str) -> None:
    moved = moved_markdown(summary, os.path.join(os.path.dirname(path), "before_restraint", "summary.csv"))
    metas = []
    for algo, dirs in model_dirs(models_root).items():
        for d in dirs:
            with open(os.path.join(d, "meta.json")) as f:
                metas.append(json.load(f))
    budget = [f"- {m['algo'].upper()} seed {m['seed']}: {m['timesteps_done']:,} env steps in {m['wall_time_s'] / 60:.1f} min "
              f"({m['machine']['cpus']} CPUs, " + (f"{m['machine']['torch_threads']} torch thread" if "torch_threads" in m["machine"] else
                                                   f"{m['generations']} generations of {m['popsize']}") + "), kept checkpoint at "
              f"{m['kept_checkpoint'].get('timesteps', 0):,} steps (validation J1 {m['kept_checkpoint'].get('val_peak_accel_ratio', float('nan')):.3f})"
              for m in metas]
    pm = ["| model | J1 | J2 | J3 | peak accel / predictor (95 % CI, paired) | episodes below predictor (%) | peak disp (mm) | peak force (% W) | worst J1 (record) |",
          "|---|---|---|---|---|---|---|---|---|"]
    for _, r in per_model.iterrows():
        if r.group in BASELINE_NAMES:
            continue
        pm.append(f"| {r.controller} | {r.J1:.3f} | {r.J2:.3f} | {r.J3:.3f} | {r.J1_vs_predictor:.4f} ± {r.vs_predictor_ci95:.4f} | "
                  f"{r.vs_predictor_lower_pct:.0f} | {r.peak_rel_disp_m * 1000:.1f} | {r.peak_force_pct_w:.1f} | "
                  f"{r.worst_J1:.2f} ({r.worst_J1_record}) |")
    trained = trained_on(models_root)  # each model's meta.json, read once
    text = [
        "# Controller comparison on the test split",
        "",
        "Generated by `experiments/comparison/comparison.py` (`make compare`); every number below comes from this run.",
        f"Episodes: the {n_rec} test records (earthquakes never used in training or tuning) x seeds {seeds}; each episode's PGA, "
        f"friction and actuator are drawn from its seed as in training ({describe()}; `isobridge.draws`; the recentering spring through "
        "the actuator, as on the shake table: docs/MODEL.md). Every controller meets the same episodes. Every contender runs as the "
        f"table's computer ran the paper's law: sampled every {1000 * make_params()['control_dt_s']:g} ms (the `{DEFAULT_ACTUATOR}` actuator's "
        "computer) from the measured signals, its command held over the period. "
        "The peak force includes the virtual spring's, which the actuator carries for every controller (passive's is the spring alone).",
        "",
        f"Of the learned models, {trained}: where that is not `{DEFAULT_ACTUATOR}`, they meet here an actuator and a "
        "control period they were not trained on, as they are shipped. PPO's and SAC's settings are those the design study chose "
        "(`experiments/results/designs/`: under the pure-delay actuator, its later rows under the slow loop, marked \"calibrated "
        "actuator\"); RecurrentPPO's are PPO's with an LSTM; the search's were set on the validation split (`baselines/README.md`).",
        "",
        "## Who wins where",
        "",
        "The aim: with the table's actuator, lower peak deck acceleration than both the passive system and the paper's law, "
        "and admissible: no more mean peak displacement than the low-friction passive system, the displacement restraint at the "
        "stroke struck no more often than by the passive system, no episode diverged.",
        "",
        *verdicts(summary),
        "",
        *moved,
        "",
        "## Learned policies against the best classical law, and the friction-reversal floor",
        "",
        *target,
        "",
        "The floor is `fmax g` over the passive peak on the same episode: the deck's acceleration while the bearings slide at full "
        "friction, which a causal law behind the actuator's delay cannot cancel at each velocity reversal. \"Way to the floor\" is "
        "(1 - mean J1) / (1 - mean floor): 0 is passive, 1 is the floor (`isobridge bench` reports both). Every ranked contender "
        f"ran under every actuator preset (`isobridge params --actuator NAME`): `{DEFAULT_ACTUATOR}` (the default, as above), "
        + ", ".join(f"`{a}` ({ACTUATORS[a]['summary']})" for a in ACTUATORS if a != DEFAULT_ACTUATOR)
        + f"; {trained}.",
        "",
        floors,
        "## Summary",
        "",
        table,
        "## By suite of origin",
        "",
        suites,
        "## Every trained model",
        "",
        *pm,
        "",
        "## Training budget",
        "",
        *(budget or ["- no trained models found"]),
        *([f"- Total: {sum(m['wall_time_s'] for m in metas) / 60:.1f} min of training (the wall time of each run as its meta.json "
           "records it; how the shipped runs shared the 2 cores is in `baselines/README.md`)."] if metas else []),
        "",
        "Design study (what was tried before these settings): `baselines/README.md`.",
        "",
    ]
    with open(path, "w") as f:
        f.write("\n".join(text))


if __name__ == "__main__":
    sys.exit(main())
