"""The ``isobridge`` command line.

- ``isobridge params [--json]``: every physical parameter's default (SI);
- ``isobridge simulate --record R [--pga G | --scale F] [--controller passive|paper] [--q22 Q] [--r R]
  [--set NAME=VALUE ...] [--seed S] [--dt DT] [--unit U] [--max-pga G] [--json]``: one episode, its
  metrics (a record file whose peak exceeds ``--max-pga``, default 5 g, is refused as wrong units);
- ``isobridge compare [--suite farfield] [--pga G] [--q22 Q] [--workers N]``: passive vs the paper's
  law over a suite, as a table: the analytical model (ideal actuator, in the physics loop), the law
  as the shake table's computer ran it (sampled, through the calibrated actuator), and under the
  pure 48 ms delay (the harder variant);
- ``isobridge evaluate --controller NAME_OR_MODEL_PATH --record R [--pga G | --scale F] [--q22 Q]
  [--set NAME=VALUE ...] [--seed S] [--randomize] [--json]``: one episode of a named baseline
  (``isobridge.registry``) or a trained model, the same keys as ``simulate``;
- ``isobridge bench --controller SPEC [--split test|validation|train] [--seeds 0-4] [--set NAME=VALUE ...]
  [--json]``: the official score of one controller (a registered name, a trained-model folder or
  ``module:attr``) on a split: J1-J3, the displacement limit, admissibility (``isobridge.benchmark``);
  ``--ray [ADDRESS]`` shards the episodes over a Ray cluster (or a local Ray), with the same numbers;
- ``isobridge tune classical [--seeds 0-2] [--q22 LIST] [--beta LIST] [--out DIR] [--install] [--ray ADDRESS]`` and
  ``isobridge tune designs CONFIG... [--timesteps N] [--runs DIR] [--ray ADDRESS]``: Ray Tune trials of the
  classical gains and of training designs, written as the tables ``make tune`` and the design study write;
- ``isobridge train --algo {ppo,sac,td3,tqc,ppo_lstm,cma} [--seed S] [--timesteps N] [--config FILE] [--out DIR]
  [--overwrite]``: stable-baselines3 / sb3-contrib training (``isobridge.training``), or CMA-ES direct policy
  search (``isobridge.search``);
- ``isobridge convert-model DIR``: rewrite a model folder's pickled ``vecnormalize.pkl`` as
  ``normalization.json`` (this one step unpickles: only for folders you trust).

Bad arguments or files: exit status 2 and one line on stderr, no traceback; Ctrl-C: exit status 130.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

from .registry import REGISTRY
from .policies import ALGOS, SEARCH_ALGOS
from .controllers import PAPER_Q22_DEFAULT, ControllerError, paper_gain_kg
from .motions import MAX_PGA_G, UNITS, resolve
from .suites import suite as load_suite
from .params import ACTUATORS, DEFAULT_ACTUATOR, default_params, make_params
from .env import NO_RANDOMIZATION, equivalent_delay_s, fixed_draws, with_drawn_df
from .simulate import CONTROLLERS, simulate


class CliError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise CliError(message)


def _set_pairs(items: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    known = default_params()
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name:
            raise CliError(f"--set expects NAME=VALUE, got {item!r}")
        if name not in known:
            raise CliError(f"--set {name}: unknown parameter; known: {', '.join(known)}")
        try:
            out[name] = float(value)
        except ValueError:
            raise CliError(f"--set {name}={value}: {value!r} is not a number") from None
    return out


def _finite(name: str):
    def parse(s: str) -> float:
        try:
            v = float(s)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {s!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {s!r}")
        return v

    return parse


def _positive(name: str):
    finite = _finite(name)

    def parse(s: str) -> float:
        v = finite(s)
        if v <= 0:
            raise argparse.ArgumentTypeError(f"{name} must be > 0, got {s!r}")
        return v

    return parse


def _numbers(name: str):
    def parse(text: str) -> list[float]:
        try:
            out = [float(x) for x in text.split(",") if x.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name}: expected comma-separated numbers, got {text!r}") from None
        if not out or not all(math.isfinite(v) for v in out):
            raise argparse.ArgumentTypeError(f"{name}: expected comma-separated finite numbers, got {text!r}")
        return out
    return parse


def _seeds(s: str) -> list[int]:
    from .benchmark import parse_seeds

    try:
        return parse_seeds(s)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def _seed(s: str) -> int:
    if not s.isdigit() or int(s) >= 2**64:
        raise argparse.ArgumentTypeError(f"seed must be a whole number in [0, 2**64), got {s!r}")
    return int(s)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="isobridge", description="Sliding-isolated bridge with hybrid control (Rust core).")
    from ._version import __version__

    p.add_argument("--version", action="version", version=f"isobridge {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    pp = sub.add_parser("params", help="print the default parameters (SI), or those of a named actuator")
    pp.add_argument("--actuator", choices=list(ACTUATORS), default=None,
                    help="the parameters with this actuator preset: " + "; ".join(f"{k}: {v['summary']}" for k, v in ACTUATORS.items()))
    pp.add_argument("--json", action="store_true", help="print JSON (default: a table)")

    ps = sub.add_parser("simulate", help="simulate one record with an in-loop controller")
    ps.add_argument("--record", required=True, help="AT2/CSV path, 'artificial[:seed]' or 'fema:<farfield|nearfield>:<id>:<a|b>'")
    g = ps.add_mutually_exclusive_group()
    g.add_argument("--pga", type=_positive("--pga"), help="scale the record to this PGA, g")
    g.add_argument("--scale", type=_finite("--scale"), help="multiply the record by this factor")
    ps.add_argument("--dt", type=_finite("--dt"), default=None, help="time step of a one-column CSV/text record, s")
    ps.add_argument("--unit", choices=sorted(UNITS), default=None, help="acceleration unit of a CSV/text record (default g; an AT2 header states its own)")
    ps.add_argument("--max-pga", type=_positive("--max-pga"), default=MAX_PGA_G, metavar="G",
                    help=f"refuse a record file whose peak exceeds this, g (default {MAX_PGA_G:g}: a larger peak is almost always wrong units)")
    ps.add_argument("--controller", choices=CONTROLLERS, default="passive")
    ps.add_argument("--q22", type=_finite("--q22"), default=PAPER_Q22_DEFAULT, help=f"Q(2,2) of eq. (14), paper units (default {PAPER_Q22_DEFAULT:g})")
    ps.add_argument("--r", type=_finite("--r"), default=1.0, help="R of eq. (14) (default 1)")
    ps.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable)")
    ps.add_argument("--actuator", choices=list(ACTUATORS), default=None, help=f"the actuator preset (default {DEFAULT_ACTUATOR}; --set fields on top)")
    ps.add_argument("--seed", type=_seed, default=0, help="seed of the sensor noise (default 0)")
    ps.add_argument("--json", action="store_true", help="print JSON (default: a table)")

    pc = sub.add_parser("compare", help="passive vs the paper's law over a suite")
    pc.add_argument("--suite", default="farfield", help="farfield (default), nearfield or artificial")
    pc.add_argument("--pga", type=_positive("--pga"), default=None, help="scale every record to this PGA, g (default: as recorded)")
    pc.add_argument("--q22", type=_finite("--q22"), default=PAPER_Q22_DEFAULT)
    pc.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    pc.add_argument("--workers", type=int, default=2, help="threads (the Rust core releases the GIL)")
    pc.add_argument("--json", action="store_true", help="print JSON rows instead of the table")

    pe = sub.add_parser("evaluate", help="one episode of a named baseline or a trained model")
    pe.add_argument("--controller", required=True, metavar="NAME_OR_MODEL_PATH",
                    help=f"a registered name ({', '.join(REGISTRY)}), a model directory / model.zip, or module:attr")
    pe.add_argument("--record", required=True, help="as for simulate")
    g = pe.add_mutually_exclusive_group()
    g.add_argument("--pga", type=_positive("--pga"), help="scale the record to this PGA, g")
    g.add_argument("--scale", type=_finite("--scale"), help="multiply the record by this factor")
    pe.add_argument("--dt", type=_finite("--dt"), default=None, help="time step of a one-column CSV/text record, s")
    pe.add_argument("--unit", choices=sorted(UNITS), default=None, help="acceleration unit of a CSV/text record (default g; an AT2 header states its own)")
    pe.add_argument("--max-pga", type=_positive("--max-pga"), default=MAX_PGA_G, metavar="G",
                    help=f"refuse a record file whose peak exceeds this, g (default {MAX_PGA_G:g}: a larger peak is almost always wrong units)")
    pe.add_argument("--q22", type=_finite("--q22"), default=None, help=f"Q(2,2) of the `paper` controller (default {PAPER_Q22_DEFAULT:g})")
    pe.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter (repeatable)")
    pe.add_argument("--actuator", choices=list(ACTUATORS), default=None, help=f"the actuator preset (default {DEFAULT_ACTUATOR}; --set fields on top)")
    pe.add_argument("--seed", type=_seed, default=0, help="episode seed: sensor noise, and the draws with --randomize (default 0)")
    pe.add_argument("--randomize", action="store_true", help="draw friction and delay from their measured ranges, as in training")
    pe.add_argument("--json", action="store_true", help="print JSON (default: a table)")

    pb = sub.add_parser("bench", help="the official score of one controller on a split")
    who = pb.add_mutually_exclusive_group(required=True)
    who.add_argument("--all", action="store_true", help="every registered controller and every trained model under --models, as one ranked table")
    who.add_argument("--controller", metavar="SPEC",
                    help=f"a registered name ({', '.join(REGISTRY)}), a trained-model folder or model.zip, or module:attr (a class or "
                         "factory giving an obs -> action callable or a predict())")
    pb.add_argument("--split", choices=("test", "validation", "train"), default="test", help="the episodes (default test)")
    pb.add_argument("--seeds", default="0-4", type=_seeds, help="randomization seeds, e.g. 0-4 or 0,2,5 (default 0-4)")
    pb.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="override a parameter's default (repeatable)")
    pb.add_argument("--actuator", choices=list(ACTUATORS), default=None, help=f"the actuator preset (default {DEFAULT_ACTUATOR}; --set fields on top)")
    pb.add_argument("--json", action="store_true", help="print JSON (default: a table)")
    pb.add_argument("--no-progress", action="store_true", help="no progress bar")
    pb.add_argument("--models", default=None, help="with --all: the folder of <algo>/seed<S>/ trained models (default: baselines/models here, "
                                                   "else the shipped models of the checkout isobridge runs from)")
    pb.add_argument("--ray", nargs="?", const=True, default=False, metavar="ADDRESS",
                    help="shard the episodes over Ray: the cluster at ADDRESS (ray start --head prints it), or without one a local Ray "
                         "started here; the numbers are the local run's")

    pu = sub.add_parser("tune", help="Ray Tune: the classical gains, or a sweep of training designs (isobridge.tuning)")
    tsub = pu.add_subparsers(dest="what", required=True, parser_class=_Parser)
    tc = tsub.add_parser("classical", help="paper-retuned's Q22 and predictor's beta on the validation split, one trial per setting")
    tc.add_argument("--seeds", default="0-2", type=_seeds, help="randomization seeds (default 0-2)")
    tc.add_argument("--q22", type=_numbers("--q22"), default=None, help="comma-separated Q22 grid (default: isobridge.tuning.Q22_GRID)")
    tc.add_argument("--beta", type=_numbers("--beta"), default=None, help="comma-separated beta grid (default: isobridge.tuning.BETA_GRID)")
    tc.add_argument("--out", default=".", help="folder for tuning.json and tuning.md (default: here)")
    tc.add_argument("--install", action="store_true", help="also ship the choice as the package's tuned_baselines.json")
    td = tsub.add_parser("designs", help="train each design file as one trial; rewrite DESIGNS.md from the runs")
    td.add_argument("configs", nargs="+", metavar="CONFIG", help="design files, <name>_<algo>.yml (e.g. baselines/designs/ZA_ppo.yml)")
    td.add_argument("--timesteps", type=int, default=None, help="budget per design (default: each file's n_timesteps)")
    td.add_argument("--seed", type=_seed, default=0)
    td.add_argument("--runs", default="designs", help="folder of the runs and DESIGNS.md (default ./designs)")
    td.add_argument("--overwrite", action="store_true", help="replace existing runs of the same names")
    for q in (tc, td):
        q.add_argument("--ray", default=None, metavar="ADDRESS", help="the Ray cluster (default: a local Ray started here)")
        q.add_argument("--storage", default=None, help="where Tune keeps the trials (on a multi-node cluster: a path every node shares, "
                                                       "or s3://...; default: a temporary folder)")

    pt = sub.add_parser("train", help="train a policy with stable-baselines3")
    pt.add_argument("--algo", required=True, choices=ALGOS + SEARCH_ALGOS,
                    help="an SB3 learner (tqc and ppo_lstm, RecurrentPPO, from sb3-contrib), or cma: direct policy search (isobridge.search)")
    pt.add_argument("--seed", type=_seed, default=0)
    pt.add_argument("--timesteps", type=int, default=None, help="training budget in env steps (default: the config's n_timesteps); "
                                                                "cma runs whole generations within it, SB3 rounds it up to whole rollouts")
    pt.add_argument("--config", default=None, help="hyperparameter YAML, keyed by env id (default: the shipped one for --algo)")
    pt.add_argument("--out", default=None, help="output directory (default runs/<algo>/seed<S>)")
    pt.add_argument("--no-progress", action="store_true", help="no progress bar")
    pt.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard logs")
    pt.add_argument("--overwrite", action="store_true", help="replace an existing --out run folder (when the new run finishes)")

    pm = sub.add_parser("convert-model", help="rewrite a model folder's pickled normalization (vecnormalize.pkl) as JSON; "
                                              "this unpickles it: only for files you trust")
    pm.add_argument("folder", help="the model folder")
    return p


def cmd_params(args: argparse.Namespace) -> None:
    p = make_params(actuator=args.actuator)
    if args.json:
        print(json.dumps(p, indent=2))
    else:
        width = max(len(k) for k in p)
        for k, v in p.items():
            print(f"{k:<{width}}  {v:.6g}")


def _print_episode(out: dict[str, Any], as_json: bool) -> None:
    """One episode's metrics, as JSON or as a table (``params`` only in the JSON)."""
    if as_json:
        print(json.dumps(out, indent=2))
        return
    for k, v in out.items():
        if k != "params":
            print(f"{k:<24} {v:.6g}" if isinstance(v, float) else f"{k:<24} {v}")


