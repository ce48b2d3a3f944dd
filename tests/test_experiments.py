"""The experiment scripts run and write the tables they document."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def read_rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def run_script(rel: str, out: Path) -> None:
    r = subprocess.run([sys.executable, str(ROOT / rel), "--quick", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr


def test_friction_calibration_prefers_6_s_per_in(tmp_path):
    run_script("experiments/calibration/calibrate_friction.py", tmp_path)
    rows = read_rows(tmp_path / "friction_calibration.csv")
    assert {"a", "a_s_per_m", "incline_deg", "fmax", "df", "hybrid_accel_g", "hybrid_disp_in", "passive_accel_g", "rms_rel_error"} <= set(rows[0])
    best = rows[0]
    assert best["a"] == "6 s/in" and float(best["incline_deg"]) < 0
    assert float(best["rms_rel_error"]) < 0.10
    other = min(float(r["rms_rel_error"]) for r in rows if r["a"] != "6 s/in")
    assert other > 0.5
    assert (tmp_path / "friction_calibration.md").read_text().startswith("# Friction calibration")


def test_convergence_default_step_within_half_percent(tmp_path):
    run_script("experiments/convergence/convergence.py", tmp_path)
    rows = read_rows(tmp_path / "convergence.csv")
    halved_from_default = [r for r in rows if float(r["physics_dt_s"]) == 5e-5]
    assert len(halved_from_default) == 3
    for r in halved_from_default:
        assert float(r["max_rel_change_vs_2dt"]) < 0.005, r


def test_vector_benchmark_script_runs(tmp_path):
    import json

    run_script("experiments/benchmarks/bench_vector.py", tmp_path)
    res = json.loads((tmp_path / "bench_vector.json").read_text())
    assert {"machine", "rows", "scaling", "memory", "targets"} <= set(res)
    row = res["rows"][0]
    for k in ("make_vec", "make_vec_fixed", "rust", "numpy", "sync"):
        assert row[k]["median"] > 0, k
    assert (tmp_path / "bench_vector.md").read_text().startswith("# Vectorized rollouts")
