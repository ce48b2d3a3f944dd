"""Train / validation / test splits of the ground motions, by earthquake.

The FEMA P695 far-field (44 records) and near-field (56 records) suites share earthquakes (Northridge,
Loma Prieta, ...). Records of one earthquake are alike, so the splits are made **by event** over both
suites: no earthquake of the test split appears in training or validation, and both horizontal
components of a station always stay together.

- ``test``: Kobe 1995, Loma Prieta 1989, Hector Mine 1999, Cape Mendocino 1992, Erzincan 1992 and
  Friuli 1976: 7 far-field + 6 near-field stations, 26 records. Training and tuning never see them.
- ``validation``: Superstition Hills 1987, San Fernando 1971, Gazli 1976 and Nahanni 1985: 3 far-field
  + 4 near-field stations, 14 records. Used for model selection during training and for tuning the
  classical baselines' gains.
- ``train``: the other nine earthquakes (Northridge, Duzce, Imperial Valley, Kocaeli, Landers, Manjil,
  Chi-Chi, Irpinia, Denali): 12 far-field + 18 near-field stations, 60 records, plus
  :data:`N_SYNTHETIC` Clough-Penzien motions with filter parameters drawn (from a fixed seed) around
  the paper's artificial preset, so that training also sees spectra no real record of the split has.

The event of a record is the prefix of its PEER component name (``"KOBE/NIS000"`` -> ``KOBE``).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .motions import FEMA_SUITES, Motion, _fema_data, fema, synthetic

SPLITS = ("train", "validation", "test")

#: Earthquakes (PEER event codes) of the held-out splits; every other event is training.
TEST_EVENTS = frozenset({"KOBE", "LOMAP", "HECTOR", "CAPEMEND", "ERZIKAN", "FRIULI"})
VALIDATION_EVENTS = frozenset({"SUPERST", "SFERN", "GAZLI", "NAHANNI"})

#: Synthetic motions added to the training split, and the seed their parameters are drawn from.
N_SYNTHETIC = 24
SYNTHETIC_SEED = 20261213


def event_of(suite: str, record: int) -> str:
    """PEER event code of a FEMA P695 record id (both components share it)."""
    gm = _fema_data(suite)
    return str(gm.loc[(int(record), "a")]["ComponentName"]).split("/")[0]


def split_of_event(event: str) -> str:
    if event in TEST_EVENTS:
        return "test"
    if event in VALIDATION_EVENTS:
        return "validation"
    return "train"


def split_ids(split: str) -> list[tuple[str, int, str]]:
    """(suite, record id, component) of every FEMA P695 record in ``split``, in suite order."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {SPLITS}, got {split!r}")
    out = []
    for suite in FEMA_SUITES:
        for r, c in _fema_data(suite).index:
            if split_of_event(event_of(suite, int(r))) == split:
                out.append((suite, int(r), str(c)))
    return out


def synthetic_train_motions(n: int = N_SYNTHETIC, seed: int = SYNTHETIC_SEED) -> list[Motion]:
    """``n`` Clough-Penzien motions, ground filter 1.5-5 Hz, damping 0.2-0.6, strong phase 6-16 s."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        fg = rng.uniform(1.5, 5.0)
        strong = rng.uniform(6.0, 16.0)
        spec = dict(omega_g=2 * math.pi * fg, zeta_g=rng.uniform(0.2, 0.6), strong_end_s=strong,
                    duration_s=strong + rng.uniform(8.0, 14.0), decay_per_s=rng.uniform(0.2, 0.6))
        m = synthetic(int(rng.integers(0, 2**32)), **spec)
        out.append(Motion(f"synthetic:train:{i} (fg {fg:.2f} Hz)", m.dt, m.accel))
    return out


@lru_cache(maxsize=None)
def _split(split: str) -> tuple[Motion, ...]:
    motions = [fema(s, r, c) for s, r, c in split_ids(split)]
    if split == "train":
        motions += synthetic_train_motions()
    return tuple(motions)


def split_motions(split: str) -> list[Motion]:
    """The motions of ``split`` (FEMA records as recorded; ``train`` adds the synthetic motions)."""
    return list(_split(split))


__all__ = ["SPLITS", "TEST_EVENTS", "VALIDATION_EVENTS", "N_SYNTHETIC", "event_of", "split_ids", "split_motions", "synthetic_train_motions"]
