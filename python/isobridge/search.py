"""Direct policy search: CMA-ES over a compact policy family, scored by the benchmark itself.

A fast environment makes the simplest learner natural. Each generation draws a fresh set of paired
training episodes (records of the train split x seeds, the default randomization), runs every
candidate of the population on all of them in **one** batch wave (candidate ``c`` owns a block of
rows), and ranks the candidates by the benchmark's objective on those episodes (J1, the peak deck
acceleration over the passive system's, when the mean peak displacement stays within the
low-friction passive system's; :func:`isobridge.benchmark.objective`). There is no reward to shape.

**The families** (``family``), each a correction on top of a registered classical law (``residual``;
none: from scratch) in the observation (the six measured signals and the past commands):

- ``linear-residual``: ``action = clip(base(obs) + w . [obs, 1], -1, 1)``; ``w = 0`` is exactly the
  base law, so the search starts there;
- ``mlp-residual``: ``action = clip(base(obs) + v . tanh(W obs + b) + c, -1, 1)``, one hidden layer of
  ``hidden`` units; it starts at the base law too (``v = 0``, ``c = 0``) with ``W`` drawn from the
  seed (scale ``1/sqrt(n_obs)``), ``b = 0``, and the search explores the hidden layer at
  ``hidden_sigma`` and the output layer at ``sigma0``.

``isobridge train --algo cma`` runs it (hyperparameters in ``hyperparams/cma.yml``); the run folder
holds ``policy.json`` (the kept weights, chosen on the validation split like every other learner's
checkpoint), ``final_policy.json`` (the search's mean at the end), ``meta.json``, ``config.yml``,
``cmdline.txt`` and ``curve.csv`` / ``curve.png``. ``load_model`` and ``bench`` take the folder.
"""

from __future__ import annotations

import json
import os
import time
from typing import Any, Mapping, Sequence

import numpy as np

import isobridge._core as _core

from .configfile import short
from .searchpolicy import FAMILIES, POLICY_FILE, Family, MlpFamily, SearchPolicy, act, base_of, family_of, load_policy

#: Keys of the search's section in its YAML (everything is the search's own; no SB3 arguments).
SEARCH_KEYS = ("n_timesteps", "n_envs", "seeds_per_generation", "popsize", "sigma0", "residual", "env_kwargs",
               "eval_freq", "eval_seeds", "family", "hidden", "hidden_sigma")
#: ``hidden_sigma`` when the config does not give it.
HIDDEN_SIGMA = 0.1


