"""Tune the classical baselines for the delay, on the validation split only.

- ``paper-retuned``: the paper's law (eq. 14, sampled at the control period like every contender,
  with the incline cancelled, through the randomized actuator) over a grid of Q22;
- ``predictor``: :class:`isobridge.controllers.StiffnessPredictor` over a grid of beta.

Criterion (the same as the learned policies' model selection): the lowest mean ratio of peak deck
acceleration to the passive system's on the same episodes, among the settings whose mean peak
displacement does not exceed the low-friction passive system's. Episodes: the validation records x
``--seeds`` drawn as in training (PGA 0.2-0.6 g, friction and delay in their measured ranges).

Writes ``experiments/results/comparison/tuning.{json,md}`` (the whole grid and the choice). With
``--install`` it also installs the choice as the package's ``isobridge/data/tuned_baselines.json``,
which ``isobridge.registry`` reads (``make tune`` does).

    python baselines/tune_classical.py                # ~1 min on 2 cores
    python baselines/tune_classical.py --install      # ... and ship the tuned values with the package
    python baselines/tune_classical.py --check        # recompute and fail if the shipped values differ
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np

from isobridge.registry import LOW_FRICTION
from isobridge.benchmark import disp_limit, score, select_best
from isobridge.controllers import PaperLaw, StiffnessPredictor
from isobridge.evaluation import evaluate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_JSON = os.path.join(ROOT, "python", "isobridge", "data", "tuned_baselines.json")
OUT_MD = os.path.join(ROOT, "experiments", "results", "comparison", "tuning.md")
OUT_RESULT = os.path.join(ROOT, "experiments", "results", "comparison", "tuning.json")
Q22_GRID = (0.0, 5.0, 10.0, 20.0, 30.0, 50.0, 70.0, 100.62, 130.0)
BETA_GRID = tuple(round(b, 2) for b in np.arange(0.0, 1.41, 0.1))


KEEP = ("j1", "j1_std", "mean_peak_disp_m", "admissible", "stroke_exceeded")


def tune(seeds: list[int]) -> dict:
    kw = dict(suite="validation", seeds=seeds, progress=False)
    passive = evaluate("passive", **kw)
    lowfric = evaluate("passive", options=LOW_FRICTION, **kw)
    limit = disp_limit(lowfric, passive)
    row = lambda df: {k: v for k, v in score(df, passive, lowfric).items() if k in KEEP}  # noqa: E731
    paper = [{"q22": q, **row(evaluate(PaperLaw(q, cancel_incline=True), **kw))} for q in Q22_GRID]
    pred = [{"beta": b, **row(evaluate(StiffnessPredictor(b), **kw))} for b in BETA_GRID]
    return {
        "paper_retuned_q22": select_best(paper)["q22"],
        "predictor_beta": select_best(pred)["beta"],
        "criterion": "lowest mean peak-accel ratio to passive with mean peak disp <= low-friction passive's",
        "episodes": f"validation split x seeds {seeds}",
        "lowfriction_peak_disp_m": limit,
        "passive_peak_accel_g": float(passive.peak_abs_accel_g.mean()),
        "paper_grid": paper,
        "predictor_grid": pred,
    }


def markdown(t: dict) -> str:
    lines = ["# Tuning the classical baselines for the delay (validation split)", "",
             f"Episodes: {t['episodes']}. Criterion: {t['criterion']}.",
             f"Low-friction passive mean peak displacement (the limit): {1000 * t['lowfriction_peak_disp_m']:.1f} mm.", "",
             f"Chosen: `paper-retuned` Q22 = {t['paper_retuned_q22']:g}; `predictor` beta = {t['predictor_beta']:g}.", "",
             "| law | setting | peak accel / passive (mean ± std) | peak disp (mm) | admissible | stroke exceeded |",
             "|---|---|---|---|---|---|"]
    for key, grid in (("q22", t["paper_grid"]), ("beta", t["predictor_grid"])):
        law = "paper, Q22" if key == "q22" else "predictor, beta"
        for r in grid:
            lines.append(f"| {law} | {r[key]:g} | {r['j1']:.3f} ± {r['j1_std']:.3f} | "
                         f"{1000 * r['mean_peak_disp_m']:.1f} | {'yes' if r['admissible'] else 'no'} | {r['stroke_exceeded']} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--check", action="store_true", help="fail if the shipped tuned values differ from a recomputation")
    ap.add_argument("--install", action="store_true", help="also write the package's isobridge/data/tuned_baselines.json")
    args = ap.parse_args(argv)
    t = tune(args.seeds)
    if args.check:
        with open(OUT_JSON) as f:
            shipped = json.load(f)
        for k in ("paper_retuned_q22", "predictor_beta"):
            if shipped[k] != t[k]:
                print(f"tuned {k}: shipped {shipped[k]}, recomputed {t[k]}", file=sys.stderr)
                return 1
        print("tuned values reproduce")
        return 0
    os.makedirs(os.path.dirname(OUT_MD), exist_ok=True)
    for path in (OUT_RESULT, OUT_JSON) if args.install else (OUT_RESULT,):
        with open(path, "w") as f:
            json.dump(t, f, indent=1)
    with open(OUT_MD, "w") as f:
        f.write(markdown(t))
    print(markdown(t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
