"""What every learner's run shares (``isobridge train``, the direct search): the validation tracker
that scores its checkpoints with the benchmark's own arithmetic, the learning curve it writes
(``curve.csv``, ``curve.png``), the code revision it records, and strict JSON for its records.
"""

from __future__ import annotations

import csv
import os
import subprocess
from typing import Any, Mapping, Sequence

import numpy as np

from .benchmark import disp_limit, objective, score
from .registry import LOW_FRICTION

#: Env arguments that shape the training episodes only: validation always runs whole episodes.
TRAINING_ONLY = ("suite", "window_s", "max_episode_steps", "stop_at_stroke")

#: Row i of the training env of seed s is seeded ENV_SEED_STRIDE * s + i: seeds never share episodes.
ENV_SEED_STRIDE = 10_000


def git_revision() -> str:
    """HEAD, with ``-dirty`` when tracked files differ from it. The shipped models' folder is left out:
    ``baselines/train_all.py`` rewrites it while it trains, which says nothing about the code."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, timeout=10)
        if rev.returncode != 0:
            return "unknown (not a git checkout)"
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=here, capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)baselines/models"],
                               cwd=top or here, capture_output=True, text=True, timeout=10)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown (git not available)"


def write_curve(rows: Sequence[Mapping[str, Any]], out_dir: str) -> None:
    with open(os.path.join(out_dir, "curve.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plain_json(v: Any) -> Any:
    """``v`` with every non-finite float as null: strict JSON (a NaN means "no value" here, e.g. a
    mean return before any episode finished)."""
    if isinstance(v, dict):
        return {k: plain_json(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [plain_json(x) for x in v]
    if isinstance(v, float) and not np.isfinite(v):
        return None
    return v


def plot_curve(rows: Sequence[Mapping[str, Any]], path: str, title: str, left_key: str = "train_ep_return_mean",
               left_label: str = "training episode return (mean of last 100)") -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    t = np.array([r["timesteps"] for r in rows], dtype=float)
    fig = Figure(figsize=(8, 3.2), dpi=110)
    ax1, ax2 = fig.subplots(1, 2)
    ax1.plot(t, [r[left_key] for r in rows], marker=".")
    ax1.set_xlabel("env steps")
    ax1.set_ylabel(left_label)
    ax2.plot(t, [r["val_peak_accel_ratio"] for r in rows], marker=".", label="peak accel / passive")
    ax2.plot(t, [r["val_peak_disp_m"] / r["val_disp_limit_m"] for r in rows], marker=".", label="peak disp / low-friction passive")
    kept = [i for i, r in enumerate(rows) if r["kept"]]
    if kept:
        ax2.axvline(t[kept[-1]], color="0.6", ls=":", label="kept checkpoint")
    ax2.axhline(1.0, color="k", lw=0.6)
    ax2.set_xlabel("env steps")
    ax2.set_ylabel("validation ratio")
    ax2.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path)


class ValidationTracker:
    """Evaluates policies on the validation split against the passive systems on the same episodes."""

    def __init__(self, env_kwargs: Mapping[str, Any], seeds: Sequence[int], n_pending: int):
        from .evaluation import evaluate

        # Whole validation episodes, whatever windows or time limit the training episodes had.
        self.kwargs = {k: v for k, v in env_kwargs.items() if k not in TRAINING_ONLY}
        self.kwargs["n_pending"] = n_pending
        self.seeds = list(seeds)
        self.passive = evaluate("passive", suite="validation", seeds=self.seeds, env_kwargs=self.kwargs, progress=False)
        self.lowfric = evaluate("passive", suite="validation", seeds=self.seeds, env_kwargs=self.kwargs, options=LOW_FRICTION, progress=False)
        self.disp_limit_m = disp_limit(self.lowfric, self.passive)

    def __call__(self, policy: Any) -> dict[str, float]:
        from .evaluation import evaluate

        df = evaluate(policy, suite="validation", seeds=self.seeds, env_kwargs=self.kwargs, progress=False)
        s = score(df, self.passive, self.lowfric)
        return {
            "val_peak_accel_ratio": s["j1"],
            "val_peak_accel_ratio_max": s["j1_max"],
            "val_rms_accel_ratio": s["j2"],
            "val_peak_accel_g": s["mean_peak_accel_g"],
            "val_peak_disp_m": s["mean_peak_disp_m"],
            "val_disp_limit_m": s["disp_limit_m"],
            "val_stroke_exceeded": s["stroke_exceeded"],
            "val_admissible": s["admissible"],
            "val_objective": objective(s),
        }


__all__ = ["ENV_SEED_STRIDE", "TRAINING_ONLY", "ValidationTracker", "git_revision", "plain_json", "plot_curve", "write_curve"]
