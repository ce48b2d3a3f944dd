"""Training learned controllers with stable-baselines3 (``isobridge train``).

Hyperparameters come from one YAML file per algorithm in rl-baselines3-zoo's layout (the defaults
ship in ``isobridge/hyperparams/{ppo,sac,td3,tqc,ppo_lstm}.yml``; ``tqc`` and ``ppo_lstm``, RecurrentPPO,
are sb3-contrib's). The section named after the env id holds only keys the zoo knows, so
``python -m rl_zoo3.train --conf-file <file>`` trains the same file; the keys the zoo has no equivalent
for (``eval_freq``, ``eval_seeds``, ``torch_threads``, ``zero_init_action``, ``init_log_std``) sit in a
second section, ``isobridge``, that the zoo never reads (older files with them under the env id load
too). These keys are isobridge's; every other key goes to the SB3 algorithm's constructor:

- ``n_timesteps``: training budget in env steps (``--timesteps`` overrides);
- ``n_envs``: rows of the Rust batch env;
- ``policy``: the SB3 policy (``MlpPolicy``; ``MlpLstmPolicy`` for ``ppo_lstm``); ``policy_kwargs`` is a mapping (``activation_fn`` by name:
  ``tanh``, ``relu``, ``elu``, ``leaky_relu``) or the zoo's string ``"dict(net_arch=[64, 64], activation_fn=nn.ReLU)"``, which is
  read, never evaluated;
- ``normalize``: ``false``, ``true`` or the keyword arguments of ``VecNormalize``;
- ``env_kwargs``: arguments of ``SlidingBridge-v1`` for training, plus the vector env's
  ``max_episode_steps``; the validation env copies them with ``suite: validation``, without
  ``window_s`` and ``max_episode_steps`` (model selection is on whole episodes);
- ``eval_freq`` (env steps) and ``eval_seeds``: the periodic validation evaluation;
- ``torch_threads``: PyTorch CPU threads (default 1: the batch env uses the other core);
- ``noise_type`` (``normal``) and ``noise_std``: for SAC/TD3/TQC, Gaussian action noise (the zoo's names);
- ``env_wrapper: [{isobridge.wrappers.ResidualAction: {base: <law>, scale: <s>}}]`` (the zoo's form, the
  only wrapper isobridge train builds) or ``residual: <law>`` with ``residual_scale: <s>``:
- ``residual``: a registered sampled classical law (``predictor``, ``paper``, ``paper-retuned``: the
  registry of :mod:`isobridge.registry`) to learn a correction on top of (residual policy learning;
  the command is ``clip(base + residual_scale * action)``; the law's constants are frozen with the
  model), or absent to learn the command itself;
- ``residual_scale``: the force a residual's full action adds, as a fraction of the limit (default 1);
- ``zero_init_action``: start the deterministic action at exactly 0 (the action layer's weights and
  bias zeroed), so that a residual policy starts as its base: SB3's default initialization leaves a
  jitter of ~1 % of the force limit, which alone raises the peak acceleration by ~10 %;
- ``init_log_std``: SAC and TQC without gSDE only: start the policy's log standard deviation at this value
  (its layer zeroed, bias set), since their actors ignore ``log_std_init`` unless ``use_sde``.

Every run writes, in its output directory: ``model.zip`` and ``normalization.json`` (the checkpoint
chosen on the validation split), ``final_model.zip`` / ``final_normalization.json``, ``config.yml`` (the
resolved hyperparameters), ``cmdline.txt``, ``meta.json`` (seed, git revision, versions, machine, wall
time, the chosen checkpoint's validation numbers), ``curve.csv`` / ``curve.png`` (training return and
validation metrics against env steps) and TensorBoard logs under ``tb/``.

**Model selection.** Every ``eval_freq`` steps the current deterministic policy runs on the
validation records x ``eval_seeds`` (episodes drawn as in training) beside the passive and
low-friction passive systems on the same episodes. A checkpoint is *admissible* when its mean peak
displacement is at most the low-friction passive system's; the kept checkpoint is the admissible one
with the lowest mean ratio of peak deck acceleration to the passive system's (if none is admissible,
the one with the smallest displacement excess). The evaluation before the first update is logged as
the curve's starting point but is never kept. The test split is never touched.
"""

