"""Batch evaluation: a controller over a suite of motions x randomization seeds -> a tidy DataFrame.

Episode ``(record r, seed s)`` is drawn exactly as ``SlidingBridge-v0`` draws after
``reset(seed=s, options={"record": r})``: the PGA, friction and delay come from seed ``s``. So every
controller evaluated with the same suite, seeds and env arguments meets the *same* episodes, and
comparisons are paired. Episodes run on the Rust batch engine, in parallel, in waves of ``n_envs``.
"""

from __future__ import annotations

import json
import sys
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np
import pandas as pd

from . import _core
from .controllers import controller_failed
from .env import DRAW_KEYS, SlidingBridgeEnv
from .simulate import summarize

DRAW_COLUMNS = DRAW_KEYS


def _policy(controller: Any) -> tuple[str, Callable[[np.ndarray], np.ndarray] | None, float]:
    """(name, obs -> action or None for zero command, in-loop Q22)."""
    if isinstance(controller, str):
        if controller == "passive":
            return "passive", None, 0.0
        if controller.startswith("paper:"):
            q = controller.partition(":")[2]
            try:
                return controller, None, float(q)
            except ValueError:
                raise ValueError(f"controller {controller!r}: expected paper:<Q22>") from None
        raise ValueError(f"controller must be a registered name, a model folder, module:attr, 'paper:<Q22>' (in the loop), "
                         f"a callable obs -> action or an object with predict(); got {controller!r}")
    if hasattr(controller, "predict"):
        return type(controller).__name__, _Predict(controller), 0.0
    if callable(controller):
        return getattr(controller, "__name__", type(controller).__name__), controller, 0.0
    raise ValueError(f"controller {controller!r} is neither a name, a callable nor a model with predict()")


class _Predict:
    """A gym-style ``predict`` as an ``obs -> action`` policy over a wave of episodes: a recurrent
    policy's state is carried from step to step (``episode_start`` True on each episode's first step)
    and begins anew with each wave (:meth:`start`). A stable-baselines3 model is given its
    observation normalization when its ``VecNormalize`` is attached; without one it is scored on raw
    observations, with a warning (a model trained under VecNormalize would be silently mis-scored)."""

    def __init__(self, obj: Any):
        import inspect
        import warnings

        self.obj = obj
        try:
            params = inspect.signature(obj.predict).parameters
        except (TypeError, ValueError):
            params = {}
        kw_any = any(p.kind == p.VAR_KEYWORD for p in params.values())
        self.takes_state = kw_any or "state" in params
        self.takes_deterministic = kw_any or "deterministic" in params
        self.normalizer = None
        if hasattr(obj, "get_vec_normalize_env") and hasattr(obj, "policy"):  # a stable-baselines3 algorithm
            self.normalizer = obj.get_vec_normalize_env()
            if self.normalizer is None:
                warnings.warn(f"{type(obj).__name__} model without VecNormalize statistics: scored on raw observations. If it was trained "
                              "under VecNormalize, give its folder (isobridge.policies.load_model) or attach them (model.set_env(vecnormalize)).",
                              UserWarning, stacklevel=3)
        self.state: Any = None
        self.episode_start: np.ndarray | None = None

    def start(self, n: int) -> None:
        self.state, self.episode_start = None, np.ones(n, dtype=bool)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.episode_start is None or self.episode_start.shape[0] != len(obs):
            self.start(len(obs))
        o = obs if self.normalizer is None else np.asarray(self.normalizer.normalize_obs(obs), dtype=np.float32)
        kw: dict[str, Any] = {"deterministic": True} if self.takes_deterministic else {}
        if self.takes_state:
            kw.update(state=self.state, episode_start=self.episode_start)
        out = self.obj.predict(o, **kw)
        action, self.state = (out[0], out[1]) if isinstance(out, tuple) else (out, None)
        self.episode_start[:] = False  # type: ignore[index]
        return np.asarray(action)


def _ours(policy: Any) -> bool:
    """Whether ``policy`` is isobridge's own code (a classical law, a loaded model), whose errors are
    about its input; anything else is a user's controller, whose errors are its own."""
    obj = policy.obj if isinstance(policy, _Predict) else policy
    return type(obj).__module__.split(".")[0] == "isobridge" or getattr(obj, "__module__", "").split(".")[0] == "isobridge"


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
    ``suite`` is the env's (default ``"train"``, as ``SlidingBridge-v0``'s; the benchmark's episodes
    are ``"test"``). ``env_kwargs`` are ``SlidingBridge-v0`` arguments (ranges, params, ...); ``options``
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


def all_jobs(n_records: int, seeds: Sequence[int]) -> list[tuple[int, int]]:
    """The episodes of :func:`evaluate`, in its order: every record under every seed."""
    return [(r, int(s)) for r in range(n_records) for s in seeds]


class _Plan(NamedTuple):
    """What :func:`_run` steps: the controller as a policy, the env that draws the episodes, the
    episodes (:func:`all_jobs`) and the width of the waves they are stepped in."""

    ctrl_name: str
    policy: Callable[[np.ndarray], np.ndarray] | None
    template: SlidingBridgeEnv
    jobs: list[tuple[int, int]]
    width: int


