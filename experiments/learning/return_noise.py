"""Why policy-gradient learners drift from the classical law: the signal in the training return
against its noise.

PPO and SAC see a policy's quality only through the return of the episodes it meets. This script
runs two policies on the *same* training episodes (train split, the default randomization, one
episode per row of the batch env, the rows seeded alike for both): the classical ``predictor`` and a
better policy (by default the shipped direct-search policy ``cma/seed0``, whose J1 is lower on the
validation split). It reports, with the shipped PPO reward (``hyperparams/ppo.yml``):

- the spread of the episode return across episodes (what a learner's advantage estimates carry as
  noise, since episodes differ in record, PGA, friction and actuator);
- the mean paired difference of the return between the two policies (the signal of the better
  policy), its standard error, and the ratio of signal to spread;
- the same for the episode's peak acceleration (J1's numerator) for comparison;
- the paired difference term by term (the return is linear in the weights: each term is the return
  with that weight alone), which says which terms of the reward rank the two policies which way.

    python experiments/learning/return_noise.py [--episodes 64] [--better baselines/models/cma/seed0]

Writes ``experiments/results/learning/return_noise.{md,json}``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

import gymnasium as gym
import numpy as np

import isobridge
from isobridge.params import G
from isobridge.policies import load_model
from isobridge.registry import baseline
from isobridge.training import load_hyperparams

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))  # experiments/: the shared helper
from common import ROOT  # noqa: E402

OUT = os.path.join(ROOT, "experiments", "results", "learning")


def episode_returns(policy, n: int, seed: int, env_kwargs: dict) -> tuple[np.ndarray, np.ndarray]:
    """The first episode's return and peak |deck acceleration| (g) of each of ``n`` rows."""
    venv = gym.make_vec(isobridge.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **env_kwargs)
    obs, _ = venv.reset(seed=seed)
    ret = np.zeros(n)
    peak = np.zeros(n)
    live = np.ones(n, dtype=bool)
    while live.any():
        a = np.asarray(policy(obs), dtype=np.float32).reshape(n, 1)
        obs, r, term, trunc, info = venv.step(np.where(live[:, None], a, 0.0).astype(np.float32))
        ret += np.where(live, r, 0.0)
        peak = np.where(live, np.maximum(peak, np.abs(info["abs_accel_m_s2"]) / G), peak)
        live &= ~(term | trunc)
    venv.close()
    return ret, peak


def episodes_needed(spread: float, diff: np.ndarray) -> tuple[float, float]:
    """Episodes to resolve a mean paired difference ``diff`` at 2 standard errors: unpaired, each
    policy on its own episodes whose values spread by ``spread`` (what an advantage estimate over
    independent episodes faces), and paired, both on the same episodes (what the search ranks by)."""
    m = abs(float(diff.mean()))
    if m == 0:
        return float("inf"), float("inf")
    return float(2 * (2 * spread / m) ** 2), float((2 * diff.std(ddof=1) / m) ** 2)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=64)
    ap.add_argument("--seed", type=int, default=12345)
    ap.add_argument("--better", default=os.path.join(ROOT, "baselines", "models", "cma", "seed0"))
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    hp = load_hyperparams("ppo")
    kw = dict(hp["env_kwargs"])
    better = load_model(args.better)
    kw["n_pending"] = better.n_pending
    base = baseline("predictor").controller
    r0, p0 = episode_returns(base, args.episodes, args.seed, kw)
    r1, p1 = episode_returns(better, args.episodes, args.seed, kw)
    n = args.episodes
    d, dp = r1 - r0, p1 / p0
    res = {
        "episodes": n, "reward_weights": kw["reward_weights"], "better": os.path.relpath(args.better, ROOT),
        "return_mean_predictor": float(r0.mean()), "return_std_across_episodes": float(r0.std(ddof=1)),
        "return_diff_mean": float(d.mean()), "return_diff_sem": float(d.std(ddof=1) / np.sqrt(n)),
        "signal_to_spread": float(d.mean() / r0.std(ddof=1)),
        "peak_ratio_mean": float(dp.mean()), "peak_ratio_sem": float(dp.std(ddof=1) / np.sqrt(n)),
        "peak_signal_to_spread": float((p1 - p0).mean() / p0.std(ddof=1)),
        "better_return_higher_pct": float(100 * (d > 0).mean()),
    }
    res["episodes_needed_unpaired"], res["episodes_needed_paired"] = episodes_needed(float(r0.std(ddof=1)), d)
    res["peak_episodes_needed_unpaired"], res["peak_episodes_needed_paired"] = episodes_needed(float(p0.std(ddof=1)), p1 - p0)
    terms = {}
    for k, v in kw["reward_weights"].items():
        if v == 0:
            continue
        only = dict(kw, reward_weights={j: (w if j == k else 0.0) for j, w in kw["reward_weights"].items()})
        t0, _ = episode_returns(base, n, args.seed, only)
        t1, _ = episode_returns(better, n, args.seed, only)
        terms[k] = {"weight": v, "predictor_mean": float(t0.mean()), "diff_mean": float((t1 - t0).mean()),
                    "diff_sem": float((t1 - t0).std(ddof=1) / np.sqrt(n))}
    res["terms"] = terms
    res["terms_sum_check"] = float(sum(t["diff_mean"] for t in terms.values()) - d.mean())
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "return_noise.json"), "w") as f:
        json.dump(res, f, indent=1)
    md = [
        "# Signal and noise in the training return",
        "",
        f"Generated by `experiments/learning/return_noise.py`: the classical `predictor` and `{res['better']}` on the same {n} training "
        f"episodes (train split, default randomization, reset seed {args.seed}), with the shipped PPO reward "
        f"({', '.join(f'{k} {v:g}' for k, v in kw['reward_weights'].items())}).",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| episode return, predictor: mean (std across episodes) | {res['return_mean_predictor']:.1f} ({res['return_std_across_episodes']:.1f}) |",
        f"| return of the better policy minus the predictor's, paired: mean ± standard error | {res['return_diff_mean']:.2f} ± {res['return_diff_sem']:.2f} |",
        f"| episodes where the better policy's return is higher | {res['better_return_higher_pct']:.0f} % |",
        f"| signal / spread (mean paired difference over the std across episodes) | {res['signal_to_spread']:.4f} |",
        f"| peak acceleration, better / predictor, paired: mean ± standard error | {res['peak_ratio_mean']:.4f} ± {res['peak_ratio_sem']:.4f} |",
        f"| episodes to resolve the return's difference at 2 standard errors: unpaired / paired | {res['episodes_needed_unpaired']:,.0f} / {res['episodes_needed_paired']:,.0f} |",
        f"| episodes to resolve the peak acceleration's difference at 2 standard errors: unpaired / paired | {res['peak_episodes_needed_unpaired']:,.0f} / {res['peak_episodes_needed_paired']:,.1f} |",
        "",
        "Term by term (each the return with that weight alone; they sum to the difference above within "
        f"{abs(res['terms_sum_check']):.2g}):",
        "",
        "| reward term (weight) | predictor's mean | better minus predictor, paired: mean ± standard error |",
        "|---|---|---|",
        *(f"| {k} ({t['weight']:g}) | {t['predictor_mean']:.1f} | {t['diff_mean']:.2f} ± {t['diff_sem']:.2f} |" for k, t in terms.items()),
        "",
    ]
    with open(os.path.join(args.out, "return_noise.md"), "w") as f:
        f.write("\n".join(md))
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    sys.exit(main())
