"""rl-baselines3-zoo on the Rust batch engine: ``python -m isobridge.zoo`` takes ``rl_zoo3.train``'s
arguments and runs it with the zoo's ``DummyVecEnv`` of single envs replaced by the batch engine.

    python -m isobridge.zoo --algo ppo --env isobridge/SlidingBridge-v0 --gym-packages isobridge \\
        --conf-file python/isobridge/hyperparams/ppo.yml --num-threads 1

The zoo has no command-line option for another VecEnv; its one hook is the class attribute
``ExperimentManager.default_vec_env_cls``, which this module sets to :func:`batch_vec_env`. That
builds one of the zoo's envs to read what the zoo asked for (the env's arguments, the
``isobridge.wrappers.ResidualAction`` env wrapper, the Monitor's file) and returns the same thing on
the batch: :class:`~isobridge.sb3.IsobridgeVecEnv`, :class:`~isobridge.sb3.ResidualActionVecEnv`,
``VecMonitor`` writing the zoo's monitor file. Any other env wrapper is refused, naming it. Row i's
episodes are seeded ``seed + i`` as the zoo seeds its envs. ``python -m rl_zoo3.train`` itself works
unchanged, on single envs (measured: 1.5x fewer PPO steps per second,
``experiments/results/benchmarks/tools.md``).
"""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

import gymnasium as gym

from . import ENV_ID

#: Wrappers the batch can stand for: gymnasium's own checks, SB3's Monitor and the residual base.
_PASSIVE = ("OrderEnforcing", "PassiveEnvChecker", "Monitor", "ResidualAction")


def batch_vec_env(env_fns: Sequence[Callable[[], gym.Env]], **vec_env_kwargs: Any) -> Any:
    """A drop-in for the zoo's ``DummyVecEnv(env_fns)``, on the batch engine (see the module doc)."""
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import VecMonitor

    from .env import SlidingBridgeEnv
    from .sb3 import IsobridgeVecEnv, ResidualActionVecEnv
    from .wrappers import ResidualAction

    if vec_env_kwargs:
        raise ValueError(f"the batch engine takes no vec_env_kwargs, got {sorted(vec_env_kwargs)}")
    probe = env_fns[0]()
    residual, monitor, e = None, None, probe
    while isinstance(e, gym.Wrapper):
        name = type(e).__name__
        if name not in _PASSIVE:
            raise ValueError(f"python -m isobridge.zoo: env wrapper {type(e).__module__}.{name} has no batch equivalent "
                             "(only isobridge.wrappers.ResidualAction): run python -m rl_zoo3.train for it")
        if isinstance(e, ResidualAction):
            residual = e
        if isinstance(e, Monitor):
            monitor = e
        e = e.env
    if not isinstance(e, SlidingBridgeEnv) or e.spec is None or e.spec.id != ENV_ID:
        raise ValueError(f"python -m isobridge.zoo runs {ENV_ID} only, got {getattr(e.spec, 'id', type(e).__name__)}")
    kwargs = dict(e.spec.kwargs)
    filename = None
    if monitor is not None and monitor.results_writer is not None:
        filename = monitor.results_writer.file_handler.name
    probe.close()
    if filename is not None and filename.endswith(".monitor.csv"):
        filename = filename[: -len(".monitor.csv")]
        if os.path.isfile(filename + ".monitor.csv"):
            os.remove(filename + ".monitor.csv")  # the probe's empty file; VecMonitor writes it anew
    venv: Any = IsobridgeVecEnv(len(env_fns), torch_threads=None, **kwargs)
    if residual is not None:
        venv = ResidualActionVecEnv(venv, residual.base, residual.scale)
    return VecMonitor(venv, filename=filename)


def main(argv: Sequence[str] | None = None) -> None:
    import sys

    from rl_zoo3.exp_manager import ExperimentManager
    from rl_zoo3.train import train

    ExperimentManager.default_vec_env_cls = staticmethod(batch_vec_env)  # type: ignore[assignment]  (a function, not a method)
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    train()


if __name__ == "__main__":
    main()
