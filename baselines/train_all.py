"""Train the shipped models: PPO, SAC, RecurrentPPO (ppo_lstm) and the direct search (cma), seeds
0, 1, 2, into ``baselines/models/<algo>/seed<S>/``.

Each run is ``isobridge train --algo A --seed S --out baselines/models/A/seedS`` with the shipped
hyperparameters (``python/isobridge/hyperparams/``). Runs go ``--jobs`` at a time (default 2: on a
2-core machine two runs side by side, each with one PyTorch thread). The whole set takes about
2.5 hours on 2 cores (``baselines/README.md`` gives each run's time).

    python baselines/train_all.py                  # the shipped set (see baselines/README.md for the time)
    python baselines/train_all.py --algos ppo --seeds 0
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "baselines", "models")


def run(algo: str, seed: int, extra: list[str]) -> tuple[str, int, float, str]:
    out = os.path.join(MODELS, algo, f"seed{seed}")
    t0 = time.time()
    # --overwrite: the shipped model is replaced only when the new run has finished.
    cmd = [sys.executable, "-m", "isobridge.cli", "train", "--algo", algo, "--seed", str(seed), "--out", os.path.relpath(out, ROOT),
           "--overwrite", "--no-progress", *extra]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    return f"{algo} seed {seed}", r.returncode, time.time() - t0, (r.stdout + r.stderr).strip().splitlines()[-1] if (r.stdout + r.stderr).strip() else ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algos", nargs="+", default=["ppo", "sac", "ppo_lstm", "cma"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timesteps", type=int, default=None)
    args = ap.parse_args(argv)
    extra = ["--timesteps", str(args.timesteps)] if args.timesteps else []
    # Interleave the algorithms so that parallel jobs mix them (PPO's and SAC's loads differ).
    jobs = [(a, s) for s in args.seeds for a in args.algos]
    t0 = time.time()
    failed = 0
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for name, rc, wall, last in pool.map(lambda j: run(j[0], j[1], extra), jobs):
            print(f"{name}: {'ok' if rc == 0 else f'FAILED ({rc})'} in {wall / 60:.1f} min: {last}", flush=True)
            failed += rc != 0
    print(f"all runs: {(time.time() - t0) / 60:.1f} min wall, {args.jobs} at a time")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
