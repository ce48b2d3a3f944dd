"""Trained stable-baselines3 policies as plain controllers: ``obs -> action``, normalization included.

A trained model is a directory (``isobridge train`` writes it) holding

- ``model.zip``: the SB3 model (the checkpoint chosen on the validation split);
- ``normalization.json``: its observation-normalization statistics (if it was trained with them);
- ``meta.json``: algorithm, seed, env arguments, git revision, budget (see ``isobridge.training``).

:func:`load_model` takes the directory or the ``model.zip`` inside it, and runs no code from them:
nothing is unpickled (see :mod:`isobridge.modelio`).
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from . import _core
from .configfile import short
from .modelio import NORMALIZATION, PICKLED_NORMALIZATION, ModelFileError, load_sb3, read_json, read_normalization

#: The SB3 learners ``isobridge train`` runs, by rl-baselines3-zoo's names, and where each class lives:
#: ``tqc`` and ``ppo_lstm`` (RecurrentPPO) come from sb3-contrib.
_CLASSES = {"ppo": ("stable_baselines3", "PPO"), "sac": ("stable_baselines3", "SAC"), "td3": ("stable_baselines3", "TD3"),
            "tqc": ("sb3_contrib", "TQC"), "ppo_lstm": ("sb3_contrib", "RecurrentPPO")}
ALGOS = tuple(_CLASSES)
#: Learners that search policy parameters directly on the batch engine (isobridge.search).
SEARCH_ALGOS = ("cma",)


def algo_class(algo: str) -> Any:
    """The SB3 class that trains and loads ``algo`` (one of :data:`ALGOS`)."""
    import importlib

    if algo not in _CLASSES:
        raise ValueError(f"algo must be one of {ALGOS}, got {algo!r}")
    package, name = _CLASSES[algo]
    try:
        return getattr(importlib.import_module(package), name)
    except ImportError as e:  # pragma: no cover - optional dependency
        raise RuntimeError(f"{algo} needs {package.replace('_', '-')}: pip install 'isobridge[sb3]'") from e


def mlp_policy_name(cls: Any) -> str:
    """The multilayer-perceptron policy of an SB3 class (``MlpLstmPolicy`` for RecurrentPPO)."""
    return "MlpLstmPolicy" if "MlpLstmPolicy" in cls.policy_aliases else "MlpPolicy"


class LearnedPolicy:
    """A loaded SB3 model with its normalization; ``policy(obs)`` or ``policy.predict(obs)``.

    A recurrent model (``ppo_lstm``) carries its LSTM state: ``predict(obs, state, episode_start)``
    returns it with the action, as SB3's do (``isobridge.evaluate`` passes it along); calling it
    as ``policy(obs)`` then raises, since one observation alone does not determine its action."""

    def __init__(self, model: Any, normalizer: Any | None, meta: dict[str, Any], path: str,
                 base: Any | None = None, residual_scale: float = 1.0):
        self.model = model
        # Anything with SB3's normalize_obs (a live VecNormalize while training, a
        # modelio.Normalization when loaded); None: no normalization.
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
        self.recurrent = bool(getattr(model.policy, "lstm_actor", None) is not None)

    def normalize(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32)
        return obs if self.normalizer is None else np.asarray(self.normalizer.normalize_obs(obs), dtype=np.float32)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        if self.recurrent:
            raise TypeError(f"{self.path}: a recurrent policy; call predict(obs, state, episode_start), which returns its state")
        return self.predict(obs)[0]

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The deterministic command for ``obs`` (one row or a batch) and the policy's next state
        (None unless recurrent). ``deterministic`` is accepted for SB3's signature; the command is
        always the deterministic one."""
        obs = np.asarray(obs, dtype=np.float32)
        if obs.shape[-1] != self.obs_dim:
            raise ValueError(f"{self.path}: the model takes {self.obs_dim} observations, got {obs.shape[-1]} "
                             f"(evaluate it with n_pending = {self.n_pending})")
        if self.recurrent:
            action, state = self.model.predict(self.normalize(obs), state=state, episode_start=episode_start, deterministic=True)
        else:
            action, _ = self.model.predict(self.normalize(obs), deterministic=True)
            state = None
        action = np.asarray(action, dtype=np.float32)
        if self.base is not None:
            action = np.clip(np.asarray(self.base(obs), dtype=np.float32).reshape(action.shape) + self.residual_scale * action, -1.0, 1.0)
        return action, state


def _model_files(path: str) -> tuple[str, str]:
    path = os.fspath(path)
    if os.path.isdir(path):
        d, zip_path = path, os.path.join(path, "model.zip")
    else:
        d, zip_path = os.path.dirname(path) or ".", path
    if not os.path.isfile(zip_path):
        raise ModelFileError(f"{path}: no model.zip there (a model is the directory `isobridge train` writes, or its model.zip)")
    return d, zip_path


