"""What each episode draws at reset: one definition of the randomized quantities, their ranges and
defaults, read by the env (its arguments' defaults), the vector env and the SB3 VecEnv (which build
it), evaluation and the benchmark (which pass the same arguments), training (which records the
resolved ranges with each model) and the reports (which describe them from here).

Each :class:`Draw` is one argument of ``SlidingBridge-v1``: a ``(low, high)`` range drawn uniformly
per episode, or ``None`` (not drawn: ``params`` holds the value). The order of the draws from the
episode's generator is fixed by :meth:`isobridge.env.SlidingBridgeEnv.draw_episode`; adding a
randomized parameter means a row here, its use there, and its documentation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from .params import ACTUATORS, DEFAULT_ACTUATOR

Range = tuple[float, float]


@dataclass(frozen=True)
class Draw:
    #: The env argument that holds the range.
    arg: str
    #: Default range, or None (not drawn by default).
    default: Range | None
    #: What is drawn, in words, and its unit ("" if dimensionless).
    what: str
    unit: str = ""
    #: Switched off by ``NO_RANDOMIZATION`` (the motion's PGA / scale is not: it picks the record's level).
    randomization: bool = True
    #: The actuator's draws: each actuator preset has its own range (:data:`ACTUATOR_RANGES`); the
    #: env argument's default, :data:`PRESET`, takes the range of the env's actuator.
    per_actuator: bool = False


DRAWS: tuple[Draw, ...] = (
    Draw("pga_g", (0.2, 0.6), "PGA", "g", randomization=False),
    Draw("scale", None, "scale factor of the record", randomization=False),
    Draw("fmax_range", (0.17, 0.22), "fmax (measured)"),
    Draw("fmin_range", (0.01, 0.06), "friction at rest fmax - df (the paper's Teflon bearings)"),
    Draw("df_range", None, "df (instead of the friction at rest)"),
    Draw("equivalent_delay_range_s", None, "identified actuator delay (48 ms measured)", "s", per_actuator=True),
    Draw("delay_range_s", None, "transport delay (instead of the identified delay)", "s", per_actuator=True),
    Draw("servo_freq_range_hz", None, "servo loop frequency", "Hz", per_actuator=True),
    Draw("servo_damping_range", None, "servo loop damping", per_actuator=True),
)
BY_ARG: dict[str, Draw] = {d.arg: d for d in DRAWS}
#: The default of an actuator draw's env argument: the range of the env's actuator preset.
PRESET = "preset"
#: Each actuator preset's draws (``isobridge.params.ACTUATORS``): the identified delay (48 ms +-
#: 1/6, the transport delay set to give it) where the chain's delay is what was identified, or the
#: transport delay itself where a filter outside the loop makes most of the identified one; the
#: loop's frequency and damping around the calibrated values.
ACTUATOR_RANGES: dict[str, dict[str, Range | None]] = {
    "table": {"equivalent_delay_range_s": None, "delay_range_s": (0.0005, 0.002), "servo_freq_range_hz": (85.0, 125.0),
              "servo_damping_range": (0.6, 0.8)},
    "slow-loop": {"equivalent_delay_range_s": (0.040, 0.056), "delay_range_s": None, "servo_freq_range_hz": (6.5, 9.5),
                  "servo_damping_range": (0.75, 1.05)},
    "pure-delay": {"equivalent_delay_range_s": (0.040, 0.056), "delay_range_s": None, "servo_freq_range_hz": None, "servo_damping_range": None},
    "ideal": {"equivalent_delay_range_s": None, "delay_range_s": None, "servo_freq_range_hz": None, "servo_damping_range": None},
}
#: Every draw's default, by env argument (:data:`PRESET` for the actuator's draws).
DEFAULT_RANGES: dict[str, Range | str | None] = {d.arg: PRESET if d.per_actuator else d.default for d in DRAWS}


def actuator_ranges(actuator: str) -> dict[str, Range | None]:
    """The actuator draws' ranges of the preset ``actuator``."""
    if actuator not in ACTUATOR_RANGES:
        raise ValueError(f"unknown actuator {actuator!r}: the presets are {', '.join(ACTUATORS)}")
    return dict(ACTUATOR_RANGES[actuator])


def resolved_ranges(ranges: Mapping[str, Range | str | None] | None, actuator: str) -> dict[str, Range | None]:
    """Every draw's range: ``ranges`` over the defaults, each :data:`PRESET` replaced by ``actuator``'s."""
    r = {**DEFAULT_RANGES, **(ranges or {})}
    preset = actuator_ranges(actuator)
    return {k: (preset[k] if isinstance(v, str) and v == PRESET else v) for k, v in r.items()}  # type: ignore[misc]
#: Environment arguments that switch every per-episode randomization off (each episode then uses
#: ``params`` as given; the record and its PGA still come from ``suite`` and ``pga_g``/``scale``).
NO_RANDOMIZATION: dict[str, None] = {d.arg: None for d in DRAWS if d.randomization}


def describe(ranges: Mapping[str, Range | str | None] | None = None, actuator: str | None = None) -> str:
    """The drawn ranges in words, e.g. ``"PGA 0.2-0.6 g, fmax (measured) 0.17-0.22, ..."`` (the
    actuator's draws those of ``actuator``, the default preset if None)."""
    r = resolved_ranges(ranges, actuator or DEFAULT_ACTUATOR)
    parts = []
    for d in DRAWS:
        v = r.get(d.arg)
        if v is None:
            continue
        scale, unit = (1000.0, "ms") if d.unit == "s" else (1.0, d.unit)
        parts.append(f"{d.what} {scale * v[0]:g}-{scale * v[1]:g}" + (f" {unit}" if unit else ""))
    return ", ".join(parts)


__all__ = ["ACTUATOR_RANGES", "BY_ARG", "DEFAULT_RANGES", "DRAWS", "Draw", "NO_RANDOMIZATION", "PRESET", "Range", "actuator_ranges", "describe",
           "resolved_ranges"]
