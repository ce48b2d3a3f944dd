"""Vectorized-rollout benchmark: everything measured in one run, on this machine, printed as JSON.

- env-steps/s of ``gymnasium.make_vec("isobridge/SlidingBridge-v1", num_envs=N)`` at the default
  configuration (FEMA P695 far-field, randomized PGA, friction and delay), N in {1, 16, 256, 1024, 4096};
- against, at the same N and the same fixed configuration (records, PGA 0.4 g, default parameters):
  (a) the pure-NumPy vectorized reference ``isobridge.reference.NumpyBridgeBatch`` (RK4 at 0.1 ms: it
      has no exact Wen map; it and the default are both within 0.1 % of the converged reference,
      ``bench_accuracy.py``),
  (b) gymnasium's ``SyncVectorEnv`` over the single env,
  (c) the raw Rust batch loop with no Python in it (``env/examples/bench_batch.rs``);
- scaling of the raw loop from 1 to 2 threads; memory per environment;
  (ratios between two timings come from runs made alternately, pair by pair, so that the load of this
  shared machine drifting between runs hits both sides)
- stable-baselines3 PPO at 16 envs (the default, the exact Wen map at 0.5 ms, and the map at 1 and 2 ms): the share of its
  wall time spent inside the env's reset and step, timed within each run (judged against the 5 %
  target), and its frames/s on our VecEnv against a zero-cost VecEnv with the same spaces.

Each rate is the median of ``--repeats`` timed runs (min and max reported too). Writes
``experiments/results/benchmarks/bench_vector.{json,md}``; ``--update-readme`` also rewrites the
README's benchmark section from the markdown. Usage:
    python experiments/benchmarks/bench_vector.py [--quick] [--update-readme]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import GM, ROOT, write_benchmark  # noqa: E402
from isobridge.params import actuator_fields  # noqa: E402
RECORDS = ["RSN1111_KOBE_NIS000.AT2", "RSN752_LOMAP_CAP000.AT2", "RSN767_LOMAP_G03000.AT2", "RSN1244_CHICHI_CHY101-N.AT2"]
#: The Cargo profile the Rust examples are built with: `dist`, the extension's own (fat LTO, one
#: codegen unit), so that the raw loops are timed as the extension is built; the tests set
#: ISOBRIDGE_CARGO_PROFILE=release to reuse their own build (they time nothing).
PROFILE = os.environ.get("ISOBRIDGE_CARGO_PROFILE", "dist")
EXAMPLES = ROOT / "target" / PROFILE / "examples"
RUST_BENCH = EXAMPLES / "bench_batch"
#: The exact Wen map at 1 ms and 2 ms on the slow-loop actuator (see bench_accuracy.py): the default
#: `table` actuator's 100 Hz loop allows no step above 0.25 ms.
EXACT_MAP_1MS = {**actuator_fields("slow-loop"), "wen_map": 1.0, "physics_dt_s": 1e-3}
EXACT_MAP_2MS = {**actuator_fields("slow-loop"), "wen_map": 1.0, "physics_dt_s": 2e-3}


def ensure_examples(*names: str) -> None:
    """Build the Rust examples ``names`` (``env/examples``) from the current sources into
    ``EXAMPLES``: cargo does nothing when they are up to date, and a binary left from older sources
    would time old code. The binding crate joins the build (it has none of these examples) so that the
    dependencies get the features they get in the extension's build, and its core library is reused."""
    subprocess.run(["cargo", "build", "--profile", PROFILE, "-q", "-p", "isobridge-env", "-p", "isobridge-python",
                    *[a for n in names for a in ("--example", n)]], cwd=ROOT, check=True)


def ensure_rust_bench() -> None:
    """Build the raw Rust loop (``env/examples/bench_batch``, ``RUST_BENCH``)."""
    ensure_examples("bench_batch")


