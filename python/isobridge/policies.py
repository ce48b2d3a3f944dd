"""Trained stable-baselines3 policies as plain controllers: ``obs -> action``, normalization included.

A trained model is a directory (``isobridge train`` writes it) holding

- ``model.zip``: the SB3 model (the checkpoint chosen on the validation split);
- ``normalization.json``: its observation-normalization statistics (if it was trained with them);
- ``meta.json``: algorithm, seed, env arguments, git revision, budget (see ``isobridge.training``).

:func:`load_model` takes the directory or the ``model.zip`` inside it, and runs no code from them:
nothing is unpickled (see :mod:`isobridge.modelio`).
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

import isobridge._core as _core

from .configfile import short
from .controllers import residual_base
from .modelio import (ALGOS, NORMALIZATION, PICKLED_NORMALIZATION, SEARCH_ALGOS, ModelFileError, algo_class, load_sb3, mlp_policy_name,
                      read_meta, read_normalization)
from .searchpolicy import load_policy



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
            action, state = self._act(self.normalize(obs)), None
        action = np.asarray(action, dtype=np.float32)
        if self.base is not None:
            action = np.clip(np.asarray(self.base(obs), dtype=np.float32).reshape(action.shape) + self.residual_scale * action, -1.0, 1.0)
        return action, state


    def _act(self, obs: np.ndarray) -> np.ndarray:
        """SB3's ``predict`` of a feed-forward policy, deterministic: the same operations, without
        its walk over every submodule to set evaluation mode on each call (about a quarter of an
        evaluation's time with the shipped MLPs); the mode is set when it is not already."""
        import torch as th

        policy = self.model.policy
        if policy.training:
            policy.set_training_mode(False)
        obs_tensor, vectorized = policy.obs_to_tensor(obs)
        with th.no_grad():
            actions = policy._predict(obs_tensor, deterministic=True)
        actions = actions.cpu().numpy().reshape((-1, *policy.action_space.shape))
        actions = policy.unscale_action(actions) if policy.squash_output else np.clip(actions, policy.action_space.low, policy.action_space.high)
        return actions if vectorized else actions.squeeze(axis=0)


def _model_files(path: str) -> tuple[str, str]:
    path = os.fspath(path)
    if os.path.isdir(path):
        d, zip_path = path, os.path.join(path, "model.zip")
    else:
        d, zip_path = os.path.dirname(path) or ".", path
    if not os.path.isfile(zip_path):
        raise ModelFileError(f"{path}: no model.zip there (a model is the directory `isobridge train` writes, or its model.zip)")
    return d, zip_path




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






__all__ = ["ALGOS", "SEARCH_ALGOS", "LearnedPolicy", "algo_class", "mlp_policy_name", "ModelFileError", "load_model", "read_meta", "residual_base"]
