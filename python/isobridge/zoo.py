"""rl-baselines3-zoo on the Rust batch engine: ``python -m isobridge.zoo`` takes ``rl_zoo3.train``'s
arguments and runs it with the zoo's ``DummyVecEnv`` of single envs replaced by the batch engine.

    python -m isobridge.zoo --algo ppo --env isobridge/SlidingBridge-v1 --gym-packages isobridge \\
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

**The configuration file is read as data.** The zoo itself evaluates several strings of a
``--conf-file`` as Python (``policy_kwargs``, ``normalize``, ``replay_buffer_class``,
``replay_buffer_kwargs``, ``monitor_kwargs``), and imports and calls the classes that
``callback`` and ``vec_env_wrapper`` name: a file is then a program. ``python -m isobridge.zoo``
replaces the zoo's reading of the file (:func:`read_hyperparameters`): the file is parsed as
``isobridge train`` parses it (:mod:`isobridge.configfile`: YAML without aliases, size-bounded), its
strings read as ``dict(key=literal, ...)`` with ``nn.<Activation>`` names, never evaluated;
``callback``, ``vec_env_wrapper``, ``replay_buffer_class`` and any ``env_wrapper`` but
``isobridge.wrappers.ResidualAction`` are refused, naming the key; a Python (``.py``) or module
configuration is refused. The command line's ``--env-kwargs`` are laid *over* the file's
``env_kwargs`` (the zoo replaces them), so the shipped ``suite: train`` and reward weights stay.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

import gymnasium as gym

from .env import ENV_IDS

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
    if not isinstance(e, SlidingBridgeEnv) or e.spec is None or e.spec.id not in ENV_IDS:
        raise ValueError(f"python -m isobridge.zoo runs {' and '.join(ENV_IDS)} only, got {getattr(e.spec, 'id', type(e).__name__)}")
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


#: Zoo keys whose values name classes the zoo imports and calls, or that it evaluates: refused.
_CODE_KEYS = ("callback", "vec_env_wrapper", "replay_buffer_class")
#: Zoo keys that may be a string the zoo would evaluate: read as dict(key=literal, ...) instead.
_CALL_KEYS = ("policy_kwargs", "normalize", "replay_buffer_kwargs", "monitor_kwargs")


def zoo_hyperparams(path: str, env_id: str) -> dict[str, Any]:
    """The section ``env_id`` of the zoo configuration ``path``, as data the zoo takes without
    evaluating anything (see the module doc); every problem a ValueError naming the file and key."""
    import torch.nn as nn

    from .configfile import literal_call, read_yaml, short
    from .wrappers import RESIDUAL_WRAPPER, residual_of_wrapper

    if not str(path).endswith((".yml", ".yaml")):
        raise ValueError(f"--conf-file {path}: python -m isobridge.zoo reads YAML files only (.yml, .yaml); a Python "
                         "configuration is a program (python -m rl_zoo3.train runs it)")
    doc = read_yaml(path, "--conf-file")
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: expected a mapping of env ids to hyperparameters")
    section = env_id if env_id in doc else ("default" if "default" in doc else None)
    if section is None:
        raise ValueError(f"{path}: no section for env id {env_id!r} (sections: {short(', '.join(map(str, doc)), 200)})")
    hp = doc[section]
    if not isinstance(hp, dict):
        raise ValueError(f"{path}: section {section!r} must be a mapping")
    hp = dict(hp)
    for key in _CODE_KEYS:
        if key in hp:
            raise ValueError(f"{path}: `{key}` names code the zoo would import or evaluate; python -m isobridge.zoo does not run code "
                             "from a configuration file (python -m rl_zoo3.train does)")
    if "env_wrapper" in hp:
        residual_of_wrapper(hp["env_wrapper"], path)  # only isobridge's ResidualAction, with base and scale
        if not isinstance(hp["env_wrapper"], (list, dict, str)):
            raise ValueError(f"{path}: `env_wrapper` must be {RESIDUAL_WRAPPER}")
    activations = {"nn.Tanh": nn.Tanh, "nn.ReLU": nn.ReLU, "nn.ELU": nn.ELU, "nn.LeakyReLU": nn.LeakyReLU}
    for key in _CALL_KEYS:
        v = hp.get(key)
        if isinstance(v, str):
            hp[key] = literal_call(v, f"{path}: `{key}`", activations if key == "policy_kwargs" else None)
    pk = hp.get("policy_kwargs")
    if isinstance(pk, dict) and isinstance(pk.get("activation_fn"), str):
        name = pk["activation_fn"]
        by_name = {**activations, **{k.split(".")[1]: c for k, c in activations.items()}}
        if name not in by_name:
            raise ValueError(f"{path}: `policy_kwargs.activation_fn` {short(name)}: one of {', '.join(by_name)}")
        hp["policy_kwargs"] = dict(pk, activation_fn=by_name[name])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        v = hp.get(key)
        if isinstance(v, str):
            kind, _, x = v.partition("_")
            try:
                ok = kind == "lin" and float(x) > 0
            except ValueError:
                ok = False
            if not ok:
                raise ValueError(f"{path}: `{key}` {short(v)}: a number, or the zoo's linear schedule lin_<number>")
    if "env_kwargs" in hp and not isinstance(hp["env_kwargs"], dict):
        raise ValueError(f"{path}: `env_kwargs` must be a mapping")
    return hp


def read_hyperparameters(self: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """``ExperimentManager.read_hyperparameters`` as ``python -m isobridge.zoo`` runs it: the file
    read by :func:`zoo_hyperparams`, the command line's ``--hyperparams`` over it, and its
    ``--env-kwargs`` laid over the file's ``env_kwargs`` (not replacing them)."""
    from collections import OrderedDict
    from pprint import pprint

    print(f"Loading hyperparameters from: {self.config}")
    hp = zoo_hyperparams(self.config, self.env_name.gym_id)
    if self.custom_hyperparams is not None:
        hp.update(self.custom_hyperparams)
    if self.env_kwargs:
        hp["env_kwargs"] = {**hp.get("env_kwargs", {}), **self.env_kwargs}
    if "env_kwargs" in hp:
        self.env_kwargs = dict(hp["env_kwargs"])
        if self._eval_env_kwargs_args is None:
            self.eval_env_kwargs = dict(hp["env_kwargs"])
    saved = OrderedDict([(k, _plain(hp[k])) for k in sorted(hp)])
    print("Default hyperparameters for environment (ones being tuned will be overridden):")
    pprint(saved)
    return hp, saved


def _plain(v: Any) -> Any:
    """``v`` as the zoo saves it in its config.yml: activation classes by their ``nn.`` name."""
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, type):
        return f"nn.{v.__name__}"
    return v


def main(argv: Sequence[str] | None = None) -> None:
    import sys

    from rl_zoo3.exp_manager import ExperimentManager
    from rl_zoo3.train import train

    ExperimentManager.default_vec_env_cls = staticmethod(batch_vec_env)  # type: ignore[assignment]  (a function, not a method)
    ExperimentManager.read_hyperparameters = read_hyperparameters  # type: ignore[method-assign]  (data, never code)
    if argv is not None:
        sys.argv = [sys.argv[0], *argv]
    try:
        train()
    except ValueError as e:  # bad input (the file, --env-kwargs, ...): one line, as the isobridge CLI prints it
        if os.environ.get("ISOBRIDGE_DEBUG"):
            raise
        print(f"isobridge.zoo: error: {' '.join(str(e).split())[:500]}", file=sys.stderr)
        raise SystemExit(2) from None


if __name__ == "__main__":
    main()