def timed(run: Callable[[], float], seconds: float) -> tuple[float, float]:
    """What ``run`` does (it does some work and returns how much) per wall second and per CPU
    second (the process's, every thread), over at least ``seconds``."""
    done, t0, c0 = 0.0, time.perf_counter(), time.process_time()
    while True:
        done += run()
        el = time.perf_counter() - t0
        if el >= seconds:
            return done / el, done / (time.process_time() - c0)


def once(run: Callable[[], int], seconds: float) -> float:
    """env-steps/s of ``run`` (which does some steps and returns how many env-steps it did) over
    at least ``seconds``."""
    return timed(run, seconds)[0]


def spread(xs: list[float]) -> dict[str, float]:
    return {"median": statistics.median(xs), "min": min(xs), "max": max(xs)}


def rate(run: Callable[[], int], seconds: float, repeats: int) -> dict[str, float]:
    """Median and range of ``repeats`` timed runs, after a warm-up."""
    run()
    return spread([once(run, seconds) for _ in range(repeats)])


def machine() -> dict[str, Any]:
    cpu = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import gymnasium

    return {"cpu": cpu, "logical_cores": os.cpu_count(), "python": platform.python_version(), "numpy": np.__version__,
            "gymnasium": gymnasium.__version__, "os": platform.platform()}


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def fixed_kwargs(motions: list[Any]) -> dict[str, Any]:
    from isobridge.env import NO_RANDOMIZATION

    return dict(suite=motions, pga_g=0.4, **NO_RANDOMIZATION)


def make_vec_stepper(n: int, **kw: Any) -> Callable[[], int]:
    import gymnasium as gym

    v = gym.make_vec("isobridge/SlidingBridge-v1", num_envs=n, **kw)
    v.reset(seed=0)
    a = np.zeros((n, 1), np.float32)

    def run() -> int:
        v.step(a)
        return n

    run()
    return run


def bench_make_vec(n: int, seconds: float, repeats: int, **kw: Any) -> dict[str, float]:
    return rate(make_vec_stepper(n, **kw), seconds, repeats)


def bench_overhead(n: int, motions: list[Any], seconds: float, repeats: int) -> tuple[dict[str, float], dict[str, float], dict[str, float]]:
    """make_vec (fixed config) and the raw Rust loop, timed alternately so that drifts in machine load
    hit both; returns their rates and the per-pair overhead 1 - make_vec / raw."""
    run = make_vec_stepper(n, **fixed_kwargs(motions))
    mv, ru, over = [], [], []
    for _ in range(repeats):
        mv.append(once(run, seconds))
        ru.append(rust_once(n, seconds))
        over.append(1 - mv[-1] / ru[-1])
    return spread(mv), spread(ru), spread(over)


def bench_numpy(n: int, motions: list[Any], seconds: float, repeats: int) -> dict[str, float]:
    from isobridge import make_params
    from isobridge.params import RK4
    from isobridge.reference import NumpyBridgeBatch

    ms = [motions[i % len(motions)] for i in range(n)]
    b = NumpyBridgeBatch([make_params(RK4)] * n, ms, 0.0, n_pending=6)
    a = np.zeros(n)

    def run() -> int:
        b.step(a)
        return n

    return rate(run, seconds, repeats)


def bench_sync(n: int, motions: list[Any], seconds: float, repeats: int) -> dict[str, float]:
    import gymnasium as gym

    v = gym.make_vec("isobridge/SlidingBridge-v1", num_envs=n, vectorization_mode="sync", **fixed_kwargs(motions))
    v.reset(seed=0)
    a = np.zeros((n, 1), np.float32)

    def run() -> int:
        v.step(a)
        return n

    return rate(run, seconds, repeats)


def rust_once(n: int, seconds: float, threads: int | None = None) -> float:
    env = dict(os.environ)
    if threads is not None:
        env["RAYON_NUM_THREADS"] = str(threads)
    # --same-rows: every row at PGA 0.4 g, the fixed configuration make_vec is compared with here.
    r = subprocess.run([str(RUST_BENCH), str(n), str(seconds), "--same-rows", *[str(GM / f) for f in RECORDS]], capture_output=True, text=True, env=env, check=True)
    return float(json.loads(r.stdout)["env_steps_per_s"])


