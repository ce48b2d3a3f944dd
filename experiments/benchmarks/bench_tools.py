"""What the tools around the env cost, measured in one run: rendering, Ray sharding, the zoo's VecEnv.

- **Rendering**: ms per ``rgb_array`` frame late in a long episode, and a 200-step rollout that renders
  every step (what ``RecordVideo`` does), against the env's former matplotlib renderer (kept here).
- **Sharded evaluation**: ``isobridge.evaluate`` of the predictor and a shipped PPO model on the test
  split, locally and with ``executor="ray"`` on a local Ray (started before the clock; its start-up
  is timed on its own). The results are checked equal.
- **The zoo's VecEnv**: SB3 PPO with the shipped ppo.yml settings on what rl-baselines3-zoo builds
  (a ``DummyVecEnv`` of 16 single envs, each with Monitor and ResidualAction) against what
  ``isobridge train`` builds (the Rust batch with ``ResidualActionVecEnv`` and ``VecMonitor``): env
  steps per second, learning included.

    python experiments/benchmarks/bench_tools.py           # about 5 min on 2 cores
Writes experiments/results/benchmarks/tools.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
OUT = os.path.join(ROOT, "experiments", "results", "benchmarks")


def spread(xs: list[float]) -> dict[str, float]:
    return {"median": float(np.median(xs)), "min": float(min(xs)), "max": float(max(xs)), "n": len(xs)}


def matplotlib_frame(env: Any) -> np.ndarray:
    """The env's former renderer (before the Rust renderer), what a user would write with matplotlib: the
    three time histories on a fresh figure each frame."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from isobridge.params import G

    h = env.history()
    fig = Figure(figsize=(6.4, 4.8), dpi=100)
    canvas = FigureCanvasAgg(fig)
    axes = fig.subplots(3, 1, sharex=True)
    if h is not None and len(h["time"]):
        t = h["time"]
        axes[0].plot(t, h["ground_accel"] / G, lw=0.6, label="table")
        axes[0].plot(t, h["abs_accel"] / G, lw=0.8, label="deck")
        axes[0].legend(loc="upper right", fontsize=7)
        axes[1].plot(t, h["rel_disp"] * 1000.0, lw=0.8)
        axes[2].plot(t, h["control_force"] / 1000.0, lw=0.8)
    axes[0].set_ylabel("accel. (g)")
    axes[1].set_ylabel("rel. disp. (mm)")
    axes[2].set_ylabel("force (kN)")
    axes[2].set_xlabel("time (s)")
    fig.tight_layout()
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def bench_render(repeats: int) -> dict[str, Any]:
    import gymnasium as gym

    import isobridge  # noqa: F401
    from isobridge.registry import baseline

    law = baseline("predictor").controller
    env = gym.make("isobridge/SlidingBridge-v1", render_mode="rgb_array", suite="nearfield")
    obs, _ = env.reset(seed=3)
    for _ in range(3000):  # 30 s into the record: the histories are long
        obs, *_ = env.step(np.asarray(law(obs[None]), np.float32).reshape(1))
    per_frame = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(50):
            env.render()
        per_frame.append((time.perf_counter() - t) / 50 * 1000)
    rollout = []
    for _ in range(repeats):
        rec = gym.wrappers.RenderCollection(gym.make("isobridge/SlidingBridge-v1", render_mode="rgb_array", suite="nearfield"))
        obs, _ = rec.reset(seed=3)
        t = time.perf_counter()
        for _ in range(200):
            obs, *_ = rec.step(np.asarray(law(obs[None]), np.float32).reshape(1))
        frames = rec.render()
        rollout.append(time.perf_counter() - t)
        assert len(frames) == 201
    before = []
    for _ in range(repeats):
        env2 = gym.make("isobridge/SlidingBridge-v1", render_mode="rgb_array", suite="nearfield")
        obs, _ = env2.reset(seed=3)
        t = time.perf_counter()
        frames = [matplotlib_frame(env2.unwrapped)]
        for _ in range(200):
            obs, *_ = env2.step(np.asarray(law(obs[None]), np.float32).reshape(1))
            frames.append(matplotlib_frame(env2.unwrapped))
        before.append(time.perf_counter() - t)
    return {"ms_per_frame_at_30s": spread(per_frame), "rollout_200_steps_s": spread(rollout), "matplotlib_rollout_200_steps_s": spread(before)}


def bench_ray(repeats: int) -> dict[str, Any]:
    import pandas as pd

    import isobridge
    from isobridge.cluster import connect

    t = time.perf_counter()
    ray = connect(None)
    start = time.perf_counter() - t
    out: dict[str, Any] = {"ray_start_s": start, "cpus": int(ray.cluster_resources()["CPU"])}
    for name, c in (("predictor", "predictor"), ("ppo/seed0", os.path.join(ROOT, "baselines", "models", "ppo", "seed0"))):
        loc, rem = [], []
        for _ in range(repeats):
            t = time.perf_counter()
            a = isobridge.evaluate(c, suite="test", seeds=range(5), progress=False)
            loc.append(time.perf_counter() - t)
            t = time.perf_counter()
            b = isobridge.evaluate(c, suite="test", seeds=range(5), progress=False, executor="ray")
            rem.append(time.perf_counter() - t)
            pd.testing.assert_frame_equal(a, b, check_exact=True)
        out[name] = {"episodes": len(a), "local_s": spread(loc), "ray_s": spread(rem), "equal": True}
    ray.shutdown()
    return out


