"""The SB3 step of 16 envs, back to back and with other work between steps (PyTorch's policy, memory).

Inside SB3 PPO the env's step costs more than alone: between two steps PPO runs its policy, which
leaves the processor's caches, TLB and predictors to other code. This times the step (``step_async``
and ``step_wait`` of ``isobridge.sb3.IsobridgeVecEnv``, the exact Wen map at 2 ms, uniformly random
commands) after each kind of work, in alternating sets of 300 steps, and prints the median of each
set's median (min-max over the sets), in us. Usage:
    python experiments/benchmarks/bench_cold_step.py [--sets 6] [--quick] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_vector import EXACT_MAP_2MS  # noqa: E402


def gaps(venv, quick: bool) -> dict[str, Callable[[], object] | None]:
    """The work put between two steps, by name (None: back to back)."""
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=64, device="cpu", seed=0)
    obs = torch.zeros((venv.num_envs, *venv.observation_space.shape))

    def forward() -> None:
        with torch.no_grad():
            model.policy(obs)

    big = np.ones((1 if quick else 32) * 2**17)  # 1 or 32 MiB of float64
    mib = lambda m: big[: m * 2**17]  # noqa: E731
    pages = big[::512][: 4096]  # one float per 4 KiB page (16 MiB span when not quick)
    data = {"a": [1, 2.5, "x"] * 20, "b": {"c": list(range(50))}}

    def python_work() -> None:
        json.loads(json.dumps(data))
        sorted(range(300), key=lambda x: -x)
        re.sub(r"\d", "x", "a1b2c3" * 30)

    out: dict[str, Callable[[], object] | None] = {"back to back": None, "policy forward pass": forward,
                                                    "reading 1 MiB": mib(1).sum}
    if not quick:
        out.update({"reading 8 MiB": mib(8).sum, "reading 32 MiB": mib(32).sum})
    out.update({"one read per 4 KiB page": pages.sum, "Python json, sort and re": python_work})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=6)
    ap.add_argument("--steps", type=int, default=300, help="steps per set")
    ap.add_argument("--quick", action="store_true", help="2 sets of 20 steps, small buffers (for tests)")
    ap.add_argument("--out", default=None, help="also write bench_cold_step.json here")
    args = ap.parse_args()
    sets, steps = (2, 20) if args.quick else (args.sets, args.steps)
    from isobridge.sb3 import make_vec_env

    venv = make_vec_env(16, seed=0, params=EXACT_MAP_2MS)
    venv.reset()
    work = gaps(venv, args.quick)
    actions = np.random.default_rng(0).uniform(-1, 1, (4000, 16, 1)).astype(np.float32)
    t = 0
    per_set: dict[str, list[float]] = {k: [] for k in work}
    for _ in range(sets):
        for name, g in work.items():
            ts = []
            for _ in range(steps):
                if g is not None:
                    g()
                t0 = time.perf_counter()
                venv.step_async(actions[t % len(actions)])
                venv.step_wait()
                ts.append(time.perf_counter() - t0)
                t += 1
            per_set[name].append(statistics.median(ts) * 1e6)
    res = {k: {"median_us": statistics.median(v), "min_us": min(v), "max_us": max(v)} for k, v in per_set.items()}
    for k, r in res.items():
        print(f"{k:28s} {r['median_us']:6.1f} us [{r['min_us']:.1f}-{r['max_us']:.1f}]")
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "bench_cold_step.json").write_text(json.dumps({"sets": sets, "steps_per_set": steps, "steps": res}, indent=2) + "\n")


if __name__ == "__main__":
    main()