def bench_scaling(n: int, seconds: float, repeats: int) -> dict[str, Any]:
    """The raw loop on 1 and 2 threads, alternately; the speed-up is the median of per-pair ratios."""
    one, two = [], []
    for _ in range(repeats):
        one.append(rust_once(n, seconds, threads=1))
        two.append(rust_once(n, seconds, threads=2))
    ratios = [b / a for a, b in zip(one, two)]
    return {"n": n, "one_thread": spread(one), "two_threads": spread(two), "speedup": statistics.median(ratios), "speedup_range": spread(ratios)}


def memory_per_env(motions: list[Any], large: int | None = None) -> dict[str, float]:
    """Resident memory added per environment, from a vector env of 16 to one of 4096 (fresh process),
    and the first reset's time per environment; with ``large``, also a vector env of that many rows
    (its memory and reset time), in a process of its own."""
    code = (
        "import sys, json, time, numpy as np, gymnasium as gym, isobridge\n"
        "sys.path.insert(0, %r)\n"
        "import bench_vector as b\n"
        "ms = [isobridge.read_at2(b.GM / f).scaled_to_pga(0.4) for f in b.RECORDS]\n"
        "out = {}\n"
        "for n in [int(a) for a in sys.argv[1:]]:\n"
        "    before = b.rss_mb()\n"
        "    v = gym.make_vec('isobridge/SlidingBridge-v1', num_envs=n, **b.fixed_kwargs(ms))\n"
        "    t = time.perf_counter(); v.reset(seed=0); t = time.perf_counter() - t\n"
        "    v.step(np.zeros((n, 1), np.float32))\n"
        "    out[n] = [b.rss_mb() - before, t]\n"
        "    del v\n"
        "print(json.dumps(out))\n" % str(Path(__file__).parent)
    )

    def run(*ns: int) -> dict[int, list[float]]:
        r = subprocess.run([sys.executable, "-c", code, *map(str, ns)], capture_output=True, text=True, check=True)
        return {int(k): v for k, v in json.loads(r.stdout).items()}

    d = run(16, 4096)
    out = {"kib_per_env": (d[4096][0] - d[16][0]) * 1024 / (4096 - 16), "mb_at_16": d[16][0], "mb_at_4096": d[4096][0],
           "reset_us_per_env_4096": d[4096][1] / 4096 * 1e6}
    if large:
        big = run(large)[large]
        out.update({"large_n": large, "mb_at_large": big[0], "reset_s_large": big[1]})
    return out