def _plan(controller: Any, suite: str | Sequence[Any], seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None,
          n_envs: int, history: bool) -> _Plan:
    """The evaluation of a resolved controller, its arguments checked."""
    ctrl_name, policy, q22 = _policy(controller)
    kwargs = dict(env_kwargs or {})
    if "suite" in kwargs:
        raise ValueError("give the suite as evaluate()'s `suite` argument, not in env_kwargs")
    if kwargs.get("stop_at_stroke"):
        raise ValueError("evaluate() runs every episode to its end (the deck strikes its stop at the stroke and goes on, paying for it): "
                         "`stop_at_stroke=True` is for training only")
    if "inloop_q22" in kwargs and q22:
        raise ValueError("give the in-loop Q22 either through the controller name or env_kwargs['inloop_q22'], not both")
    if q22:
        kwargs["inloop_q22"] = q22
    if history:
        kwargs["record_history"] = True
    template = SlidingBridgeEnv(suite=suite, **kwargs)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty")
    if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
        raise ValueError(f"n_envs must be a whole number >= 1, got {n_envs!r}")
    jobs = all_jobs(len(template.motions), seeds)
    return _Plan(ctrl_name, policy, template, jobs, min(n_envs, len(jobs)))


def _run(plan: _Plan, options: Mapping[str, Any] | None, progress: bool, name: str | None, history: bool,
         active: Sequence[int] | None = None) -> pd.DataFrame:
    """The episodes of ``plan``, or only those in ``active`` (indices into its jobs) in the waves the
    whole run would step: an active row meets the same batch, at the same place, as in the whole run
    (the other rows of its wave are parked), so a policy whose numbers depend on the batch's shape
    (PyTorch's do, in the last bits) gives the same actions."""
    ctrl_name, policy, template, jobs, width = plan
    run = np.ones(len(jobs), dtype=bool)
    if active is not None:
        run[:] = False
        run[list(active)] = True
    d = template.observation_space.shape[0]
    batch = _core.Batch(width, d)
    obs = np.zeros((width, d), dtype=np.float32)
    rew = np.zeros(width)
    flags = np.zeros((4, width), dtype=bool)
    term, trunc = flags[0], flags[1]
    signals = np.zeros((width, _core.N_SIGNALS))
    rows: list[dict[str, Any]] = []
    bar = _progress(int(run.sum()), progress, ctrl_name)
    threads = _one_torch_thread()
    try:
        for start in range(0, len(jobs), width):
            wave = jobs[start:start + width]
            n = len(wave)
            if not run[start:start + n].any():
                continue
            draws = []
            for i, (r, s) in enumerate(wave):
                template.reset_rng(s)
                spec = template.draw_episode({**(options or {}), "record": r})
                batch.set(i, *template.episode_args(spec))
                draws.append(template.episode_info(spec))
            for i in range(n, width):  # a short last wave: park the spare rows on a copy of row 0
                batch.set(i, *template.episode_args(spec))
            done = np.zeros(width, dtype=bool)
            done[n:] = True
            done[:n] = ~run[start:start + n]  # parked: another shard's episodes
            batch.observe(obs)
            if isinstance(policy, _Predict):
                policy.start(width)
            actions = np.zeros(width)
            while not done.all():
                if policy is not None:
                    try:
                        raw = policy(obs)
                    except (Exception, SystemExit) as e:
                        if _ours(policy):
                            raise
                        raise controller_failed(name or ctrl_name, e) from e  # the controller's own code: not bad input to isobridge
                    a = np.asarray(raw, dtype=np.float64).reshape(-1)
                    if a.size != width:
                        raise ValueError(f"controller returned {a.size} actions for {width} observations")
                    actions[:] = np.where(done, 0.0, a)
                    if not np.isfinite(actions).all():
                        raise ValueError("controller returned a non-finite action")
                batch.step(actions, done, obs, rew, flags, signals)
                ended = (term | trunc) & ~done
                for i in np.flatnonzero(ended):
                    r, s = wave[i]
                    m = summarize(json.loads(batch.metrics_json(int(i))))
                    row = {"controller": name or ctrl_name, "record_index": r, "seed": s, **draws[i], **m}
                    if history:
                        row["history"] = batch.history(int(i))
                    rows.append(row)
                    bar.update(1)
                done |= ended
    finally:
        bar.close()
        if threads is not None:
            sys.modules["torch"].set_num_threads(threads)
    return pd.DataFrame(rows).sort_values(["record_index", "seed"], kind="stable").reset_index(drop=True)


def _one_torch_thread() -> int | None:
    """Put PyTorch (if a policy brought it in) on one thread for an evaluation; returns the count to
    restore. One thread is faster here (6.0-6.2 s against 7.8-9.6 s for a PPO model on the test
    split, 2 cores), leaves the cores to the batch engine, and makes a policy's numbers independent
    of the machine's core count (PyTorch's last bits depend on how its threads split a batch), so a
    sharded evaluation (isobridge.cluster) reproduces the local one exactly."""
    torch = sys.modules.get("torch")
    if torch is None:
        return None
    n = torch.get_num_threads()
    if n != 1:
        torch.set_num_threads(1)
    return n


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, enabled: bool, desc: str) -> Any:
    if not enabled or total < 2:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"evaluate {desc}", unit="episode", mininterval=0.5)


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
