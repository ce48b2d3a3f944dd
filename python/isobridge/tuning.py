"""``isobridge tune``: Ray Tune for the classical gains and for training-design sweeps.

**Classical gains** (``isobridge tune classical``): ``paper-retuned`` (the paper's law, sampled, incline
cancelled) over a grid of Q22 and ``predictor`` (:class:`~isobridge.controllers.StiffnessPredictor`)
over a grid of beta, each setting one Tune trial on the validation split x ``seeds``, scored against
the passive systems on the same episodes (computed once, shared with every trial). The criterion is
the learned policies' model selection: the lowest mean J1 among the settings whose mean peak
displacement stays within the low-friction passive system's. Writes ``tuning.json`` and
``tuning.md`` (the tables ``baselines/tune_classical.py`` always wrote); ``--install`` also ships
the choice as ``isobridge/data/tuned_baselines.json``.

**Designs** (``isobridge tune designs CONFIG...``): each design file (``baselines/designs/<name>_<algo>.yml``)
is one trial, ``isobridge train`` of it for ``--timesteps``; the trial's run folder comes back to
``--runs`` as a Tune checkpoint, and ``DESIGNS.md`` is rewritten from the runs' validation curves.

Trials run on one CPU each: on a local Ray started in-process, or on the cluster at ``--ray
ADDRESS``. A run on a multi-node cluster needs ``--storage`` on a path every node shares (NFS, or
``s3://...``): that is where Tune puts the trials' checkpoints.
"""

from __future__ import annotations

import csv
import glob
import json
import os
import shutil
import tempfile
from typing import Any, Mapping, Sequence

import numpy as np

Q22_GRID = (0.0, 5.0, 10.0, 20.0, 30.0, 50.0, 70.0, 100.62, 130.0)
BETA_GRID = tuple(round(float(b), 2) for b in np.arange(0.0, 1.41, 0.1))
#: The columns of a classical setting's row (a subset of :func:`isobridge.benchmark.score`).
KEEP = ("j1", "j1_std", "mean_peak_disp_m", "admissible", "stroke_exceeded")
CRITERION = ("lowest mean peak-accel ratio to passive among admissible settings (mean peak disp <= low-friction "
             "passive's, the stop struck in no more episodes than passive's, none diverged)")


# -- classical gains ------------------------------------------------------------------------------
def _setting_controller(setting: Mapping[str, Any]) -> Any:
    from .controllers import PaperLaw, StiffnessPredictor

    if setting["law"] == "paper":
        return PaperLaw(float(setting["q22"]), cancel_incline=True)
    return StiffnessPredictor(float(setting["beta"]))


def _classical_trial(config: Mapping[str, Any], passive: Any, lowfric: Any, seeds: Sequence[int]) -> None:
    from ray import tune

    from .benchmark import score
    from .evaluation import evaluate

    s = config["setting"]
    df = evaluate(_setting_controller(s), suite="validation", seeds=list(seeds), progress=False)
    row = {k: v for k, v in score(df, passive, lowfric).items() if k in KEEP}
    tune.report({**row, "admissible": bool(row["admissible"]), "stroke_exceeded": int(row["stroke_exceeded"])})


