"""Episodes of a resolved controller, stepped in waves on the Rust batch engine: the plan (which
episodes, in which order, how wide a wave) and the run of all of them, or of a shard's rows only.
:func:`isobridge.evaluate` runs a plan here in this process; :mod:`isobridge.cluster` runs its
shards as Ray tasks, each with the same waves.
"""

from __future__ import annotations

import json
import sys
from typing import Any, Callable, Mapping, NamedTuple, Sequence

import numpy as np
import pandas as pd

import isobridge._core as _core

from .controllers import controller_failed
from .env import SlidingBridgeEnv
from .simulate import summarize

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


def all_jobs(n_records: int, seeds: Sequence[int]) -> list[tuple[int, int]]:
    """The episodes of :func:`evaluate`, in its order: every record under every seed."""
    return [(r, int(s)) for r in range(n_records) for s in seeds]


class Plan(NamedTuple):
    """What :func:`run` steps: the controller as a policy, the env that draws the episodes, the
    episodes (:func:`all_jobs`) and the width of the waves they are stepped in."""

    ctrl_name: str
    policy: Callable[[np.ndarray], np.ndarray] | None
    template: SlidingBridgeEnv
    jobs: list[tuple[int, int]]
    width: int


def plan(controller: Any, suite: str | Sequence[Any], seeds: Sequence[int], env_kwargs: Mapping[str, Any] | None,
          n_envs: int, history: bool) -> Plan:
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
    return Plan(ctrl_name, policy, template, jobs, min(n_envs, len(jobs)))


def run(plan: Plan, options: Mapping[str, Any] | None, progress: bool, name: str | None, history: bool,
         active: Sequence[int] | None = None) -> pd.DataFrame:
    """The episodes of ``plan``, or only those in ``active`` (indices into its jobs) in the waves the
    whole run would step: an active row meets the same batch, at the same place, as in the whole run
    (the other rows of its wave are parked), so a policy whose numbers depend on the batch's shape
    (PyTorch's do, in the last bits) gives the same actions."""
    ctrl_name, policy, template, jobs, width = plan
    wanted = np.ones(len(jobs), dtype=bool)
    if active is not None:
        wanted[:] = False
        wanted[list(active)] = True
    d = template.observation_space.shape[0]
    batch = _core.Batch(width, d)
    obs = np.zeros((width, d), dtype=np.float32)
    rew = np.zeros(width)
    flags = np.zeros((4, width), dtype=bool)
    term, trunc = flags[0], flags[1]
    signals = np.zeros((width, _core.N_SIGNALS))
    rows: list[dict[str, Any]] = []
    bar = progress_bar(int(wanted.sum()), progress, ctrl_name)
    threads = _one_torch_thread()
    try:
        for start in range(0, len(jobs), width):
            wave = jobs[start:start + width]
            n = len(wave)
            if not wanted[start:start + n].any():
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
            done[:n] = ~wanted[start:start + n]  # parked: another shard's episodes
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


def progress_bar(total: int, enabled: bool, desc: str) -> Any:
    if not enabled or total < 2:
        return _NoBar()
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=f"evaluate {desc}", unit="episode", mininterval=0.5)


__all__ = ["Plan", "all_jobs", "plan", "progress_bar", "run"]
