"""Named suites of motions: the FEMA P695 sets, the artificial motion's seeds, and the splits.

Its own module so that :mod:`isobridge.motions` (records) and :mod:`isobridge.splits` (which earthquake
goes where, built on the records) do not import each other.
"""

from __future__ import annotations

from .motions import FEMA_SUITES, Motion, artificial, fema_suite
from .splits import SPLITS, split_motions

SUITES = FEMA_SUITES + ("artificial",) + SPLITS


def suite(name: str) -> list[Motion]:
    """A named suite: ``farfield``, ``nearfield`` (FEMA P695), ``artificial`` (10 seeds), or a split
    of :mod:`isobridge.splits`: ``train``, ``validation``, ``test``."""
    if name in FEMA_SUITES:
        return fema_suite(name)
    if name == "artificial":
        return [artificial(s) for s in range(10)]
    if name in SPLITS:
        return split_motions(name)
    raise ValueError(f"suite must be one of {SUITES}, got {name!r}")


__all__ = ["SUITES", "suite"]
