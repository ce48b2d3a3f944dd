"""The direct search's policies (:mod:`isobridge.search`) as controllers: the policy families, the
policy itself and its file, ``policy.json``, read back without running code.

A search policy is ``clip(base(obs) + f(obs; w), -1, 1)``: a correction ``f`` of a :class:`Family`
with weights ``w``, on top of a classical base law stored with it by its constants (or none).
"""

from __future__ import annotations

import os
from typing import Any, Mapping, Sequence

import numpy as np

import isobridge._core as _core

from .configfile import short
from .controllers import residual_base
from .modelio import ModelFileError, read_json, read_meta

POLICY_FILE = "policy.json"
FORMAT = "isobridge-search-policy/1"
#: The most hidden units an ``mlp-residual`` policy may have.
MAX_HIDDEN = 256


class Family:
    """A policy family: how many parameters a policy of ``n_obs`` inputs has, and its correction
    ``f(obs; w)`` for one parameter vector or one per row (``w`` of shape (P,) or (N, P))."""

    name = "linear-residual"
    hidden = 0

    def size(self, n_obs: int) -> int:
        return n_obs + 1

    def n_obs(self, size: int) -> int | None:
        """The inputs of a policy with ``size`` parameters (None: no whole number fits)."""
        return size - 1

    def correction(self, o: np.ndarray, w: np.ndarray) -> np.ndarray:
        return (o * w[..., :-1]).sum(axis=-1) + w[..., -1]

    def start(self, n_obs: int, sigma0: float, hidden_sigma: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """The search's first mean (the base law itself) and each parameter's initial spread."""
        return np.zeros(self.size(n_obs)), np.full(self.size(n_obs), sigma0)

    def to_json(self) -> dict[str, Any]:
        return {"family": self.name}


class MlpFamily(Family):
    name = "mlp-residual"

    def __init__(self, hidden: int):
        self.hidden = int(hidden)

    def size(self, n_obs: int) -> int:
        return self.hidden * (n_obs + 2) + 1

    def n_obs(self, size: int) -> int | None:
        d, r = divmod(size - 1 - 2 * self.hidden, self.hidden)
        return d if r == 0 and d >= 1 else None

    def correction(self, o: np.ndarray, w: np.ndarray) -> np.ndarray:
        h, d = self.hidden, o.shape[-1]
        W = w[..., : h * d].reshape(w.shape[:-1] + (h, d))
        b, v, c = w[..., h * d: h * d + h], w[..., h * d + h: h * d + 2 * h], w[..., -1]
        z = np.tanh(np.einsum("...hd,...d->...h", W, o) + b)
        return (z * v).sum(axis=-1) + c

    def start(self, n_obs: int, sigma0: float, hidden_sigma: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        h = self.hidden
        x0 = np.zeros(self.size(n_obs))
        x0[: h * n_obs] = rng.normal(scale=1.0 / np.sqrt(n_obs), size=h * n_obs)
        spread = np.full(self.size(n_obs), sigma0)
        spread[: h * n_obs + h] = hidden_sigma
        return x0, spread

    def to_json(self) -> dict[str, Any]:
        return {"family": self.name, "hidden": self.hidden}


FAMILIES = ("linear-residual", "mlp-residual")


def family_of(name: Any, hidden: Any = None, where: str = "family") -> Family:
    """The family called ``name`` (``hidden`` units for ``mlp-residual``); errors name ``where``."""
    if name == "linear-residual":
        if hidden is not None:
            raise ValueError(f"{where}: `hidden` is for the mlp-residual family only")
        return Family()
    if name == "mlp-residual":
        if isinstance(hidden, bool) or not isinstance(hidden, int) or not 1 <= hidden <= MAX_HIDDEN:
            raise ValueError(f"{where}: `hidden` must be a whole number of units in [1, {MAX_HIDDEN}], got {short(hidden)}")
        return MlpFamily(hidden)
    raise ValueError(f"{where}: `family` must be one of {', '.join(FAMILIES)}, got {short(name)}")


def base_of(spec: Mapping[str, Any] | None) -> Any:
    """The residual base a search policy adds its correction to (None: none), from its stored spec."""
    return residual_base(dict(spec) if spec is not None else None, "residual")


def act(obs: np.ndarray, w: np.ndarray, base: Any, family: Family) -> np.ndarray:
    """``clip(base(obs) + f(obs; w), -1, 1)`` as (..., 1) float32: ``w`` one parameter vector, or one
    per row (the population). The search ranks and the kept policy acts with the same arithmetic."""
    o = np.asarray(obs, dtype=np.float64)
    a = family.correction(o, w)
    if base is not None:
        a = a + np.asarray(base(obs), dtype=np.float64)[..., 0]
    return np.clip(a, -1.0, 1.0)[..., None].astype(np.float32)


class SearchPolicy:
    """``obs -> clip(base(obs) + f(obs; w), -1, 1)`` of a :class:`Family`, on one observation or a batch."""

    def __init__(self, weights: Sequence[float], base_spec: Mapping[str, Any] | None, meta: Mapping[str, Any] | None = None,
                 path: str = "(search)", family: Family | None = None):
        self.family = family if family is not None else Family()
        w = np.asarray(weights, dtype=np.float64)
        n_obs = self.family.n_obs(w.size) if w.ndim == 1 else None
        if n_obs is None or not _core.OBS_MEASURED <= n_obs <= _core.OBS_MEASURED + _core.MAX_PENDING or not np.isfinite(w).all():
            lo, hi = self.family.size(_core.OBS_MEASURED), self.family.size(_core.OBS_MEASURED + _core.MAX_PENDING)
            raise ValueError(f"{path}: weights must be {lo} + "
                             f"{self.family.size(_core.OBS_MEASURED + 1) - lo} k finite numbers (k past commands), at most {hi}, for the "
                             f"{self.family.name} family; got {w.size}")
        self.weights = w
        self.base_spec = dict(base_spec) if base_spec is not None else None
        self.base = base_of(self.base_spec)
        self.meta = dict(meta or {})
        self.path = path
        self.obs_dim = n_obs
        self.n_pending = self.obs_dim - _core.OBS_MEASURED
        seed = self.meta.get("seed")
        self.name = "cma" + (f" seed {seed}" if seed is not None else "")
        self.description = f"CMA-ES {self.family.name} policy from {path}" + (f" (on {self.base_spec.get('controller', 'a classical law')})" if self.base_spec else "")

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        d = np.shape(obs)[-1]
        if d != self.obs_dim:
            raise ValueError(f"{self.path}: the policy takes {self.obs_dim} observations, got {d} "
                             f"(evaluate it with n_pending = {self.n_pending})")
        return act(obs, self.weights, self.base, self.family)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None

    def to_json(self) -> dict[str, Any]:
        # What each weight multiplies (linear), or the hidden layer's inputs (mlp): for the reader, not read back.
        inputs = list(_core.OBS_FIELDS) + [f"pending_{k + 1}" for k in range(self.n_pending)]
        return {"format": FORMAT, **self.family.to_json(), "weights": self.weights.tolist(), "residual": self.base_spec,
                "features": inputs + (["bias"] if self.family.hidden == 0 else [])}


def load_policy(folder: str, name: str = POLICY_FILE) -> SearchPolicy:
    """A search policy from its folder (``policy.json``, checked; ``meta.json`` if there)."""
    path = os.path.join(folder, name)
    d = read_json(path)
    if not isinstance(d, dict) or d.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a search policy (format {FORMAT})")
    try:
        family = family_of(d.get("family"), d.get("hidden"), path)
    except ValueError as e:
        raise ModelFileError(str(e)) from None
    w = d.get("weights")
    if not isinstance(w, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in w):
        raise ModelFileError(f"{path}: `weights` must be a list of numbers")
    if d.get("residual") is not None and not isinstance(d["residual"], dict):
        raise ModelFileError(f"{path}: `residual` must be a mapping or null")
    try:
        return SearchPolicy(w, d.get("residual"), read_meta(folder), folder, family)
    except ValueError as e:
        raise ModelFileError(f"{path}: {e}") from None


__all__ = ["FAMILIES", "FORMAT", "MAX_HIDDEN", "POLICY_FILE", "Family", "MlpFamily", "SearchPolicy", "family_of", "load_policy"]
