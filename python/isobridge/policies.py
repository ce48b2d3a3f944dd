"""Trained stable-baselines3 policies as plain controllers: ``obs -> action``, normalization included.

A trained model is a directory (``isobridge train`` writes it) holding

- ``model.zip``: the SB3 model (the checkpoint chosen on the validation split);
- ``vecnormalize.pkl``: its observation-normalization statistics (if it was trained with them);
- ``meta.json``: algorithm, seed, env arguments, git revision, budget (see ``isobridge.training``).

:func:`load_model` takes the directory or the ``model.zip`` inside it.
"""

from __future__ import annotations

import json
import os
import pickle
from typing import Any

import numpy as np

from . import _core

ALGOS = ("ppo", "sac", "td3")


class LearnedPolicy:
    """A loaded SB3 model with its normalization; ``policy(obs)`` or ``policy.predict(obs)``."""

    def __init__(self, model: Any, normalizer: Any | None, meta: dict[str, Any], path: str,
                 base: Any | None = None, residual_scale: float = 1.0):
        self.model = model
        # SB3's VecNormalize (live or unpickled): its normalize_obs applies the statistics, or passes
        # the observations through if it does not normalize them; None: no normalization.
        self.normalizer = normalizer
        self.base = base
        self.residual_scale = float(residual_scale)
        self.meta = meta
        self.path = path
        shape = model.observation_space.shape
        self.obs_dim = int(shape[0])
        self.n_pending = self.obs_dim - _core.OBS_MEASURED
        algo = meta.get("algo", type(model).__name__.lower())
        seed = meta.get("seed")
        self.name = f"{algo}" + (f" seed {seed}" if seed is not None else "")
        self.description = f"{algo.upper()} policy from {path}" + (" (residual on a classical base)" if base is not None else "")

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        return obs if self.normalizer is None else np.asarray(self.normalizer.normalize_obs(obs), dtype=np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(f"{self.path}: the model takes {self.obs_dim} observations, got {obs.shape[-1]} "
                             f"(evaluate it with n_pending = {self.n_pending})")
        action, _ = self.model.predict(self.normalize(obs), deterministic=True)
        action = np.asarray(action, dtype=np.float32)
        if self.base is not None:
            action = np.clip(np.asarray(self.base(obs), dtype=np.float32).reshape(action.shape) + self.residual_scale * action, -1.0, 1.0)
        return action

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        return self(obs), None


def _model_files(path: str) -> tuple[str, str]:
    path = os.fspath(path)
    if os.path.isdir(path):
        d, zip_path = path, os.path.join(path, "model.zip")
    else:
        d, zip_path = os.path.dirname(path) or ".", path
    if not os.path.isfile(zip_path):
        raise ValueError(f"{path}: no model.zip there (a model is the directory `isobridge train` writes, or its model.zip)")
    return d, zip_path


def load_model(path: str | os.PathLike[str]) -> LearnedPolicy:
    """Load a trained model (directory or ``model.zip``) with its normalization statistics."""
    d, zip_path = _model_files(os.fspath(path))
    meta_path = os.path.join(d, "meta.json")
    meta: dict[str, Any] = {}
    if os.path.isfile(meta_path):
        try:
            with open(meta_path) as f:
                meta = json.load(f)
        except json.JSONDecodeError as e:
            raise ValueError(f"{meta_path}: not valid JSON ({e})") from None
    try:
        import stable_baselines3 as sb3
    except ImportError as e:  # pragma: no cover - optional dependency
        raise RuntimeError("loading a model needs stable-baselines3: pip install 'isobridge[sb3]'") from e
    classes = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}
    algo = meta.get("algo")
    if algo is not None and algo not in classes:
        raise ValueError(f"{meta_path}: algo {algo!r} is not one of {ALGOS}")
    candidates = [classes[algo]] if algo else list(classes.values())
    model = None
    errors = []
    for cls in candidates:
        try:
            model = cls.load(zip_path, device="cpu")
            break
        except Exception as e:  # noqa: BLE001 - SB3 raises many kinds on a mismatched class
            errors.append(f"{cls.__name__}: {e}")
    if model is None:
        raise ValueError(f"{zip_path}: could not load as an SB3 model ({'; '.join(errors)})")
    normalizer = None
    norm_path = os.path.join(d, "vecnormalize.pkl")
    if os.path.isfile(norm_path):
        with open(norm_path, "rb") as f:
            normalizer = pickle.load(f)
    elif meta.get("normalize_obs"):
        raise ValueError(f"{d}: meta.json says the model was trained on normalized observations, but vecnormalize.pkl is missing")
    spec = meta.get("residual")
    return LearnedPolicy(model, normalizer, meta, os.fspath(path), residual_base(spec, meta_path),
                         float(spec.get("scale", 1.0)) if isinstance(spec, dict) else 1.0)


def residual_base(spec: Any, where: str = "residual") -> Any | None:
    """The classical controller a residual policy adds to: ``None``, or the registered name it was
    built from with the law's constants frozen (``{"controller": name, "law": ..., ..., "scale": s}``,
    stored with the model, so later re-tuning does not change it; the correction is ``scale`` times
    the policy's action, default 1). The former form ``{"controller": "predictor", "beta": b}`` loads too."""
    if spec is None:
        return None
    from .controllers import StiffnessPredictor, from_spec

    if not isinstance(spec, dict):
        raise ValueError(f"{where}: `residual` must be a mapping, got {spec!r}")
    if "law" in spec:
        try:
            return from_spec(spec)
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"{where}: `residual` {spec!r}: {e}") from None
    if spec.get("controller") != "predictor" or not isinstance(spec.get("beta"), (int, float)):
        raise ValueError(f"{where}: `residual` must name a classical law ({{law: ..., ...}}) or be {{controller: predictor, beta: <number>}}, got {spec!r}")
    return StiffnessPredictor(float(spec["beta"]))


__all__ = ["ALGOS", "LearnedPolicy", "load_model", "residual_base"]
