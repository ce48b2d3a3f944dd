"""Model folders on disk, read without running code from them.

A model folder (``isobridge train`` writes it) holds ``model.zip`` (SB3's format), ``meta.json`` and,
when the policy was trained on normalized observations, ``normalization.json``. Nothing in it is
unpickled:

- ``normalization.json`` holds the observation statistics as numbers (:class:`Normalization`);
- ``model.zip`` is read with every pickled (``:serialized:``) entry of its ``data`` replaced before
  SB3 sees it: the spaces, the policy's keyword arguments and the schedules are rebuilt from the
  plain JSON beside them, anything else that is pickled is refused; the weights are loaded with
  ``torch.load(weights_only=True)`` (SB3 does so);
- ``meta.json`` is JSON, checked field by field.

Pickled files (SB3's ``vecnormalize.pkl``) are refused with an error naming them. A folder from a
source you trust can be converted once with :func:`convert_pickled_normalization`
(``isobridge convert-model DIR``), which does unpickle, and says so.
"""

from __future__ import annotations

import json
import math
import os
import re
import zipfile
from typing import Any, Callable, Mapping

import numpy as np

from .configfile import file_problem, short

NORMALIZATION = "normalization.json"
FORMAT = "isobridge-normalization/1"
PICKLED_NORMALIZATION = "vecnormalize.pkl"


class ModelFileError(ValueError):
    """A model file that cannot be used; the message names the file."""


class Normalization:
    """Observation normalization as SB3's VecNormalize applies it, from plain numbers:
    ``clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)`` as float32."""

    def __init__(self, mean: np.ndarray, var: np.ndarray, count: float, clip_obs: float, epsilon: float, norm_obs: bool = True):
        self.mean = np.asarray(mean, dtype=np.float64)
        self.var = np.asarray(var, dtype=np.float64)
        self.count = float(count)
        self.clip_obs = float(clip_obs)
        self.epsilon = float(epsilon)
        self.norm_obs = bool(norm_obs)

    def normalize_obs(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        if not self.norm_obs:
            return obs
        return np.clip((obs - self.mean) / np.sqrt(self.var + self.epsilon), -self.clip_obs, self.clip_obs).astype(np.float32)

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "norm_obs": self.norm_obs, "clip_obs": self.clip_obs, "epsilon": self.epsilon,
                "count": self.count, "obs_mean": self.mean.tolist(), "obs_var": self.var.tolist()}

    @classmethod
    def from_vec_normalize(cls, venv: Any) -> "Normalization | None":
        """From a live (or unpickled) SB3 VecNormalize with a single Box observation; None when it
        does not normalize observations (there is nothing to apply)."""
        d = vars(venv)  # not getattr: an unpickled VecNormalize has no wrapped env to forward to
        if not d.get("norm_obs"):
            return None
        rms = d.get("obs_rms")
        if rms is None or isinstance(rms, dict) or not all(hasattr(rms, a) for a in ("mean", "var", "count")):
            raise ModelFileError("only a single Box observation's statistics are supported")
        if "clip_obs" not in d or "epsilon" not in d:
            raise ModelFileError("no clip_obs / epsilon")
        return cls(rms.mean, rms.var, rms.count, d["clip_obs"], d["epsilon"], True)


def write_normalization(norm: Normalization, path: str) -> None:
    with open(path, "w") as f:
        json.dump(norm.to_json(), f, indent=1)


def _number(d: Mapping[str, Any], key: str, path: str, lo: float = -math.inf) -> float:
    v = d.get(key)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < lo:
        raise ModelFileError(f"{path}: `{key}` must be a finite number{f' >= {lo}' if lo > -math.inf else ''}, got {v!r}")
    return float(v)


