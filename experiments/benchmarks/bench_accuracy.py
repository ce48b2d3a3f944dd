"""Accuracy per cost: isobridge against what a user would otherwise use, at equal accuracy.

Measured in one run, printed as JSON, written to experiments/results/benchmarks/accuracy.{json,md,png}:

1. **Accuracy** against the converged reference (isobridge's RK4 on eq. (3) at 10 us) of the peak
   and RMS absolute deck acceleration and the peak displacement, on real records (near-fault pulses
   and a far-field record) at 0.2, 0.54 and 1.0 g, for five loops: passive (the virtual spring
   through the calibrated, delayed actuator), passive on the ideal actuator with a physical spring
   (the bridge a structural model holds), the paper's law (Q22 = 100.62) at delay 0 with the ideal
   actuator, the same law through the delayed actuator, and behind the bare 48 ms delay.
   Contenders: isobridge's default (the exact Wen map at 0.5 ms), the map at 1 and 2 ms, RK4 on
   eq. (3) at 0.1 ms, and the
   plain NumPy script (``plain_numpy.py``: semi-implicit Euler at 0.1 ms; its careful
   form computes the same numbers to rounding, tested).
2. **The NumPy script's own step for 0.1 %**: the script at 0.1 ms, 50, 20 and 10 us (down to the first
   step that holds 0.1 % on every cell) on each record's first 20 s (its strong motion) at 0.54 and
   1.0 g with a 2 s tail, against the same reference on the same windows (without the displacement
   restraint, which the scripts do not model): a full-length scan at 10 us would take the NumPy
   script hours.
3. **OpenSees** (``opensees_bridge.py``, in an environment of its own: openseespy needs Python >=
   3.12): the passive bridge with the physical spring, as a ``zeroLength`` with a ``BoucWen``
   material at Wen's parameters (its friction ``mu(v)`` set before each step) at 1, 0.5, 0.2, 0.1
   and 0.05 ms, and as OpenSees' own ``flatSliderBearing`` (``VelDependent`` friction; a different model of
   the bearing) at 0.1 ms, on the same cells; CPU seconds per bridge-second.
4. **Cost**: bridge-seconds per wall second and per CPU second at N = 1024 through
   ``gymnasium.make_vec`` (default randomization, zero actions), against both NumPy scripts on the
   same N at 0.1 ms and at the step where they hold 0.1 %, timed alternately round by round (the load
   of a shared machine drifts). The ratios at equal accuracy are isobridge's default over the faster
   NumPy script at its 0.1 % step, and over OpenSees' Bouc-Wen form at its 0.1 % step, per CPU second.
5. **The benchmark's own episodes**: J1 (the mean over episodes of the peak deck acceleration over
   passive's) of the paper's law sampled as on the table, behind the bare delay (the ``pure-delay``
   variant's randomized episodes: the test split, seeds 0-4), for each scheme against RK4 at 10 us:
   the case the accuracy table's in-loop law does not cover: a held command's jumps through the delay.
6. **Threads**: the raw Rust batch loop (``env/examples/bench_batch``) with the exact map at 1 ms on
   1 and 2 threads, its rows distinct (each record at its own PGA), as the randomized rows of
   ``make_vec`` are: identical rows would share their retakes. Beside it the machine's own ceiling:
   two one-thread loops run at once, one pinned to each core, their rates summed.

The front (worst error against bridge-seconds per second, log-log) is drawn into ``accuracy.png``.

Usage: python experiments/benchmarks/bench_accuracy.py [--quick] [--repeats 3] [--seconds 3] [--opensees-python PATH]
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
from bench_vector import EXACT_MAP_1MS, EXACT_MAP_2MS, RECORDS as SPEED_RECORDS, RUST_BENCH, ensure_rust_bench, machine, spread, timed  # noqa: E402
from isobridge.params import RK4, actuator_fields  # noqa: E402
from isobridge.registry import SCHEME_FIELDS  # noqa: E402

# Near-fault pulses (Pacoima Dam, Sylmar, Chi-Chi CHY101) and a far-field record (Kobe, Nishi-Akashi).
RECORDS = ["RSN77_SFERN_PUL164.AT2", "RSN1086_NORTHR_SYL_032.AT2", "RSN1244_CHICHI_CHY101-N.AT2", "RSN1111_KOBE_NIS000.AT2"]
PGAS = [0.2, 0.54, 1.0]
Q22 = 100.62
IDEAL = {"delay_s": 0.0, "servo_freq_hz": 0.0, "spring_through_actuator": 0.0}
#: The paper's law behind the bare 48 ms transport delay (the `pure-delay` variant): friction limit
#: cycles at 11-13 Hz, the delayed command carrying the acceleration's cusps 48 ms later.
PURE_DELAY = dict(IDEAL, delay_s=0.048)
#: The loop OpenSees models: the passive bridge, its spring physical, no actuator.
PASSIVE_PHYSICAL = "passive, physical spring"
#: The study runs on the slow-loop actuator (its 10 ms computer and 0.5 ms step; every scheme's step
#: divides its period): the default `table`'s 100 Hz loop allows 0.25 ms at most, and
#: env/tests/wen_map.rs holds the map there within 0.1 % of the converged reference.
SLOW = actuator_fields("slow-loop")
LOOPS = {"passive": (SLOW, 0.0), PASSIVE_PHYSICAL: ({**SLOW, **IDEAL}, 0.0), "law, delay 0": ({**SLOW, **IDEAL}, Q22), "law, delayed actuator": (SLOW, Q22),
         "law, bare 48 ms delay": ({**SLOW, **PURE_DELAY}, Q22)}
METRICS = [("peak_abs_accel", "peak_abs_accel_m_s2"), ("rms_abs_accel", "rms_abs_accel_m_s2"), ("peak_rel_disp", "peak_rel_disp_m")]
REFERENCE = {"wen_map": 0.0, "physics_dt_s": 1e-5}
DEFAULT = "isobridge exact map 0.5 ms"
RK4_NAME = "isobridge RK4 0.1 ms"
CONTENDERS = {
    DEFAULT: {},
    "isobridge exact map 1 ms": {k: EXACT_MAP_1MS[k] for k in SCHEME_FIELDS},  # the schemes alone, laid over each loop
    "isobridge exact map 2 ms": {k: EXACT_MAP_2MS[k] for k in SCHEME_FIELDS},
    RK4_NAME: RK4,
}
NUMPY = "plain NumPy, semi-implicit Euler 0.1 ms"
NUMPY_CAREFUL_KEY = "numpy careful"
NUMPY_CAREFUL = "careful NumPy, the same scheme (in place, incremental record reads)"
#: The NumPy script's steps, scanned from the largest down to the first that holds 0.1 %.
NUMPY_STEPS = [1e-4, 5e-5, 2e-5, 1e-5]
NUMPY_SCAN = {"window_s": 20.0, "tail_s": 2.0, "pgas": [0.54, 1.0]}
OPENSEES_STEPS = [1e-3, 5e-4, 2e-4, 1e-4, 5e-5]
OPENSEES_FLAT_STEP = 1e-4
TOL = 1e-3


def worst_error(errors: dict[str, float]) -> float:
    return max(abs(e) for e in errors.values())


def reference(m: Any, extra: dict[str, float], kw: dict[str, Any]) -> dict[str, float]:
    from isobridge.simulate import simulate

    return simulate(m, params=dict(extra, **REFERENCE), **kw)


def loop_kw(q22: float) -> dict[str, Any]:
    return dict(controller="paper", q22=q22) if q22 else dict(controller="passive")


def gain_of(q22: float, p: dict[str, float]) -> float:
    from isobridge.controllers import paper_gain_kg

    return paper_gain_kg(q22, 1.0, p["weight_n"]) if q22 else 0.0


def load_motions(records: list[str], pgas: list[float], window_s: float | None) -> list[tuple[str, float, Any]]:
    import isobridge

    def load(r: str, pga: float) -> Any:
        m = isobridge.read_at2(GM / r)
        return (m.window(0.0, window_s) if window_s else m).scaled_to_pga(pga)

    return [(r, pga, load(r, pga)) for pga in pgas for r in records]


def accuracy(records: list[str], pgas: list[float], window_s: float | None = None, tail_s: float | None = None) -> list[dict[str, Any]]:
    """Errors of every contender on every record, PGA and loop (``window_s``: the records' first
    seconds only; ``tail_s``: a shorter free-vibration tail; both for a quick run). The references
    are kept on the rows (``reference``) for the OpenSees forms."""
    import isobridge
    from isobridge.simulate import simulate

    motions = load_motions(records, pgas, window_s)
    rows = []
    for loop, (extra, q22) in LOOPS.items():
        extra = dict(extra, **({} if tail_s is None else {"tail_s": tail_s}))
        kw = loop_kw(q22)
        p = isobridge.make_params(extra)
        t0 = time.perf_counter()
        numpy = plain_numpy.simulate([m for _, _, m in motions], p, gain_of(q22, p), 1e-4)
        numpy_s = time.perf_counter() - t0
        for i, (rec, pga, m) in enumerate(motions):
            ref = reference(m, extra, kw)
            errs: dict[str, dict[str, float]] = {}
            for name, over in CONTENDERS.items():
                r = simulate(m, params=dict(extra, **over), **kw)
                errs[name] = {k: r[rk] / ref[rk] - 1 for k, rk in METRICS}
            errs[NUMPY] = {k: float(numpy[k][i]) / ref[rk] - 1 for k, rk in METRICS}
            rows.append({"record": rec, "pga_g": pga, "loop": loop, "errors": errs, "numpy_batch_s": numpy_s,
                         "reference": {k: ref[rk] for k, rk in METRICS}})
            print(json.dumps(rows[-1]), file=sys.stderr)
    return rows


def numpy_scan(records: list[str], pgas: list[float], window_s: float, tail_s: float, steps: list[float]) -> list[dict[str, Any]]:
    """The careful NumPy script (the plain one's numbers to rounding, faster) at each step, largest
    first, on every loop, until a step holds ``TOL`` on every cell; each step's worst error per loop,
    against the reference without the displacement restraint (the scripts have none)."""
    import isobridge

    motions = load_motions(records, pgas, window_s)
    refs = {}
    # The scripts model no displacement restraint: their reference has none either (a deck that
    # strikes it at 1 g would otherwise be compared with one that slides on).
    free = {"tail_s": tail_s, "stop_stiffness_n_per_m": 0.0}
    for loop, (extra, q22) in LOOPS.items():
        refs[loop] = [reference(m, dict(extra, **free), loop_kw(q22)) for _, _, m in motions]
    out = []
    for dt in steps:
        per_loop = {}
        for loop, (extra, q22) in LOOPS.items():
            p = isobridge.make_params(dict(extra, **free))
            got = plain_numpy.simulate([m for _, _, m in motions], p, gain_of(q22, p), dt, careful=True)
            per_loop[loop] = max(abs(float(got[k][i]) / ref[rk] - 1) for i, ref in enumerate(refs[loop]) for k, rk in METRICS)
        row = {"dt": dt, "worst_by_loop": per_loop, "worst": max(per_loop.values())}
        out.append(row)
        print(json.dumps(row), file=sys.stderr)
        if row["worst"] <= TOL:
            break
    return out


def numpy_held(scan: list[dict[str, Any]]) -> tuple[float | None, list[str]]:
    """The largest step scanned at which the script holds ``TOL`` on every loop it holds at any
    step scanned, and the loops it holds at none (judged apart: no step of the scan is equal accuracy there)."""
    never = [lp for lp in LOOPS if all(r["worst_by_loop"][lp] > TOL for r in scan)]
    held = [r["dt"] for r in scan if all(v <= TOL for lp, v in r["worst_by_loop"].items() if lp not in never)]
    return (max(held) if held else None), never


def numpy_held_step(scan: list[dict[str, Any]]) -> float | None:
    return numpy_held(scan)[0]


def episodes_j1(suite: Any, seeds: list[int]) -> dict[str, Any]:
    """J1 (mean over episodes of the peak deck acceleration over passive's) of the paper's law sampled
    as on the table, behind the bare delay (the pure-delay variant's randomized episodes), for each
    scheme against RK4 at 10 us, with the spread of the episodes' peak errors."""
    from isobridge.evaluation import evaluate
    from isobridge.params import make_params
    from isobridge.registry import baseline

    pure = {**SLOW, "servo_freq_hz": 0.0, "spring_through_actuator": 0.0}
    peaks: dict[str, dict[str, np.ndarray]] = {}
    for name, over in {"reference": REFERENCE, **CONTENDERS}.items():
        p = dict(pure, **over)
        peaks[name] = {}
        for ctl in ("passive", "paper"):
            b = baseline(ctl, params=make_params(p))
            df = evaluate(b.controller, suite=suite, seeds=seeds, options=b.options, env_kwargs={"params": p, "actuator": "slow-loop", **b.env_kwargs},
                          progress=False)  # the slow loop's draws: its identified delay, 40-56 ms, becomes the pure delay
            peaks[name][ctl] = df["peak_abs_accel_g"].to_numpy()
    ref = peaks["reference"]
    j1_ref = float(np.mean(ref["paper"] / ref["passive"]))
    out: dict[str, Any] = {"episodes": int(ref["paper"].size), "j1_reference": j1_ref, "schemes": {}}
    for name in CONTENDERS:
        got = peaks[name]
        j1 = float(np.mean(got["paper"] / got["passive"]))
        e = got["paper"] / ref["paper"] - 1
        out["schemes"][name] = {"j1": j1, "j1_error": j1 / j1_ref - 1, "peak_error_median": float(np.median(np.abs(e))),
                                "peak_error_max": float(np.max(np.abs(e))), "peak_error_mean": float(np.mean(e))}
    print(json.dumps(out), file=sys.stderr)
    return out


def find_opensees_python(given: str | None) -> str | None:
    """A Python with openseespy: ``given``, else ``$ISOBRIDGE_OPENSEES_PYTHON``, else the
    environment ``make bench`` makes (``.venv-opensees``); None when there is none."""
    for cand in (given, os.environ.get("ISOBRIDGE_OPENSEES_PYTHON"), str(ROOT / ".venv-opensees/bin/python")):
        if cand and Path(cand).exists():
            ok = subprocess.run([cand, "-c", "import openseespy.opensees"], capture_output=True)
            if ok.returncode == 0:
                return cand
    return None


def opensees(python: str, rows: list[dict[str, Any]], records: list[str], pgas: list[float], window_s: float | None, tail_s: float | None,
             steps: list[float], flat_step: float) -> dict[str, Any]:
    """Both OpenSees forms on the passive, physical-spring loop's cells, against the converged
    reference without the displacement restraint (neither OpenSees model has one: at 1.0 g the deck
    would strike it)."""
    import isobridge

    extra, _ = LOOPS[PASSIVE_PHYSICAL]
    extra = dict(extra, stop_stiffness_n_per_m=0.0, **({} if tail_s is None else {"tail_s": tail_s}))
    p = isobridge.make_params(extra)
    motions = load_motions(records, pgas, window_s)
    refs = {}
    for rec, pga, m in motions:
        ref = reference(m, extra, loop_kw(0.0))
        refs[(rec, pga)] = {k: ref[rk] for k, rk in METRICS}
    job = {"params": p, "steps": [], "forms": [],
           "motions": [{"name": f"{rec}@{pga:g}", "dt": m.dt, "accel": [float(a) for a in m.accel]} for rec, pga, m in motions]}
    res: dict[str, Any] = {"forms": {}}
    for form, form_steps in (("boucwen", steps), ("flatslider", [flat_step])):
        out = subprocess.run([python, str(Path(__file__).with_name("opensees_bridge.py"))], input=json.dumps(dict(job, steps=form_steps, forms=[form])),
                             capture_output=True, text=True)
        if out.returncode != 0:
            raise RuntimeError(f"opensees_bridge.py ({form}) failed: {out.stderr[-2000:]}")
        got = json.loads(out.stdout)
        res["version"], res["python"] = got["opensees"], got["python"]
        by_step = []
        for dt in form_steps:
            cells = [r for r in got["rows"] if r["dt"] == dt]
            errs = []
            for c in cells:
                rec, pga = c["motion"].rsplit("@", 1)
                ref = refs[(rec, float(pga))]
                errs.append({k: c[k] / ref[k] - 1 for k, _ in METRICS})
            by_step.append({"dt": dt, "worst": max(worst_error(e) for e in errs), "median": statistics.median(worst_error(e) for e in errs),
                            "worst_by_metric": {k: max(abs(e[k]) for e in errs) for k, _ in METRICS},
                            "signed_extremes": {k: [min(e[k] for e in errs), max(e[k] for e in errs)] for k, _ in METRICS},
                            "bridge_s_per_cpu_s": sum(c["bridge_s"] for c in cells) / sum(c["cpu_s"] for c in cells)})
        res["forms"][form] = by_step
        print(json.dumps({form: by_step}), file=sys.stderr)
    held = [r for r in res["forms"]["boucwen"] if r["worst"] <= TOL]
    res["boucwen_held"] = max(held, key=lambda r: r["dt"]) if held else None
    return res


def make_vec_stepper(n: int, params: dict[str, float] | None) -> Callable[[], float]:
    import gymnasium as gym

    import isobridge

    v = gym.make_vec(isobridge.ENV_ID, num_envs=n, params=params)
    v.reset(seed=0)
    a = np.zeros((n, 1), np.float32)
    dt = isobridge.make_params(params)["control_dt_s"]

    def run() -> float:
        v.step(a)
        return n * dt

    run()
    return run


def numpy_stepper(n: int, careful: bool = False, dt: float = 1e-4) -> Callable[[], float]:
    import isobridge

    ms = [isobridge.read_at2(GM / f).scaled_to_pga(0.4) for f in SPEED_RECORDS]
    script = plain_numpy.CarefulNumpyBridges if careful else plain_numpy.PlainNumpyBridges
    b = script([ms[i % len(ms)] for i in range(n)], isobridge.make_params(), 0.0, dt)
    steps = int(round(0.01 / dt))  # one control period of 10 ms per call, as an env step

    def run() -> float:
        b.advance(steps)
        return n * steps * b.dt

    run()
    return run


NUMPY_HELD = "numpy at its 0.1 % step"
NUMPY_HELD_CAREFUL = "numpy careful at its 0.1 % step"
MAKE_VEC_DEFAULT = "make_vec exact map 0.5 ms"
MAKE_VEC = {MAKE_VEC_DEFAULT: SLOW, "make_vec exact map 1 ms": EXACT_MAP_1MS, "make_vec exact map 2 ms": EXACT_MAP_2MS, "make_vec RK4 0.1 ms": {**SLOW, **RK4}}


def cost(n: int, seconds: float, repeats: int, numpy_dt: float | None) -> dict[str, Any]:
    """Bridge-seconds per second, alternately: the two NumPy scripts at 0.1 ms and at their 0.1 %
    step, then make_vec with each scheme. The ratios are over the faster NumPy script of the same
    round (at 0.1 ms, and at its 0.1 % step)."""
    runs = {"numpy": numpy_stepper(n), NUMPY_CAREFUL_KEY: numpy_stepper(n, careful=True)}
    if numpy_dt is not None:
        runs[NUMPY_HELD] = numpy_stepper(n, dt=numpy_dt)
        runs[NUMPY_HELD_CAREFUL] = numpy_stepper(n, careful=True, dt=numpy_dt)
    runs.update({k: make_vec_stepper(n, p) for k, p in MAKE_VEC.items()})
    wall: dict[str, list[float]] = {k: [] for k in runs}
    cpu: dict[str, list[float]] = {k: [] for k in runs}
    for _ in range(repeats):
        for k, run in runs.items():
            w, c = timed(run, seconds)
            wall[k].append(w)
            cpu[k].append(c)
    best = [max(a, b) for a, b in zip(wall["numpy"], wall[NUMPY_CAREFUL_KEY])]
    ratios = {k: [a / b for a, b in zip(wall[k], best)] for k in MAKE_VEC}
    res = {"n": n, "bridge_s_per_s": {k: spread(v) for k, v in wall.items()}, "bridge_s_per_cpu_s": {k: spread(v) for k, v in cpu.items()},
           "over_numpy": {k: spread(v) for k, v in ratios.items()},
           "careful_over_plain": spread([a / b for a, b in zip(wall[NUMPY_CAREFUL_KEY], wall["numpy"])])}
    if numpy_dt is not None:
        held = [max(a, b) for a, b in zip(wall[NUMPY_HELD], wall[NUMPY_HELD_CAREFUL])]
        res["numpy_held_dt"] = numpy_dt
        res["default_over_numpy_held"] = spread([a / b for a, b in zip(wall[MAKE_VEC_DEFAULT], held)])
    return res


def threads(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    """The raw loop on 1 and 2 threads, and the machine's own ceiling beside them: two one-thread
    loops at once, each pinned to its own core (where the process may use two), their rates summed.
    Nothing is shared between those two processes, so their sum over one loop alone is what the
    two cores give this work now; the two threads' rate over that sum is the engine's own share
    of the scaling. Alternately, round by round (a shared machine's load drifts)."""
    files = [str(GM / f) for f in SPEED_RECORDS]
    cmd = [str(RUST_BENCH), str(n), str(seconds), "--params=" + json.dumps(EXACT_MAP_1MS), *files]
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


def worst_of(res: dict[str, Any], name: str) -> float:
    return max(worst_error(r["errors"][name]) for r in res["accuracy"])


def front_points(res: dict[str, Any]) -> list[tuple[str, str, float, float]]:
    """(family, label, worst error, bridge-seconds per CPU second) of every contender measured."""
    c = res["cost"]["bridge_s_per_cpu_s"]
    pts = []
    for name, key in zip(CONTENDERS, MAKE_VEC):
        pts.append(("isobridge make_vec", name.replace("isobridge ", ""), worst_of(res, name), c[key]["median"]))
    pts.append(("NumPy (faster script)", "0.1 ms", worst_of(res, NUMPY), max(c["numpy"]["median"], c[NUMPY_CAREFUL_KEY]["median"])))
    held = res["cost"].get("numpy_held_dt")
    if held is not None:
        w = next(r["worst"] for r in res["numpy_scan"] if r["dt"] == held)
        pts.append(("NumPy (faster script)", f"{held * 1e6:g} us (windows)", w, max(c[NUMPY_HELD]["median"], c[NUMPY_HELD_CAREFUL]["median"])))
    os_ = res.get("opensees")
    if os_:
        for r in os_["forms"]["boucwen"]:
            pts.append(("OpenSees zeroLength + BoucWen", f"{r['dt'] * 1e3:g} ms", r["worst"], r["bridge_s_per_cpu_s"]))
        for r in os_["forms"]["flatslider"]:
            pts.append(("OpenSees flatSliderBearing", f"{r['dt'] * 1e3:g} ms", r["worst"], r["bridge_s_per_cpu_s"]))
    return pts


def plot(res: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 5))
    marks = {"isobridge make_vec": "o", "NumPy (faster script)": "s", "OpenSees zeroLength + BoucWen": "^", "OpenSees flatSliderBearing": "v"}
    for fam, mk in marks.items():
        pts = [p for p in front_points(res) if p[0] == fam]
        if not pts:
            continue
        ax.plot([p[3] for p in pts], [max(p[2], 1e-6) * 100 for p in pts], mk + ("-" if fam.startswith("OpenSees zero") else ""), label=fam)
        for _, lab, e, r in pts:
            ax.annotate(lab, (r, max(e, 1e-6) * 100), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.axhline(TOL * 100, color="grey", ls="--", lw=0.8)
    ax.text(ax.get_xlim()[0], TOL * 100, " 0.1 %", va="bottom", fontsize=8, color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("bridge-seconds per CPU second (N = 1024 for isobridge and NumPy; one bridge for OpenSees)")
    ax.set_ylabel("worst relative error against RK4 at 10 us, %")
    ax.set_title(f"Accuracy per cost ({res['machine']['cpu']})", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
            w = [worst_error(r["errors"][nm]) for r in rows]
            cells.append(f"{max(w):.3%} (median {statistics.median(w):.3%})")
        out.append(f"| {loop} | " + " | ".join(cells) + " |")
    recs = sorted({r["record"] for r in res["accuracy"]})
    pgas = sorted({r["pga_g"] for r in res["accuracy"]})
    out.append(f"\n{len(recs)} records ({', '.join(x.split('.')[0] for x in recs)}) at {', '.join(f'{p:g} g' for p in pgas)}; each cell the worst of the three metrics over them. "
               "The NumPy scripts model no displacement restraint: where the deck strikes the stop, their column reads the impact they miss; "
               "their own step for 0.1 % is judged below, without the restraint on both sides.\n")
    sc, scan = res["numpy_scan_cells"], res["numpy_scan"]
    out.append(f"### The NumPy script's step for 0.1 % (each record's first {sc['window_s']:g} s at {', '.join(f'{p:g} g' for p in sc['pgas'])}, "
               f"{sc['tail_s']:g} s tail; the same reference on the same windows)\n")
    out.append("| step | " + " | ".join(LOOPS) + " | every loop |")
    out.append("|---" * (len(LOOPS) + 2) + "|")
    for r in scan:
        out.append(f"| {r['dt'] * 1e6:g} us | " + " | ".join(f"{r['worst_by_loop'][lp]:.3%}" for lp in LOOPS) + f" | {r['worst']:.3%} |")
    held, never = numpy_held(scan)
    line = f"The largest step scanned at which it holds 0.1 % on every cell of every loop{' but ' + ', '.join(never) if never else ''}: **{held * 1e6:g} us**." if held else \
        f"No step scanned down to {scan[-1]['dt'] * 1e6:g} us holds 0.1 % on every cell."
    if never:
        line += " " + "; ".join(f"{lp}: not held down to {scan[-1]['dt'] * 1e6:g} us ({scan[-1]['worst_by_loop'][lp]:.3%} there)" for lp in never) + \
            ", so the ratios below are at equal accuracy on the other loops."
    out.append("\n" + line + "\n")
    ej = res["episodes_j1"]
    out.append(f"### The benchmark's own episodes: the paper's law sampled as on the table, behind the bare delay ({ej['episodes']} randomized episodes of the pure-delay variant)\n")
    out.append(f"J1 against RK4 at 10 us ({ej['j1_reference']:.4f}); the paper law's peak deck acceleration episode by episode.\n")
    out.append("| scheme | J1 | its error | peak error, median | max | mean (signed) |")
    out.append("|---|---|---|---|---|---|")
    for name, r in ej["schemes"].items():
        out.append(f"| {name.replace('isobridge ', '')} | {r['j1']:.4f} | {r['j1_error']:+.3%} | {r['peak_error_median']:.3%} | {r['peak_error_max']:.3%} | {r['peak_error_mean']:+.3%} |")
    out.append("")
    os_ = res.get("opensees")
    out.append("### OpenSees, the passive bridge with the physical spring (the table's records and PGAs; both sides without the displacement restraint, which OpenSees' models lack)\n")
    if os_:
        out.append(f"OpenSees {os_['version']} (openseespy, Python {os_['python']}), Newmark average acceleration, Newton; one bridge at a time.\n")
        out.append("| form | step | worst error | peak z'' (signed errors) | RMS z'' | peak x | bridge-s per CPU s |")
        out.append("|---|---|---|---|---|---|---|")
        lab = {"boucwen": "zeroLength + BoucWen (Wen's model, mu(v) set each step)", "flatslider": "flatSliderBearing, VelDependent friction"}
        for form, rows in os_["forms"].items():
            for r in rows:
                ex = r["signed_extremes"]
                rng = {k: f"{ex[k][0]:+.2%} .. {ex[k][1]:+.2%}" for k in ex}
                out.append(f"| {lab[form]} | {r['dt'] * 1e3:g} ms | {r['worst']:.3%} | {rng['peak_abs_accel']} | {rng['rms_abs_accel']} | {rng['peak_rel_disp']} | {r['bridge_s_per_cpu_s']:,.1f} |")
        b = os_["boucwen_held"]
        out.append("\n" + (f"The Bouc-Wen form's largest step within 0.1 %: {b['dt'] * 1e3:g} ms ({b['worst']:.3%})." if b else
                           "No Bouc-Wen step scanned holds 0.1 % on every cell.") + "\n")
    else:
        out.append(f"Not measured: {res.get('opensees_skipped', 'no Python with openseespy')}.\n")
    c = res["cost"]
    out.append(f"### Cost at N = {c['n']}: bridge-seconds per second (median of {res['repeats']} alternating runs [min-max])\n")
    out.append("| contender | per wall second | per CPU second | over the faster NumPy script at 0.1 ms (wall) |")
    out.append("|---|---|---|---|")
    fmt = lambda r: f"{r['median']:,.0f} [{r['min']:,.0f}-{r['max']:,.0f}]"  # noqa: E731
    hd = c.get("numpy_held_dt")
    for k, r in c["bridge_s_per_s"].items():
        ratio = c["over_numpy"].get(k)
        label = {"numpy": NUMPY, NUMPY_CAREFUL_KEY: NUMPY_CAREFUL,
                 NUMPY_HELD: f"plain NumPy at {hd * 1e6:g} us" if hd else "", NUMPY_HELD_CAREFUL: f"careful NumPy at {hd * 1e6:g} us" if hd else ""}.get(k, k)
        cell = "-" if ratio is None else f"{ratio['median']:.1f}x [{ratio['min']:.1f}-{ratio['max']:.1f}]"
        out.append(f"| {label} | {fmt(r)} | {fmt(c['bridge_s_per_cpu_s'][k])} | {cell} |")
    cp = c["careful_over_plain"]
    out.append(f"\nThe careful NumPy script made {cp['median']:.2f}x [{cp['min']:.2f}-{cp['max']:.2f}] the plain one's rate at 0.1 ms.")
    t = res["threads"]
    out.append(f"\nRaw Rust loop, the exact map at 1 ms, N = {t['n']}: {fmt(t['one_thread'])} bridge-s/s on 1 thread, {fmt(t['two_threads'])} on 2: "
               f"**{t['speedup']['median']:.2f}x** [{t['speedup']['min']:.2f}-{t['speedup']['max']:.2f}].")
    if "two_processes" in t:
        out[-1] += (f" The machine's own ceiling, two one-thread loops at once (one pinned to each core, nothing shared): {fmt(t['two_processes'])}, "
                    f"{t['ceiling']['median']:.2f}x [{t['ceiling']['min']:.2f}-{t['ceiling']['max']:.2f}] the one unpinned thread above; the two threads made "
                    f"{t['of_ceiling']['median']:.1%} [{t['of_ceiling']['min']:.1%}-{t['of_ceiling']['max']:.1%}] of it.")
    out.append("\n![accuracy per cost](accuracy.png)\n" if res.get("plotted") else "")
    out.append("### Targets, at equal accuracy\n")
    worst = worst_of(res, DEFAULT)
    out.append(f"- The map at 0.5 ms (the slow loop's step) within 0.1 % of the converged reference on every cell: worst {worst:.3%}: {'met' if worst <= TOL else 'NOT met'}.")
    ejs = res["episodes_j1"]["schemes"]
    d = ejs[DEFAULT]
    out.append(f"- The map at 0.5 ms on the benchmark's pure-delay episodes within 0.1 %: J1 {d['j1_error']:+.3%} (RK4 at 0.1 ms {ejs[RK4_NAME]['j1_error']:+.3%}), "
               f"the law's peaks {d['peak_error_mean']:+.3%} on average: {'met' if abs(d['j1_error']) <= TOL else 'NOT met'}.")
    if hd is not None:
        x = c["default_over_numpy_held"]
        never = numpy_held(res["numpy_scan"])[1]
        out.append(f"- make_vec at the map's 0.5 ms >= 100x the faster NumPy script at its 0.1 % step ({hd * 1e6:g} us{', on every loop but ' + ', '.join(never) if never else ''}), per wall second: "
                   f"{x['median']:.0f}x [{x['min']:.0f}-{x['max']:.0f}]: {'met' if x['median'] >= 100 else 'NOT met'}.")
    else:
        out.append("- make_vec at the map's 0.5 ms >= 100x the NumPy script at equal accuracy: not judged (no NumPy step scanned held 0.1 %).")
    if os_ and os_["boucwen_held"]:
        b = os_["boucwen_held"]
        x = c["bridge_s_per_cpu_s"][MAKE_VEC_DEFAULT]["median"] / b["bridge_s_per_cpu_s"]
        out.append(f"- make_vec at the map's 0.5 ms >= 1000x OpenSees' Bouc-Wen form at its 0.1 % step ({b['dt'] * 1e3:g} ms), per CPU second: "
                   f"{x:,.0f}x: {'met' if x >= 1000 else 'NOT met'}.")
    elif os_:
        fin = min(os_["forms"]["boucwen"], key=lambda r: r["dt"])
        x = c["bridge_s_per_cpu_s"][MAKE_VEC_DEFAULT]["median"] / fin["bridge_s_per_cpu_s"]
        out.append(f"- make_vec at the map's 0.5 ms >= 1000x OpenSees' Bouc-Wen form at equal accuracy: no OpenSees step scanned holds 0.1 %; at its finest "
                   f"({fin['dt'] * 1e3:g} ms: worst {fin['worst']:.3%}, median {fin['median']:.3%}, where the map's worst is {worst:.3%}) the map runs "
                   f"{x:,.0f}x it per CPU second, a lower bound of the ratio at equal accuracy: {'met' if x >= 1000 else 'NOT met'}.")
    else:
        out.append("- make_vec at the map's 0.5 ms >= 1000x OpenSees' Bouc-Wen form at equal accuracy: not judged (OpenSees not measured).")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one record, one PGA, short windows, N = 64, short timings (for tests)")
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/benchmarks"))
    ap.add_argument("--opensees-python", help="a Python with openseespy (default: $ISOBRIDGE_OPENSEES_PYTHON, else .venv-opensees)")
    ap.add_argument("--update-readme", action="store_true", help="rewrite docs/SPEED.md's section between <!-- accuracy:start --> and <!-- accuracy:end -->")
    args = ap.parse_args()
    ensure_rust_bench()
    quick = args.quick
    seconds, repeats, n = (0.5, 1, 64) if quick else (args.seconds, args.repeats, 1024)
    res: dict[str, Any] = {"machine": machine(), "repeats": repeats, "seconds_per_run": seconds}
    cells = (RECORDS[:1], PGAS[:1], 6.0, 1.0) if quick else (RECORDS, PGAS, None, None)
    res["accuracy"] = accuracy(*cells)
    sc = {"window_s": 2.0, "tail_s": 0.5, "pgas": [1.0]} if quick else NUMPY_SCAN
    res["numpy_scan_cells"] = sc
    res["numpy_scan"] = numpy_scan(RECORDS[:1] if quick else RECORDS, sc["pgas"], sc["window_s"], sc["tail_s"], NUMPY_STEPS[:2] if quick else NUMPY_STEPS)
    from isobridge.suites import suite as load_suite

    res["episodes_j1"] = episodes_j1(load_suite("test")[:4], [0]) if quick else episodes_j1("test", [0, 1, 2, 3, 4])
    py = find_opensees_python(args.opensees_python)
    if py:
        res["opensees"] = opensees(py, res["accuracy"], *cells, OPENSEES_STEPS[:2] if quick else OPENSEES_STEPS, 1e-3 if quick else OPENSEES_FLAT_STEP)
    else:
        res["opensees_skipped"] = "no Python with openseespy (`make bench` makes .venv-opensees when a Python >= 3.12 is on the PATH)"
    res["cost"] = cost(n, seconds, repeats, numpy_held_step(res["numpy_scan"]))
    res["threads"] = threads(n, seconds, repeats)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    plot(res, out / "accuracy.png")
    res["plotted"] = True
    write_benchmark(args.out, "accuracy", "Accuracy per cost: benchmark", res, table(res), "accuracy" if args.update_readme else None)


if __name__ == "__main__":
    main()