def _run_tuner(trainable: Any, settings: list[dict[str, Any]], name: str, storage: str | None, address: str | None,
               collect: Any = None) -> Any:
    """One Tune trial per setting (one CPU each); ``collect(results)`` (default: the results), the
    results in ``settings``' order, before a temporary storage is removed."""
    from ray import tune

    from .cluster import connect

    import ray

    started = not ray.is_initialized()
    connect(address)
    # Tune's newer console output prints its trial table whatever the verbosity; the classic reporter at
    # verbose=0 prints nothing (a user's own setting wins).
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    # Ctrl-C stops the sweep at once (Tune's own handler would wind the trials down and return): the
    # interrupt reaches the handler below, which takes down the Ray this run started, workers and all.
    os.environ.setdefault("TUNE_DISABLE_SIGINT_HANDLER", "1")
    tmp = None
    if storage is None:
        tmp = tempfile.mkdtemp(prefix="isobridge-tune-")
        storage = tmp
    try:
        tuner = tune.Tuner(tune.with_resources(trainable, {"cpu": 1}),
                           param_space={"setting": tune.grid_search(settings)},
                           run_config=tune.RunConfig(name=name, storage_path=os.path.abspath(storage) if "://" not in storage else storage,
                                                     verbose=0))
        grid = tuner.fit()
        by_setting = {json.dumps(r.config["setting"], sort_keys=True): r for r in grid}
        out = []
        for s in settings:
            r = by_setting[json.dumps(s, sort_keys=True)]
            if r.error is not None:
                what = s.get("name") or s
                last = [ln for ln in str(r.error).strip().splitlines() if ln.strip()]
                raise RuntimeError(f"trial {what} failed: {last[-1] if last else type(r.error).__name__}")
            out.append(r)
        return collect(out) if collect is not None else out
    except KeyboardInterrupt:
        if started:
            ray.shutdown()
        raise
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def tune_classical(seeds: Sequence[int] = (0, 1, 2), q22_grid: Sequence[float] = Q22_GRID, beta_grid: Sequence[float] = BETA_GRID,
                   address: str | None = None, storage: str | None = None, out: str | None = None) -> dict[str, Any]:
    """The classical gains chosen on the validation split (the dict ``tuning.json`` holds). ``out``:
    the folder :func:`write_classical` will write to, checked before any trial runs."""
    from ray import tune

    from .benchmark import disp_limit, select_best
    from .evaluation import evaluate
    from .registry import LOW_FRICTION

    seeds = [int(s) for s in seeds]
    if not seeds or not q22_grid or not beta_grid:
        raise ValueError("tune: give at least one seed, one Q22 and one beta")
    for name, grid, lo, hi in (("--q22", q22_grid, 0.0, 1e4), ("--beta", beta_grid, 0.0, 100.0)):
        for v in grid:
            if not (isinstance(v, (int, float)) and np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{name}: {v!r} must be a number within [{lo:g}, {hi:g}]")
    if out is not None:
        check_writable_outputs(out, ("tuning.json", "tuning.md"), "--out")
    kw = dict(suite="validation", seeds=seeds, progress=False)
    passive = evaluate("passive", **kw)
    lowfric = evaluate("passive", options=LOW_FRICTION, **kw)
    settings = [{"law": "paper", "q22": float(q)} for q in q22_grid] + [{"law": "predictor", "beta": float(b)} for b in beta_grid]
    trainable = tune.with_parameters(_classical_trial, passive=passive, lowfric=lowfric, seeds=seeds)
    results = _run_tuner(trainable, settings, "classical", storage, address)
    rows = [{**({"q22": s["q22"]} if s["law"] == "paper" else {"beta": s["beta"]}), **{k: r.metrics[k] for k in KEEP}}
            for s, r in zip(settings, results)]
    paper, pred = rows[:len(q22_grid)], rows[len(q22_grid):]
    return {
        "paper_retuned_q22": select_best(paper)["q22"],
        "predictor_beta": select_best(pred)["beta"],
        "criterion": CRITERION,
        "episodes": f"validation split x seeds {seeds}",
        "lowfriction_peak_disp_m": disp_limit(lowfric, passive),
        "passive_peak_accel_g": float(passive.peak_abs_accel_g.mean()),
        "paper_grid": paper,
        "predictor_grid": pred,
    }


def classical_markdown(t: Mapping[str, Any]) -> str:
    lines = ["# Tuning the classical baselines for the delay (validation split)", "",
             f"Episodes: {t['episodes']}. Criterion: {t['criterion']}.",
             f"Low-friction passive mean peak displacement (the limit): {1000 * t['lowfriction_peak_disp_m']:.1f} mm.", "",
             f"Chosen: `paper-retuned` Q22 = {t['paper_retuned_q22']:g}; `predictor` beta = {t['predictor_beta']:g}.", "",
             "| law | setting | peak accel / passive (mean ± std) | peak disp (mm) | admissible | stroke exceeded |",
             "|---|---|---|---|---|---|"]
    for key, grid in (("q22", t["paper_grid"]), ("beta", t["predictor_grid"])):
        law = "paper, Q22" if key == "q22" else "predictor, beta"
        for r in grid:
            lines.append(f"| {law} | {r[key]:g} | {r['j1']:.3f} ± {r['j1_std']:.3f} | "
                         f"{1000 * r['mean_peak_disp_m']:.1f} | {'yes' if r['admissible'] else 'no'} | {r['stroke_exceeded']} |")
    return "\n".join(lines) + "\n"


def installed_path() -> str:
    """The package's tuned constants (read by :mod:`isobridge.registry`)."""
    return os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "tuned_baselines.json")


