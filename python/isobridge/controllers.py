"""Controllers: passive, and the paper's instantaneous-optimal law with absolute-acceleration feedback.

Equation (14), ``u = -(1/R) b^T Q z'``, with ``b = {0, 1/m, 0}`` and only ``Q(2,2)`` non-zero, is a gain
``alpha = Q22 / (R m)`` on the absolute deck acceleration, with ``Q22``, ``R`` and ``m`` in the paper's
units (lb, in, s). ``Q22 = 100.62`` gives ``alpha = 7.77 lb s^2/in = 1360.7 kg = 0.6 m``.

Two ways to run the law, one gain function (in Rust):

- in the physics loop, at physics-step resolution (``simulate(..., controller="paper")``): exact, the
  delay-0 algebraic loop solved; this is the paper's analytical model (Table 2);
- as an ``obs -> action`` policy on the gymnasium env (:class:`PaperLaw`), sampled at the control
  period from the measured signals and held over it, as the shake table's computer ran it and as
  any learned policy runs. The benchmark compares every contender this way (docs/MODEL.md).

The classical laws can cancel the static force of the inclined bearings, ``W sin(theta)``
(:func:`incline_force_n`), which the designer knows; the paper's published law does not.
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping

import numpy as np

import isobridge._core as _core

from .configfile import short
from .params import G, OBS, default_params

class ControllerError(Exception):
    """A controller of the user's (a ``module:attr``, a callable, a model's ``predict``) raised while
    it was built or asked for actions. Not a ValueError: the input to isobridge was fine, the
    controller's own code failed. The original exception is the ``__cause__``."""


def controller_failed(name: str, e: BaseException) -> ControllerError:
    """The :class:`ControllerError` for controller ``name`` having raised ``e``."""
    msg = " ".join(str(e).split()) or "(no message)"
    return ControllerError(f"controller {name!r} raised {type(e).__name__}: {msg}")


#: The paper's Q(2,2): passive and the three tested gains; the default is Table 1's (exported by the core).
PAPER_Q22 = tuple(_core.PAPER_Q22)
PAPER_Q22_DEFAULT: float = _core.PAPER_Q22_DEFAULT


def paper_gain_kg(q22: float = PAPER_Q22_DEFAULT, r: float = 1.0, weight_n: float | None = None) -> float:
    """Gain of eq. (14) in SI (N per m/s^2 = kg) for Q(2,2) and R in the paper's units."""
    w = default_params()["weight_n"] if weight_n is None else weight_n
    return _core.paper_gain_kg(float(q22), float(r), float(w))


def incline_force_n(params: Mapping[str, float] | None = None) -> float:
    """The gravity force of the inclined bearings on the deck's equation, ``W sin(theta)``, N: a
    command of this value cancels it (docs/MODEL.md: ``m z'' = ... - W sin(theta) + u``)."""
    p = dict(default_params(), **(params or {}))
    return float(p["weight_n"] * np.sin(np.radians(p["incline_deg"])))


