"""The design study behind the shipped hyperparameters: one row per design tried.

Each design is a config in ``baselines/designs/<name>.yml`` (its first line says what it changes) and a
run of it, ``isobridge train --algo <algo> --config baselines/designs/<name>.yml --timesteps N --out
experiments/results/designs/<name>``, whose ``curve.csv`` (validation metrics against env steps) is
kept. This script reads those curves and writes ``experiments/results/designs/DESIGNS.md``.

    python experiments/comparison/designs.py
"""

from __future__ import annotations

import argparse
import csv
import glob
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # experiments/: the shared helper
from common import ROOT  # noqa: E402
CONFIGS = os.path.join(ROOT, "baselines", "designs")
RUNS = os.path.join(ROOT, "experiments", "results", "designs")


def rows(path: str) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def describe(config: str) -> str:
    with open(config) as f:
        first = f.readline().strip()
    return first.lstrip("# ").partition(": ")[2] or first


def table(configs: str, runs: str) -> str:
    lines = ["# Design study: what was tried before the shipped settings", "",
             "Validation split (14 records x 2 seeds, drawn as in training), ratios to the passive system on the same "
             "episodes. 'start' is the policy before any update. 'best admissible' is the lowest validation J1 over the "
             "run's later evaluations among those whose mean peak displacement is within the low-friction passive "
             "system's (the limit); 'lowest' ignores the limit and gives the displacement it took. Runs were stopped "
             "early once the trend was clear.", "",
             "| design | what it changes | env steps run | start J1 | best admissible J1 (at steps) | last J1 | lowest J1 (disp / limit) |",
             "|---|---|---|---|---|---|---|"]
    for cfg in sorted(glob.glob(os.path.join(configs, "*.yml"))):
        name = os.path.splitext(os.path.basename(cfg))[0]
        curve = os.path.join(runs, name, "curve.csv")
        if not os.path.isfile(curve):
            lines.append(f"| {name} | {describe(cfg)} | not run | | | | |")
            continue
        r = rows(curve)
        later = r[1:] or r
        j1 = lambda x: float(x["val_peak_accel_ratio"])  # noqa: E731
        disp = lambda x: float(x["val_peak_disp_m"]) / float(x["val_disp_limit_m"])  # noqa: E731
        ok = [x for x in later if disp(x) <= 1.0]
        best = f"{j1(min(ok, key=j1)):.3f} ({int(min(ok, key=j1)['timesteps']):,})" if ok else "none admissible"
        low = min(later, key=j1)
        lines.append(f"| {name} | {describe(cfg)} | {int(r[-1]['timesteps']):,} | {j1(r[0]):.3f} | {best} | {j1(r[-1]):.3f} | "
                     f"{j1(low):.3f} ({disp(low):.2f}) |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", default=CONFIGS)
    ap.add_argument("--runs", default=RUNS)
    ap.add_argument("--out", default=None, help="output directory (default: --runs)")
    args = ap.parse_args(argv)
    text = table(args.configs, args.runs)
    out = args.out or args.runs
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "DESIGNS.md"), "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
