"""The ceiling of the exact map's scheme against the NumPy scripts: how fast ``make_vec``
could be at 2 ms if everything around the physics cost its measured floor.

Measured in one run, round by round (a shared machine's load drifts), at N = 1024:

1. the two NumPy scripts' bridge-seconds per second (``plain_numpy.py``, plain and careful), the
   denominator of the 30x target;
2. ``make_vec`` at 2 ms split into its Rust step (``Batch.step``) and its Python layer (the resets'
   Python side and the step's bookkeeping), per batch step of 1024 rows and 10 ms;
3. the physics alone (``env/examples/bench_physics``: the exact map's 2 ms step on four AVX2 lanes, no
   episode around it), ns per row and physics step;
4. the floor of a structure-of-arrays engine (``env/examples/bench_floor``: the per-row path, in
   arrays over the rows, with a stand-in for the physics), ns per row and physics step;
5. the same structure-of-arrays loop with the engine's own physics in place of the stand-in
   (``bench_floor``'s ``with_physics`` case: the exact map on each quad's lanes, its retakes lane by
   lane as the engine takes them), and with its retakes skipped (timing only), on the same rows:
   what a rewrite of the per-row path would reach with the physics as it is, and the fraction of
   row-steps retaken and their substeps, counted.

The ceiling adds the least each part could cost: the physics of a kept step, the retakes' substeps at
the same cost each (as if every retake ran on four full lanes; the fraction retaken and the mean
substeps are an instrumented build's count, ``RETAKEN`` and ``RETAKE_SUBSTEPS``), the floor of the per-row path,
and a perfect 2x from two threads; with the Python layer as measured, and with it free. Every
part of it is optimistic, so the ceiling is an upper bound on what this scheme can reach through
``make_vec`` on this machine. Each round's ceiling is over the faster NumPy script of that round,
and separately over the plain one.

The prototype's bound (5) is measured where the first is assembled: its rows are the benchmark's
(distinct records and scales, stuck and sliding, through the delayed actuator), where the physics of
a kept step costs about twice what ``bench_physics`` times on its fast synthetic motion (docs/SPEED.md,
the structure-of-arrays prototype). Its least puts every retake substep on four full lanes at a kept step's
physics cost (``with_physics_no_retakes`` less the floor's loop) and adds nothing for gathering them.

Beside it, the same bound for the other target, the env's share of SB3 PPO's frame time at 16
envs by default (the exact map at 0.5 ms): PPO's own time per vector step (``bench_vector``'s PPO
runs, the env timed inside them), against the least the env's step could cost: 16 rows x 20
steps of the map's kept step alone (``bench_physics SECONDS 0.0005``, no retakes) plus the per-row
floor at 0.5 ms (``bench_floor --dt=0.0005``, 16 rows), with the VecEnv's Python layer free; and
the prototype's own step there (the structure-of-arrays loop with the default's physics, 16 rows).

Usage: python experiments/benchmarks/bench_ceiling.py [--quick] [--repeats 5] [--seconds 3] [--update-readme]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import GM, ROOT, write_benchmark  # noqa: E402

from bench_accuracy import NUMPY_CAREFUL_KEY, numpy_stepper  # noqa: E402
from bench_vector import EXACT_MAP_2MS, EXAMPLES, bench_ppo, ensure_examples, machine, once, spread  # noqa: E402

# The raw loop's records (bench_accuracy's threads line and the pairs of docs/SPEED_HISTORY.md).
FLOOR_RECORDS = ["RSN1086_NORTHR_SYL_032.AT2", "RSN1111_KOBE_NIS000.AT2", "RSN1244_CHICHI_CHY101-N.AT2", "RSN77_SFERN_PUL164.AT2"]
# An instrumented build ( the raw loop at 2 ms, N = 1024, distinct rows): the
# share of row-steps retaken and their mean substeps.
RETAKEN = 0.143
RETAKE_SUBSTEPS = 2.6
SUBSTEPS_PER_CONTROL_STEP = 5  # 10 ms of 2 ms physics steps
TARGET = 30.0
# The PPO share: SB3 PPO at 16 envs on the default actuator (`table`: 20 map steps of 0.25 ms a 5 ms
# control step); the physics of a step is timed at 0.5 ms (bench_physics' finest map step: its cost per
# step is the same, the retakes aside).
PPO_ENVS = 16
DEFAULT_DT = 0.0005
DEFAULT_SUBSTEPS = 20
PPO_TARGET = 0.05


class MakeVecSplit:
    """``make_vec`` at 2 ms, one env kept across rounds (its resets reach their steady rate, as in
    bench_accuracy's rounds), each round split into its Rust calls (``Batch.step`` and the rows'
    ``Batch.set``) and the rest, its Python layer."""

    def __init__(self, n: int, warm_up_s: float) -> None:
        import gymnasium as gym

        self.v = gym.make_vec("isobridge/SlidingBridge-v1", num_envs=n, params=EXACT_MAP_2MS)
        self.v.reset(seed=0)
        self.a = np.zeros((n, 1), np.float32)
        self.split(warm_up_s)

    def split(self, seconds: float) -> dict[str, float]:
        """us per batch step over ``seconds``: the whole, the Rust calls, and the Python layer."""
        u = self.v.unwrapped
        batch = u._batch
        spent = {"rust": 0.0}

        class Timed:
            """The batch, with its step and its row resets timed (the rest passed through)."""

            def __getattr__(self, k: str) -> Any:
                return getattr(batch, k)

            def step(self, *args: Any) -> Any:
                t = time.perf_counter()
                r = batch.step(*args)
                spent["rust"] += time.perf_counter() - t
                return r

            def set(self, *args: Any) -> Any:
                t = time.perf_counter()
                r = batch.set(*args)
                spent["rust"] += time.perf_counter() - t
                return r

        u._batch = Timed()
        try:
            steps, t0 = 0, time.perf_counter()
            while time.perf_counter() - t0 < seconds:
                self.v.step(self.a)
                steps += 1
            wall = time.perf_counter() - t0
        finally:
            u._batch = batch
        return {"step_us": wall / steps * 1e6, "rust_us": spent["rust"] / steps * 1e6, "python_us": (wall - spent["rust"]) / steps * 1e6}


def example(name: str, *args: str) -> dict[str, Any]:
    out = subprocess.run([str(EXAMPLES / name), *args], capture_output=True, text=True, check=True).stdout
    return json.loads(out)


def ceiling(n: int, numpy_rate: float, python_us: float, physics_ns: float, floor_ns: float) -> float:
    """The make_vec rate over ``numpy_rate`` if a batch step cost the parts' least (perfect 2x)."""
    return over(n, numpy_rate, python_us, physics_ns * (1.0 + RETAKEN * RETAKE_SUBSTEPS) + floor_ns)


