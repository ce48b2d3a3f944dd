"""A stable-baselines3 ``VecEnv`` over the Rust batch engine: PPO, SAC and TD3 train on it directly.

    from stable_baselines3 import PPO
    from isobridge.sb3 import make_vec_env
    venv = make_vec_env(8, seed=0, suite="farfield")
    PPO("MlpPolicy", venv).learn(10_000)

Same-step reset as SB3 expects: when a row's episode ends, ``step_wait`` returns the first observation
of the next episode, with the last one in ``infos[i]["terminal_observation"]`` and
``infos[i]["TimeLimit.truncated"]`` set when the episode was cut by its end rather than terminated.
Observations are fresh arrays every step (SB3 keeps references).

**PyTorch threads.** Left alone, PyTorch starts one thread per core, and they fight the batch
engine's workers for the same cores: PPO's frames per second fall about 15x. So the VecEnv sets
PyTorch to ``torch_threads`` (default 1; the engine uses the other cores) when it is built, unless
the environment variable ``ISOBRIDGE_TORCH_THREADS`` says otherwise (a number, or ``keep`` to leave
PyTorch as it is); ``torch_threads=None`` leaves it too. ``seed`` and ``set_options`` take
effect at the next ``reset``, per SB3's convention; ``get_attr``, ``set_attr`` and ``env_method``
address the per-row :class:`~isobridge.env.SlidingBridgeEnv` that draws each row's episodes.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvWrapper
except ImportError as e:  # pragma: no cover - optional dependency
    raise ImportError("isobridge.sb3 needs stable-baselines3: pip install 'isobridge[sb3]'") from e

from .vector import SlidingBridgeVectorEnv
from .wrappers import residual_command


def set_torch_threads(n: int | None) -> int | None:
    """Set PyTorch's CPU threads to ``n`` (None: leave them), ``ISOBRIDGE_TORCH_THREADS`` overriding
    (a number, or ``keep``). Returns the number set, or None."""
    import os

    env = os.environ.get("ISOBRIDGE_TORCH_THREADS", "").strip()
    if env:
        if env == "keep":
            return None
        if not env.isdigit() or int(env) < 1:
            raise ValueError(f"ISOBRIDGE_TORCH_THREADS must be a whole number >= 1 or 'keep', got {env!r}")
        n = int(env)
    if n is None:
        return None
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"torch_threads must be a whole number >= 1 or None, got {n!r}")
    import torch

    torch.set_num_threads(n)
    return n


class IsobridgeVecEnv(VecEnv):
    """``n_envs`` bridges for stable-baselines3; keyword arguments are those of ``SlidingBridge-v1``."""

    def __init__(self, n_envs: int = 1, torch_threads: int | None = 1, **env_kwargs: Any):
        set_torch_threads(torch_threads)
        self.venv = SlidingBridgeVectorEnv(num_envs=n_envs, autoreset_mode=AutoresetMode.SAME_STEP, **env_kwargs)
        super().__init__(n_envs, self.venv.single_observation_space, self.venv.single_action_space)
        self._actions: Any = None

    def reset(self) -> np.ndarray:
        obs, info = self.venv.reset_rows(list(range(self.num_envs)), list(self._seeds), list(self._options))
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{k: info[k][i] for k in ("record", "pga_g", "fmax", "df", "delay_s")} for i in range(self.num_envs)]
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions  # read and checked by the step (float32 or float64 without a conversion)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, dones, finals = self.venv.step_sb3(self._actions)
        self._actions = None
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i, (final_obs, metrics, time_limit) in finals.items():
            infos[i] = {
                "terminal_observation": final_obs,
                "TimeLimit.truncated": time_limit,
                "episode_metrics": {k: v for k, v in metrics.items() if k != "params"},
            }
        return obs, rewards, dones, infos

    def close(self) -> None:
        pass

    def _rows(self, indices: VecEnvIndices) -> list[Any]:
        return [self.venv.envs[i] for i in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(env, attr_name) for env in self._rows(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for env in self._rows(indices):
            setattr(env, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        return [getattr(env, method_name)(*method_args, **method_kwargs) for env in self._rows(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


class ResidualActionVecEnv(VecEnvWrapper):
    """Residual policy learning: the command sent is ``clip(base(obs) + scale * action, -1, 1)``.

    ``base`` is a stateless ``obs -> action`` controller (e.g. :class:`~isobridge.controllers.StiffnessPredictor`)
    fed the raw observations; the agent learns only the correction. Put it *under* ``VecNormalize``
    so that ``base`` sees physical observations.
    """

    def __init__(self, venv: VecEnv, base: Any, scale: float = 1.0):
        super().__init__(venv)
        if not (np.isfinite(scale) and 0 < scale <= 1):
            raise ValueError(f"residual scale must be in (0, 1], got {scale}")
        self.base = base
        self.scale = float(scale)
        self._obs: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise RuntimeError("step_async() before reset()")
        self.venv.step_async(residual_command(self.base, self._obs, actions, self.scale))

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs
        return obs, rewards, dones, infos


def make_vec_env(n_envs: int = 1, seed: int | None = None, torch_threads: int | None = 1, **env_kwargs: Any) -> IsobridgeVecEnv:
    """An :class:`IsobridgeVecEnv`; with ``seed``, row ``i`` is seeded ``seed + i`` at the first reset.
    PyTorch is set to ``torch_threads`` (see the module doc)."""
    venv = IsobridgeVecEnv(n_envs, torch_threads=torch_threads, **env_kwargs)
    if seed is not None:
        venv.seed(seed)
    return venv


__all__: Sequence[str] = ("IsobridgeVecEnv", "ResidualActionVecEnv", "make_vec_env")
