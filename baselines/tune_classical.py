"""Tune the classical baselines for the delay, on the validation split only.

- ``paper-retuned``: the paper's law (eq. 14, sampled at the control period like every contender,
  with the incline cancelled, through the randomized actuator) over a grid of Q22;
- ``predictor``: :class:`isobridge.controllers.StiffnessPredictor` over a grid of beta.

Criterion (the same as the learned policies' model selection): the lowest mean ratio of peak deck
acceleration to the passive system's on the same episodes, among the admissible settings
(:func:`isobridge.benchmark.admissible`: mean peak displacement no more than the low-friction
passive system's, the stop at the stroke struck in no more episodes than passive's, none diverged). Episodes: the validation records x
``--seeds`` drawn as in training (PGA 0.2-0.6 g, friction and delay in their measured ranges).

The grid runs as Ray Tune trials (``isobridge tune classical`` is the same, with a cluster
``--ray ADDRESS``). Writes ``experiments/results/comparison/tuning.{json,md}`` (the whole grid and the choice). With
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

from isobridge.tuning import BETA_GRID, Q22_GRID, classical_markdown, installed_path, tune_classical, write_classical

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT_DIR = os.path.join(ROOT, "experiments", "results", "comparison")


def tune(seeds: list[int]) -> dict:
    """The grids of isobridge.tuning as Ray Tune trials (a local Ray on this machine)."""
    return tune_classical(seeds, Q22_GRID, BETA_GRID)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--check", action="store_true", help="fail if the shipped tuned values differ from a recomputation")
    ap.add_argument("--install", action="store_true", help="also write the package's isobridge/data/tuned_baselines.json")
    args = ap.parse_args(argv)
    t = tune(args.seeds)
    if args.check:
        with open(installed_path()) as f:
            shipped = json.load(f)
        for k in ("paper_retuned_q22", "predictor_beta"):
            if shipped[k] != t[k]:
                print(f"tuned {k}: shipped {shipped[k]}, recomputed {t[k]}", file=sys.stderr)
                return 1
        print("tuned values reproduce")
        return 0
    write_classical(t, OUT_DIR, install=args.install)
    print(classical_markdown(t))
    return 0


if __name__ == "__main__":
    sys.exit(main())
