"""Batch evaluation: a controller over a suite of motions x randomization seeds -> a tidy DataFrame.

Episode ``(record r, seed s)`` is drawn exactly as ``SlidingBridge-v1`` draws after
``reset(seed=s, options={"record": r})``: the PGA, friction and delay come from seed ``s``. So every
controller evaluated with the same suite, seeds and env arguments meets the *same* episodes, and
comparisons are paired. Episodes run on the Rust batch engine, in parallel, in waves of ``n_envs``.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import pandas as pd

from .env import DRAW_KEYS
from .episodes import plan as _plan
from .episodes import run as _run

DRAW_COLUMNS = DRAW_KEYS


def evaluate(
    controller: Any,
    suite: str | Sequence[Any] = "train",
    seeds: Sequence[int] = (0,),
    env_kwargs: Mapping[str, Any] | None = None,
    options: Mapping[str, Any] | None = None,
    n_envs: int = 256,
    progress: bool = True,
    name: str | None = None,
    history: bool = False,
    executor: str = "local",
    address: str | None = None,
) -> pd.DataFrame:
    """Run ``controller`` on every record of ``suite`` under every seed; one row per episode.

    ``controller``: a registered name (``isobridge.registry.REGISTRY``: ``"passive"``, ``"predictor"``,
    ``"paper"`` (the law sampled as on the table), ...; its reset options and env arguments apply), a
    trained-model folder, ``"module:attr"`` (see :func:`isobridge.benchmark.load_spec`),
    ``"paper:<Q22>"`` (the paper's law in the physics loop), a callable ``obs (N, d) -> action (N, 1)``,
    or an SB3 model (its deterministic ``predict``).
    ``suite`` is the env's (default ``"train"``, as ``SlidingBridge-v1``'s; the benchmark's episodes
    are ``"test"``). ``env_kwargs`` are ``SlidingBridge-v1`` arguments (ranges, params, ...); ``options``
    fix parts of every episode as in ``reset(options=...)``. Every episode runs to its end (a deck
    that reaches the stroke strikes its stop and goes on), so ``stop_at_stroke=True`` is refused. Columns: ``controller, record_index, seed`` and the
    draw (``record, pga_g, fmax, df, delay_s``), then every episode metric of ``isobridge.simulate``;
    with ``history=True`` also ``history``: each episode's time histories (control rate, SI).

    ``executor="ray"`` shards the episodes over a Ray cluster (``address``; ``None``: a local Ray
    started in-process, or the one this process is already connected to), one CPU per task: see
    :mod:`isobridge.cluster`. The result equals the local run's number for number.
    """
    if executor not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {executor!r}")
    if address is not None and executor != "ray":
        raise ValueError("`address` is the Ray cluster's: give it with executor='ray'")
    if isinstance(controller, str) and controller != "passive" and not controller.startswith("paper:"):
        from .registry import resolve_controller

        c = resolve_controller(controller, params=(env_kwargs or {}).get("params"))
        controller, name = c.controller, name or c.name
        options = {**c.options, **(options or {})}
        env_kwargs = {**c.env_kwargs, **(env_kwargs or {})}
    plan = _plan(controller, suite, seeds, env_kwargs, n_envs, history)  # every argument checked here, before any shard
    if executor == "ray":
        from .cluster import evaluate_sharded

        return evaluate_sharded(controller, suite, seeds, env_kwargs, options, n_envs, progress, name, history, address, len(plan.jobs))
    return _run(plan, options, progress, name, history)


#: Where :func:`evaluate` runs its episodes.
EXECUTORS = ("local", "ray")



def summary(df: pd.DataFrame, baseline: pd.DataFrame | None = None) -> pd.DataFrame:
    """Mean, std, min, median and max of the main metrics per controller, and with ``baseline``
    (e.g. the passive system on the same episodes) the per-episode ratio of peak acceleration."""
    metrics = ["peak_abs_accel_g", "rms_abs_accel_g", "peak_rel_disp_m", "residual_disp_m", "peak_force_over_weight", "saturated_fraction"]
    df = df.copy()
    if baseline is not None:
        key = ["record_index", "seed"]
        b = baseline.set_index(key)["peak_abs_accel_g"]
        df["peak_accel_ratio"] = df.peak_abs_accel_g.to_numpy() / b.loc[list(map(tuple, df[key].to_numpy()))].to_numpy()
        metrics.append("peak_accel_ratio")
    out = df.groupby("controller")[metrics].agg(["mean", "std", "min", "median", "max"])
    out.insert(0, ("episodes", "n"), df.groupby("controller").size())
    return out


__all__ = ["evaluate", "summary", "DRAW_COLUMNS"]