def cmd_simulate(args: argparse.Namespace) -> None:
    params = make_params(_set_pairs(args.set), actuator=args.actuator)
    out = simulate(args.record, args.controller, q22=args.q22, r=args.r, params=params, pga_g=args.pga, scale=args.scale, seed=args.seed, dt=args.dt,
                   unit=args.unit, max_pga_g=args.max_pga)
    _print_episode(out, args.json)


def _mean_std(xs: Sequence[float]) -> str:
    n = len(xs)
    m = sum(xs) / n
    s = math.sqrt(sum((x - m) ** 2 for x in xs) / (n - 1)) if n > 1 else 0.0
    return f"{m:.3f} ± {s:.3f}"


def cmd_compare(args: argparse.Namespace) -> None:
    from .registry import IDEAL_ACTUATOR, PURE_DELAY
    from .controllers import PaperLaw
    from .evaluation import evaluate

    params = make_params(_set_pairs(args.set))
    if args.workers < 1:
        raise CliError(f"--workers must be >= 1, got {args.workers}")
    motions = load_suite(args.suite)
    if args.pga is not None:
        motions = [m.scaled_to_pga(args.pga) for m in motions]
    eq_ms = 1000 * equivalent_delay_s(params)
    pure = dict(params, **PURE_DELAY)
    # (name, in-loop controller or None for the sampled law, params)
    systems: list[tuple[str, str | None, dict[str, float]]] = [
        ("passive", "passive", params),
        ("paper, analytical (ideal actuator, in the loop)", "paper", dict(params, **IDEAL_ACTUATOR)),
        (f"paper, as on the table (sampled, actuator {eq_ms:.0f} ms equivalent)", None, params),
        ("paper, pure 48 ms delay (in the loop)", "paper", pure),
    ]
    keys = ("pga_g", "peak_abs_accel_g", "rms_abs_accel_g", "peak_rel_disp_m", "residual_disp_m", "peak_force_over_weight",
            "saturated_fraction", "tail_rms_abs_accel_g", "diverged", "stroke_exceeded")
    jobs = [(name, ctrl, p, m) for m in motions for name, ctrl, p in systems if ctrl is not None]

    def run(job: tuple[str, str, dict[str, float], Any]) -> dict[str, Any]:
        name, ctrl, p, m = job
        r = simulate(m, ctrl, q22=args.q22, params=p)
        return {"system": name, "record": m.name.split(" ")[0], **{k: r[k] for k in keys}}

    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run, jobs))
    sampled = next(name for name, ctrl, _ in systems if ctrl is None)
    df = evaluate(PaperLaw(args.q22, params=params), suite=motions, env_kwargs=dict(pga_g=None, params=params, stop_at_stroke=False, **NO_RANDOMIZATION),
                  progress=False, n_envs=64)
    rows += [{"system": sampled, "record": r["record"].split(" ")[0], **{k: r[k] for k in keys}} for r in df.to_dict("records")]
    if args.json:
        print(json.dumps(rows, indent=2))
        return
    passive = {r["record"]: r for r in rows if r["system"] == "passive"}
    scaled = f"scaled to {args.pga} g" if args.pga is not None else "as recorded"
    print(f"# Passive vs the paper's law (Q22 = {args.q22}), {args.suite} suite: {len(motions)} records {scaled}")
    print(f"# fmax {params['fmax']}, df {params['df']}, a {params['friction_rate_s_per_m']:.1f} s/m; actuator: {params['delay_s'] * 1000:.1f} ms "
          f"+ servo {params['servo_freq_hz']:g} Hz / {params['servo_damping_ratio']:g}, spring through actuator {int(params['spring_through_actuator'])}; "
          "mean ± std over records\n")
    cols = ["system", "peak accel (g)", "RMS accel (g)", "peak disp (mm)", "abs residual (mm)", "peak force / W",
            "peak accel / passive", "tail RMS accel (g)", "saturated", "stroke exceeded"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for name, _, _ in systems:
        rs = [r for r in rows if r["system"] == name]
        print("| " + " | ".join([
            name,
            _mean_std([r["peak_abs_accel_g"] for r in rs]),
            _mean_std([r["rms_abs_accel_g"] for r in rs]),
            _mean_std([1000 * r["peak_rel_disp_m"] for r in rs]),
            _mean_std([1000 * abs(r["residual_disp_m"]) for r in rs]),
            _mean_std([r["peak_force_over_weight"] for r in rs]),
            _mean_std([r["peak_abs_accel_g"] / passive[r["record"]]["peak_abs_accel_g"] for r in rs]),
            _mean_std([r["tail_rms_abs_accel_g"] for r in rs]),
            f"{sum(r['saturated_fraction'] for r in rs) / len(rs):.1%}",
            f"{sum(r['stroke_exceeded'] for r in rs)}/{len(rs)}",
        ]) + " |")


def cmd_evaluate(args: argparse.Namespace) -> None:
    from .registry import controller
    from .benchmark import resolve_controller
    from .evaluation import evaluate

    overrides = _set_pairs(args.set)
    params = make_params(with_drawn_df(overrides) if args.randomize else overrides, actuator=args.actuator)
    # The classical laws decode observations and scale commands with the episode's parameters.
    ctrl = controller(args.controller, args.q22, params) if args.q22 is not None else resolve_controller(args.controller, params=params)
    m = resolve(args.record, dt=args.dt, max_pga_g=args.max_pga, unit=args.unit)
    if args.pga is not None:
        m = m.scaled_to_pga(args.pga)
    elif args.scale is not None:
        m = m.scaled(args.scale)
    kwargs: dict[str, Any] = dict(pga_g=None, params=params, actuator=args.actuator, **ctrl.env_kwargs)
    if not args.randomize:
        kwargs.update(NO_RANDOMIZATION)
    else:  # the env draws what was not set; a drawn parameter given with --set is fixed at its value
        kwargs.update(params=overrides, **fixed_draws(overrides))
    row = evaluate(ctrl.controller, suite=[m], seeds=[args.seed], env_kwargs=kwargs, options=ctrl.options,
                   n_envs=1, progress=False, name=ctrl.name).iloc[0].to_dict()
    drawn = ("fmax", "df", "delay_s", "servo_freq_hz", "servo_damping_ratio")
    p = dict(params, **{k: float(row[k]) for k in drawn})

    out: dict[str, Any] = {k: _plain(v) for k, v in row.items() if k not in ("controller", "record_index", "seed", "record", *drawn[:2], *drawn[3:])}
    gain = paper_gain_kg(ctrl.q22, 1.0, p["weight_n"]) if ctrl.q22 is not None else 0.0
    out.update(record=m.name, controller=ctrl.name, gain_kg=gain, seed=args.seed, params=p)
    if ctrl.q22 is not None:
        out.update(q22=ctrl.q22, r=1.0)
    _print_episode(out, args.json)


def _plain(v: Any) -> Any:
    if hasattr(v, "item"):
        v = v.item()
    return v


def cmd_bench(args: argparse.Namespace) -> None:
    from .benchmark import bench, bench_all, table

    where: dict[str, Any] = {}
    if args.ray is not False:
        where = dict(executor="ray", address=None if args.ray is True else args.ray)
    if args.models is not None and not args.all:
        raise CliError("--models goes with --all (one controller is --controller DIR)")
    if args.all:
        results = bench_all(split=args.split, seeds=args.seeds, params=_set_pairs(args.set), actuator=args.actuator,
                            models_root=_models_root(args.models), progress=not args.no_progress, **where)
        print(json.dumps([dict(r) for r in results], indent=2) if args.json else table(results))
        return
    r = bench(args.controller, split=args.split, seeds=args.seeds, params=_set_pairs(args.set), progress=not args.no_progress, actuator=args.actuator,
              **where)
    if args.json:
        print(json.dumps(dict(r), indent=2))
        return
    for k, v in r.items():
        if k not in ("params", "options"):
            print(f"{k:<20} {v:.6g}" if isinstance(v, float) else f"{k:<20} {v}")


def _models_root(given: str | None) -> str | None:
    """The folder ``bench --all`` takes its trained models from: ``given`` (which must hold some), or
    ``baselines/models`` in the current folder, or the shipped models of the checkout this package
    runs from; None (with a note on stderr) when there are none."""
    import os

    from .benchmark import model_dirs, shipped_models_root

    if given is not None:
        if not os.path.isdir(given):
            raise CliError(f"--models {given}: no such folder")
        if not model_dirs(given):
            raise CliError(f"--models {given}: no trained models in it (folders <algo>/seed<S>/ holding meta.json and model.zip or policy.json)")
        return given
    for root in ("baselines/models", shipped_models_root()):
        if root is not None and os.path.isdir(root) and model_dirs(root):
            return root
    print("isobridge: note: no trained models found (no baselines/models here or beside the package): ranking the registered "
          "controllers only; --models DIR adds yours", file=sys.stderr)
    return None


def cmd_tune(args: argparse.Namespace) -> None:
    from . import tuning

    if args.what == "classical":
        t = tuning.tune_classical(args.seeds, args.q22 or tuning.Q22_GRID, args.beta or tuning.BETA_GRID, address=args.ray,
                                  storage=args.storage, out=args.out)
        paths = tuning.write_classical(t, args.out, install=args.install)
        print(tuning.classical_markdown(t))
        print("wrote " + ", ".join(paths))
        return
    runs = tuning.tune_designs(args.configs, args.runs, timesteps=args.timesteps, seed=args.seed, address=args.ray,
                               storage=args.storage, overwrite=args.overwrite)
    import os

    text = tuning.designs_table(args.configs, args.runs)
    with open(os.path.join(args.runs, "DESIGNS.md"), "w") as f:
        f.write(text)
    print(text)
    print(f"wrote {len(runs)} runs and {os.path.join(args.runs, 'DESIGNS.md')}")


def cmd_train(args: argparse.Namespace) -> None:
    from .training import train

    argv = ["isobridge"] + list(sys.argv[1:] if args.argv is None else args.argv)
    meta = train(args.algo, seed=args.seed, timesteps=args.timesteps, config=args.config, out_dir=args.out,
                 progress_bar=not args.no_progress, tensorboard=not args.no_tensorboard, cmdline=argv, overwrite=args.overwrite)
    kept = meta["kept_checkpoint"]
    done, budget = int(meta["timesteps_done"]), int(meta["n_timesteps"])
    if done > budget:  # SB3 stops at the end of the rollout (or training round) that reaches the budget
        print(f"isobridge: note: {done:,} env steps for a budget of {budget:,}: stable-baselines3 collects whole rollouts "
              f"(n_steps x n_envs) and stops at the end of the one that reaches the budget", file=sys.stderr)
    print(f"trained {args.algo} seed {args.seed}: {meta['timesteps_done']} steps in {meta['wall_time_s']:.0f} s; "
          f"kept the checkpoint at {kept.get('timesteps')} steps: validation peak accel / passive "
          f"{kept.get('val_peak_accel_ratio', float('nan')):.3f}, peak disp {1000 * kept.get('val_peak_disp_m', float('nan')):.1f} mm "
          f"(limit {1000 * kept.get('val_disp_limit_m', float('nan')):.1f} mm)")


def cmd_convert_model(args: argparse.Namespace) -> None:
    import os

    from .modelio import convert_pickled_normalization
    from .policies import load_model

    if not os.path.isdir(args.folder):
        raise CliError(f"{args.folder}: not a folder")
    # Everything is checked, and the converted folder loads without unpickling, before a pickle goes.
    written = convert_pickled_normalization(args.folder, verify=load_model)
    if not written:
        raise CliError(f"{args.folder}: no *vecnormalize.pkl to convert")
    for w in written:
        print(w if w.startswith("(") else f"wrote {w}")


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str, lineno: int, line: str | None = None) -> str:
    return f"isobridge: warning: {category.__name__}: {' '.join(str(message).split())}\n"