class _Population:
    """Every candidate at once: candidate ``c`` acts on rows ``[c k, (c + 1) k)`` of one batch wave."""

    def __init__(self, weights: np.ndarray, rows_per_candidate: int, base: Any, family: Family | None = None):
        self.w = np.asarray(weights, dtype=np.float64)
        self.k = rows_per_candidate
        self.base = base
        self.family = family if family is not None else Family()

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return act(obs, self.w[np.arange(len(obs)) // self.k], self.base, self.family)


def _check(hp: Mapping[str, Any], source: str) -> Family:
    """The search's settings checked (errors name ``source``); returns its policy family."""
    unknown = [k for k in hp if k not in SEARCH_KEYS]
    if unknown:
        raise ValueError(f"{source}: `{unknown[0]}` is not a key of the search (known: {', '.join(SEARCH_KEYS)})")
    for key, lo in (("popsize", 4), ("seeds_per_generation", 1)):
        v = hp.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"{source}: `{key}` must be a whole number >= {lo}, got {short(v)}")
    from .vector import MAX_NUM_ENVS

    if hp["popsize"] * hp["n_envs"] > MAX_NUM_ENVS:
        raise ValueError(f"{source}: `popsize` x `n_envs` = {hp['popsize'] * hp['n_envs']:,} rows in one wave: at most {MAX_NUM_ENVS:,}")
    if hp["n_envs"] % hp["seeds_per_generation"]:
        raise ValueError(f"{source}: `n_envs` (episodes per candidate per generation) must be a multiple of `seeds_per_generation`")
    for key in ("sigma0", "hidden_sigma"):
        s = hp.get(key, HIDDEN_SIGMA if key == "hidden_sigma" else None)
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0 < s <= 1:
            raise ValueError(f"{source}: `{key}` must be a number in (0, 1], got {short(s)}")
    if "hidden_sigma" in hp and hp.get("family") != "mlp-residual":
        raise ValueError(f"{source}: `hidden_sigma` is for the mlp-residual family only")
    return family_of(hp.get("family", "linear-residual"), hp.get("hidden"), source)


def search_into(out: str, seed: int, hp: dict[str, Any], source: str, progress: bool, cmdline: Sequence[str] | None) -> dict[str, Any]:
    """Run the search described by ``hp`` (the resolved ``cma.yml`` section) into the folder ``out``."""
    import platform
    import shlex
    import sys

    import yaml

    try:
        import cma
    except ImportError as e:  # pragma: no cover - optional dependency
        raise RuntimeError("the search needs the `cma` package: pip install 'isobridge[search]'") from e

    from ._version import __version__
    from .benchmark import objective, score
    from .evaluation import evaluate
    from .env import ENV_ID, SlidingBridgeEnv
    from .registry import LOW_FRICTION
    from .suites import suite as load_suite
    from .registry import residual_spec_of
    from .runs import ENV_SEED_STRIDE, ValidationTracker, git_revision, plain_json, plot_curve, write_curve

    family = _check(hp, source)
    if "max_episode_steps" in hp["env_kwargs"]:
        raise ValueError(f"{source}: env_kwargs: the search scores whole episodes (or windows: `window_s`), not `max_episode_steps`")
    env_kwargs = {k: v for k, v in hp["env_kwargs"].items() if k not in ("suite", "reward_weights")}
    motions = load_suite(hp["env_kwargs"].get("suite", "train"))
    spec = residual_spec_of(hp.get("residual"), source)
    base = base_of(spec)
    n_pending = SlidingBridgeEnv(suite=motions[:1], **env_kwargs).observation_space.shape[0] - _core.OBS_MEASURED
    per_seed = hp["n_envs"] // hp["seeds_per_generation"]
    lam = hp["popsize"]
    revision = git_revision()
    rng = np.random.default_rng(ENV_SEED_STRIDE * seed)  # the generations' episodes
    sigma0 = float(hp["sigma0"])
    x0, spread = family.start(_core.OBS_MEASURED + n_pending, sigma0, float(hp.get("hidden_sigma", HIDDEN_SIGMA)), np.random.default_rng([seed, 1]))
    es = cma.CMAEvolutionStrategy(x0, sigma0, {"popsize": lam, "seed": seed + 1, "verbose": -9, "CMA_stds": spread / sigma0})
    eval_freq = int(hp.get("eval_freq", max(hp["n_timesteps"] // 10, 1)))
    rows: list[dict[str, Any]] = []
    best: dict[str, Any] | None = None
    t0 = time.time()
    steps = candidate_steps = gen = 0
    next_eval = 0
    kw = {**env_kwargs, "n_pending": n_pending}
    last_f = (float("nan"), float("nan"))  # the latest generation's mean and best objective (training episodes)

    def validate() -> None:
        nonlocal best
        pol = SearchPolicy(es.mean, spec, {"seed": seed}, "(search)", family)
        v = tracker(pol)
        row = {"timesteps": steps, "wall_s": round(time.time() - t0, 2), "generation": gen,
               "train_objective_mean": last_f[0], "train_objective_best": last_f[1], "train_episodes": gen * lam * hp["n_envs"], **v}
        better = gen > 0 and (best is None or v["val_objective"] < best["val_objective"])
        row["kept"] = bool(better)
        if better:
            best = row
            _write_policy(pol, os.path.join(out, POLICY_FILE))
        rows.append(row)
        write_curve(rows, out)
        if progress:
            print(f"  gen {gen:4d}  steps {steps:>11,}  val J1 {v['val_peak_accel_ratio']:.4f}  disp {v['val_peak_disp_m'] / v['val_disp_limit_m']:.3f} of limit"
                  f"{'  kept' if better else ''}", file=sys.stderr, flush=True)

    from .params import make_params

    p = make_params(env_kwargs.get("params"), actuator=env_kwargs.get("actuator"))
    window = env_kwargs.get("window_s")

    def episode_steps(m: Any) -> int:
        """At most the control steps of an episode on ``m`` (it runs to its end; one step more for a
        window's rounding to the record's samples)."""
        seconds = (min(float(window), m.duration) if window is not None else m.duration) + p["tail_s"]
        return max(1, int(np.ceil(seconds / p["control_dt_s"] - 1e-9))) + (window is not None)

    def draw() -> tuple[list[Any], list[int], int]:
        """The next generation's records and seeds, and the env steps it takes (candidates and baselines)."""
        pick = [motions[i] for i in rng.choice(len(motions), size=min(per_seed, len(motions)), replace=False)]
        seeds = [int(s) for s in rng.integers(0, 2**31, size=hp["seeds_per_generation"])]
        return pick, seeds, (lam + 2) * len(seeds) * sum(episode_steps(m) for m in pick)

    # The budget is honoured: a generation runs only if it fits in what is left (the validation
    # episodes are not counted, as SB3's evaluations are not).
    pick, seeds, cost = draw()
    if cost > hp["n_timesteps"]:
        raise ValueError(f"{source}: a budget of {hp['n_timesteps']:,} env steps is less than one generation of the search: {lam} candidates "
                         f"and the 2 passive baselines on {len(pick) * len(seeds)} episodes take {cost:,} steps here; give at least that "
                         "(--timesteps), or fewer episodes (n_envs) or candidates (popsize)")
    tracker = ValidationTracker(hp["env_kwargs"], hp.get("eval_seeds", [0]), n_pending)
    while steps + cost <= hp["n_timesteps"]:
        if steps >= next_eval:
            validate()
            next_eval = steps + eval_freq
        passive = evaluate("passive", suite=pick, seeds=seeds, env_kwargs=kw, progress=False)
        lowfric = evaluate("passive", suite=pick, seeds=seeds, env_kwargs=kw, options=LOW_FRICTION, progress=False)
        cands = es.ask()
        k = len(pick) * len(seeds)
        df = evaluate(_Population(np.array(cands), k, base, family), suite=pick * lam, seeds=seeds, env_kwargs=kw, progress=False,
                      n_envs=lam * k, name="population")
        block = df.record_index.to_numpy() // len(pick)
        f = [objective(score(df[block == c], passive, lowfric)) for c in range(lam)]
        es.tell(cands, f)
        last_f = (float(np.mean(f)), float(np.min(f)))
        gen += 1
        candidate_steps += int(df.steps.sum())
        steps += int(df.steps.sum() + passive.steps.sum() + lowfric.steps.sum())
        pick, seeds, cost = draw()
    validate()
    if best is None:  # a run too short for any candidate: keep its end
        rows[-1]["kept"] = True
        best = rows[-1]
        _write_policy(SearchPolicy(es.mean, spec, {"seed": seed}, family=family), os.path.join(out, POLICY_FILE))
        write_curve(rows, out)
    _write_policy(SearchPolicy(es.mean, spec, {"seed": seed}, family=family), os.path.join(out, "final_" + POLICY_FILE))
    wall = time.time() - t0
    with open(os.path.join(out, "config.yml"), "w") as fh:
        yaml.safe_dump({ENV_ID: hp}, fh, sort_keys=False)
    with open(os.path.join(out, "cmdline.txt"), "w") as fh:
        fh.write(shlex.join(cmdline if cmdline is not None else sys.argv) + "\n")
    plot_curve(rows, os.path.join(out, "curve.png"), f"CMA-ES ({family.name}) seed {seed}", left_key="train_objective_best",
               left_label="best candidate's training J1 (latest generation)")
    meta = {
        "algo": "cma", **family.to_json(), "env_id": ENV_ID, "seed": seed, "env_seed": ENV_SEED_STRIDE * seed,
        "n_timesteps": hp["n_timesteps"], "timesteps_done": steps, "candidate_timesteps": candidate_steps, "generations": gen,
        "popsize": lam, "episodes_per_candidate_per_generation": hp["n_envs"],
        "kept_checkpoint": {k: v for k, v in best.items() if k != "kept"}, "wall_time_s": round(wall, 1),
        "env_kwargs": hp["env_kwargs"], "n_pending": n_pending, "residual": spec, "normalize_obs": False,
        "config_source": source, "git_revision": revision,
        "versions": {"isobridge": __version__, "cma": cma.__version__, "numpy": np.__version__, "python": platform.python_version()},
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine()},
    }
    with open(os.path.join(out, "meta.json"), "w") as fh:
        json.dump(plain_json(meta), fh, indent=2, allow_nan=False)
    return meta


def _write_policy(pol: SearchPolicy, path: str) -> None:
    with open(path, "w") as f:
        json.dump(pol.to_json(), f, indent=1)


__all__ = ["FAMILIES", "Family", "MlpFamily", "SearchPolicy", "family_of", "load_policy", "search_into"]
