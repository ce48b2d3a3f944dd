"""Controllers: passive, and the paper's instantaneous-optimal law with absolute-acceleration feedback.

Equation (14), ``u = -(1/R) b^T Q z'``, with ``b = {0, 1/m, 0}`` and only ``Q(2,2)`` non-zero, is a gain
``alpha = Q22 / (R m)`` on the absolute deck acceleration, with ``Q22``, ``R`` and ``m`` in the paper's
units (lb, in, s). ``Q22 = 100.62`` gives ``alpha = 7.77 lb s^2/in = 1360.7 kg = 0.6 m``.

Two ways to run the law, one gain function (in Rust):

- in the physics loop, at physics-step resolution (``simulate(..., controller="paper")``): exact, the
  delay-0 algebraic loop solved; this is the paper's analytical model and the benchmark's baseline;
- as an ``obs -> action`` policy on the gymnasium env (:class:`PaperLaw`), sampled at the control rate
  like any learned policy.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from . import _core
from .params import G, default_params

PAPER_Q22 = (0.0, 100.62, 167.59, 217.88)


def paper_gain_kg(q22: float = 100.62, r: float = 1.0, weight_n: float | None = None) -> float:
    """Gain of eq. (14) in SI (N per m/s^2 = kg) for Q(2,2) and R in the paper's units."""
    w = default_params()["weight_n"] if weight_n is None else weight_n
    return _core.paper_gain_kg(float(q22), float(r), float(w))


class PaperLaw:
    """The paper's law as a policy on ``SlidingBridge-v0`` observations: ``u = -alpha * measured z''``.

    Usable as ``policy(obs)`` or SB3-style ``policy.predict(obs)``; works on one observation or a batch.
    """

    def __init__(self, q22: float = 100.62, r: float = 1.0, params: Mapping[str, float] | None = None):
        p = dict(default_params(), **(params or {}))
        self.gain_kg = paper_gain_kg(q22, r, p["weight_n"])
        self.force_limit_n = p["force_limit_n"]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        accel = obs[..., 0:1].astype(np.float64) * G  # observation 0 is z''/g
        if self.force_limit_n == 0:
            return np.zeros_like(accel, dtype=np.float32)
        return np.clip(-self.gain_kg * accel / self.force_limit_n, -1.0, 1.0).astype(np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None


class Passive:
    """Zero command."""

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        return np.zeros(obs.shape[:-1] + (1,), dtype=np.float32)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None