def read_normalization(path: str, obs_dim: int | None = None) -> Normalization:
    """Read ``normalization.json``, checking every field (and the width, if ``obs_dim`` is given)."""
    d = read_json(path)
    if not isinstance(d, dict):
        raise ModelFileError(f"{path}: expected a JSON object, got {type(d).__name__}")
    if d.get("format") != FORMAT:
        raise ModelFileError(f"{path}: `format` must be {FORMAT!r}, got {d.get('format')!r}")
    arrays = []
    for key in ("obs_mean", "obs_var"):
        v = d.get(key)
        if not isinstance(v, list) or not v or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise ModelFileError(f"{path}: `{key}` must be a non-empty list of numbers")
        a = np.asarray(v, dtype=np.float64)
        if not np.isfinite(a).all():
            raise ModelFileError(f"{path}: `{key}` has a non-finite entry")
        arrays.append(a)
    mean, var = arrays
    big = float(np.finfo(np.float32).max)
    for key, a in (("obs_mean", mean), ("obs_var", var)):
        if (np.abs(a) > big).any():
            raise ModelFileError(f"{path}: `{key}` has an entry beyond float32 ({big:.3g}): the observations are float32")
    if mean.shape != var.shape:
        raise ModelFileError(f"{path}: `obs_mean` has {mean.size} entries, `obs_var` {var.size}")
    if (var < 0).any():
        raise ModelFileError(f"{path}: `obs_var` has a negative entry")
    if obs_dim is not None and mean.size != obs_dim:
        raise ModelFileError(f"{path}: statistics for {mean.size} observations, the model takes {obs_dim}")
    norm_obs = d.get("norm_obs")
    if not isinstance(norm_obs, bool):
        raise ModelFileError(f"{path}: `norm_obs` must be true or false, got {norm_obs!r}")
    clip_obs, epsilon = _number(d, "clip_obs", path, 0.0), _number(d, "epsilon", path, 0.0)
    for key, v in (("clip_obs", clip_obs), ("epsilon", epsilon)):
        if v > big:
            raise ModelFileError(f"{path}: `{key}` = {v:g} is beyond float32 ({big:.3g}): the observations are float32")
    return Normalization(mean, var, _number(d, "count", path, 0.0), clip_obs, epsilon, norm_obs)


#: The largest JSON file of a model folder read, bytes.
MAX_JSON_BYTES = 64 << 20
#: The largest uncompressed model.zip read, bytes (the shipped ones are 0.2 MB).
MAX_ZIP_BYTES = 1 << 30


def regular_file(path: str, limit: int) -> None:
    """Refuse what is not a regular file of at most ``limit`` bytes (``configfile.file_problem``)."""
    problem = file_problem(path, limit)
    if problem:
        raise ModelFileError(f"{path}: {problem}")


def read_json(path: str, allow_nan: bool = False) -> Any:
    """A JSON file's content; errors (unreadable, not a regular file, too large, not UTF-8, not JSON,
    nested too deep, NaN unless ``allow_nan``) name the file."""
    regular_file(path, MAX_JSON_BYTES)
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except OSError as e:
        raise ModelFileError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ModelFileError(f"{path}: not UTF-8 text (byte {e.start})") from None

    def no_constants(c: str) -> Any:
        raise ModelFileError(f"{path}: `{c}` is not a JSON number")

    try:
        return json.loads(text, parse_constant=None if allow_nan else no_constants)
    except json.JSONDecodeError as e:
        raise ModelFileError(f"{path}: not valid JSON ({e.msg} at line {e.lineno}, column {e.colno})") from None
    except RecursionError:
        raise ModelFileError(f"{path}: JSON nested too deeply") from None


# -- SB3 zips -----------------------------------------------------------------------------------

#: Activation functions a policy may name (by the class SB3 records in the zip's plain JSON).
_ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish")
#: Pickled entries of ``data`` that prediction never reads: replaced by None (SB3 rebuilds them).
_UNUSED = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer", "ep_success_buffer",
           "rollout_buffer_class", "replay_buffer_class", "action_noise", "_last_lstm_states")
#: Pickled schedules: replaced by their constant when the zip's plain JSON states it.
_SCHEDULES = ("lr_schedule", "clip_range", "clip_range_vf", "learning_rate", "ent_coef_schedule")


