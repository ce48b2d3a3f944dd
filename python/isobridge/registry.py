"""The registry of named controllers (``REGISTRY``: name -> factory), and loading of trained models,
behind one name space: the CLI, :func:`isobridge.evaluate`, :func:`isobridge.bench`, the comparison
and training's residual base resolve names here. (Formerly ``isobridge.baselines``, which still imports.)

Every baseline is evaluated on the *same* episodes as the others: it changes only the controller and,
where its definition says so, fixes parts of each drawn episode through reset options (which keeps
the draws paired: a fixed value replaces the drawn one, it does not shift the random stream).

Every contender runs as the shake table's computer ran the paper's law: an ``obs -> action`` policy
sampled at the control period (10 ms) from the measured signals, its command held over the period
and passed through the actuator. Only ``paper-ideal`` runs in the physics loop (at the physics step, with the
ideal actuator): it is the paper's analytical model, a reference that no real controller can reach,
and it is kept out of the ranking (``Controller.in_loop``).

| name                  | controller                                                   | episode changes     |
|-----------------------|--------------------------------------------------------------|---------------------|
| `passive`             | no command (high-friction bearings, friction drawn as usual) |                     |
| `passive-lowfriction` | no command                                                   | fmax 0.12, df 0.11  |
| `paper-ideal`         | eq. (14), Q22 = 100.62, in the physics loop (reference)      | ideal actuator      |
| `paper`               | eq. (14), Q22 (default 100.62), sampled, with the actuator   |                     |
| `paper-retuned`       | eq. (14) with Q22 re-tuned on the validation split, incline cancelled |            |
| `predictor`           | :class:`~isobridge.controllers.StiffnessPredictor`, beta tuned likewise |          |

The tuned constants live in ``isobridge/data/tuned_baselines.json``, written by
``baselines/tune_classical.py`` together with the validation numbers that chose them.

Anything else is taken as the path of a trained model (``model.zip`` or the directory holding it,
with its ``normalization.json``): see :func:`load_model`, which unpickles nothing.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import sys
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any, Callable, Mapping

import numpy as np

from .configfile import short
from .controllers import PAPER_Q22_DEFAULT, PaperLaw, StiffnessPredictor, controller_failed
from .params import actuator_fields

LOW_FRICTION = {"fmax": 0.12, "df": 0.11}
#: The fields of an actuator preset that are the integration scheme's, not the actuator's: parameter
#: sets laid over a user's leave them to the user (``params=isobridge.params.RK4`` stays RK4).
SCHEME_FIELDS = ("physics_dt_s", "wen_map")
#: The ideal actuator of the paper's analytical model (Table 2; the ``ideal`` preset's fields but the
#: scheme's): no delay, no servo loop, no lag, a physical spring, unfiltered sensors, the computer at 10 ms.
IDEAL_ACTUATOR = {k: v for k, v in actuator_fields("ideal").items() if k not in SCHEME_FIELDS}
#: The bare 48 ms transport delay and nothing else (the harder variant; the ``pure-delay`` preset's fields but the scheme's).
PURE_DELAY = {k: v for k, v in actuator_fields("pure-delay").items() if k not in SCHEME_FIELDS}


@dataclass(frozen=True)
class Controller:
    """A controller ready for :func:`isobridge.evaluate`: what to pass as ``controller``, which
    reset ``options`` its definition fixes, and the env arguments it needs."""

    name: str
    controller: Any
    options: Mapping[str, float] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    description: str = ""
    q22: float | None = None
    #: Runs in the physics loop (a reference, not a contender: it is not sampled like a computer).
    in_loop: bool = False
    #: A contender of the ranking; references (the in-loop analytical model, the low-friction bearings
    #: that set the displacement limit) are listed but not ranked.
    ranked: bool = True


@lru_cache(maxsize=1)
def tuned() -> dict[str, Any]:
    """The tuned constants of ``paper-retuned`` and ``predictor`` (and how they were chosen)."""
    text = resources.files("isobridge").joinpath("data/tuned_baselines.json").read_text()
    return json.loads(text)


def _paper(q22: float | None = None, params: Mapping[str, float] | None = None) -> Controller:
    q = PAPER_Q22_DEFAULT if q22 is None else float(q22)
    if not np.isfinite(q) or q < 0:
        raise ValueError(f"--q22 must be a finite number >= 0, got {q22}")
    return Controller("paper", PaperLaw(q, params=params), description=f"eq. (14), Q22 = {q:g}, sampled at the control period, through the actuator", q22=q)


def _paper_retuned(params: Mapping[str, float] | None = None) -> Controller:
    q = float(tuned()["paper_retuned_q22"])
    return Controller("paper-retuned", PaperLaw(q, params=params, cancel_incline=True),
                      description=f"eq. (14), Q22 = {q:g} (re-tuned for the actuator), incline cancelled", q22=q)


def _predictor(params: Mapping[str, float] | None = None) -> Controller:
    beta = float(tuned()["predictor_beta"])
    return Controller("predictor", StiffnessPredictor(beta, params=params), description=f"delay-compensated stiffness cancellation, beta = {beta:g}")


#: The named controllers: name -> factory (given the episode's parameters, which the classical laws
#: decode their observations and scale their commands with). The CLI's choices, :func:`isobridge.evaluate`,
#: :func:`isobridge.bench`, the comparison and training's residual base all resolve names here.
REGISTRY: dict[str, Callable[..., Controller]] = {
    "passive": lambda params=None: Controller("passive", "passive", description="no command, high-friction bearings"),
    "passive-lowfriction": lambda params=None: Controller("passive-lowfriction", "passive", dict(LOW_FRICTION),
                                              description="no command, low-friction bearings (fmax 0.12, df 0.11): the displacement yardstick",
                                              ranked=False),
    "paper-ideal": lambda params=None: Controller("paper-ideal", f"paper:{PAPER_Q22_DEFAULT}", dict(IDEAL_ACTUATOR),
                                      description=f"eq. (14), Q22 = {PAPER_Q22_DEFAULT:g}, in the physics loop, ideal actuator: the analytical reference",
                                      q22=PAPER_Q22_DEFAULT, in_loop=True, ranked=False),
    "paper": _paper,
    "paper-retuned": _paper_retuned,
    "predictor": _predictor,
}
BASELINE_NAMES = tuple(REGISTRY)


def baseline(name: str, q22: float | None = None, params: Mapping[str, float] | None = None) -> Controller:
    """The registered controller called ``name`` (see the module table), for episodes with ``params``
    (default: the defaults). ``q22`` applies to ``paper`` only."""
    if q22 is not None and name != "paper":
        raise ValueError(f"--q22 applies to the `paper` controller only, not {name!r}")
    if name not in REGISTRY:
        raise ValueError(f"unknown controller {name!r}: known names are {', '.join(BASELINE_NAMES)}, or give a model path")
    return _paper(q22, params) if name == "paper" else REGISTRY[name](params=params)


def controller(name_or_path: str, q22: float | None = None, params: Mapping[str, float] | None = None) -> Controller:
    """A baseline by name, or a trained model by path (``model.zip`` or its directory)."""
    if name_or_path in BASELINE_NAMES:
        return baseline(name_or_path, q22, params)
    if os.path.exists(name_or_path):
        if q22 is not None:
            raise ValueError("--q22 applies to the `paper` controller only, not to a model")
        from .policies import load_model

        policy = load_model(name_or_path)
        return Controller(policy.name, policy, env_kwargs={"n_pending": policy.n_pending}, description=policy.description)
    raise ValueError(f"controller {name_or_path!r} is neither a known name ({', '.join(BASELINE_NAMES)}) nor an existing model path")


# ---- Controllers by specification ------------------------------------------------------------------


def load_spec(spec: str) -> Any:
    """A controller from ``module:attr``: a class or a factory (called with no arguments) giving an
    ``obs -> action`` callable or an object with a gym-style ``predict``; or such a callable itself.
    The current directory is importable, as with ``python -m``."""
    mod_name, _, attr = spec.partition(":")
    if not mod_name or not attr:
        raise ValueError(f"controller {spec!r}: expected module:attr")
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        module = importlib.import_module(mod_name)
    except ImportError as e:
        raise ValueError(f"controller {spec!r}: cannot import module {mod_name!r} ({e})") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"controller {spec!r}: module {mod_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if inspect.isclass(obj) or (callable(obj) and not hasattr(obj, "predict") and _takes_no_arguments(obj)):
        try:
            obj = obj()
        except (Exception, SystemExit) as e:  # the user's factory failed (or tried to exit): say whose it was
            raise controller_failed(spec, e) from e
    if not (hasattr(obj, "predict") or callable(obj)):
        raise ValueError(f"controller {spec!r} is neither an obs -> action callable nor has predict()")
    return obj


def _takes_no_arguments(f: Callable[..., Any]) -> bool:
    try:
        params = inspect.signature(f).parameters.values()
    except (TypeError, ValueError):
        return False
    return all(p.default is not p.empty or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in params)


def in_loop_paper(spec: str) -> Controller:
    """``paper:<Q22>``: the paper's law at that Q22 in the physics loop, on the episode's actuator (not
    sampled like the table's computer: a reference, listed and not ranked)."""
    text = spec.partition(":")[2]
    try:
        q = float(text)
    except ValueError:
        raise ValueError(f"controller {spec!r}: expected paper:<Q22>, Q22 a number") from None
    if not np.isfinite(q) or q < 0:
        raise ValueError(f"controller {spec!r}: Q22 must be a finite number >= 0")
    return Controller(spec, f"paper:{q:g}", description=f"eq. (14), Q22 = {q:g}, in the physics loop, through the episode's actuator",
                      q22=q, in_loop=True, ranked=False)


def resolve_controller(spec: Any, params: Mapping[str, float] | None = None) -> Any:
    """A :class:`isobridge.registry.Controller` for a registered name, a trained-model folder or
    ``model.zip``, ``module:attr``, or a controller object (callable or with ``predict``)."""
    if isinstance(spec, Controller):
        return spec
    if isinstance(spec, str):
        if spec.startswith("paper:") and not os.path.exists(spec):
            return in_loop_paper(spec)
        if ":" in spec and not os.path.exists(spec):
            obj = load_spec(spec)
            return Controller(spec, obj, description=f"user controller {spec}")
        return controller(spec, params=params)
    if hasattr(spec, "predict") or callable(spec):
        return Controller(getattr(spec, "__name__", type(spec).__name__), spec)
    raise ValueError(f"controller {spec!r}: expected a registered name, a model folder, module:attr or a controller object")


def residual_spec_of(residual: Any, source: str, scale: Any = 1.0) -> dict[str, Any] | None:
    """The classical base a residual policy is trained on, by its registered name (None: none),
    with the law's constants frozen and the correction's ``scale``: what ``meta.json`` stores."""
    if residual is None:
        return None
    bases = [n for n in REGISTRY if hasattr(baseline(n).controller, "spec")]
    if residual not in bases:
        raise ValueError(f"{source}: `residual` must be a registered sampled classical law ({', '.join(bases)}) or absent, got {short(residual)}")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 1:
        raise ValueError(f"{source}: `residual_scale` must be a number in (0, 1], got {short(scale)}")
    return {"controller": residual, **baseline(residual).controller.spec(), "scale": float(scale)}


__all__ = ["in_loop_paper", "residual_spec_of", "load_spec", "resolve_controller", "BASELINE_NAMES", "IDEAL_ACTUATOR", "LOW_FRICTION", "PURE_DELAY", "REGISTRY", "Controller", "baseline", "controller", "tuned"]
