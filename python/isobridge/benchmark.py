"""The benchmark's arithmetic, written once: paired ratios, J1-J3, the displacement limit, admissibility,
model selection, and :func:`bench`, the official score of one controller on a split.

Every ratio pairs episodes by ``(record, seed)`` (:data:`EPISODE_KEY`), never by row position: two
tables of the same episodes in any row order give the same numbers, and a table that does not hold
exactly the baseline's episodes is refused.

- J1: peak |deck acceleration| over the passive system's, on the same episode;
- J2: RMS deck acceleration over passive's; J3: peak |relative displacement| over passive's;
- the displacement limit: the low-friction passive system's mean peak displacement on the same episodes;
- admissible (:func:`admissible`): a mean peak displacement within that limit, the displacement
  restraint (the stop at the stroke) struck in no more episodes than the passive system strikes it on
  the same episodes, and no episode diverged; :func:`select_best` picks, among admissible settings,
  the lowest mean J1.

Every episode runs to its end: the stop is part of the physics (a stiff, damped contact), so a
controller that drives the deck into it pays for the impact in its peaks, on the whole episode.
"""

from __future__ import annotations

import os
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

#: The columns that identify an episode: the same draw for every controller.
EPISODE_KEY = ("record", "seed")
#: J criteria: name -> the metric column whose per-episode ratio to passive it is.
J_COLUMNS = {"J1": "peak_abs_accel_g", "J2": "rms_abs_accel_g", "J3": "peak_rel_disp_m"}
#: What :func:`bench` draws, unless told otherwise.
DEFAULT_SPLIT = "test"
DEFAULT_SEEDS = (0, 1, 2, 3, 4)


from .registry import load_spec, resolve_controller  # noqa: E402,F401  (part of this module's interface)


def _keys(df: pd.DataFrame, what: str) -> list[tuple[Any, ...]]:
    missing = [k for k in EPISODE_KEY if k not in df.columns]
    if missing:
        raise ValueError(f"{what}: no column {missing[0]!r} to pair episodes by (need {EPISODE_KEY})")
    keys = list(map(tuple, df[list(EPISODE_KEY)].to_numpy()))
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise ValueError(f"{what}: episode {dup} appears more than once")
    return keys


def paired_ratio(df: pd.DataFrame, base: pd.DataFrame, column: str) -> np.ndarray:
    """``df[column] / base[column]`` episode by episode, paired by ``(record, seed)``, in ``df``'s row
    order. Every episode of ``df`` must be in ``base``."""
    keys, bkeys = _keys(df, "table"), _keys(base, "baseline")
    index = dict(zip(bkeys, range(len(bkeys))))
    missing = [k for k in keys if k not in index]
    if missing:
        raise ValueError(f"episode {missing[0]} is not among the baseline's episodes: compare controllers on the same draws")
    b = base[column].to_numpy(dtype=float)[[index[k] for k in keys]]
    return df[column].to_numpy(dtype=float) / b


def with_j(df: pd.DataFrame, passive: pd.DataFrame) -> pd.DataFrame:
    """A copy of ``df`` with per-episode J1, J2, J3 against ``passive``, and ``J1_floor``: the
    friction-reversal floor, ``fmax g`` over the passive peak (the deck's acceleration when the
    bearings slide at full friction; a causal law behind the actuator's delay cannot cancel the
    friction's jumps at each velocity reversal, so its J1 rarely goes below it)."""
    out = df.copy()
    for j, col in J_COLUMNS.items():
        out[j] = paired_ratio(df, passive, col)
    if "fmax" in df.columns:
        passive_peak = df.peak_abs_accel_g.to_numpy(dtype=float) / out.J1.to_numpy()
        out["J1_floor"] = df.fmax.to_numpy(dtype=float) / passive_peak
    return out


def disp_limit(lowfric: pd.DataFrame, episodes: pd.DataFrame | None = None) -> float:
    """The low-friction passive system's mean peak displacement, m; with ``episodes``, checked to be
    the same episodes."""
    if episodes is not None and set(_keys(lowfric, "low-friction baseline")) != set(_keys(episodes, "table")):
        raise ValueError("the low-friction baseline is not on the same episodes as the table")
    return float(lowfric.peak_rel_disp_m.mean())


def stop_episodes(df: pd.DataFrame) -> int:
    """How many episodes of ``df`` struck the displacement restraint (the stop at the stroke)."""
    return int(df.stroke_exceeded.astype(bool).sum())


def diverged_episodes(df: pd.DataFrame) -> int:
    return int(df.diverged.astype(bool).sum()) if "diverged" in df.columns else 0