def read_meta(folder: str) -> dict[str, Any]:
    """A model folder's ``meta.json`` ({} when there is none), its fields checked."""
    meta_path = os.path.join(folder, "meta.json")
    if not os.path.exists(meta_path):
        return {}
    meta = read_json(meta_path, allow_nan=True)  # a record: NaN (no episode finished) is a fact
    if not isinstance(meta, dict):
        raise ModelFileError(f"{meta_path}: expected a JSON object, got {type(meta).__name__}")
    algo = meta.get("algo")
    if algo is not None and algo not in ALGOS + SEARCH_ALGOS:
        raise ModelFileError(f"{meta_path}: `algo` must be one of {', '.join(ALGOS + SEARCH_ALGOS)}, got {algo!r}")
    for key, kind in (("seed", int), ("n_pending", int), ("normalize_obs", bool), ("env_kwargs", dict)):
        v = meta.get(key)
        if v is not None and (not isinstance(v, kind) or (kind is int and isinstance(v, bool))):
            raise ModelFileError(f"{meta_path}: `{key}` must be {kind.__name__}, got {short(v)}")
    if meta.get("residual") is not None and not isinstance(meta["residual"], dict):
        raise ModelFileError(f"{meta_path}: `residual` must be a mapping or null, got {short(meta['residual'])}")
    return meta


def load_model(path: str | os.PathLike[str]) -> Any:
    """Load a trained model (directory or ``model.zip``) with its normalization statistics, or a
    direct-search policy (a directory with ``policy.json``, :mod:`isobridge.search`).
    Nothing is unpickled (see :mod:`isobridge.modelio`); errors name the file."""
    p = os.fspath(path)
    search = None
    if os.path.isdir(p) and os.path.isfile(os.path.join(p, "policy.json")) and not os.path.isfile(os.path.join(p, "model.zip")):
        search = (p, "policy.json")
    elif os.path.basename(p).endswith("policy.json") and os.path.isfile(p):
        search = (os.path.dirname(p) or ".", os.path.basename(p))
    if search is not None:
        from .search import load_policy

        return load_policy(*search)
    d, zip_path = _model_files(p)
    meta_path = os.path.join(d, "meta.json")
    meta = read_meta(d)
    spec = meta.get("residual")
    base = residual_base(spec, meta_path)  # checked before the weights are loaded
    algo = meta.get("algo")
    # Without a meta.json, try the classes of stable-baselines3 itself (sb3-contrib's need it).
    candidates = [algo_class(algo)] if algo else [algo_class(a) for a in ("ppo", "sac", "td3")]
    model = None
    errors = []
    for cls in candidates:
        try:
            model = load_sb3(zip_path, cls)
            break
        except ModelFileError as e:
            errors.append(str(e))
    if model is None:
        raise ModelFileError(errors[0] if len(errors) == 1 else f"{zip_path}: not a PPO, SAC or TD3 model ({'; '.join(errors)})")
    # The normalization that goes with this zip: model.zip -> normalization.json, final_model.zip ->
    # final_normalization.json.
    name = os.path.basename(zip_path)
    prefix = name[: -len("model.zip")] if name.endswith("model.zip") else ""
    norm_path = os.path.join(d, prefix + NORMALIZATION)
    pickled = os.path.join(d, prefix + PICKLED_NORMALIZATION)
    normalizer = None
    if os.path.exists(norm_path):
        normalizer = read_normalization(norm_path, int(model.observation_space.shape[0]))
    elif os.path.exists(pickled):
        raise ModelFileError(f"{pickled}: a pickle, which isobridge does not load (unpickling can run code). If you trust "
                             f"its source, convert it once: isobridge convert-model {d}")
    elif meta.get("normalize_obs"):
        raise ModelFileError(f"{meta_path}: says the model was trained on normalized observations, but {norm_path} is missing")
    scale = spec.get("scale", 1.0) if isinstance(spec, dict) else 1.0
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 1:
        raise ModelFileError(f"{meta_path}: residual.scale must be a number in (0, 1], got {short(scale)}")
    return LearnedPolicy(model, normalizer, meta, os.fspath(path), base, float(scale))


def residual_spec_of(residual: Any, source: str, scale: Any = 1.0) -> dict[str, Any] | None:
    """The classical base a residual policy is trained on, by its registered name (None: none),
    with the law's constants frozen and the correction's ``scale``: what ``meta.json`` stores."""
    if residual is None:
        return None
    from .registry import REGISTRY, baseline

    bases = [n for n in REGISTRY if hasattr(baseline(n).controller, "spec")]
    if residual not in bases:
        raise ValueError(f"{source}: `residual` must be a registered sampled classical law ({', '.join(bases)}) or absent, got {short(residual)}")
    if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale <= 1:
        raise ValueError(f"{source}: `residual_scale` must be a number in (0, 1], got {short(scale)}")
    return {"controller": residual, **baseline(residual).controller.spec(), "scale": float(scale)}


def residual_base(spec: Any, where: str = "residual") -> Any | None:
    """The classical controller a residual policy adds to: ``None``, or the registered name it was
    built from with the law's constants frozen (``{"controller": name, "law": ..., ..., "scale": s}``,
    stored with the model, so later re-tuning does not change it; the correction is ``scale`` times
    the policy's action, default 1). The former form ``{"controller": "predictor", "beta": b}`` loads too."""
    if spec is None:
        return None
    from .controllers import StiffnessPredictor, from_spec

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


__all__ = ["ALGOS", "SEARCH_ALGOS", "LearnedPolicy", "algo_class", "mlp_policy_name", "ModelFileError", "load_model", "read_meta", "residual_base", "residual_spec_of"]
