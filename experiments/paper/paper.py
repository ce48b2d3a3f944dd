"""The paper's numbers (Tables 1 and 2) and its motions as this repository has them: what the
reproduction and the actuator calibration both compare with."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

import isobridge

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # experiments/: the shared helper
from common import GM  # noqa: E402

PACOIMA = "RSN77_SFERN_PUL164.AT2"
# The paper's Table 2 (analytical, no delay) and Table 1 (experimental, hybrid Q22 = 100.62).
# None: not given in the paper (the Pacoima passive-displacement and low-friction cells are not
# legible in the shared copy of the paper).
PAPER = {
    "Pacoima Dam S16E 50%": {"table_accel_g": 0.540, "table_disp_in": 4.640, "hybrid": (0.166, 0.965), "passive": (0.254, None),
                             "low": (None, None), "low_friction": (0.12, 0.11), "exp": (0.177, 0.875, 560.0)},
    "Hachinohe EW 100%": {"table_accel_g": 0.195, "table_disp_in": 3.740, "hybrid": (0.129, 0.812), "passive": (0.180, 0.180),
                          "low": (0.140, 1.396), "low_friction": (0.09, 0.08), "exp": (0.134, 0.766, 582.0)},
    "Artificial motion": {"table_accel_g": 0.416, "table_disp_in": 3.488, "hybrid": (0.183, 1.549), "passive": (0.230, 0.640),
                          "low": (0.181, 3.265), "low_friction": (0.07, 0.06), "exp": (0.175, 1.400, 558.0)},
}


def band_share(m: isobridge.Motion, lo: float, hi: float) -> float:
    f = np.fft.rfftfreq(m.accel.size, m.dt)
    p = np.abs(np.fft.rfft(m.accel)) ** 2
    return float(p[(f >= lo) & (f <= hi)].sum() / p[1:].sum())


def hachinohe_stand_in() -> tuple[isobridge.Motion, str]:
    """Of the shared far-field records, the one with the largest share of power in Hachinohe's
    0.25-2 Hz band (Hachinohe 1968 was recorded far from the Tokachi-Oki rupture, so near-fault pulse
    records, marked as such in MANIFEST.csv, are not candidates)."""
    with open(GM / "MANIFEST.csv", newline="") as fh:
        manifest = list(csv.DictReader(fh))
    best = None
    for entry in manifest:
        if entry["file"] == PACOIMA or "nearfield" in entry["source"]:
            continue
        m = isobridge.read_at2(GM / entry["file"])
        f = GM / entry["file"]
        share = band_share(m, 0.25, 2.0)
        if best is None or share > best[0]:
            best = (share, m, f.name)
    if best is None:
        raise SystemExit(f"no far-field record in {GM / 'MANIFEST.csv'} to stand in for Hachinohe")
    why = (f"`{best[2]}`: of the shared far-field records (Pacoima and the near-fault pulse records excluded) it has the "
           f"largest share of its power in the 0.25-2 Hz band the paper gives for Hachinohe EW ({best[0]:.0%}); scaled to the "
           f"table's 0.195 g.")
    return best[1], why
