"""Gymnasium wrappers for tools that build their own environments (rl-baselines3-zoo, RLlib, ...).

``ResidualAction`` is residual policy learning on the single env: the command sent is
``clip(base(obs) + scale * action, -1, 1)``, where ``base`` is a registered sampled classical law
(``predictor``, ``paper``, ``paper-retuned``) fed the raw observation. It is what ``isobridge train``
does on the batch engine (:class:`isobridge.sb3.ResidualActionVecEnv`), so a zoo run of the shipped
hyperparameters learns the same correction::

    env_wrapper:
      - isobridge.wrappers.ResidualAction: {base: predictor, scale: 1.0}

Put it below any observation normalization (the zoo does: ``env_wrapper`` wraps each env, and
``VecNormalize`` the vector of them), so that the base law sees physical observations.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np

from .configfile import short

#: The wrapper's dotted name, as it appears in ``env_wrapper`` of the hyperparameter files.
RESIDUAL_WRAPPER = "isobridge.wrappers.ResidualAction"


class ResidualAction(gym.Wrapper[np.ndarray, np.ndarray, np.ndarray, np.ndarray]):
    """Add a classical base law's command to the agent's action (see the module doc)."""

    def __init__(self, env: gym.Env, base: str = "predictor", scale: float = 1.0):
        from .controllers import residual_base
        from .registry import residual_spec_of

        super().__init__(env)
        self.spec_ = residual_spec_of(base, RESIDUAL_WRAPPER, scale)
        assert self.spec_ is not None
        self.base = residual_base(self.spec_)
        self.scale = float(self.spec_["scale"])
        self._obs: np.ndarray | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = obs
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._obs is None:
            raise RuntimeError("call reset() before step()")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.size != 1 or not np.isfinite(a[0]):
            raise ValueError(f"action must hold one finite value, got {action!r}")
        command = residual_command(self.base, self._obs[None, :], a, self.scale)
        obs, reward, terminated, truncated, info = self.env.step(command.reshape(1).astype(np.float32))
        self._obs = obs
        return obs, reward, terminated, truncated, info


def residual_command(base: Any, obs: np.ndarray, action: Any, scale: float) -> np.ndarray:
    """The residual command of each row, ``clip(base(obs) + scale * action, -1, 1)``, shape (N, 1),
    float64: what :class:`ResidualAction` and :class:`isobridge.sb3.ResidualActionVecEnv` send."""
    n = len(obs)
    total = np.asarray(base(obs), dtype=np.float64).reshape(n, -1) + scale * np.asarray(action, dtype=np.float64).reshape(n, -1)
    return np.clip(total, -1.0, 1.0)


def residual_of_wrapper(entry: Any, source: str) -> tuple[str, float]:
    """``(base, scale)`` of an ``env_wrapper`` hyperparameter naming :class:`ResidualAction` (a name,
    a one-key mapping of name to keyword arguments, or a list of one such entry); anything else is
    refused, naming it: ``isobridge train`` builds no other wrapper."""
    items = entry if isinstance(entry, list) else [entry]
    item = items[0] if len(items) == 1 else None
    if isinstance(item, str):
        name, kwargs = item, {}
    elif isinstance(item, dict) and len(item) == 1:
        name, kwargs = next(iter(item.items()))
    else:
        name, kwargs = None, None
    if name != RESIDUAL_WRAPPER:
        raise ValueError(f"{source}: `env_wrapper` may hold only {RESIDUAL_WRAPPER} for isobridge train, got {short(entry)}")
    kwargs = {} if kwargs is None else kwargs
    if not isinstance(kwargs, dict) or set(kwargs) - {"base", "scale"}:
        raise ValueError(f"{source}: {RESIDUAL_WRAPPER} takes `base` and `scale`, got {short(kwargs)}")
    return kwargs.get("base", "predictor"), kwargs.get("scale", 1.0)


__all__ = ["RESIDUAL_WRAPPER", "ResidualAction", "residual_command", "residual_of_wrapper"]