#: The first line of each file the tuning writes: a file found there that does not start so is not
#: the project's, and is never replaced.
OWN_HEADERS = {"tuning.md": "# Tuning the classical baselines", "DESIGNS.md": "# Design study:", "tuning.json": '{\n "paper_retuned_q22"'}


def check_writable_outputs(folder: str, names: Sequence[str], what: str) -> None:
    """Refuse, before any work, a ``folder`` that is a file or a link, or that holds one of ``names``
    that isobridge did not write (its first line is not :data:`OWN_HEADERS`'), or that is a link."""
    if os.path.islink(folder):
        raise ValueError(f"{what} {folder}: a symbolic link; give the folder it points to")
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise ValueError(f"{what} {folder}: exists and is not a folder")
    for name in names:
        path = os.path.join(folder, name)
        if os.path.islink(path):
            raise ValueError(f"{path}: a symbolic link; isobridge writes its own file there, not through a link")
        if os.path.exists(path):
            try:
                with open(path, encoding="utf-8") as f:
                    head = f.read(len(OWN_HEADERS[name]))
            except (OSError, UnicodeDecodeError):
                head = ""
            if not os.path.isfile(path) or head != OWN_HEADERS[name]:
                raise ValueError(f"{path}: exists and is not a file isobridge wrote; refusing to replace it (move it, or choose another folder)")


def write_classical(t: Mapping[str, Any], out_dir: str, install: bool = False) -> list[str]:
    check_writable_outputs(out_dir, ("tuning.json", "tuning.md"), "--out")
    os.makedirs(out_dir, exist_ok=True)
    paths = [os.path.join(out_dir, "tuning.json")] + ([installed_path()] if install else [])
    for path in paths:
        with open(path, "w") as f:
            json.dump(t, f, indent=1)
    md = os.path.join(out_dir, "tuning.md")
    with open(md, "w") as f:
        f.write(classical_markdown(t))
    return paths + [md]


# -- design sweeps --------------------------------------------------------------------------------
def design_name(config: str) -> tuple[str, str]:
    """``(name, algo)`` of ``<dir>/<name>.yml`` whose name ends in ``_<algo>``."""
    from .policies import ALGOS, SEARCH_ALGOS

    name = os.path.splitext(os.path.basename(config))[0]
    for algo in sorted(ALGOS + SEARCH_ALGOS, key=len, reverse=True):
        if name.endswith("_" + algo):
            return name, algo
    raise ValueError(f"{config}: a design file is named <name>_<algo>.yml, <algo> one of {', '.join(ALGOS + SEARCH_ALGOS)}")


def _design_trial(config: Mapping[str, Any], timesteps: int | None, seed: int) -> None:
    from ray import tune

    from .training import train

    s = config["setting"]
    work = tempfile.mkdtemp(prefix="isobridge-design-")
    try:
        cfg = os.path.join(work, s["name"] + ".yml")
        with open(cfg, "w") as f:
            f.write(s["text"])
        out = os.path.join(work, "run")
        meta = train(s["algo"], seed=seed, timesteps=timesteps, config=cfg, out_dir=out, progress_bar=False, tensorboard=False)
        kept = meta.get("kept_checkpoint") or {}
        metrics = {"timesteps": int(meta.get("timesteps_done", 0)), "val_j1": float(kept.get("val_peak_accel_ratio", float("nan"))),
                   "val_admissible": bool(kept.get("val_admissible", False))}
        tune.report(metrics, checkpoint=tune.Checkpoint.from_directory(out))
    finally:
        shutil.rmtree(work, ignore_errors=True)


