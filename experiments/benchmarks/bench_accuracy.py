"""Accuracy per cost: isobridge against the plain NumPy script a user would write.

Measured in one run, printed as JSON, written to experiments/results/benchmarks/accuracy.{json,md}:

1. **Accuracy** against the converged reference (isobridge's RK4 on eq. (3) at 10 us) of the peak
   and RMS absolute deck acceleration and the peak displacement, on real records (near-fault pulses
   and a far-field record) at 0.54 g and 1.0 g, for four loops: passive (the virtual spring through
   the calibrated, delayed actuator), the paper's law (Q22 = 100.62) at delay 0 with the ideal
   actuator, the same law through the delayed actuator, and behind the bare 48 ms delay.
   Contenders: isobridge's default (RK4 at 0.1 ms), isobridge with the exact Wen map (``wen_map =
   1``) at 2 ms and 1 ms, and the plain NumPy script (``plain_numpy.py``: semi-implicit Euler at 0.1
   ms; its careful form computes the same numbers to rounding, tested).
2. **Cost**: bridge-seconds simulated per wall second at N = 1024 through ``gymnasium.make_vec``
   (default randomization, zero actions), against both NumPy scripts on the same N (the plain one
   and the careful one), timed alternately round by round (the load of a shared machine drifts).
   The ratios are over the faster NumPy script of each round.
3. **Threads**: the raw Rust batch loop (``env/examples/bench_batch``) with the exact map at 1 ms on
   1 and 2 threads, its rows distinct (each record at its own PGA), as the randomized rows of
   ``make_vec`` are: identical rows would share their retakes. Beside it the machine's own ceiling:
   two one-thread loops run at once, one pinned to each core, their rates summed.

Usage: python experiments/benchmarks/bench_accuracy.py [--quick] [--repeats 3] [--seconds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import GM, ROOT, write_benchmark  # noqa: E402

import plain_numpy  # noqa: E402
from bench_vector import EXACT_MAP, EXACT_MAP_2MS, RECORDS as SPEED_RECORDS, RUST_BENCH, ensure_rust_bench, machine, once, spread  # noqa: E402

# Near-fault pulses (Pacoima Dam, Sylmar, Chi-Chi CHY101) and a far-field record (Kobe, Nishi-Akashi).
RECORDS = ["RSN77_SFERN_PUL164.AT2", "RSN1086_NORTHR_SYL_032.AT2", "RSN1244_CHICHI_CHY101-N.AT2", "RSN1111_KOBE_NIS000.AT2"]
PGAS = [0.2, 0.54, 1.0]
Q22 = 100.62
IDEAL = {"delay_s": 0.0, "servo_freq_hz": 0.0, "spring_through_actuator": 0.0}
#: The paper's law behind the bare 48 ms transport delay (the `pure-delay` variant): friction limit
#: cycles at 11-13 Hz, the delayed command carrying the acceleration's cusps 48 ms later.
PURE_DELAY = dict(IDEAL, delay_s=0.048)
LOOPS = {"passive": ({}, 0.0), "law, delay 0": (IDEAL, Q22), "law, delayed actuator": ({}, Q22), "law, bare 48 ms delay": (PURE_DELAY, Q22)}
METRICS = [("peak_abs_accel", "peak_abs_accel_m_s2"), ("rms_abs_accel", "rms_abs_accel_m_s2"), ("peak_rel_disp", "peak_rel_disp_m")]
CONTENDERS = {
    "isobridge RK4 0.1 ms (default)": {"physics_dt_s": 1e-4},
    "isobridge exact map 1 ms": EXACT_MAP,  # as fast as 2 ms here (fewer steps retaken) and about 4x more accurate
    "isobridge exact map 2 ms": EXACT_MAP_2MS,
}
NUMPY = "plain NumPy, semi-implicit Euler 0.1 ms"
NUMPY_CAREFUL_KEY = "numpy careful"
NUMPY_CAREFUL = "careful NumPy, the same scheme (in place, incremental record reads)"


def accuracy(records: list[str], pgas: list[float], window_s: float | None = None, tail_s: float | None = None) -> list[dict[str, Any]]:
    """Errors of every contender on every record, PGA and loop (``window_s``: the records' first
    seconds only; ``tail_s``: a shorter free-vibration tail; both for a quick run)."""
    import isobridge
    from isobridge.controllers import paper_gain_kg
    from isobridge.simulate import simulate

    def load(r: str, pga: float) -> Any:
        m = isobridge.read_at2(GM / r)
        return (m.window(0.0, window_s) if window_s else m).scaled_to_pga(pga)

    motions = [(r, pga, load(r, pga)) for pga in pgas for r in records]
    rows = []
    for loop, (extra, q22) in LOOPS.items():
        extra = dict(extra, **({} if tail_s is None else {"tail_s": tail_s}))
        kw = dict(controller="paper", q22=q22) if q22 else dict(controller="passive")
        p = isobridge.make_params(extra)
        t0 = time.perf_counter()
        numpy = plain_numpy.simulate([m for _, _, m in motions], p, paper_gain_kg(q22, 1.0, p["weight_n"]) if q22 else 0.0, 1e-4)
        numpy_s = time.perf_counter() - t0
        for i, (rec, pga, m) in enumerate(motions):
            ref = simulate(m, params=dict(extra, physics_dt_s=1e-5), **kw)
            errs: dict[str, dict[str, float]] = {}
            for name, over in CONTENDERS.items():
                r = simulate(m, params=dict(extra, **over), **kw)
                errs[name] = {k: r[rk] / ref[rk] - 1 for k, rk in METRICS}
            errs[NUMPY] = {k: float(numpy[k][i]) / ref[rk] - 1 for k, rk in METRICS}
            rows.append({"record": rec, "pga_g": pga, "loop": loop, "errors": errs, "numpy_batch_s": numpy_s})
            print(json.dumps(rows[-1]), file=sys.stderr)
    return rows


def make_vec_stepper(n: int, params: dict[str, float] | None) -> Callable[[], int]:
    import gymnasium as gym

    v = gym.make_vec("isobridge/SlidingBridge-v0", num_envs=n, params=params)
    v.reset(seed=0)
    a = np.zeros((n, 1), np.float32)
    import isobridge

    dt = isobridge.make_params(params)["control_dt_s"]

    def run() -> float:
        v.step(a)
        return n * dt

    run()
    return run


def numpy_stepper(n: int, careful: bool = False) -> Callable[[], float]:
    import isobridge

    ms = [isobridge.read_at2(GM / f).scaled_to_pga(0.4) for f in SPEED_RECORDS]
    script = plain_numpy.CarefulNumpyBridges if careful else plain_numpy.PlainNumpyBridges
    b = script([ms[i % len(ms)] for i in range(n)], isobridge.make_params(), 0.0, 1e-4)
    steps = 100  # one control period of 10 ms per call, as an env step

    def run() -> float:
        b.advance(steps)
        return n * steps * b.dt

    run()
    return run


def cost(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    """Bridge-seconds per second, alternately: the two NumPy scripts, make_vec default, make_vec
    fast. The ratios are over the faster NumPy script of the same round."""
    runs = {"numpy": numpy_stepper(n), NUMPY_CAREFUL_KEY: numpy_stepper(n, careful=True), "make_vec default (RK4 0.1 ms)": make_vec_stepper(n, None), "make_vec exact map 1 ms": make_vec_stepper(n, EXACT_MAP), "make_vec exact map 2 ms": make_vec_stepper(n, EXACT_MAP_2MS)}
    rates: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for k, run in runs.items():
            rates[k].append(once(run, seconds))
    best = [max(a, b) for a, b in zip(rates["numpy"], rates[NUMPY_CAREFUL_KEY])]
    ratios = {k: [a / b for a, b in zip(rates[k], best)] for k in runs if k not in ("numpy", NUMPY_CAREFUL_KEY)}
    careful = [a / b for a, b in zip(rates[NUMPY_CAREFUL_KEY], rates["numpy"])]
    return {"n": n, "bridge_s_per_s": {k: spread(v) for k, v in rates.items()}, "over_numpy": {k: spread(v) for k, v in ratios.items()}, "careful_over_plain": spread(careful)}


def threads(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    """The raw loop on 1 and 2 threads, and the machine's own ceiling beside them: two one-thread
    loops at once, each pinned to its own core (where the process may use two), their rates summed.
    Nothing is shared between those two processes, so their sum over one loop alone is what the
    two cores give this work now; the two threads' rate over that sum is the engine's own share
    of the scaling. Alternately, round by round (a shared machine's load drifts)."""
    files = [str(GM / f) for f in SPEED_RECORDS]
    cmd = [str(RUST_BENCH), str(n), str(seconds), "--params=" + json.dumps(EXACT_MAP), *files]
    cores = sorted(os.sched_getaffinity(0))[:2] if hasattr(os, "sched_getaffinity") else []

    def start(t: int, core: int | None = None) -> subprocess.Popen[str]:
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True, env={"RAYON_NUM_THREADS": str(t), "PATH": "/usr/bin:/bin"})
        if core is not None:
            # Pinned from here, not in the child before exec (preexec_fn may deadlock in a process
            # with threads, as this one has: the engine's workers). The loop starts its worker
            # after reading its records, so the worker inherits the core.
            try:
                os.sched_setaffinity(p.pid, {core})
            except ProcessLookupError:  # it has already exited: rate() reports how
                pass
        return p

    def rate(p: subprocess.Popen[str]) -> float:
        out, _ = p.communicate()
        if p.returncode != 0:
            raise RuntimeError(f"{RUST_BENCH.name} exited with {p.returncode}")
        return float(json.loads(out)["env_steps_per_s"]) * 0.01  # 10 ms per env step: bridge-s/s

    one, two, pair = [], [], []
    for _ in range(repeats):
        one.append(rate(start(1)))
        two.append(rate(start(2)))
        if len(cores) == 2:
            procs = [start(1, c) for c in cores]
            pair.append(sum(rate(p) for p in procs))
    res: dict[str, Any] = {"n": n, "one_thread": spread(one), "two_threads": spread(two), "speedup": spread([b / a for a, b in zip(one, two)])}
    if pair:
        res["two_processes"] = spread(pair)
        res["ceiling"] = spread([b / a for a, b in zip(one, pair)])
        res["of_ceiling"] = spread([b / a for a, b in zip(pair, two)])
    return res


