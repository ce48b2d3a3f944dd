"""Shared fixtures. Real records are read from ../shared (ISOBRIDGE_SHARED overrides); never copied."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def shared_dir() -> Path:
    p = Path(os.environ.get("ISOBRIDGE_SHARED", ROOT.parent / "shared"))
    if not (p / "ground_motions" / "MANIFEST.csv").exists():
        raise RuntimeError(f"shared data not found at {p} (set ISOBRIDGE_SHARED)")
    return p


@pytest.fixture(scope="session")
def gm_dir() -> Path:
    return shared_dir() / "ground_motions"


@pytest.fixture(scope="session")
def pacoima(gm_dir: Path) -> Path:
    return gm_dir / "RSN77_SFERN_PUL164.AT2"
