"""RLlib: the plain env id in remote env runners, and a config that steps the Rust batch engine.

``import isobridge`` registers ``isobridge/SlidingBridge-v1`` (and ``-v0``) with gymnasium in *this*
process, but RLlib's remote env runners are other processes that never import isobridge, so
``.environment("isobridge/SlidingBridge-v1")`` alone would not resolve there. isobridge therefore also
registers both ids in Ray's env registry (``ray.tune.register_env``), which Ray ships to every worker
of the cluster: at ``import isobridge`` when Ray Tune is already imported, otherwise the moment it is
(a one-shot import hook that only watches ``ray.tune.registry``; importing isobridge never imports
Ray). The registered creator, :func:`env_creator`, is pickled by reference, so a worker that
unpickles it imports isobridge itself.

With RLlib's default ``gym_env_vectorize_mode="sync"`` each runner steps ``num_envs_per_env_runner``
single envs; :func:`config` sets ``"vector_entry_point"``, so a runner steps all of its envs in one
Rust call (:class:`~isobridge.vector.SlidingBridgeVectorEnv`)::

    import isobridge.rllib
    algo = isobridge.rllib.config("PPO", env_config={"suite": "train"}, num_env_runners=2).build_algo()
    algo.train()

``env_config`` takes the env's arguments, plus ``max_episode_steps`` (a time limit, as
``gymnasium.make`` takes it).
"""

from __future__ import annotations

import warnings
from typing import Any, Mapping

from .env import ENV_ID, ENV_ID_V0, ENV_IDS


def env_creator(env_config: Mapping[str, Any]) -> Any:
    """The env for RLlib: with ``num_envs`` in ``env_config`` (RLlib's vector entry point) a
    :class:`~isobridge.vector.SlidingBridgeVectorEnv` of that many rows, else one
    :class:`~isobridge.env.SlidingBridgeEnv` (with a ``TimeLimit`` when ``max_episode_steps`` is given)."""
    import gymnasium as gym

    from .vector import SlidingBridgeVectorEnv

    kwargs = dict(env_config)  # an EnvContext is a dict; the worker's index is in its attributes
    n = kwargs.pop("num_envs", None)
    max_steps = kwargs.pop("max_episode_steps", None)
    if n is not None:
        return SlidingBridgeVectorEnv(num_envs=n, max_episode_steps=max_steps, **kwargs)
    return gym.make(ENV_ID, max_episode_steps=max_steps, **kwargs)


def env_creator_v0(env_config: Mapping[str, Any]) -> Any:
    """:func:`env_creator` for ``isobridge/SlidingBridge-v0``: the ``slow-loop`` actuator unless
    ``env_config`` names another."""
    return env_creator({"actuator": ENV_IDS[ENV_ID_V0], **dict(env_config)})


def register() -> None:
    """Register :data:`~isobridge.ENV_ID` and ``-v0`` in Ray's env registry (done for you; see the module doc)."""
    from ray.tune.registry import register_env

    register_env(ENV_ID, env_creator)
    register_env(ENV_ID_V0, env_creator_v0)


def config(algo: str = "PPO", env_config: Mapping[str, Any] | None = None, num_env_runners: int = 1,
           num_envs_per_env_runner: int = 16) -> Any:
    """An RLlib ``AlgorithmConfig`` of ``algo`` (any RLlib algorithm name) on the sliding bridge: the
    plain env id with ``env_config``, ``num_env_runners`` remote runners (0: sample in the driver),
    each stepping ``num_envs_per_env_runner`` rows of the Rust batch engine. Chain the rest of the
    configuration (``.training(...)``, ``.learners(...)``) onto it as usual."""
    import gymnasium as gym
    from ray.rllib.algorithms.registry import ALGORITHMS

    if algo not in ALGORITHMS:
        raise ValueError(f"`algo` must be one of RLlib's algorithms ({', '.join(ALGORITHMS)}), got {algo!r}")
    for name, v, lo in (("num_env_runners", num_env_runners, 0), ("num_envs_per_env_runner", num_envs_per_env_runner, 1)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ValueError(f"`{name}` must be a whole number >= {lo}, got {v!r}")
    if env_config is not None and not isinstance(env_config, Mapping):
        raise ValueError(f"`env_config` must be a mapping of the env's arguments, got {env_config!r}")
    env_creator(dict(env_config or {}, num_envs=1))  # bad arguments fail here, naming the argument, not in a worker
    register()
    cfg = ALGORITHMS[algo]()[0].get_default_config()  # imports that algorithm only
    return (cfg.environment(ENV_ID, env_config=dict(env_config or {}))
            .env_runners(num_env_runners=num_env_runners, num_envs_per_env_runner=num_envs_per_env_runner,
                         gym_env_vectorize_mode=gym.VectorizeMode.VECTOR_ENTRY_POINT))


# -- the import hook ------------------------------------------------------------------------------
_TARGET = "ray.tune.registry"


def _register_quietly() -> None:
    try:
        register()
    except Exception as e:  # never break the user's import of Ray
        warnings.warn(f"isobridge: could not register {ENV_ID} with Ray's env registry ({e}); call isobridge.rllib.register()",
                      RuntimeWarning, stacklevel=2)


class _Loader:
    """Runs the real loader of ``ray.tune.registry``, then registers the env."""

    def __init__(self, inner: Any):
        self._inner = inner

    def create_module(self, spec: Any) -> Any:
        return self._inner.create_module(spec)

    def exec_module(self, module: Any) -> None:
        import sys

        self._inner.exec_module(module)
        for f in [f for f in sys.meta_path if isinstance(f, _Finder)]:  # once: the module is loaded now
            sys.meta_path.remove(f)
        _register_quietly()

    def __getattr__(self, name: str) -> Any:  # get_resource_reader, is_package, ...
        return getattr(self._inner, name)


class _Finder:
    """A one-shot meta-path finder: it answers only for ``ray.tune.registry``, and is removed once
    that module has been loaded."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != _TARGET:
            return None
        import importlib.machinery

        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _Loader(spec.loader)
        return spec


def install_hook() -> None:
    """Register with Ray now if Ray Tune is imported, else when it is (called by ``import isobridge``)."""
    import sys

    if _TARGET in sys.modules:
        _register_quietly()
    elif not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.insert(0, _Finder())


__all__ = ["config", "env_creator", "install_hook", "register"]