def table(res: dict[str, Any]) -> str:
    m = res["machine"]
    out = [f"Measured by `python experiments/benchmarks/bench_accuracy.py` on {m['cpu']}, {m['logical_cores']} logical cores, "
           f"Python {m['python']}, NumPy {m['numpy']}.\n",
           "### Accuracy: worst relative error against RK4 at 10 us (peak and RMS |z''|, peak |x|)\n"]
    names = list(CONTENDERS) + [NUMPY]
    out.append("| loop | " + " | ".join(names) + " |")
    out.append("|---" * (len(names) + 1) + "|")
    for loop in LOOPS:
        rows = [r for r in res["accuracy"] if r["loop"] == loop]
        cells = []
        for nm in names:
            w = [max(abs(e) for e in r["errors"][nm].values()) for r in rows]
            cells.append(f"{max(w):.3%} (median {statistics.median(w):.3%})")
        out.append(f"| {loop} | " + " | ".join(cells) + " |")
    recs = sorted({r["record"] for r in res["accuracy"]})
    pgas = sorted({r["pga_g"] for r in res["accuracy"]})
    out.append(f"\n{len(recs)} records ({', '.join(x.split('.')[0] for x in recs)}) at {', '.join(f'{p:g} g' for p in pgas)}; each cell the worst of the three metrics over them.\n")
    c = res["cost"]
    out.append(f"### Cost at N = {c['n']}: bridge-seconds per wall second (median of {res['repeats']} alternating runs [min-max])\n")
    out.append("| contender | bridge-s/s | over the faster NumPy script |")
    out.append("|---|---|---|")
    fmt = lambda r: f"{r['median']:,.0f} [{r['min']:,.0f}-{r['max']:,.0f}]"  # noqa: E731
    for k, r in c["bridge_s_per_s"].items():
        ratio = c["over_numpy"].get(k)
        label = {"numpy": NUMPY, NUMPY_CAREFUL_KEY: NUMPY_CAREFUL}.get(k, k)
        cell = "-" if ratio is None else f"{ratio['median']:.1f}x [{ratio['min']:.1f}-{ratio['max']:.1f}]"
        out.append(f"| {label} | {fmt(r)} | {cell} |")
    if "careful_over_plain" in c:
        cp = c["careful_over_plain"]
        out.append(f"\nThe careful NumPy script made {cp['median']:.2f}x [{cp['min']:.2f}-{cp['max']:.2f}] the plain one's rate; each ratio above is over the faster of the two in its round.")
    t = res["threads"]
    out.append(f"\nRaw Rust loop, exact map at 1 ms, N = {t['n']}: {fmt(t['one_thread'])} bridge-s/s on 1 thread, {fmt(t['two_threads'])} on 2: "
               f"**{t['speedup']['median']:.2f}x** [{t['speedup']['min']:.2f}-{t['speedup']['max']:.2f}].")
    if "two_processes" in t:
        out[-1] += (f" The machine's own ceiling, two one-thread loops at once (one pinned to each core, nothing shared): {fmt(t['two_processes'])}, "
                    f"{t['ceiling']['median']:.2f}x [{t['ceiling']['min']:.2f}-{t['ceiling']['max']:.2f}] the one unpinned thread above; the two threads made "
                    f"{t['of_ceiling']['median']:.1%} [{t['of_ceiling']['min']:.1%}-{t['of_ceiling']['max']:.1%}] of it.")
    # The target is judged on the fastest contender that holds 0.1 % on every case.
    judged = []
    for step in ("1 ms", "2 ms"):
        worst = max(max(abs(e) for e in r["errors"][f"isobridge exact map {step}"].values()) for r in res["accuracy"])
        judged.append((c["over_numpy"][f"make_vec exact map {step}"]["median"], worst, step))
    held = [j for j in judged if j[1] <= 1e-3]
    if held:
        x, worst, step = max(held)
        measured = f"Measured (the fastest contender within 0.1 %, the exact map at {step}): {x:.1f}x, worst error {worst:.3%}"
    else:
        measured = "Measured: neither step of the exact map holds 0.1 % on every case (" + ", ".join(f"{s} {w:.3%} at {r:.1f}x" for r, w, s in judged) + ")"
    met = bool(held) and max(held)[0] >= 30
    out.append(f"\nTarget: >= 30x the (faster) NumPy script at N = 1024 within 0.1 % of the reference. {measured}: {'met' if met else 'NOT met'}.")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one record, one PGA, N = 64, short timings (for tests)")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/benchmarks"))
    ap.add_argument("--update-readme", action="store_true", help="rewrite docs/SPEED.md's section between <!-- accuracy:start --> and <!-- accuracy:end -->")
    args = ap.parse_args()
    ensure_rust_bench()
    quick = args.quick
    seconds, repeats, n = (0.5, 1, 64) if quick else (args.seconds, args.repeats, 1024)
    res: dict[str, Any] = {"machine": machine(), "repeats": repeats, "seconds_per_run": seconds}
    res["accuracy"] = accuracy(RECORDS[:1], PGAS[:1], window_s=6.0, tail_s=1.0) if quick else accuracy(RECORDS, PGAS)
    res["cost"] = cost(n, seconds, repeats)
    res["threads"] = threads(n, seconds, repeats)
    write_benchmark(args.out, "accuracy", "Accuracy per cost: benchmark", res, table(res), "accuracy" if args.update_readme else None)


if __name__ == "__main__":
    main()
