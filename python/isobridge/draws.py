"""What each episode draws at reset: one definition of the randomized quantities, their ranges and
defaults, read by the env (its arguments' defaults), the vector env and the SB3 VecEnv (which build
it), evaluation and the benchmark (which pass the same arguments), training (which records the
resolved ranges with each model) and the reports (which describe them from here).

Each :class:`Draw` is one argument of ``SlidingBridge-v0``: a ``(low, high)`` range drawn uniformly
per episode, or ``None`` (not drawn: ``params`` holds the value). The order of the draws from the
episode's generator is fixed by :meth:`isobridge.env.SlidingBridgeEnv.draw_episode`; adding a
randomized parameter means a row here, its use there, and its documentation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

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


DRAWS: tuple[Draw, ...] = (
    Draw("pga_g", (0.2, 0.6), "PGA", "g", randomization=False),
    Draw("scale", None, "scale factor of the record", randomization=False),
    Draw("fmax_range", (0.17, 0.22), "fmax (measured)"),
    Draw("fmin_range", (0.01, 0.06), "friction at rest fmax - df (the paper's Teflon bearings)"),
    Draw("df_range", None, "df (instead of the friction at rest)"),
    Draw("equivalent_delay_range_s", (0.040, 0.056), "identified actuator delay (48 ms measured)", "s"),
    Draw("delay_range_s", None, "transport delay (instead of the identified delay)", "s"),
    Draw("servo_freq_range_hz", (6.5, 9.5), "servo loop frequency", "Hz"),
    Draw("servo_damping_range", (0.75, 1.05), "servo loop damping"),
)
BY_ARG: dict[str, Draw] = {d.arg: d for d in DRAWS}
#: Every draw's default range, by env argument.
DEFAULT_RANGES: dict[str, Range | None] = {d.arg: d.default for d in DRAWS}
#: Environment arguments that switch every per-episode randomization off (each episode then uses
#: ``params`` as given; the record and its PGA still come from ``suite`` and ``pga_g``/``scale``).
NO_RANDOMIZATION: dict[str, None] = {d.arg: None for d in DRAWS if d.randomization}


def describe(ranges: Mapping[str, Range | None] | None = None) -> str:
    """The drawn ranges in words, e.g. ``"PGA 0.2-0.6 g, fmax (measured) 0.17-0.22, ..."``."""
    r = {**DEFAULT_RANGES, **(ranges or {})}
    parts = []
    for d in DRAWS:
        v = r.get(d.arg)
        if v is None:
            continue
        scale, unit = (1000.0, "ms") if d.unit == "s" else (1.0, d.unit)
        parts.append(f"{d.what} {scale * v[0]:g}-{scale * v[1]:g}" + (f" {unit}" if unit else ""))
    return ", ".join(parts)


__all__ = ["BY_ARG", "DEFAULT_RANGES", "DRAWS", "Draw", "NO_RANDOMIZATION", "Range", "describe"]