from __future__ import annotations

import copy
import json
import math
import os
import platform
import shlex
import shutil
import sys
import time
from importlib import resources
from typing import Any, Mapping, Sequence

import numpy as np

import isobridge._core as _core

from ._version import __version__
from .configfile import short
from .draws import resolved_ranges
from .params import ACTUATORS, DEFAULT_ACTUATOR
from .env import ENV_ID, ENV_IDS
from .policies import ALGOS, SEARCH_ALGOS, algo_class, mlp_policy_name
from .registry import residual_spec_of
from .runs import ENV_SEED_STRIDE, ValidationTracker, git_revision, plain_json, plot_curve, write_curve

#: Keys of the hyperparameter files that ``isobridge train`` reads itself; the rest go to the algorithm.
ISOBRIDGE_KEYS = ("n_timesteps", "n_envs", "policy", "normalize", "env_kwargs", "eval_freq", "eval_seeds", "torch_threads",
                  "noise_type", "noise_std", "residual", "residual_scale", "zero_init_action", "init_log_std")
#: The keys rl-baselines3-zoo does not know: the shipped files keep them in the ``isobridge`` section,
#: which the zoo never reads (it reads the section named after the env id).
OWN_SECTION = "isobridge"
OWN_KEYS = ("eval_freq", "eval_seeds", "torch_threads", "residual", "residual_scale", "zero_init_action", "init_log_std")
ACTIVATIONS = ("tanh", "relu", "elu", "leaky_relu")


def default_config_path(algo: str) -> str:
    if algo not in ALGOS + SEARCH_ALGOS:
        raise ValueError(f"--algo must be one of {ALGOS + SEARCH_ALGOS}, got {algo!r}")
    return str(resources.files("isobridge").joinpath(f"hyperparams/{algo}.yml"))


