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
from typing import Any, Mapping

import numpy as np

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
        if rms is None or isinstance(rms, dict):
            raise ModelFileError("only a single Box observation's statistics are supported")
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
    if mean.shape != var.shape:
        raise ModelFileError(f"{path}: `obs_mean` has {mean.size} entries, `obs_var` {var.size}")
    if (var < 0).any():
        raise ModelFileError(f"{path}: `obs_var` has a negative entry")
    if obs_dim is not None and mean.size != obs_dim:
        raise ModelFileError(f"{path}: statistics for {mean.size} observations, the model takes {obs_dim}")
    norm_obs = d.get("norm_obs")
    if not isinstance(norm_obs, bool):
        raise ModelFileError(f"{path}: `norm_obs` must be true or false, got {norm_obs!r}")
    return Normalization(mean, var, _number(d, "count", path, 0.0), _number(d, "clip_obs", path, 0.0),
                         _number(d, "epsilon", path, 0.0), norm_obs)


def read_json(path: str, allow_nan: bool = False) -> Any:
    """A JSON file's content; errors (unreadable, not UTF-8, not JSON, NaN unless ``allow_nan``)
    name the file."""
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


# -- SB3 zips -----------------------------------------------------------------------------------

#: Activation functions a policy may name (by the class SB3 records in the zip's plain JSON).
_ACTIVATIONS = ("Tanh", "ReLU", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid", "Softplus", "Mish")
#: Pickled entries of ``data`` that prediction never reads: replaced by None (SB3 rebuilds them).
_UNUSED = ("_last_obs", "_last_episode_starts", "_last_original_obs", "ep_info_buffer", "ep_success_buffer",
           "rollout_buffer_class", "replay_buffer_class", "action_noise")
#: Pickled schedules: replaced by their constant when the zip's plain JSON states it.
_SCHEDULES = ("lr_schedule", "clip_range", "clip_range_vf", "learning_rate", "ent_coef_schedule")


def _zip_data(zip_path: str) -> dict[str, Any]:
    try:
        with zipfile.ZipFile(zip_path) as z:
            names = z.namelist()
            if "data" not in names or "policy.pth" not in names:
                raise ModelFileError(f"{zip_path}: not an SB3 model (it has no `data` or `policy.pth`; entries: {', '.join(names[:8]) or 'none'})")
            raw = z.read("data")
    except zipfile.BadZipFile as e:
        raise ModelFileError(f"{zip_path}: not a zip file ({e})") from None
    except OSError as e:
        raise ModelFileError(f"{zip_path}: cannot read ({e.strerror or e})") from None
    try:
        data = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelFileError(f"{zip_path}: its `data` entry is not JSON ({e})") from None
    if not isinstance(data, dict):
        raise ModelFileError(f"{zip_path}: its `data` entry is not a JSON object")
    return data


def _floats(text: Any, where: str) -> np.ndarray:
    if not isinstance(text, str) or "..." in text:
        raise ModelFileError(f"{where}: bounds are not stated in full")
    try:
        return np.array([float(t) for t in text.replace("[", " ").replace("]", " ").split()], dtype=np.float64)
    except ValueError:
        raise ModelFileError(f"{where}: bounds {text[:60]!r} are not numbers") from None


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
    try:
        low, high = _floats(entry.get("low"), where), _floats(entry.get("high"), where)
        if low.size not in (1, n) or high.size not in (1, n):
            raise ModelFileError(f"{where}: bounds do not match the shape {n}")
    except ModelFileError:
        if need_bounds:
            raise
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
            ok = isinstance(v, list) and all(isinstance(x, int) and 0 < x <= 65536 for x in v)
            ok = ok or (isinstance(v, dict) and all(isinstance(x, list) and all(isinstance(y, int) and 0 < y <= 65536 for y in x) for x in v.values()))
            if not ok:
                raise ModelFileError(f"{where}: policy_kwargs.net_arch must be a list of layer widths (or a dict of them), got {v!r}")
            out[k] = v
        elif isinstance(v, (bool, int, float, str)) and not (isinstance(v, str) and v.startswith("<")):
            out[k] = v
        else:
            raise ModelFileError(f"{where}: policy_kwargs.{k} = {str(v)[:60]!r} is a Python object; isobridge loads plain values only")
    return out


def _constant(entry: Mapping[str, Any]) -> float:
    m = re.search(r"ConstantSchedule\(val=([-+0-9.eE]+)\)", str(entry.get("value_schedule", "")))
    return float(m.group(1)) if m else 0.0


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
            policy = cls.policy_aliases["MlpPolicy"]
            if entry.get("__module__") != policy.__module__:
                raise ModelFileError(f"{where}: a policy from {entry.get('__module__')!r}; {cls.__name__}'s MlpPolicy is from {policy.__module__}")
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


def convert_pickled_normalization(folder: str) -> list[str]:
    """Rewrite a folder's pickled ``*vecnormalize.pkl`` as ``*normalization.json`` and delete the
    pickles (one that does not normalize observations is simply removed). This unpickles them: run
    it only on files from a source you trust. Returns what was written and removed."""
    import pickle

    written = []
    for name in sorted(os.listdir(folder)):
        if not name.endswith(PICKLED_NORMALIZATION):
            continue
        src = os.path.join(folder, name)
        with open(src, "rb") as f:
            venv = pickle.load(f)  # noqa: S301 - the documented, explicit trust step
        norm = Normalization.from_vec_normalize(venv)
        if norm is not None:  # else it did not normalize observations: nothing to keep
            dst = os.path.join(folder, name[: -len(PICKLED_NORMALIZATION)] + NORMALIZATION)
            write_normalization(norm, dst)
            written.append(dst)
        os.remove(src)
        written.append(f"(removed {src})")
    return written


__all__ = ["ModelFileError", "Normalization", "NORMALIZATION", "convert_pickled_normalization", "load_sb3", "read_json",
           "read_normalization", "safe_objects", "write_normalization"]