def main(argv: Sequence[str] | None = None) -> int:
    import os
    import warnings

    warnings.formatwarning = _one_line_warning  # a warning is one line on stderr, like an error
    try:
        args = build_parser().parse_args(argv)
        args.argv = argv
        {"params": cmd_params, "simulate": cmd_simulate, "compare": cmd_compare, "evaluate": cmd_evaluate,
         "bench": cmd_bench, "tune": cmd_tune, "train": cmd_train, "convert-model": cmd_convert_model}[args.command](args)
        sys.stdout.flush()  # here, so that a closed pipe is met inside the handlers below, not at exit
    except BrokenPipeError:  # output piped to `head` or `true`: stop quietly (and flush nothing more at exit)
        _quiet_stdout()
        return 0
    except ControllerError as e:  # the user's controller failed: its error, not bad input
        if os.environ.get("ISOBRIDGE_DEBUG"):
            raise
        print(f"isobridge: error: {_one_line(str(e))} (ISOBRIDGE_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    except (CliError, ValueError, OSError, RuntimeError) as e:
        if os.environ.get("ISOBRIDGE_DEBUG"):
            raise
        print(f"isobridge: error: {_one_line(str(e)) or type(e).__name__}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("isobridge: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("isobridge: error: out of memory", file=sys.stderr)
        return 1
    except Exception as e:  # noqa: BLE001 - anything else (a bug): one line, not a traceback
        if os.environ.get("ISOBRIDGE_DEBUG"):
            raise
        print(f"isobridge: error: {type(e).__name__}: {_one_line(str(e))} (ISOBRIDGE_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1
    return 0


def _one_line(text: str, limit: int = 800) -> str:
    """A message as one line of at most ``limit`` characters (a message can quote a whole input)."""
    msg = " ".join(text[: 4 * limit].split())
    return msg if len(msg) <= limit else msg[: limit - 3] + "..."


def _quiet_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit does not fail again."""
    import os

    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except OSError:
        pass


if __name__ == "__main__":
    sys.exit(main())
