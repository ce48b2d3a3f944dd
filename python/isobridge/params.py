"""Bridge parameters: defaults (the paper's test bridge) and validated overrides, SI units.

Parameters are plain dicts; the Rust core validates them and names the offending field.
"""

from __future__ import annotations

import json
import math
from typing import Any, Mapping

import numpy as np

import isobridge._core as _core

#: Units, exported by the core (``env/src/units.rs``): standard gravity m/s^2, the inch m, the pound-force N.
G: float = _core.G
INCH: float = _core.INCH
LBF: float = _core.LBF

#: Index of each measured entry of the observation, by name (``_core.OBS_FIELDS``: the core's layout).
OBS = {name: i for i, name in enumerate(_core.OBS_FIELDS)}


#: The RK4 scheme (eq. (3) integrated with the rest at 0.1 ms) as parameter overrides: the default is
#: the exact Wen map (at the preset's step: 0.25 ms for ``table``, 0.5 ms for the others); RK4 is the
#: scheme the NumPy reference and the golden tests use.
RK4: dict[str, float] = {"wen_map": 0.0, "physics_dt_s": 1e-4}


#: The named actuators (the core's presets, ``env/src/presets.rs``), the default first: each name maps
#: to its one-line summary and its fields (the actuator chain and the computer's period), which
#: ``make_params(actuator=NAME)`` and ``gym.make(ENV_ID, actuator=NAME)`` apply under any ``params``.
ACTUATORS: dict[str, dict[str, Any]] = {p["name"]: {"summary": p["summary"], "fields": p["fields"]} for p in json.loads(_core.actuator_presets_json())}
#: The default actuator (``BridgeParams::default()`` carries its fields).
DEFAULT_ACTUATOR: str = next(iter(ACTUATORS))


def actuator_fields(name: str) -> dict[str, float]:
    """The fields of the actuator preset ``name``, or a ValueError listing the presets."""
    if not isinstance(name, str) or name not in ACTUATORS:
        raise ValueError(f"unknown actuator {name!r}: the presets are {', '.join(ACTUATORS)}")
    return dict(ACTUATORS[name]["fields"])


def is_real(v: Any) -> bool:
    """A real number as an argument may be: a Python or NumPy int or float, not a bool."""
    return not isinstance(v, bool) and isinstance(v, (int, float, np.integer, np.floating))


def check_seed(seed: Any) -> int:
    """A 64-bit episode or noise seed, or a ValueError naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed {seed!r} must be a whole number in [0, 2**64)")
    return int(seed)


def default_params() -> dict[str, float]:
    """Every physical and numerical parameter with its default value, SI."""
    return json.loads(_core.default_params_json())


def make_params(base: Mapping[str, Any] | None = None, *, actuator: str | None = None, **overrides: float) -> dict[str, float]:
    """Defaults, then the ``actuator`` preset's fields (a name of :data:`ACTUATORS`; None: the
    default's), then ``base``, then ``overrides``; validated (ValueError names the field)."""
    p = default_params()
    if actuator is not None:
        p.update(actuator_fields(actuator))
    if base is not None and not isinstance(base, Mapping):
        raise ValueError(f"parameters must be a mapping of names to numbers, got {base!r}")
    for src in (base or {}), overrides:
        for k, v in src.items():
            if k not in p:
                raise ValueError(f"unknown parameter `{k}`; known: {', '.join(p)}")
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ValueError(f"parameter `{k}` must be a number, got {v!r}")
            if not math.isfinite(v):
                raise ValueError(f"invalid parameter `{k}` = {v}: must be a finite number")
            p[k] = float(v)
    return json.loads(_core.validate_params_json(params_json(p)))


def params_json(p: Mapping[str, float]) -> str:
    """JSON for the Rust core (validated there)."""
    for k, v in p.items():
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError(f"invalid parameter `{k}` = {v}: must be a finite number")
    return json.dumps(dict(p))