def _zip_data(zip_path: str) -> dict[str, Any]:
    regular_file(zip_path, MAX_ZIP_BYTES)
    try:
        with zipfile.ZipFile(zip_path) as z:
            names = z.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise ModelFileError(f"{zip_path}: not an SB3 model (it has no `data` or `policy.pth`; entries: {', '.join(names[:8]) or 'none'})")
            # Sizes as the archive states them, checked before anything is inflated (a zip bomb).
            total = sum(i.file_size for i in z.infolist())
            if total > MAX_ZIP_BYTES or z.getinfo("data").file_size > MAX_JSON_BYTES:
                raise ModelFileError(f"{zip_path}: {total} bytes uncompressed, more than the {MAX_ZIP_BYTES}-byte limit "
                                     f"(or a `data` entry over {MAX_JSON_BYTES})")
            raw = z.read("data")
    except zipfile.BadZipFile as e:
        raise ModelFileError(f"{zip_path}: not a zip file ({e})") from None
    except OSError as e:
        raise ModelFileError(f"{zip_path}: cannot read ({e.strerror or e})") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelFileError(f"{zip_path}: its `data` entry is not JSON ({e})") from None
    except RecursionError:
        raise ModelFileError(f"{zip_path}: its `data` entry is nested too deeply") from None
    if not isinstance(data, dict):
        raise ModelFileError(f"{zip_path}: its `data` entry is not a JSON object")
    return data


def _floats(text: Any, where: str) -> np.ndarray | None:
    """A space's bounds from SB3's plain repr; None when not stated in full (a long repr is
    abbreviated); NaN or beyond float32 is refused."""
    if not isinstance(text, str) or "..." in text:
        return None
    try:
        a = np.array([float(t) for t in text.replace("[", " ").replace("]", " ").split()], dtype=np.float64)
    except ValueError:
        return None
    if np.isnan(a).any():
        raise ModelFileError(f"{where}: a bound is NaN")
    if (np.abs(a[np.isfinite(a)]) > np.finfo(np.float32).max).any():
        raise ModelFileError(f"{where}: a bound is beyond float32")
    return a


def _box(entry: Mapping[str, Any], where: str, need_bounds: bool) -> Any:
    from gymnasium import spaces

    if entry.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
        raise ModelFileError(f"{where}: only Box spaces are supported, got {entry.get(':type:')!r}")
    shape = entry.get("_shape")
    if not isinstance(shape, list) or len(shape) != 1 or not isinstance(shape[0], int) or not 1 <= shape[0] <= 100_000:
        raise ModelFileError(f"{where}: `_shape` must be one whole number, got {shape!r}")
    dtype = entry.get("dtype")
    if dtype not in ("float32", "float64"):
        raise ModelFileError(f"{where}: dtype must be float32 or float64, got {dtype!r}")
    n = shape[0]
    low, high = _floats(entry.get("low"), where), _floats(entry.get("high"), where)
    if low is None or high is None or low.size not in (1, n) or high.size not in (1, n):
        if need_bounds:
            raise ModelFileError(f"{where}: bounds are not stated in full for shape {n}")
        low, high = np.array([-np.inf]), np.array([np.inf])
    return spaces.Box(np.broadcast_to(low, (n,)).astype(dtype), np.broadcast_to(high, (n,)).astype(dtype), (n,), dtype)


def _policy_kwargs(value: Any, where: str) -> dict[str, Any]:
    import torch.nn as nn

    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ModelFileError(f"{where}: `policy_kwargs` must be a mapping")
    out: dict[str, Any] = {}
    for k, v in value.items():
        if k in (":type:", ":serialized:"):
            continue
        if k == "activation_fn":
            m = re.fullmatch(r"<class 'torch\.nn\.modules\.activation\.(\w+)'>", str(v))
            if not m or m.group(1) not in _ACTIVATIONS:
                raise ModelFileError(f"{where}: policy_kwargs.activation_fn {v!r} is not one of {', '.join(_ACTIVATIONS)}")
            out[k] = getattr(nn, m.group(1))
        elif k == "net_arch":
            nets = list(v.values()) if isinstance(v, dict) else [v]
            if not _small_nets(nets):
                raise ModelFileError(f"{where}: policy_kwargs.net_arch must be layer widths (a list, or a dict of lists) of at most "
                                     f"{MAX_LAYERS} layers of at most {MAX_WIDTH} units and {MAX_WEIGHTS:.0e} weights, got {str(v)[:80]}")
            out[k] = v
        elif isinstance(v, (bool, int, float, str)) and not (isinstance(v, str) and v.startswith("<")):
            out[k] = v
        else:
            raise ModelFileError(f"{where}: policy_kwargs.{k} = {str(v)[:60]!r} is a Python object; isobridge loads plain values only")
    return out