def bench_zoo_vecenv(timesteps: int, repeats: int) -> dict[str, Any]:
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    import isobridge  # noqa: F401
    from isobridge.policies import residual_base
    from isobridge.sb3 import ResidualActionVecEnv, make_vec_env
    from isobridge.training import _policy_kwargs, load_hyperparams
    from isobridge.wrappers import ResidualAction

    torch.set_num_threads(1)
    hp = load_hyperparams("ppo")
    algo = {k: v for k, v in hp.items() if k in ("n_steps", "batch_size", "n_epochs", "learning_rate", "gamma", "gae_lambda",
                                                  "clip_range", "ent_coef", "max_grad_norm")}
    algo["policy_kwargs"] = _policy_kwargs(hp["policy_kwargs"])
    env_kwargs = dict(hp["env_kwargs"])
    n = hp["n_envs"]
    from isobridge.registry import residual_spec_of

    spec = residual_spec_of(hp["residual"], "ppo.yml", hp["residual_scale"])

    def zoo() -> Any:
        spec_ = gym.spec("isobridge/SlidingBridge-v1")
        return sb3_make_vec_env(lambda **kw: spec_.make(**kw), n_envs=n, seed=0, env_kwargs=env_kwargs,
                                wrapper_class=lambda e: ResidualAction(e, base=hp["residual"]), vec_env_cls=DummyVecEnv)

    def batch() -> Any:
        return VecMonitor(ResidualActionVecEnv(make_vec_env(n, seed=0, torch_threads=None, **env_kwargs), residual_base(spec), 1.0))

    out: dict[str, Any] = {"timesteps": timesteps, "n_envs": n}
    for name, build in (("zoo DummyVecEnv", zoo), ("isobridge batch", batch)):
        rates = []
        for _ in range(repeats):
            venv = VecNormalize(build(), norm_obs=True, norm_reward=True, gamma=algo["gamma"])
            model = PPO("MlpPolicy", venv, seed=0, device="cpu", verbose=0, **algo)
            t = time.perf_counter()
            model.learn(timesteps)
            rates.append(model.num_timesteps / (time.perf_counter() - t))
        out[name] = spread(rates)
    return out


def markdown(res: dict[str, Any]) -> str:
    r, z = res["render"], res["zoo"]
    lines = ["# The tools around the env, measured (experiments/benchmarks/bench_tools.py)", "",
             f"Machine: {res['machine']}. Median (min-max) of {r['rollout_200_steps_s']['n']} repeats.", "",
             "| what | measured | against |", "|---|---|---|",
             f"| one `rgb_array` frame, 30 s into a record | {r['ms_per_frame_at_30s']['median']:.1f} ms "
             f"({r['ms_per_frame_at_30s']['min']:.1f}-{r['ms_per_frame_at_30s']['max']:.1f}) | 10 ms: the control period (real time) |",
             f"| 200 steps rendering every step (RecordVideo's loop) | {r['rollout_200_steps_s']['median']:.2f} s "
             f"({r['rollout_200_steps_s']['min']:.2f}-{r['rollout_200_steps_s']['max']:.2f}) | the former matplotlib renderer: "
             f"{r['matplotlib_rollout_200_steps_s']['median']:.1f} s ({r['matplotlib_rollout_200_steps_s']['min']:.1f}-"
             f"{r['matplotlib_rollout_200_steps_s']['max']:.1f}), {r['matplotlib_rollout_200_steps_s']['median'] / r['rollout_200_steps_s']['median']:.0f}x |"]
    if "ray" in res:
        g = res["ray"]
        lines.append(f"| Ray start-up (local, {g['cpus']} CPUs) | {g['ray_start_s']:.1f} s | once per process |")
        for name in ("predictor", "ppo/seed0"):
            e = g[name]
            lines.append(f"| evaluate {name}, test split x 5 seeds ({e['episodes']} episodes), executor='ray' | "
                         f"{e['ray_s']['median']:.1f} s ({e['ray_s']['min']:.1f}-{e['ray_s']['max']:.1f}), equal numbers | "
                         f"local: {e['local_s']['median']:.1f} s ({e['local_s']['min']:.1f}-{e['local_s']['max']:.1f}) |")
    a, b = z["zoo DummyVecEnv"], z["isobridge batch"]
    lines.append(f"| SB3 PPO (ppo.yml, {z['n_envs']} envs, {z['timesteps']:,} steps) on the zoo's DummyVecEnv | "
                 f"{a['median']:,.0f} steps/s ({a['min']:,.0f}-{a['max']:,.0f}) | on isobridge's batch: {b['median']:,.0f} steps/s "
                 f"({b['min']:,.0f}-{b['max']:,.0f}), {b['median'] / a['median']:.2f}x |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--timesteps", type=int, default=3 * 8192)
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--out", default=OUT)
    args = ap.parse_args(argv)
    import platform

    res: dict[str, Any] = {"machine": f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"}
    res["render"] = bench_render(args.repeats)
    if not args.no_ray:
        res["ray"] = bench_ray(args.repeats)
    res["zoo"] = bench_zoo_vecenv(args.timesteps, args.repeats)
    os.makedirs(args.out, exist_ok=True)
    with open(os.path.join(args.out, "tools.json"), "w") as f:
        json.dump(res, f, indent=1)
    text = markdown(res)
    with open(os.path.join(args.out, "tools.md"), "w") as f:
        f.write(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