def bench_ppo(timesteps: int, n_envs: int, repeats: int, params: dict[str, float] | None = None) -> dict[str, Any]:
    """SB3 PPO's frames/s on our VecEnv (with ``params``, e.g. the exact Wen map) against a zero-cost
    VecEnv with the same spaces, alternately."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

    from isobridge.sb3 import make_vec_env

    class ZeroCostVecEnv(VecEnv):
        """Same spaces, no physics: zeros, episodes of 500 steps."""

        def __init__(self, n: int, obs_space: Any, act_space: Any):
            super().__init__(n, obs_space, act_space)
            self.t = 0

        def reset(self) -> np.ndarray:
            return np.zeros((self.num_envs, *self.observation_space.shape), np.float32)

        def step_async(self, actions: np.ndarray) -> None:
            pass

        def step_wait(self) -> Any:
            self.t += 1
            done = self.t % 500 == 0
            obs = np.zeros((self.num_envs, *self.observation_space.shape), np.float32)
            infos = [{"terminal_observation": obs[i], "TimeLimit.truncated": True} if done else {} for i in range(self.num_envs)]
            return obs, np.zeros(self.num_envs, np.float32), np.full(self.num_envs, done), infos

        def close(self) -> None:
            pass

        def get_attr(self, name: str, indices: Any = None) -> list[Any]:
            return [None] * self.num_envs

        def set_attr(self, name: str, value: Any, indices: Any = None) -> None:
            pass

        def env_method(self, name: str, *args: Any, indices: Any = None, **kw: Any) -> list[Any]:
            return [None] * self.num_envs

        def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
            return [False] * self.num_envs

    class TimedVecEnv(VecEnvWrapper):
        """Passes everything through and sums the wall time spent inside the env's reset and step."""

        def __init__(self, venv: VecEnv):
            super().__init__(venv)
            self.seconds = 0.0

        def reset(self) -> Any:
            t0 = time.perf_counter()
            out = self.venv.reset()
            self.seconds += time.perf_counter() - t0
            return out

        def step_async(self, actions: np.ndarray) -> None:
            t0 = time.perf_counter()
            self.venv.step_async(actions)
            self.seconds += time.perf_counter() - t0

        def step_wait(self) -> Any:
            t0 = time.perf_counter()
            out = self.venv.step_wait()
            self.seconds += time.perf_counter() - t0
            return out

    ours = TimedVecEnv(make_vec_env(n_envs, seed=0, params=params))
    zero = ZeroCostVecEnv(n_envs, ours.observation_space, ours.action_space)
    models = {name: PPO("MlpPolicy", venv, n_steps=256, batch_size=256, n_epochs=4, device="cpu", seed=0, verbose=0)
              for name, venv in (("isobridge", ours), ("zero_cost", zero))}
    for m in models.values():
        m.learn(n_envs * 256)  # warm-up: one rollout + update
    fps: dict[str, list[float]] = {name: [] for name in models}
    inside: list[float] = []
    for _ in range(repeats):  # alternate, so load drifts hit both
        for name, m in models.items():
            ours.seconds = 0.0
            t0 = time.perf_counter()
            m.learn(timesteps, reset_num_timesteps=False)
            wall = time.perf_counter() - t0
            fps[name].append(timesteps / wall)
            if name == "isobridge":
                inside.append(ours.seconds / wall)
    costs = [1 - a / b for a, b in zip(fps["isobridge"], fps["zero_cost"])]
    # Two readings of the env's share. ``env_time_fraction``: the share of PPO's wall time spent inside
    # the env's reset and step, timed within each run (a ratio of one run's own times, so the load of a
    # shared machine largely cancels). ``env_cost_fraction``: 1 - frames/s against a zero-cost VecEnv,
    # alternately; it also counts what the env costs PPO's own work (caches it leaves cold), but as the
    # difference of two noisy runs its per-pair spread is wide (one run read -12.9 % to 32.3 %).
    return {"timesteps": timesteps, "n_envs": n_envs, "repeats": repeats, "isobridge_fps": statistics.median(fps["isobridge"]),
            "zero_cost_fps": statistics.median(fps["zero_cost"]), "env_cost_fraction": statistics.median(costs), "env_cost_range": spread(costs),
            "env_time_fraction": statistics.median(inside), "env_time_range": spread(inside)}