#: Bounds on a loaded network, so a crafted file cannot make the loader allocate gigabytes (the
#: shipped policies are two layers of 64).
MAX_LAYERS, MAX_WIDTH, MAX_WEIGHTS = 16, 4096, 4_000_000


def _small_nets(nets: list[Any]) -> bool:
    for net in nets:
        if not isinstance(net, list) or len(net) > MAX_LAYERS:
            return False
        if not all(isinstance(x, int) and not isinstance(x, bool) and 0 < x <= MAX_WIDTH for x in net):
            return False
        if sum(a * b for a, b in zip(net, net[1:])) > MAX_WEIGHTS:
            return False
    return True


def _constant(entry: Mapping[str, Any]) -> float:
    m = re.search(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", str(entry.get("value_schedule", "")))
    return float(m.group(1)) if m else 0.0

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


def mlp_policy_name(cls: Any) -> str:
    """The multilayer-perceptron policy of an SB3 class (``MlpLstmPolicy`` for RecurrentPPO)."""
    return "MlpLstmPolicy" if "MlpLstmPolicy" in cls.policy_aliases else "MlpPolicy"


def safe_objects(zip_path: str, cls: Any) -> dict[str, Any]:
    """Replacements for every pickled entry of ``model.zip``'s ``data`` (SB3's ``custom_objects``),
    so that loading unpickles nothing; an entry that cannot be rebuilt from plain values is refused."""
    from stable_baselines3.common.type_aliases import TrainFreq, TrainFrequencyUnit

    data = _zip_data(zip_path)
    objects: dict[str, Any] = {}
    for key, entry in data.items():
        if not (isinstance(entry, dict) and ":serialized:" in entry):
            continue
        where = f"{zip_path}: data.{key}"
        if key == "policy_class":
            policy = cls.policy_aliases[mlp_policy_name(cls)]
            if entry.get("__module__") != policy.__module__:
                raise ModelFileError(f"{where}: a policy from {entry.get('__module__')!r}; {cls.__name__}'s {policy.__name__} is from {policy.__module__}")
            objects[key] = policy
        elif key == "policy_kwargs":
            objects[key] = _policy_kwargs(entry, where)
        elif key in ("observation_space", "action_space"):
            objects[key] = _box(entry, where, need_bounds=key == "action_space")
        elif key in _UNUSED:
            objects[key] = None
        elif key in _SCHEDULES:
            objects[key] = _constant(entry)
        elif key == "train_freq":
            objects[key] = TrainFreq(1, TrainFrequencyUnit.STEP)
        else:
            raise ModelFileError(f"{where} is a pickled Python object isobridge does not load (it could run code)")
    for key in ("observation_space", "action_space"):
        if key not in objects:
            raise ModelFileError(f"{zip_path}: data has no {key}")
    # The spaces of this environment: a deck force in [-1, 1], 6 measured signals and the past commands.
    from ._core import MAX_PENDING, OBS_MEASURED

    act, obs = objects["action_space"], objects["observation_space"]
    if act.shape != (1,) or not (np.all(act.low == -1.0) and np.all(act.high == 1.0)):
        raise ModelFileError(f"{zip_path}: the model's action space is {act}; isobridge's is one force in [-1, 1]")
    if not OBS_MEASURED <= obs.shape[0] <= OBS_MEASURED + MAX_PENDING:
        raise ModelFileError(f"{zip_path}: the model takes {obs.shape[0]} observations; isobridge's are "
                             f"{OBS_MEASURED} to {OBS_MEASURED + MAX_PENDING} wide")
    if "policy_class" not in objects:
        raise ModelFileError(f"{zip_path}: data has no policy_class")
    return objects


def load_sb3(zip_path: str, cls: Any) -> Any:
    """Load an SB3 model of class ``cls`` from ``zip_path`` without unpickling anything."""
    objects = safe_objects(zip_path, cls)
    try:
        return cls.load(zip_path, device="cpu", custom_objects=objects)
    except ModelFileError:
        raise
    except Exception as e:  # noqa: BLE001 - torch and SB3 raise many kinds on a corrupt or mismatched file
        raise ModelFileError(f"{zip_path}: could not load as {cls.__name__} ({type(e).__name__}: {' '.join(str(e).split())[:300]})") from None


def convert_pickled_normalization(folder: str, verify: Callable[[str], Any] | None = None) -> list[str]:
    """Rewrite a model folder's pickled ``*vecnormalize.pkl`` as ``*normalization.json`` and delete the
    pickles (one that does not normalize observations is simply removed). This unpickles them: run
    it only on files from a source you trust. Returns what was written and removed.

    Everything is checked before the first change: the folder is a folder (not a link), each pickle
    a regular file (not a link) beside its ``*model.zip``, no ``*normalization.json`` is there already
    (that one is what isobridge loads: it is never replaced), and every pickle unpickles into
    finite statistics. The JSON files are then created (never through a link, never over a file),
    ``verify(zip_path)`` (e.g. loading the model with them) runs for each model, and only then are
    the pickles removed; if anything fails, the files written are removed again and the folder is
    as it was."""
    import pickle

    if os.path.islink(folder) or not os.path.isdir(folder):
        raise ModelFileError(f"{folder}: not a folder (a symbolic link is refused: give the folder it points to)")
    names = sorted(n for n in os.listdir(folder) if n.endswith(PICKLED_NORMALIZATION))
    plans: list[tuple[str, str, str, Normalization | None]] = []
    for name in names:
        src = os.path.join(folder, name)
        prefix = name[: -len(PICKLED_NORMALIZATION)]
        zip_path = os.path.join(folder, prefix + "model.zip")
        dst = os.path.join(folder, prefix + NORMALIZATION)
        if os.path.islink(src):
            raise ModelFileError(f"{src}: a symbolic link; nothing converted")
        if os.path.islink(zip_path) or not os.path.isfile(zip_path):
            raise ModelFileError(f"{src}: no {prefix}model.zip beside it (a model folder holds the model and its normalization); nothing converted")
        if os.path.lexists(dst):
            raise ModelFileError(f"{dst} exists already: it is the normalization isobridge loads, and is never replaced; nothing converted "
                                 f"(remove {src} yourself if it is stale)")
        regular_file(src, MAX_JSON_BYTES)
        try:
            with open(src, "rb") as f:
                venv = pickle.load(f)  # noqa: S301 - the documented, explicit trust step
            if not hasattr(venv, "__dict__") or "norm_obs" not in vars(venv):
                raise ModelFileError("not a VecNormalize")
            norm = Normalization.from_vec_normalize(venv)
        except ModelFileError as e:
            raise ModelFileError(f"{src}: {e}; nothing converted") from None
        except Exception as e:  # noqa: BLE001 - a pickle can fail in any way
            raise ModelFileError(f"{src}: not a readable VecNormalize pickle ({type(e).__name__}: {' '.join(str(e).split())[:200]}); nothing converted") from None
        if norm is not None and not (np.isfinite(norm.mean).all() and np.isfinite(norm.var).all() and (norm.var >= 0).all()):
            raise ModelFileError(f"{src}: its statistics are not finite: nothing converted")
        plans.append((src, zip_path, dst, norm))
    written: list[str] = []
    try:
        for _, _, dst, norm in plans:
            if norm is not None:
                _write_new(dst, json.dumps(norm.to_json(), indent=1))
                written.append(dst)
                read_normalization(dst)  # written as it will be read
        if verify is not None:
            for _, zip_path, _, _ in plans:
                verify(zip_path)
    except BaseException:
        for dst in written:
            os.remove(dst)
        raise
    out = list(written)
    for src, _, _, _ in plans:
        os.remove(src)
        out.append(f"(removed {src})")
    return out


def _write_new(path: str, text: str) -> None:
    """Create ``path`` with ``text``: never over an existing file, never through a symbolic link."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0), 0o644)
    with os.fdopen(fd, "w") as f:
        f.write(text)


__all__ = ["ModelFileError", "Normalization", "NORMALIZATION", "convert_pickled_normalization", "load_sb3", "read_json",
           "read_normalization", "safe_objects", "write_normalization"]