def load_hyperparams(algo: str, config: str | os.PathLike[str] | None = None, env_id: str | None = None) -> dict[str, Any]:
    """The hyperparameters of ``algo`` for ``env_id`` from ``config`` (default: the shipped YAML).
    Without ``env_id``, the section of :data:`~isobridge.ENV_ID`, else of the former id
    ``isobridge/SlidingBridge-v0`` (a run trained on it trains again): that id's actuator is then the
    default of the section's ``env_kwargs``."""
    from .configfile import read_yaml

    path = os.fspath(config) if config is not None else default_config_path(algo)
    doc = read_yaml(path)
    if env_id is None and isinstance(doc, dict):
        env_id = next((i for i in ENV_IDS if i in doc), ENV_ID)
    if not isinstance(doc, dict) or env_id not in doc:
        keys = short(", ".join(map(str, doc)), 200) if isinstance(doc, dict) else "none"
        raise ValueError(f"{path}: no section for env id {env_id or ENV_ID!r} (sections: {keys})")
    hp = doc[env_id]
    if not isinstance(hp, dict):
        raise ValueError(f"{path}: section {env_id!r} must be a mapping")
    hp = copy.deepcopy(hp)
    if env_id in ENV_IDS and ENV_IDS[env_id] != DEFAULT_ACTUATOR and isinstance(hp.get("env_kwargs", {}), dict):
        hp["env_kwargs"] = {"actuator": ENV_IDS[env_id], **hp.get("env_kwargs", {})}
    own = doc.get(OWN_SECTION, {})
    if not isinstance(own, dict):
        raise ValueError(f"{path}: section {OWN_SECTION!r} must be a mapping")
    for k, v in own.items():
        if k not in OWN_KEYS:
            raise ValueError(f"{path}: section {OWN_SECTION!r}: unknown key `{k if isinstance(k, str) and len(k) <= 40 else short(k, 40)}` (it holds {', '.join(OWN_KEYS)}; "
                             f"algorithm arguments belong in the {env_id!r} section)")
        if k in hp:
            raise ValueError(f"{path}: `{k}` is given in both the {env_id!r} and the {OWN_SECTION!r} sections")
        hp[k] = copy.deepcopy(v)
    if "env_wrapper" in hp:  # the zoo's spelling of the residual base: isobridge.wrappers.ResidualAction
        from .wrappers import residual_of_wrapper

        if "residual" in hp or "residual_scale" in hp:
            raise ValueError(f"{path}: give the residual base either as `env_wrapper` or as `residual`, not both")
        hp["residual"], hp["residual_scale"] = residual_of_wrapper(hp.pop("env_wrapper"), path)
    for key in ("vec_env_wrapper", "frame_stack", "callback", "monitor_kwargs"):
        if key in hp:
            raise ValueError(f"{path}: `{key}` is a zoo key isobridge train does not build (run the zoo itself for it)")
    from .benchmark import MAX_SEEDS
    from .vector import MAX_NUM_ENVS

    for key, most in (("n_timesteps", 10**13), ("n_envs", MAX_NUM_ENVS)):
        v = hp.get(key)
        if isinstance(v, float) and v.is_integer() and abs(v) < 2**63:
            hp[key] = int(v)
        if isinstance(hp.get(key), bool) or not isinstance(hp.get(key), int) or not 1 <= hp[key] <= most:
            raise ValueError(f"{path}: `{key}` must be a whole number in [1, {most:,}], got {short(v)}")
    pk = hp.get("policy_kwargs", {})
    if isinstance(pk, str):  # the zoo's form, "dict(net_arch=[64, 64], activation_fn=nn.Tanh)": read, never evaluated
        pk = hp["policy_kwargs"] = _zoo_policy_kwargs(pk, path)
    if not isinstance(pk, dict):
        raise ValueError(f"{path}: `policy_kwargs` must be a mapping, got {short(pk)}")
    act = pk.get("activation_fn")
    if act is not None and act not in ACTIVATIONS:
        raise ValueError(f"{path}: `policy_kwargs.activation_fn` must be one of {ACTIVATIONS}, got {short(act)}")
    if not isinstance(hp.get("env_kwargs", {}), dict):
        raise ValueError(f"{path}: `env_kwargs` must be a mapping")
    norm = hp.get("normalize", False)
    if not isinstance(norm, (bool, dict)):
        raise ValueError(f"{path}: `normalize` must be true, false or a mapping of VecNormalize arguments, got {short(norm)}")
    seeds = hp.get("eval_seeds", [0])
    if not isinstance(seeds, list) or not 0 < len(seeds) <= MAX_SEEDS or not all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s < 2**63 for s in seeds):
        raise ValueError(f"{path}: `eval_seeds` must be a list of 1 to {MAX_SEEDS:,} whole numbers, got {short(seeds)}")
    hp["_source"] = path
    return hp


def zoo_layout(hp: Mapping[str, Any]) -> dict[str, Any]:
    """Resolved hyperparameters as the shipped files lay them out: the zoo's keys (the residual base as
    its ``env_wrapper``) under the env id, isobridge's own in the ``isobridge`` section; so a run's
    ``config.yml`` trains again with ``isobridge train --config`` or ``rl_zoo3.train --conf-file``."""
    from .wrappers import RESIDUAL_WRAPPER

    zoo = {k: copy.deepcopy(v) for k, v in hp.items() if k not in OWN_KEYS}
    own = {k: copy.deepcopy(v) for k, v in hp.items() if k in OWN_KEYS and k not in ("residual", "residual_scale")}
    if hp.get("residual") is not None:
        zoo["env_wrapper"] = [{RESIDUAL_WRAPPER: {"base": hp["residual"], "scale": float(hp.get("residual_scale", 1.0))}}]
    return {ENV_ID: zoo, OWN_SECTION: own} if own else {ENV_ID: zoo}