def tune_designs(configs: Sequence[str], runs: str, timesteps: int | None = None, seed: int = 0, address: str | None = None,
                 storage: str | None = None, overwrite: bool = False) -> list[str]:
    """Train every design of ``configs`` as a Tune trial into ``runs/<name>/``; returns the run folders."""
    from ray import tune

    from .env import SlidingBridgeEnv
    from .training import load_hyperparams

    from .training import check_config, check_replaceable

    if timesteps is not None and (isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1):
        raise ValueError(f"--timesteps must be a whole number >= 1, got {timesteps!r}")
    check_writable_outputs(runs, ("DESIGNS.md",), "--runs")
    settings = []
    for c in configs:
        if not os.path.isfile(c):
            raise ValueError(f"{c}: no such design file")
        name, algo = design_name(c)
        if any(s["name"] == name for s in settings):
            raise ValueError(f"{c}: design {name} is given twice")
        hp = load_hyperparams(algo, c)  # a bad file is named here, not in a worker
        try:
            SlidingBridgeEnv(**hp.get("env_kwargs", {}))
        except (TypeError, ValueError) as e:
            raise ValueError(f"{c}: env_kwargs: {e}") from None
        check_config(algo, c)  # the learner built from it once, here: a bad setting fails now, in one line
        check_replaceable(os.path.join(runs, name), overwrite, what="design run")
        with open(c, encoding="utf-8") as f:
            settings.append({"name": name, "algo": algo, "text": f.read()})
    trainable = tune.with_parameters(_design_trial, timesteps=timesteps, seed=int(seed))

    def collect(results: list[Any]) -> list[str]:
        from .training import _publish

        out = []
        os.makedirs(runs, exist_ok=True)
        for s, r in zip(settings, results):
            dest = os.path.join(runs, s["name"])
            stage = tempfile.mkdtemp(prefix=f".{s['name']}.partial-", dir=runs)
            r.checkpoint.to_directory(stage)
            _publish(stage, dest)  # replaces dest only if it is (still) a run folder isobridge wrote
            out.append(dest)
        return out

    return _run_tuner(trainable, settings, "designs", storage, address, collect)


def _rows(path: str) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def describe(config: str) -> str:
    """What a design changes: its file's first line."""
    with open(config) as f:
        first = f.readline().strip()
    return first.lstrip("# ").partition(": ")[2] or first


def _j1(row: Mapping[str, str]) -> float:
    return float(row["val_peak_accel_ratio"])


def _disp(row: Mapping[str, str]) -> float:
    """Mean peak displacement over the limit, of a curve row."""
    return float(row["val_peak_disp_m"]) / float(row["val_disp_limit_m"])


def designs_table(configs: str | Sequence[str], runs: str) -> str:
    """``DESIGNS.md``: one row per design file (a folder of them, or a list) from its run's curve."""
    files = sorted(glob.glob(os.path.join(configs, "*.yml"))) if isinstance(configs, str) else list(configs)
    lines = ["# Design study: what was tried before the shipped settings", "",
             "Validation split (14 records x 2 seeds, drawn as in training), ratios to the passive system on the same "
             "episodes. 'start' is the policy before any update. 'best admissible' is the lowest validation J1 over the "
             "run's later evaluations among those whose mean peak displacement is within the low-friction passive "
             "system's (the limit); 'lowest' ignores the limit and gives the displacement it took. Runs were stopped "
             "early once the trend was clear.", "",
             "| design | what it changes | env steps run | start J1 | best admissible J1 (at steps) | last J1 | lowest J1 (disp / limit) |",
             "|---|---|---|---|---|---|---|"]
    for cfg in files:
        name = os.path.splitext(os.path.basename(cfg))[0]
        curve = os.path.join(runs, name, "curve.csv")
        if not os.path.isfile(curve):
            lines.append(f"| {name} | {md_cell(describe(cfg))} | not run | | | | |")
            continue
        r = _rows(curve)
        later = r[1:] or r
        ok = [x for x in later if _disp(x) <= 1.0]
        kept = min(ok, key=_j1) if ok else None
        best = f"{_j1(kept):.3f} ({int(kept['timesteps']):,})" if kept else "none admissible"
        low = min(later, key=_j1)
        lines.append(f"| {name} | {md_cell(describe(cfg))} | {int(r[-1]['timesteps']):,} | {_j1(r[0]):.3f} | {best} | {_j1(r[-1]):.3f} | "
                     f"{_j1(low):.3f} ({_disp(low):.2f}) |")
    return "\n".join(lines) + "\n"


def md_cell(text: str) -> str:
    """Text safe inside a Markdown table cell: a ``|`` would end the cell."""
    return str(text).replace("|", "\\|")


__all__ = ["BETA_GRID", "Q22_GRID", "classical_markdown", "designs_table", "md_cell", "tune_classical", "tune_designs", "write_classical"]