def table(res: dict[str, Any]) -> str:
    from isobridge.params import DEFAULT_ACTUATOR, RK4, make_params

    m = res["machine"]
    p = make_params()
    dt = p["control_dt_s"]
    sub, rk = round(dt / p["physics_dt_s"]), round(dt / RK4["physics_dt_s"])
    lines = [
        "Measured by `python experiments/benchmarks/bench_vector.py` on: "
        f"{m['cpu']}, {m['logical_cores']} logical cores, Python {m['python']}, NumPy {m['numpy']}, gymnasium {m['gymnasium']}. "
        f"Env-steps/s of the default actuator (`{DEFAULT_ACTUATOR}`: one step = {dt * 1e3:g} ms of simulated time = {sub} steps of the exact "
        f"Wen map per env; the NumPy reference: {rk} RK4 steps), median of {res['repeats']} runs [min-max].\n",
        "| N | make_vec (default config) | make_vec (fixed config) | raw Rust loop | NumPy reference | SyncVectorEnv | make_vec / NumPy | Python overhead vs raw Rust (per pair) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    fmt = lambda r: f"{r['median']:,.0f} [{r['min']:,.0f}-{r['max']:,.0f}]" if r else "-"  # noqa: E731
    for row in res["rows"]:
        ratio = row["make_vec_fixed"]["median"] / row["numpy"]["median"]
        o = row["overhead"]
        lines.append(f"| {row['n']} | {fmt(row['make_vec'])} | {fmt(row['make_vec_fixed'])} | {fmt(row['rust'])} | {fmt(row['numpy'])} | "
                     f"{fmt(row.get('sync'))} | {ratio:.1f}x | {o['median']:.1%} [{o['min']:.1%} to {o['max']:.1%}] |")
    s = res["scaling"]
    lines.append(f"\nRaw Rust loop at N = {s['n']}: {s['one_thread']['median']:,.0f} env-steps/s on 1 thread, "
                 f"{s['two_threads']['median']:,.0f} on 2: **{s['speedup']:.2f}x** (per-pair range "
                 f"{s['speedup_range']['min']:.2f}-{s['speedup_range']['max']:.2f}).")
    mem = res["memory"]
    lines.append(f"Memory: {mem['kib_per_env']:.1f} KiB per environment (resident, 16 -> 4096 envs; the rows share their records); "
                 f"the first reset takes {mem['reset_us_per_env_4096']:.0f} us per environment at N = 4096"
                 + (f", and {mem['large_n']:,} environments take {mem['mb_at_large']:,.0f} MB and a {mem['reset_s_large']:.1f} s reset." if mem.get("large_n") else "."))
    if res.get("ppo"):
        p = res["ppo"]
        lines.append(f"SB3 PPO (MlpPolicy, {p['n_envs']} envs, {p['timesteps']} steps): {p['isobridge_fps']:,.0f} frames/s on our VecEnv, "
                     f"{p['zero_cost_fps']:,.0f} on a zero-cost VecEnv (medians of {p['repeats']} alternating runs): the env costs PPO "
                     f"{p['env_cost_fraction']:.1%} of its frames/s (per-pair range {p['env_cost_range']['min']:.1%} to {p['env_cost_range']['max']:.1%}); "
                     f"timed inside each run, the env's reset and step take **{p['env_time_fraction']:.1%}** of PPO's wall time "
                     f"[{p['env_time_range']['min']:.1%}-{p['env_time_range']['max']:.1%}].")
    for key, over in (("ppo_exact_map", EXACT_MAP_1MS), ("ppo_exact_map_2ms", EXACT_MAP_2MS)):
        if res.get(key):
            p = res[key]
            lines.append(f"On the `slow-loop` actuator (its 10 ms computer) with the exact Wen map at {over['physics_dt_s'] * 1e3:g} ms "
                         f"(`actuator=\"slow-loop\", params={{'physics_dt_s': {over['physics_dt_s']:g}}}`): {p['isobridge_fps']:,.0f} frames/s against {p['zero_cost_fps']:,.0f}, "
                         f"the env's cost {p['env_cost_fraction']:.1%} (per-pair range {p['env_cost_range']['min']:.1%} to {p['env_cost_range']['max']:.1%}), "
                         f"its time inside the runs **{p['env_time_fraction']:.1%}** [{p['env_time_range']['min']:.1%}-{p['env_time_range']['max']:.1%}].")
    lines.append("\nTargets: >= 30x NumPy at N = 1024; Python overhead <= 10 % of raw Rust for N >= 256; "
                 ">= 1.8x from 1 to 2 threads; env <= 5 % of PPO's frame time (judged on its time inside the runs); <= 8 KiB per environment; the env <= 5 % of PPO's frame time at 16 envs.")
    t = res["targets"]
    lines.append("Met: " + ", ".join(f"{k} {'yes' if v['met'] else 'NO'} ({v['value']})" for k, v in t.items()) + ".")
    return "\n".join(lines) + "\n"


def targets(res: dict[str, Any]) -> dict[str, Any]:
    by_n = {r["n"]: r for r in res["rows"]}
    t: dict[str, Any] = {}
    if 1024 in by_n:
        x = by_n[1024]["make_vec_fixed"]["median"] / by_n[1024]["numpy"]["median"]
        t["numpy_ratio_1024"] = {"value": f"{x:.1f}x", "met": x >= 30}
    over = [r["overhead"]["median"] for r in res["rows"] if r["n"] >= 256]
    if over:
        t["python_overhead"] = {"value": f"max {max(over):.1%}", "met": max(over) <= 0.10}
    sp = res["scaling"]["speedup"]
    t["thread_scaling"] = {"value": f"{sp:.2f}x", "met": sp >= 1.8}
    kib = res["memory"]["kib_per_env"]
    t["memory_per_env"] = {"value": f"{kib:.1f} KiB", "met": kib <= 8.0}
    # Judged on the env's time inside PPO's runs (both readings are in the table; see bench_ppo).
    for key, name in (("ppo", "ppo_env_share"), ("ppo_exact_map", "ppo_env_share_exact_map"), ("ppo_exact_map_2ms", "ppo_env_share_exact_map_2ms")):
        if res.get(key):
            c = res[key]["env_time_fraction"]
            t[name] = {"value": f"{c:.1%} (against a zero-cost VecEnv {res[key]['env_cost_fraction']:.1%})", "met": c <= 0.05}
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small N, short timings, no PPO (for tests)")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/benchmarks"))
    ap.add_argument("--update-readme", action="store_true")
    args = ap.parse_args()
    import isobridge

    ensure_rust_bench()
    seconds, repeats = (0.3, 1) if args.quick else (args.seconds, args.repeats)
    ns = [1, 16] if args.quick else [1, 16, 256, 1024, 4096]
    motions = [isobridge.read_at2(GM / f).scaled_to_pga(0.4) for f in RECORDS]
    res: dict[str, Any] = {"machine": machine(), "repeats": repeats, "seconds_per_run": seconds, "rows": []}
    for n in ns:
        row: dict[str, Any] = {"n": n}
        row["make_vec"] = bench_make_vec(n, seconds, repeats)
        row["make_vec_fixed"], row["rust"], row["overhead"] = bench_overhead(n, motions, seconds, repeats)
        row["numpy"] = bench_numpy(n, motions, seconds if n <= 1024 else 2 * seconds, repeats)
        if n <= 1024:
            row["sync"] = bench_sync(n, motions, seconds, repeats)
        res["rows"].append(row)
        print(json.dumps(row), file=sys.stderr)
    n_scale = 16 if args.quick else 1024
    res["scaling"] = bench_scaling(n_scale, seconds, repeats)
    res["memory"] = memory_per_env(motions, large=None if args.quick else 100_000)
    res["ppo"] = None if args.quick else bench_ppo(timesteps=16 * 256 * 4, n_envs=16, repeats=repeats)
    res["ppo_exact_map"] = None if args.quick else bench_ppo(timesteps=16 * 256 * 4, n_envs=16, repeats=repeats, params=EXACT_MAP_1MS)
    res["ppo_exact_map_2ms"] = None if args.quick else bench_ppo(timesteps=16 * 256 * 4, n_envs=16, repeats=repeats, params=EXACT_MAP_2MS)
    res["targets"] = targets(res)
    write_benchmark(args.out, "bench_vector", "Vectorized rollouts: benchmark", res, table(res), "bench" if args.update_readme else None)


if __name__ == "__main__":
    main()