class PaperLaw:
    """The paper's law as a policy on ``SlidingBridge-v1`` observations: ``u = -alpha * measured z''``
    (plus, with ``cancel_incline``, the constant :func:`incline_force_n`).

    Usable as ``policy(obs)`` or SB3-style ``policy.predict(obs)``; works on one observation or a batch.
    """

    def __init__(self, q22: float = PAPER_Q22_DEFAULT, r: float = 1.0, params: Mapping[str, float] | None = None, cancel_incline: bool = False):
        p = dict(default_params(), **(params or {}))
        self.q22, self.r, self.cancel_incline = float(q22), float(r), bool(cancel_incline)
        self.gain_kg = paper_gain_kg(q22, r, p["weight_n"])
        self.force_limit_n = p["force_limit_n"]
        self.offset_n = incline_force_n(p) if cancel_incline else 0.0

    def spec(self) -> dict[str, Any]:
        """The law's constants, enough to rebuild it (:func:`from_spec`; stored with residual policies)."""
        return {"law": "paper", "q22": self.q22, "r": self.r, "cancel_incline": self.cancel_incline}

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        a = OBS["abs_accel_g"]
        accel = obs[..., a:a + 1].astype(np.float64) * G
        if self.force_limit_n == 0:
            return np.zeros_like(accel, dtype=np.float32)
        return np.clip((self.offset_n - self.gain_kg * accel) / self.force_limit_n, -1.0, 1.0).astype(np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None


class Passive:
    """Zero command."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        return np.zeros(obs.shape[:-1] + (1,), dtype=np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None


class StiffnessPredictor:
    """A delay-compensated classical law: cancel a fraction ``beta`` of the *predicted* restoring force.

    At zero delay the paper's law is ``u = beta (k x + c x' + F_f)`` with ``beta = alpha / (m + alpha)``
    (its acceleration feedback makes the actuator carry that share of the spring, damper and friction
    forces). Across a 48 ms delay the friction share cannot be delivered: friction flips with every
    reversal of the sliding velocity, and a late cancellation doubles the jump instead of removing it.
    The spring and damper forces are smooth, so this law keeps only them and predicts them over the
    delay:

        u(t) = beta (k x^ + c v^) + W sin(theta),   x^ = x + v tau + a_rel tau^2 / 2,   v^ = v + a_rel tau,

    with ``tau`` = the observed equivalent delay (which includes the half control period the command
    is held), ``a_rel`` = measured deck acceleration minus table acceleration, ``k``, ``c`` the nominal
    spring and damper, and ``W sin(theta)`` the inclined bearings' static force (cancelled).
    ``beta`` is tuned on the validation split (``baselines/tune_classical.py``).
    """

    def __init__(self, beta: float, params: Mapping[str, float] | None = None):
        if not np.isfinite(beta):
            raise ValueError(f"beta must be finite, got {beta}")
        p = dict(default_params(), **(params or {}))
        m = p["weight_n"] / G
        self.beta = float(beta)
        self.k = m * (2 * np.pi / p["period_s"]) ** 2
        self.c = 2 * p["damping_ratio"] * np.sqrt(self.k * m)
        self.force_limit_n = p["force_limit_n"]
        self.stroke_m = p["stroke_limit_m"]
        self.offset_n = incline_force_n(p)
        obs = json.loads(_core.default_config_json())["obs"]
        self.vel_scale = obs["vel_scale_m_s"]
        self.delay_scale = obs["delay_scale_s"]

    def spec(self) -> dict[str, Any]:
        """The law's constants, enough to rebuild it (:func:`from_spec`; stored with residual policies)."""
        return {"law": "predictor", "beta": self.beta}

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float64)
        x = o[..., OBS["rel_disp_stroke"]] * self.stroke_m
        v = o[..., OBS["rel_vel_scaled"]] * self.vel_scale
        a_rel = (o[..., OBS["abs_accel_g"]] - o[..., OBS["ground_accel_g"]]) * G
        tau = o[..., OBS["equivalent_delay_scaled"]] * self.delay_scale
        x_hat = x + v * tau + 0.5 * a_rel * tau**2
        v_hat = v + a_rel * tau
        u = self.beta * (self.k * x_hat + self.c * v_hat) + self.offset_n
        if self.force_limit_n == 0:
            return np.zeros(o.shape[:-1] + (1,), dtype=np.float32)
        return np.clip(u / self.force_limit_n, -1.0, 1.0)[..., None].astype(np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None


def from_spec(spec: Mapping[str, Any]) -> "PaperLaw | StiffnessPredictor":
    """A sampled classical law from its :meth:`spec` (``{"law": "paper" | "predictor", ...}``)."""
    law = spec.get("law")
    if law == "paper":
        return PaperLaw(float(spec["q22"]), float(spec.get("r", 1.0)), cancel_incline=bool(spec.get("cancel_incline", False)))
    if law == "predictor":
        return StiffnessPredictor(float(spec["beta"]))
    raise ValueError(f"unknown classical law {law!r} in {dict(spec)!r}: expected 'paper' or 'predictor'")


def residual_base(spec: Any, where: str = "residual") -> Any | None:
    """The classical controller a residual policy adds to: ``None``, or the registered name it was
    built from with the law's constants frozen (``{"controller": name, "law": ..., ..., "scale": s}``,
    stored with the model, so later re-tuning does not change it; the correction is ``scale`` times
    the policy's action, default 1). The former form ``{"controller": "predictor", "beta": b}`` loads too."""
    if spec is None:
        return None
    if not isinstance(spec, dict):
        raise ValueError(f"{where}: `residual` must be a mapping, got {short(spec)}")
    if "law" in spec:
        try:
            return from_spec(spec)
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{where}: `residual` {short(spec)}: {e}") from None
    if spec.get("controller") != "predictor" or not isinstance(spec.get("beta"), (int, float)):
        raise ValueError(f"{where}: `residual` must name a classical law ({{law: ..., ...}}) or be {{controller: predictor, beta: <number>}}, got {short(spec)}")
    beta = float(spec["beta"])
    if not (math.isfinite(beta) and 0 <= beta <= 100):
        raise ValueError(f"{where}: residual.beta must be a finite number within [0, 100], got {short(spec['beta'])}")
    return StiffnessPredictor(beta)