def admissible(df: pd.DataFrame, limit_m: float, passive: pd.DataFrame | None = None) -> bool:
    """The benchmark's admissibility rule, three conditions:

    - the mean peak displacement is within ``limit_m`` (no worse than the low-friction passive
      system's: a controller may not buy its acceleration with displacement the softer bearings
      would also give);
    - the displacement restraint is struck in no more episodes than the passive system strikes it
      on the same episodes (``passive``; without it, in none): engaging the restraints is what the
      paper names as the source of large forces in sliding bridges, and what hybrid control is
      there to prevent, and one impact in a table of means could otherwise hide behind the others;
    - no episode diverged.
    """
    allowed = stop_episodes(passive) if passive is not None else 0
    return bool(float(df.peak_rel_disp_m.mean()) <= limit_m and stop_episodes(df) <= allowed and diverged_episodes(df) == 0)


def score(df: pd.DataFrame, passive: pd.DataFrame, lowfric: pd.DataFrame) -> dict[str, Any]:
    """The benchmark's numbers for one controller's episodes ``df`` against the baselines on the same episodes."""
    j = with_j(df, passive)
    limit = disp_limit(lowfric, df)
    out: dict[str, Any] = {}
    for name in J_COLUMNS:
        v = j[name].to_numpy()
        out[name.lower()] = float(v.mean())
        out[f"{name.lower()}_std"] = float(v.std(ddof=1)) if v.size > 1 else float("nan")
    if "J1_floor" in j.columns:
        floor = float(j.J1_floor.mean())
        out.update(j1_floor=floor, floor_reached=floor_reached(out["j1"], floor))
    contacts = int(df.stop_contacts.sum()) if "stop_contacts" in df.columns else stop_episodes(df)
    out.update(j1_max=float(j.J1.max()), mean_peak_accel_g=float(df.peak_abs_accel_g.mean()), mean_peak_disp_m=float(df.peak_rel_disp_m.mean()),
               disp_limit_m=limit, admissible=admissible(df, limit, passive), stroke_exceeded=stop_episodes(df), stop_engagements=contacts,
               passive_stroke_exceeded=stop_episodes(passive), diverged=diverged_episodes(df), episodes=int(len(df)))
    return out


def floor_reached(mean_j1: float, mean_floor: float) -> float:
    """How far down from passive (1) to the friction-reversal floor a controller gets (1: at it),
    from the means over its episodes: ``(1 - mean J1) / (1 - mean floor)``. Per episode the ratio is
    ill-posed: where the passive deck barely slides, its peak is near fmax g and the floor near 1,
    and the ratio explodes."""
    return (1.0 - float(mean_j1)) / (1.0 - float(mean_floor)) if mean_floor < 1.0 else float("nan")


def objective(s: Mapping[str, Any]) -> float:
    """What model selection minimizes: J1 when admissible, else 10 + the displacement over its limit
    + the share of episodes that struck the stop beyond passive's + the share that diverged (so
    that any admissible setting beats any inadmissible one, and fewer failures beat more)."""
    if s["admissible"]:
        return float(s["j1"])
    n = max(int(s.get("episodes", 1)), 1)
    extra_stops = max(int(s.get("stroke_exceeded", 0)) - int(s.get("passive_stroke_exceeded", 0)), 0)
    return 10.0 + float(s["mean_peak_disp_m"]) / float(s["disp_limit_m"]) + extra_stops / n + int(s.get("diverged", 0)) / n


def select_best(rows: Iterable[Mapping[str, Any]], strict: bool = True) -> Mapping[str, Any]:
    """The admissible row (a :func:`score` dict, plus whatever describes the setting) with the lowest J1.
    With ``strict`` it is an error when none is admissible; otherwise the lowest :func:`objective`."""
    rows = list(rows)
    if not rows:
        raise ValueError("select_best: no rows")
    ok = [r for r in rows if r["admissible"]]
    if not ok and strict:
        raise ValueError("no setting is admissible (the displacement within the low-friction passive system's, the stop struck no more "
                         "often than by the passive system, no episode diverged)")
    return min(ok or rows, key=objective)


# ---- The official score ------------------------------------------------------------------------------


class BenchResult(dict):  # type: ignore[type-arg]
    """The numbers of :func:`bench` (a dict, as ``isobridge bench --json`` prints them) and, as
    ``.episodes_table``, one row per episode with J1-J3."""

    episodes_table: pd.DataFrame


#: The most seeds one benchmark takes (each is a full pass over the split).
MAX_SEEDS = 10_000