def over(n: int, numpy_rate: float, python_us: float, per_row_step_ns: float) -> float:
    """The make_vec rate over ``numpy_rate`` if a row's physics step cost ``per_row_step_ns`` of a
    core, the two threads made a perfect 2x, and the Python layer cost ``python_us`` a batch step."""
    step_s = python_us * 1e-6 + n * SUBSTEPS_PER_CONTROL_STEP * per_row_step_ns * 1e-9 / 2.0
    bridge_s_per_s = n * 0.01 / step_s
    return bridge_s_per_s / numpy_rate


def soa_least_ns(floor: dict[str, Any]) -> float:
    """The prototype's least per row-step: its kept steps as measured, and each retake substep on
    four full lanes at a kept step's physics cost (the kept case less the floor's own loop)."""
    t = floor["ns_per_row_step"]
    kept = t["with_physics_no_retakes"]["median"]
    physics = kept - t["all_record_cursor"]["median"] + t["stand_in_only"]["median"]
    return kept + floor["retaken_share"] * floor["retake_substeps_mean"] * physics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 64, one short round (for tests)")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/benchmarks"))
    ap.add_argument("--update-readme", action="store_true", help="rewrite docs/SPEED.md's section between <!-- ceiling:start --> and <!-- ceiling:end -->")
    args = ap.parse_args()
    ensure_examples("bench_physics", "bench_floor")
    seconds, repeats, n = (0.3, 1, 64) if args.quick else (args.seconds, args.repeats, 1024)
    control_steps = "200" if args.quick else "2000"
    files = [str(GM / f) for f in FLOOR_RECORDS]
    plain, careful = numpy_stepper(n), numpy_stepper(n, careful=True)
    make_vec = MakeVecSplit(n, 2 * seconds)
    rounds: list[dict[str, float]] = []
    for _ in range(repeats):
        r: dict[str, float] = {"numpy": once(plain, seconds), NUMPY_CAREFUL_KEY: once(careful, seconds)}
        mv = make_vec.split(seconds)
        r.update({f"make_vec_{k}": x for k, x in mv.items()})
        r["physics_ns"] = float(example("bench_physics", str(seconds))["ns_per_lane_step"])
        floor = example("bench_floor", str(n), control_steps, "--rounds=1", *files)
        r["floor_ns"] = float(floor["floor_ns"])
        r["soa_ns"] = float(floor["ns_per_row_step"]["with_physics"]["median"])
        r["soa_kept_ns"] = float(floor["ns_per_row_step"]["with_physics_no_retakes"]["median"])
        r["soa_least_ns"] = soa_least_ns(floor)
        r["retaken_counted"] = float(floor["retaken_share"])
        r["retake_substeps_counted"] = float(floor["retake_substeps_mean"])
        r["physics_default_ns"] = float(example("bench_physics", str(seconds), str(DEFAULT_DT))["ns_per_lane_step"])
        floor_default = example("bench_floor", str(PPO_ENVS), "200" if args.quick else "20000", "--rounds=1", f"--dt={DEFAULT_DT}", *files)
        r["floor_default_ns"] = float(floor_default["floor_ns"])
        r["default_least_env_us"] = PPO_ENVS * DEFAULT_SUBSTEPS * (r["physics_default_ns"] + r["floor_default_ns"]) * 1e-3
        r["soa_default_ns"] = float(floor_default["ns_per_row_step"]["with_physics"]["median"])
        r["soa_default_env_us"] = PPO_ENVS * DEFAULT_SUBSTEPS * r["soa_default_ns"] * 1e-3
        best = max(r["numpy"], r[NUMPY_CAREFUL_KEY])
        r["make_vec_over_best"] = n * 0.01 / (mv["step_us"] * 1e-6) / best
        r["ceiling_over_best"] = ceiling(n, best, mv["python_us"], r["physics_ns"], r["floor_ns"])
        r["ceiling_over_best_free_python"] = ceiling(n, best, 0.0, r["physics_ns"], r["floor_ns"])
        r["ceiling_over_plain"] = ceiling(n, r["numpy"], mv["python_us"], r["physics_ns"], r["floor_ns"])
        r["ceiling_over_plain_free_python"] = ceiling(n, r["numpy"], 0.0, r["physics_ns"], r["floor_ns"])
        for name, ns in (("soa", r["soa_ns"]), ("soa_least", r["soa_least_ns"])):
            r[f"{name}_over_best"] = over(n, best, mv["python_us"], ns)
            r[f"{name}_over_plain"] = over(n, r["numpy"], mv["python_us"], ns)
            r[f"{name}_over_plain_free_python"] = over(n, r["numpy"], 0.0, ns)
        rounds.append(r)
    ppo = None
    if not args.quick:
        # PPO's own time per vector step, from its runs on the default env (alternating with a
        # zero-cost VecEnv, as bench_vector does); the env's share of it now, and at its least.
        ppo = bench_ppo(timesteps=PPO_ENVS * 256 * 4, n_envs=PPO_ENVS, repeats=repeats)
        step_us = PPO_ENVS / ppo["isobridge_fps"] * 1e6
        ppo["ppo_own_us"] = (1.0 - ppo["env_time_fraction"]) * step_us
        ppo["env_inside_us"] = ppo["env_time_fraction"] * step_us
        for r in rounds:
            r["ppo_share_least"] = r["default_least_env_us"] / (r["default_least_env_us"] + ppo["ppo_own_us"])
            r["ppo_share_soa"] = r["soa_default_env_us"] / (r["soa_default_env_us"] + ppo["ppo_own_us"])
    keys = list(rounds[0])
    res: dict[str, Any] = {
        "machine": machine(),
        "n": n,
        "repeats": repeats,
        "seconds_per_run": seconds,
        "retaken": RETAKEN,
        "retake_substeps": RETAKE_SUBSTEPS,
        "rounds": rounds,
        "ppo": ppo,
        "summary": {k: spread([r[k] for r in rounds]) for k in keys},
    }
    write_benchmark(args.out, "ceiling", "The exact map's ceiling against the NumPy scripts", res, table(res), "ceiling" if args.update_readme else None)


