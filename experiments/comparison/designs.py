"""The design study behind the shipped hyperparameters: one row per design tried.

Each design is a config in ``baselines/designs/<name>.yml`` (its first line says what it changes) and a
run of it, ``isobridge train --algo <algo> --config baselines/designs/<name>.yml --timesteps N --out
experiments/results/designs/<name>``, whose ``curve.csv`` (validation metrics against env steps) is
kept (``isobridge tune designs`` runs them as Ray Tune trials). This script reads those curves and
writes ``experiments/results/designs/DESIGNS.md`` (the table is :func:`isobridge.tuning.designs_table`).

    python experiments/comparison/designs.py
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # experiments/: the shared helper
from common import ROOT  # noqa: E402

from isobridge.tuning import designs_table  # noqa: E402

CONFIGS = os.path.join(ROOT, "baselines", "designs")
RUNS = os.path.join(ROOT, "experiments", "results", "designs")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--configs", default=CONFIGS)
    ap.add_argument("--runs", default=RUNS)
    ap.add_argument("--out", default=None, help="output directory (default: --runs)")
    args = ap.parse_args(argv)
    text = designs_table(args.configs, args.runs)
    out = args.out or args.runs
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "DESIGNS.md"), "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