def parse_seeds(text: str) -> list[int]:
    """``"0-4"``, ``"0,2,5"`` or ``"3"`` -> seeds."""
    out: list[int] = []
    for part in text.split(","):
        lo, dash, hi = part.strip().partition("-")
        if not lo.isdigit() or (dash and not hi.isdigit()):
            raise ValueError(f"seeds {text!r}: expected e.g. 0-4 or 0,1,2")
        a, b = int(lo), int(hi) if dash else int(lo)
        if b < a:
            raise ValueError(f"seeds {text!r}: {a}-{b} is empty")
        if b >= 2**63 or len(out) + (b - a + 1) > MAX_SEEDS:
            raise ValueError(f"seeds {text!r}: at most {MAX_SEEDS} seeds, each below 2**63")
        out += range(a, b + 1)
    if not out or len(set(out)) != len(out):
        raise ValueError(f"seeds {text!r}: no seeds, or a seed twice")
    return out


_BASELINES: dict[str, tuple[pd.DataFrame, pd.DataFrame]] = {}  # (split, seeds, params) -> (passive, low friction), this process


def _baselines(split: str, seeds: list[int], p: Mapping[str, float], progress: bool, n_envs: int,
               executor: str = "local", address: str | None = None, fix: Mapping[str, Any] | None = None,
               actuator: str | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The passive and low-friction passive systems on the episodes of (split, seeds, params, the
    fixed draws ``fix``), computed once per process (every controller of a comparison meets the same ones)."""
    import json

    from .registry import baseline
    from .evaluation import evaluate

    fix = dict(fix or {})
    key = json.dumps([split, seeds, dict(p), fix, actuator], sort_keys=True)
    if key not in _BASELINES:
        runs = []
        for name in ("passive", "passive-lowfriction"):
            c = baseline(name)
            runs.append(evaluate(c.controller, suite=split, seeds=seeds, env_kwargs={"params": dict(p), "actuator": actuator, **fix, **c.env_kwargs},
                                 options=c.options,
                                 progress=progress, n_envs=n_envs, name=name, executor=executor, address=address))
        _BASELINES[key] = (runs[0], runs[1])
    return _BASELINES[key]


def episode_draws(df: pd.DataFrame) -> dict[str, list[float]]:
    """What the episodes of ``df`` had of each drawn quantity: ``[min, max]`` over them."""
    from .env import DRAW_KEYS

    return {k: [float(df[k].min()), float(df[k].max())] for k in DRAW_KEYS if k in df.columns and k != "record"}


def bench(controller: Any, split: str = DEFAULT_SPLIT, seeds: Iterable[int] = DEFAULT_SEEDS, params: Mapping[str, float] | None = None,
          progress: bool = True, n_envs: int = 256, executor: str = "local", address: str | None = None, actuator: str | None = None) -> BenchResult:
    """The official score of ``controller`` on ``split`` (``test``, ``validation`` or ``train``) over
    ``seeds``, with the default randomization, the actuator preset ``actuator`` (a name of
    ``isobridge.params.ACTUATORS``; None: the default) and ``params`` overriding single fields. ``controller``:
    a registered name (``isobridge.registry.REGISTRY``), a trained-model folder, ``module:attr``,
    ``paper:<Q22>`` (the law in the physics loop, a reference), or a controller object. The passive
    and low-friction passive systems run on the same episodes.

    A parameter of ``params`` that the episodes draw (``fmax``, ``df``, ``delay_s``, ``servo_freq_hz``,
    ``servo_damping_ratio``) is fixed at its value for every episode, for every controller and both
    baselines (:func:`isobridge.env.fixed_draws`; a baseline's own definition, the low friction's
    ``fmax`` and ``df``, still wins). The result says so (``fixed``) and gives what the episodes
    had of every drawn quantity (``episode_draws``: min and max)."""
    from .env import DRAWN_PARAMS, fixed_draws, with_drawn_df
    from .evaluation import evaluate
    from .splits import SPLITS

    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty")
    from .params import make_params

    user = dict(params or {})
    p = make_params(with_drawn_df(user), actuator=actuator)  # the parameters in full (the episodes draw df unless it is set)
    fixed = {k: p[k] for k in user if k in DRAWN_PARAMS}
    fix = fixed_draws(fixed)
    c = resolve_controller(controller, params=p)
    # The env gets what was set (it draws the rest), the classical laws the parameters in full.
    ref, low = _baselines(split, seeds, user, progress, n_envs, executor, address, fix, actuator)
    if c.name == "passive" and c.controller == "passive" and not c.options:
        df = ref
    else:
        df = evaluate(c.controller, suite=split, seeds=seeds, env_kwargs={"params": user, "actuator": actuator, **fix, **c.env_kwargs}, options=c.options,
                      progress=progress,
                      n_envs=n_envs, name=c.name, executor=executor, address=address)
    s = score(df, ref, low)
    from .params import DEFAULT_ACTUATOR

    out = BenchResult(controller=c.name, description=c.description, split=split, seeds=seeds, actuator=actuator or DEFAULT_ACTUATOR,
                      in_loop=c.in_loop, ranked=c.ranked, **s,
                      params={k: float(v) for k, v in p.items()}, fixed=fixed, episode_draws=episode_draws(df), options=dict(c.options))
    out.episodes_table = with_j(df, ref)
    return out


def model_dirs(root: str) -> list[str]:
    """Every finished trained-model folder under ``root`` (``<algo>/seed<S>/`` with meta.json and
    model.zip, or policy.json for a direct-search policy)."""
    import glob

    return [d for d in sorted(glob.glob(os.path.join(root, "*", "seed*")))
            if os.path.isfile(os.path.join(d, "meta.json")) and any(os.path.isfile(os.path.join(d, f)) for f in ("model.zip", "policy.json"))]


def shipped_models_root() -> str | None:
    """``baselines/models`` of the checkout this package runs from (an editable install, as ``make``
    sets up), or None when the package is installed elsewhere."""
    root = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "baselines", "models")
    return root if os.path.isdir(root) else None


def bench_all(split: str = DEFAULT_SPLIT, seeds: Iterable[int] = DEFAULT_SEEDS, params: Mapping[str, float] | None = None,
              models_root: str | None = None, progress: bool = True, executor: str = "local", address: str | None = None,
              actuator: str | None = None) -> list[BenchResult]:
    """:func:`bench` of every registered controller and every trained model under ``models_root``,
    on the same episodes (the passive baselines run once)."""
    from .registry import REGISTRY

    specs: list[str] = list(REGISTRY) + (model_dirs(models_root) if models_root else [])
    seeds = [int(s) for s in seeds]
    return [bench(s, split=split, seeds=seeds, params=params, progress=progress, executor=executor, address=address, actuator=actuator) for s in specs]


def table(results: Sequence[Mapping[str, Any]]) -> str:
    """The comparison as a markdown table, ranked by J1. References (the in-loop analytical model, not
    sampled like a computer; the low-friction bearings that set the displacement limit) follow the
    ranking, marked."""
    ranked = sorted((r for r in results if r["ranked"]), key=lambda r: r["j1"])
    refs = [r for r in results if not r["ranked"]]
    lines = ["| rank | controller | J1 peak accel / passive | J2 RMS accel / passive | J3 peak disp / passive | mean peak disp (mm) | "
             "stop struck (episodes / contacts) | admissible | way to the friction floor | episodes |", "|" + "---|" * 10]
    for i, r in enumerate(ranked + refs):
        rank = str(i + 1) if r["ranked"] else ("(in-loop reference)" if r["in_loop"] else "(reference)")
        floor = f"{r['floor_reached']:.2f}" if np.isfinite(r.get("floor_reached", np.nan)) else "-"
        lines.append(f"| {rank} | {r['controller']} | {r['j1']:.3f} ± {r['j1_std']:.3f} | {r['j2']:.3f} | {r['j3']:.3f} | "
                     f"{1000 * r['mean_peak_disp_m']:.1f} | {r['stroke_exceeded']} / {r.get('stop_engagements', r['stroke_exceeded'])} | "
                     f"{'yes' if r['admissible'] else 'no'} | {floor} | {r['episodes']} |")
    if results:
        r0 = results[0]
        lines += ["", f"Split `{r0['split']}`, seeds {r0['seeds']}; displacement limit {1000 * r0['disp_limit_m']:.1f} mm; J means ± std over episodes, "
                      "each a ratio to the passive system on the same (record, seed) episode. Every episode runs to its end; the deck "
                      f"that reaches the stroke ({1000 * r0['params']['stroke_limit_m']:.0f} mm) strikes its stop and pays for it in its peaks. "
                      "Admissible: mean peak displacement within the limit, the stop struck in no more episodes than the passive "
                      f"system strikes it ({r0.get('passive_stroke_exceeded', 0)} here), no episode diverged."
                      + (f" The friction-reversal floor (fmax g over the passive peak) is J1 = {r0['j1_floor']:.3f} on average; "
                         "'way to the floor' is (1 - J1) / (1 - floor) of the means: 0 is passive, 1 is at the floor." if "j1_floor" in r0 else "")]
    return "\n".join(lines)


__all__ = ["BenchResult", "DEFAULT_SEEDS", "DEFAULT_SPLIT", "EPISODE_KEY", "J_COLUMNS", "admissible", "bench", "bench_all", "disp_limit", "diverged_episodes",
           "episode_draws", "floor_reached", "load_spec", "model_dirs", "shipped_models_root", "objective", "paired_ratio", "parse_seeds", "resolve_controller", "score", "select_best",
           "stop_episodes", "table", "with_j"]