def table(res: dict[str, Any]) -> str:
    s = res["summary"]

    def cell(k: str, fmt: str = "{:,.1f}") -> str:
        v = s[k]
        return f"{fmt.format(v['median'])} [{fmt.format(v['min'])}-{fmt.format(v['max'])}]"

    m = res["machine"]
    lines = [
        f"Measured by `python experiments/benchmarks/bench_ceiling.py` on {m.get('cpu', 'unknown')}, N = {res['n']}, {res['repeats']} rounds (median [min-max]).",
        "",
        "| part | measured |",
        "|---|---|",
        f"| plain NumPy script, bridge-s/s | {cell('numpy', '{:,.0f}')} |",
        f"| careful NumPy script, bridge-s/s | {cell(NUMPY_CAREFUL_KEY, '{:,.0f}')} |",
        f"| make_vec at 2 ms, us per batch step | {cell('make_vec_step_us', '{:,.0f}')} |",
        f"| of which the Rust step and resets | {cell('make_vec_rust_us', '{:,.0f}')} |",
        f"| of which the Python layer | {cell('make_vec_python_us', '{:,.0f}')} |",
        f"| the physics of a kept step (bench_physics), ns per row-step | {cell('physics_ns')} |",
        f"| the per-row path's floor (bench_floor), ns per row-step | {cell('floor_ns')} |",
        "",
        "| over the NumPy script | make_vec now | ceiling, the Python layer as measured | ceiling, the Python layer free | target |",
        "|---|---|---|---|---|",
        f"| the faster of the two | {cell('make_vec_over_best')}x | {cell('ceiling_over_best')}x | {cell('ceiling_over_best_free_python')}x | {TARGET:.0f}x |",
        f"| the plain one | - | {cell('ceiling_over_plain')}x | {cell('ceiling_over_plain_free_python')}x | {TARGET:.0f}x |",
        "",
        f"The ceiling: a kept step's physics, the retakes' substeps at that cost each ({res['retaken']:.1%} of row-steps retaken as {res['retake_substeps']} substeps, an instrumented build's count), the per-row floor and a perfect 2x from two threads.",
        "",
        "The structure-of-arrays prototype (bench_floor's `with_physics`: the per-row path in arrays over the rows, with the engine's own physics and retakes on the benchmark's rows), ns per row-step of one core:",
        "",
        "| part | measured |",
        "|---|---|",
        f"| the prototype, retakes lane by lane (as the engine takes them) | {cell('soa_ns')} |",
        f"| the prototype, its retakes skipped (timing only) | {cell('soa_kept_ns')} |",
        f"| row-steps retaken, counted / their mean substeps | {cell('retaken_counted', '{:.1%}')} / {cell('retake_substeps_counted', '{:.2f}')} |",
        f"| its least: every retake substep on four full lanes at a kept step's physics cost | {cell('soa_least_ns')} |",
        "",
        "| over the NumPy script, perfect 2x | the prototype, the Python layer as measured | its least, the Python layer as measured | its least, the Python layer free | target |",
        "|---|---|---|---|---|",
        f"| the faster of the two | {cell('soa_over_best')}x | {cell('soa_least_over_best')}x | - | {TARGET:.0f}x |",
        f"| the plain one | {cell('soa_over_plain')}x | {cell('soa_least_over_plain')}x | {cell('soa_least_over_plain_free_python')}x | {TARGET:.0f}x |",
        "",
    ]
    p = res.get("ppo")
    if p:
        lines += [
            f"The env's share of SB3 PPO's frame time, {PPO_ENVS} envs, the default `table` actuator ({DEFAULT_SUBSTEPS} map steps a control "
            f"step; its physics timed at a {DEFAULT_DT * 1e3:g} ms step, the finest bench_physics takes):",
            "",
            "| part | measured |",
            "|---|---|",
            f"| PPO's own time per vector step (its {p['repeats']} runs, median) | {p['ppo_own_us']:,.0f} us |",
            f"| the env's step inside those runs | {p['env_inside_us']:,.0f} us: **{p['env_time_fraction']:.1%}** [{p['env_time_range']['min']:.1%}-{p['env_time_range']['max']:.1%}] of PPO's time |",
            f"| the map's kept step alone at {DEFAULT_DT * 1e3:g} ms (bench_physics), ns per row-step | {cell('physics_default_ns')} |",
            f"| the per-row floor at {DEFAULT_DT * 1e3:g} ms (bench_floor, {PPO_ENVS} rows), ns per row-step | {cell('floor_default_ns')} |",
            f"| the env's step at its least ({PPO_ENVS} x {DEFAULT_SUBSTEPS} row-steps of both, the Python layer free), us | {cell('default_least_env_us')} |",
            f"| **the share at that least** | {cell('ppo_share_least', '{:.1%}')} (target {PPO_TARGET:.0%}) |",
            f"| the prototype's step at {DEFAULT_DT * 1e3:g} ms with the default's physics ({PPO_ENVS} rows), ns per row-step | {cell('soa_default_ns')} |",
            f"| the env's step at the prototype's cost ({PPO_ENVS} x {DEFAULT_SUBSTEPS} row-steps, the Python layer free), us | {cell('soa_default_env_us')} |",
            f"| **the share at the prototype's cost** | {cell('ppo_share_soa', '{:.1%}')} (target {PPO_TARGET:.0%}) |",
            "",
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