def _zoo_policy_kwargs(text: str, path: str) -> dict[str, Any]:
    """``policy_kwargs`` written as the zoo writes it, ``dict(key=value, ...)`` with literal values and
    ``nn.<Activation>`` names, read without evaluating it (a file must not run code)."""
    from .configfile import literal_call

    return literal_call(text, f"{path}: `policy_kwargs`", ZOO_ACTIVATIONS)


#: The activation names a zoo ``policy_kwargs`` string may use, and isobridge's names for them.
ZOO_ACTIVATIONS = {"nn.Tanh": "tanh", "nn.ReLU": "relu", "nn.ELU": "elu", "nn.LeakyReLU": "leaky_relu"}




def _policy_kwargs(pk: Mapping[str, Any]) -> dict[str, Any]:
    import torch.nn as nn

    out = dict(pk)
    if "activation_fn" in out:
        out["activation_fn"] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU}[out["activation_fn"]]
    return out




def _zero_action_layer(model: Any) -> None:
    import torch
    from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

    # PPO and RecurrentPPO: the policy's action head; the off-policy learners: the actor's mean.
    layer = model.policy.action_net if isinstance(model, OnPolicyAlgorithm) else model.actor.mu
    if isinstance(layer, torch.nn.Sequential):  # TD3: the whole MLP then Tanh; SAC with gSDE: Linear then Hardtanh
        layer = [m for m in layer if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        layer.weight.zero_()
        layer.bias.zero_()
    if getattr(model, "actor_target", None) is not None:  # TD3: the target actor starts as the actor
        model.actor_target.load_state_dict(model.actor.state_dict())




def _save_pair(model: Any, venv: Any, out_dir: str, prefix: str) -> None:
    """The model and its normalization statistics (as JSON numbers, never a pickle)."""
    from stable_baselines3.common.vec_env import VecNormalize

    from .modelio import NORMALIZATION, Normalization, write_normalization

    model.save(os.path.join(out_dir, f"{prefix}model.zip"))
    norm = Normalization.from_vec_normalize(venv) if isinstance(venv, VecNormalize) else None
    if norm is not None:
        write_normalization(norm, os.path.join(out_dir, f"{prefix}{NORMALIZATION}"))




#: The file that marks a folder as a run isobridge wrote (``isobridge train``, ``tune designs``, the
#: shipped models): ``--overwrite`` replaces such a folder and nothing else.
RUN_MARKER = ".isobridge-run"
RUN_FORMAT = "isobridge-run/1"


def write_run_marker(folder: str, algo: str, seed: int) -> None:
    """Mark ``folder`` as a run folder of isobridge's (see :data:`RUN_MARKER`)."""
    with open(os.path.join(folder, RUN_MARKER), "x") as f:
        json.dump({"format": RUN_FORMAT, "algo": algo, "seed": int(seed)}, f)
        f.write("\n")


def is_run_folder(folder: str) -> bool:
    """Whether ``folder`` is a real folder (not a link) holding isobridge's run marker (a regular
    file, not a link, of the marker's format)."""
    marker = os.path.join(folder, RUN_MARKER)
    if os.path.islink(folder) or not os.path.isdir(folder) or os.path.islink(marker) or not os.path.isfile(marker):
        return False
    try:
        with open(marker, encoding="utf-8") as f:
            d = json.loads(f.read(4096))
    except (OSError, ValueError):
        return False
    return isinstance(d, dict) and d.get("format") == RUN_FORMAT


def check_replaceable(out: str, overwrite: bool, what: str = "--out") -> None:
    """Refuse ``out`` unless it does not exist, is an empty folder, or (with ``overwrite``) is a run
    folder isobridge wrote (:func:`is_run_folder`); never a link, never the current folder or one above it."""
    if not out or not str(out).strip():
        raise ValueError(f"{what}: empty path")
    if os.path.islink(out):
        raise ValueError(f"{what} {out}: a symbolic link; give the folder it points to")
    here = os.path.realpath(os.getcwd())
    target = os.path.realpath(out)
    if here == target or here.startswith(target.rstrip(os.sep) + os.sep) or target == os.sep:
        raise ValueError(f"{what} {out}: the current folder or one above it; give a folder of its own for the run")
    if not os.path.exists(out):
        return
    if not os.path.isdir(out):
        raise ValueError(f"{what} {out}: exists and is not a folder")
    if not os.listdir(out):
        return
    if not overwrite:
        raise ValueError(f"{what} {out}: exists (a previous run?); pass --overwrite to replace it, or choose another folder")
    if not is_run_folder(out):
        raise ValueError(f"{what} {out}: not a run folder isobridge wrote (it has no {RUN_MARKER} marker); refusing to replace it")


def _claim_out(out: str, overwrite: bool) -> str:
    """A fresh staging folder beside ``out``; the run is written there and moved into place at the
    end, so ``out`` never holds files of two runs. An existing ``out`` is refused unless
    ``overwrite``, and even then unless it is a run folder isobridge wrote (:data:`RUN_MARKER`)."""
    import tempfile

    check_replaceable(out, overwrite)
    out = os.path.normpath(out)
    parent = os.path.dirname(out) or "."
    os.makedirs(parent, exist_ok=True)
    return tempfile.mkdtemp(prefix=f".{os.path.basename(out)}.partial-", dir=parent)


def _publish(stage: str, out: str) -> None:
    """Replace ``out`` by the finished run in ``stage``; the old ``out`` only if it is still a run
    folder isobridge wrote (checked again: the run may have taken hours)."""
    import tempfile

    out = os.path.normpath(out)
    old = None
    if os.path.lexists(out):
        if os.path.isdir(out) and not os.path.islink(out) and not os.listdir(out):
            os.rmdir(out)
        elif is_run_folder(out):
            old = tempfile.mkdtemp(prefix=f".{os.path.basename(out)}.old-", dir=os.path.dirname(out) or ".")
            os.rename(out, old)  # onto the empty folder: atomic
        else:
            raise ValueError(f"{out} changed while the run went on and is no longer a run folder isobridge wrote: the finished run "
                             f"is in {stage}")
    os.rename(stage, out)
    if old is not None:
        shutil.rmtree(old)


def _make_callback(tracker: ValidationTracker, venv: Any, out_dir: str, eval_freq: int, base: Any,
                   residual_spec: dict[str, Any] | None, t0: float) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import VecNormalize

    from .policies import LearnedPolicy

    class ValidationCallback(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.rows: list[dict[str, Any]] = []
            self.best: dict[str, Any] | None = None
            self.next_eval = 0
            self.first_step: int | None = None

        def _evaluate(self) -> None:
            policy = LearnedPolicy(self.model, venv if isinstance(venv, VecNormalize) else None, {}, "(training)", base,
                                   residual_spec["scale"] if residual_spec else 1.0)
            v = tracker(policy)
            ep = [e["r"] for e in self.model.ep_info_buffer] if self.model.ep_info_buffer else []
            row = {"timesteps": int(self.num_timesteps), "wall_s": round(time.time() - t0, 2),
                   "train_ep_return_mean": float(np.mean(ep)) if ep else float("nan"),
                   "train_episodes": len(ep), **v}
            # The first evaluation (before any update) is the reference point of the curve, not a candidate.
            better = self.num_timesteps > self.first_step and (self.best is None or v["val_objective"] < self.best["val_objective"])
            row["kept"] = bool(better)
            if better:
                self.best = row
                _save_pair(self.model, venv, out_dir, "")
            for k, val in v.items():
                self.logger.record(f"validation/{k[4:]}", float(val))
            self.rows.append(row)
            write_curve(self.rows, out_dir)  # as it goes, so a long run can be watched

        def _on_step(self) -> bool:
            if self.first_step is None:
                self.first_step = self.num_timesteps
            if self.num_timesteps >= self.next_eval:
                self._evaluate()
                self.next_eval = self.num_timesteps + eval_freq
            return True

        def _on_training_end(self) -> None:
            if not self.rows or self.rows[-1]["timesteps"] != self.num_timesteps:
                self._evaluate()
            if self.best is None:  # a run too short for any candidate: keep its end
                self.rows[-1]["kept"] = True
                self.best = self.rows[-1]
                _save_pair(self.model, venv, out_dir, "")
                write_curve(self.rows, out_dir)

    return ValidationCallback()


def train(
    algo: str,
    seed: int = 0,
    timesteps: int | None = None,
    config: str | os.PathLike[str] | None = None,
    out_dir: str | os.PathLike[str] | None = None,
    progress_bar: bool = True,
    tensorboard: bool = True,
    cmdline: Sequence[str] | None = None,
    overwrite: bool = False,
) -> dict[str, Any]:
    """Train ``algo`` (one of ``ALGOS`` or ``SEARCH_ALGOS``) from ``seed``; returns ``meta.json``'s contents. See the module doc.
    An existing ``out_dir`` is refused unless ``overwrite``; the run is written beside it and moved
    into place when it finishes, so the folder never mixes two runs' files."""
    if algo not in ALGOS + SEARCH_ALGOS:
        raise ValueError(f"--algo must be one of {ALGOS + SEARCH_ALGOS}, got {algo!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31:
        raise ValueError(f"--seed must be a whole number in [0, 2**31), got {seed!r}")
    resolved, source = _resolve(algo, config, timesteps)
    n_timesteps = resolved["n_timesteps"]
    n_envs = resolved["n_envs"]
    final_out = os.fspath(out_dir) if out_dir is not None else os.path.join("runs", algo, f"seed{seed}")
    out = _claim_out(final_out, overwrite)
    write_run_marker(out, algo, seed)
    try:
        if algo in SEARCH_ALGOS:
            from .search import search_into

            meta = search_into(out, seed, resolved, source, progress_bar, cmdline)
        else:
            meta = _train_into(out, algo, seed, resolved, source, n_timesteps, n_envs, progress_bar, tensorboard, cmdline)
    except KeyboardInterrupt:
        print(f"isobridge: training interrupted; the unfinished run is in {out}", file=sys.stderr)
        raise
    except BaseException:
        shutil.rmtree(out, ignore_errors=True)
        raise
    _publish(out, final_out)
    return meta


def _build_learner(algo: str, seed: int, resolved: dict[str, Any], source: str, n_envs: int, tb_dir: str | None) -> tuple[Any, ...]:
    """The SB3 learner of ``resolved`` (a resolved hyperparameter section) on its batch env:
    ``(model, venv, raw, residual_spec, base, normalize, cls)``; errors name ``source``."""
    import torch
    from stable_baselines3.common.noise import NormalActionNoise
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from .policies import residual_base
    from .sb3 import ResidualActionVecEnv, make_vec_env

    env_kwargs = resolved["env_kwargs"]
    algo_kwargs = {k: v for k, v in resolved.items() if k not in ISOBRIDGE_KEYS}
    policy = resolved.get("policy")
    if "policy_kwargs" in algo_kwargs:
        algo_kwargs["policy_kwargs"] = _policy_kwargs(algo_kwargs["policy_kwargs"])
    set_random_seed(seed)
    try:
        raw = make_vec_env(n_envs, seed=ENV_SEED_STRIDE * seed, torch_threads=None, **env_kwargs)
    except TypeError as e:
        raise ValueError(f"{source}: env_kwargs: {e}") from None
    except ValueError as e:
        raise ValueError(f"{source}: env_kwargs: {e}") from None
    residual = resolved.get("residual")
    if residual is None and "residual_scale" in resolved:
        raise ValueError(f"{source}: `residual_scale` needs `residual`")
    residual_spec = residual_spec_of(residual, source, resolved.get("residual_scale", 1.0))
    base = residual_base(residual_spec)
    venv: Any = VecMonitor(ResidualActionVecEnv(raw, base, residual_spec["scale"]) if residual_spec else raw)
    norm = resolved.get("normalize", False)
    if norm:
        norm_kwargs = dict(norm) if isinstance(norm, dict) else {}
        norm_kwargs.setdefault("gamma", float(algo_kwargs.get("gamma", 0.99)))
        try:
            venv = VecNormalize(venv, **norm_kwargs)
        except TypeError as e:
            raise ValueError(f"{source}: normalize: {e}") from None
    cls = algo_class(algo)
    noise = resolved.get("noise_type")  # the zoo's names: noise_type (normal) and noise_std
    if noise is not None or "noise_std" in resolved:
        std = resolved.get("noise_std")
        if not issubclass(cls, OffPolicyAlgorithm):
            raise ValueError(f"{source}: `noise_type` / `noise_std` are for the off-policy learners (SAC, TD3, TQC), not {algo}")
        if noise != "normal" or isinstance(std, bool) or not isinstance(std, (int, float)) or not (std >= 0 and math.isfinite(std)):
            raise ValueError(f"{source}: action noise is `noise_type: normal` with `noise_std: <number >= 0>`, got {short(noise)} / {short(std)}")
        algo_kwargs["action_noise"] = NormalActionNoise(np.zeros(1), np.full(1, float(std)))
    if policy is None:
        policy = mlp_policy_name(cls)
    try:
        model = cls(policy, venv, seed=seed, device="cpu", verbose=0, tensorboard_log=tb_dir, **algo_kwargs)
    except TypeError as e:
        raise ValueError(f"{source}: a hyperparameter {algo.upper()} does not take: {' '.join(str(e).split())[:300]}") from None
    except (AssertionError, ValueError, KeyError) as e:  # SB3 checks its arguments with asserts
        raise ValueError(f"{source}: a hyperparameter {algo.upper()} refuses: {' '.join(str(e).split())[:300] or type(e).__name__}") from None
    if resolved.get("zero_init_action", False):
        _zero_action_layer(model)
    if "init_log_std" in resolved:
        v = resolved["init_log_std"]
        # SAC's and TQC's actors without gSDE have a log-std layer; with gSDE it is a parameter.
        log_std = getattr(getattr(model, "actor", None), "log_std", None)
        if not isinstance(log_std, torch.nn.Linear) or isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{source}: `init_log_std` is a number, for SAC or TQC without use_sde only (got {short(v)} with {algo})")
        with torch.no_grad():
            model.actor.log_std.weight.zero_()
            model.actor.log_std.bias.fill_(float(v))
    return model, venv, raw, residual_spec, base, norm, cls


def _resolve(algo: str, config: str | os.PathLike[str] | None, timesteps: int | None) -> tuple[dict[str, Any], str]:
    """The hyperparameters of ``algo`` from ``config`` with the budget and the draws' defaults
    resolved, as a run records them; and the file they came from."""
    hp = load_hyperparams(algo, config)
    source = hp.pop("_source")
    resolved = copy.deepcopy(hp)
    if timesteps is not None:
        if isinstance(timesteps, bool) or not isinstance(timesteps, int) or timesteps < 1:
            raise ValueError(f"--timesteps must be a whole number >= 1, got {timesteps!r}")
        resolved["n_timesteps"] = timesteps
    # The draws default to isobridge.draws (the actuator's draws to its preset's); the resolved ranges
    # are recorded with the model (config.yml).
    given = resolved.get("env_kwargs", {})
    actuator = given.get("actuator") if isinstance(given, dict) else None
    if not (actuator is None or (isinstance(actuator, str) and actuator in ACTUATORS)):
        raise ValueError(f"{source}: env_kwargs: unknown actuator {actuator!r}: the presets are {', '.join(ACTUATORS)}")
    ranges = resolved_ranges(None, actuator or DEFAULT_ACTUATOR)
    env_kwargs = {**{k: (list(v) if v is not None else None) for k, v in ranges.items()}, **given}
    env_kwargs.setdefault("suite", "train")
    env_kwargs.setdefault("actuator", DEFAULT_ACTUATOR)  # recorded: a later default does not change what the run was
    resolved["env_kwargs"] = env_kwargs
    return resolved, source


def check_config(algo: str, config: str | os.PathLike[str] | None = None) -> None:
    """Build what ``isobridge train --algo algo --config config`` would train, and nothing more: every
    setting is checked now (a bad learning rate, an argument the learner does not take), so a sweep
    fails before its first trial, in one line naming the file."""
    resolved, source = _resolve(algo, config, None)
    if algo in SEARCH_ALGOS:
        from .env import SlidingBridgeEnv
        from .search import _check

        _check(resolved, source)
        kwargs = {k: v for k, v in resolved["env_kwargs"].items() if k not in ("reward_weights",)}
        try:
            SlidingBridgeEnv(**kwargs)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{source}: env_kwargs: {e}") from None
        return
    model, venv, *_ = _build_learner(algo, 0, resolved, source, int(resolved["n_envs"]), None)
    venv.close()
    del model


def _train_into(out: str, algo: str, seed: int, resolved: dict[str, Any], source: str, n_timesteps: int, n_envs: int,
                progress_bar: bool, tensorboard: bool, cmdline: Sequence[str] | None) -> dict[str, Any]:
    import yaml
    import stable_baselines3 as sb3
    import torch

    env_kwargs = resolved["env_kwargs"]
    eval_freq = int(resolved.get("eval_freq", max(n_timesteps // 10, 1)))
    eval_seeds = list(resolved.get("eval_seeds", [0]))
    revision = git_revision()  # at the start: the code this run imported
    from .sb3 import set_torch_threads

    threads = set_torch_threads(int(resolved.get("torch_threads", 1))) or torch.get_num_threads()  # ISOBRIDGE_TORCH_THREADS overrides
    t0 = time.time()
    model, venv, raw, residual_spec, base, norm, cls = _build_learner(algo, seed, resolved, source, n_envs, os.path.join(out, "tb") if tensorboard else None)
    n_pending = int(raw.observation_space.shape[0]) - _core.OBS_MEASURED
    tracker = ValidationTracker(env_kwargs, eval_seeds, n_pending)
    callback = _make_callback(tracker, venv, out, eval_freq, base, residual_spec, t0)
    model.learn(total_timesteps=n_timesteps, callback=callback, progress_bar=progress_bar, tb_log_name=algo)
    wall = time.time() - t0
    _save_pair(model, venv, out, "final_")

    with open(os.path.join(out, "config.yml"), "w") as f:
        yaml.safe_dump(zoo_layout(resolved), f, sort_keys=False)
    with open(os.path.join(out, "cmdline.txt"), "w") as f:
        f.write(shlex.join(cmdline if cmdline is not None else sys.argv) + "\n")
    rows = callback.rows
    write_curve(rows, out)
    plot_curve(rows, os.path.join(out, "curve.png"), f"{algo.upper()} seed {seed}")
    meta = {
        "algo": algo,
        "env_id": ENV_ID,
        "seed": seed,
        "env_seed": ENV_SEED_STRIDE * seed,
        "n_timesteps": n_timesteps,
        "timesteps_done": int(model.num_timesteps),
        "kept_checkpoint": {k: v for k, v in (callback.best or {}).items() if k != "kept"},
        "wall_time_s": round(wall, 1),
        "env_kwargs": env_kwargs,
        "n_pending": n_pending,
        "residual": residual_spec,
        "normalize_obs": bool(norm) and bool(getattr(venv, "norm_obs", False)),
        "config_source": source,
        "git_revision": revision,
        "versions": {"isobridge": __version__, "stable_baselines3": sb3.__version__,
                     **({"sb3_contrib": _contrib_version()} if cls.__module__.startswith("sb3_contrib") else {}),
                     "torch": torch.__version__, "numpy": np.__version__, "python": platform.python_version()},
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(), "torch_threads": threads},
    }
    with open(os.path.join(out, "meta.json"), "w") as f:
        json.dump(plain_json(meta), f, indent=2, allow_nan=False)
    return meta


def _contrib_version() -> str:
    import sb3_contrib

    return str(sb3_contrib.__version__)




__all__ = ["ENV_SEED_STRIDE", "RUN_MARKER", "check_config", "check_replaceable", "is_run_folder", "load_hyperparams", "plot_curve", "train", "write_run_marker",
           "zoo_layout"]
