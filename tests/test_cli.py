"""The command-line contract that scripts rely on."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import isobridge

PARAM_KEYS = ["weight_n", "period_s", "damping_ratio", "fmax", "df", "friction_rate_s_per_m", "wen_y_m", "wen_gamma",
              "wen_beta", "incline_deg", "force_limit_n", "delay_s", "servo_freq_hz", "servo_damping_ratio", "actuator_lag_s",
              "spring_through_actuator", "accel_filter_hz", "physics_dt_s", "control_dt_s"]
SIM_KEYS = ["peak_abs_accel_g", "rms_abs_accel_g", "peak_rel_disp_m", "residual_disp_m", "peak_force_n",
            "peak_force_over_weight", "saturated_fraction", "diverged", "pga_g", "params", "peak_abs_accel_measured_g",
            "tail_rms_abs_accel_g", "equivalent_delay_s"]


def cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "isobridge.cli", *args], capture_output=True, text=True, timeout=300)


def test_params_json():
    r = cli("params", "--json")
    assert r.returncode == 0, r.stderr
    p = json.loads(r.stdout)
    for k in PARAM_KEYS:
        assert isinstance(p[k], float), k
    assert p["weight_n"] == pytest.approx(22241.1, abs=0.1)
    # The default actuator is the table's; the former one is a preset.
    assert p["period_s"] == 2.0 and p["delay_s"] == 0.0005 and p["control_dt_s"] == 0.005
    assert (p["servo_freq_hz"], p["servo_damping_ratio"], p["spring_through_actuator"], p["accel_filter_hz"], p["load_cell_filter_hz"]) == (100.0, 0.7, 1.0, 0.0, 6.007)
    r = cli("params", "--actuator", "slow-loop", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert (s["delay_s"], s["servo_freq_hz"], s["servo_damping_ratio"], s["load_cell_filter_hz"], s["control_dt_s"]) == (0.0088, 8.0, 0.9, 0.0, 0.01)
    assert p["friction_rate_s_per_m"] == pytest.approx(6 / 0.0254)
    assert p["force_limit_n"] == pytest.approx(24465.2, abs=0.1)


def test_simulate_json(pacoima):
    r = cli("simulate", "--record", str(pacoima), "--pga", "0.54", "--controller", "paper", "--q22", "100.62",
            "--set", "delay_s=0", "--seed", "3", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    for k in SIM_KEYS:
        assert k in out, k
    assert out["pga_g"] == pytest.approx(0.54)
    assert out["params"]["delay_s"] == 0.0
    assert out["diverged"] is False
    assert out["equivalent_delay_s"] == pytest.approx(0.0475, abs=5e-4)  # the loop, the load cells and the hold alone
    assert 0 < out["peak_force_over_weight"] < 0.12


def test_simulate_fema_and_artificial_and_scale():
    r = cli("simulate", "--record", "fema:farfield:1:a", "--scale", "0.5", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["pga_g"] == pytest.approx(0.5 * 0.4158, abs=1e-3)
    r = cli("simulate", "--record", "artificial", "--json")
    assert json.loads(r.stdout)["pga_g"] == pytest.approx(0.416)


@pytest.mark.parametrize("args, needle", [
    (["simulate", "--record", "missing.AT2"], "no such file"),
    (["simulate", "--record", "artificial", "--set", "delay_s=-1"], "delay_s"),
    (["simulate", "--record", "artificial", "--set", "spring_through_actuator=2"], "spring_through_actuator"),
    (["simulate", "--record", "artificial", "--set", "servo_freq_hz=900"], "servo_freq_hz"),
    (["simulate", "--record", "artificial", "--set", "mass=3"], "unknown parameter"),
    (["simulate", "--record", "artificial", "--set", "fmax=abc"], "not a number"),
    (["simulate", "--record", "artificial", "--pga", "nan"], "--pga"),
    (["simulate", "--record", "artificial", "--pga", "0.3", "--scale", "2"], "not allowed"),
    (["simulate", "--record", "artificial", "--controller", "magic"], "invalid choice"),
    (["simulate", "--record", "artificial", "--controller", "paper", "--r", "0"], "R = 0"),
    (["simulate", "--record", "fema:farfield:0:a"], "no FEMA P695"),
    (["simulate"], "required"),
])
def test_bad_input_one_line_no_traceback(args, needle):
    r = cli(*args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], r.stderr


def test_bad_at2_file_names_line(tmp_path):
    f = tmp_path / "x.AT2"
    f.write_text("a\nb\nACCELERATION IN UNITS OF G\nNPTS= 2, DT= 0.01 SEC\n0.1 zz\n")
    r = cli("simulate", "--record", str(f))
    assert r.returncode == 2 and "line 5" in r.stderr and "Traceback" not in r.stderr


def test_one_column_csv_needs_dt(tmp_path):
    f = tmp_path / "one.txt"
    f.write_text("\n".join(str(0.1 * (i % 7 - 3)) for i in range(500)))
    r = cli("simulate", "--record", str(f), "--json")
    assert r.returncode == 2 and "time step" in r.stderr
    r = cli("simulate", "--record", str(f), "--dt", "0.01", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["pga_g"] == pytest.approx(0.3)
    r = cli("simulate", "--record", "artificial", "--dt", "0.01")
    assert r.returncode == 2 and "one-column" in r.stderr


def test_compare_prints_table():
    r = cli("compare", "--suite", "artificial", "--set", "tail_s=1")
    assert r.returncode == 0, r.stderr
    lines = [l for l in r.stdout.splitlines() if l.startswith("| ")]
    assert len(lines) == 5 and "passive" in lines[1] and "analytical" in lines[2] and "as on the table" in lines[3] and "48 ms" in lines[4]


@pytest.mark.parametrize("npts", ["1000000000000", "1e20"])
def test_crafted_at2_header_is_one_line_not_an_abort(tmp_path, npts):
    f = tmp_path / "crafted.AT2"
    f.write_text(f"a\nb\nACCELERATION IN UNITS OF G\nNPTS= {npts}, DT= 0.01 SEC\n0.1 0.2\n")
    r = cli("simulate", "--record", str(f))
    assert r.returncode == 2 and "Traceback" not in r.stderr and "panicked" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "crafted.AT2" in r.stderr and "line 4" in r.stderr, r.stderr


@pytest.mark.parametrize("sets, field", [
    (["weight_n=1e-308"], "weight_n"),
    (["physics_dt_s=1e-12", "control_dt_s=1e-12"], "physics_dt_s"),
    (["period_s=1e-308"], "period_s"),
    (["fmax=1e308", "df=0"], "fmax"),
    (["control_dt_s=1e9"], "control_dt_s"),
])
def test_extreme_parameters_are_refused_up_front(sets, field):
    r = cli("simulate", "--record", "artificial", *[a for s in sets for a in ("--set", s)])
    assert r.returncode == 2 and field in r.stderr and "Traceback" not in r.stderr, r.stderr


def test_classical_laws_follow_the_set_parameters():
    # The predictor decodes observations and scales its command with the episode's parameters: a
    # stroke it never reaches, or a larger force limit, must not change the force it applies.
    args = ("evaluate", "--controller", "predictor", "--record", "artificial", "--set", "tail_s=1", "--json")
    base = json.loads(cli(*args).stdout)["peak_force_n"]
    for extra in (["--set", "stroke_limit_m=0.6"], ["--set", "force_limit_n=48930"]):
        r = cli(*args, *extra)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["peak_force_n"] == pytest.approx(base, rel=2e-3), extra


def test_version_license_and_citation_agree_with_the_package():
    import tomllib

    import yaml

    root = Path(__file__).resolve().parents[1]
    project = tomllib.loads((root / "pyproject.toml").read_text())["project"]
    r = subprocess.run([sys.executable, "-m", "isobridge.cli", "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"isobridge {project['version']}" == f"isobridge {isobridge.__version__}"
    assert (root / "LICENSE").read_text().splitlines()[0] == f"{project['license']['text']} License"
    cff = yaml.safe_load((root / "CITATION.cff").read_text())
    assert cff["version"] == project["version"] and cff["license"] == project["license"]["text"]
    paper = cff["preferred-citation"]
    assert (paper["journal"], paper["volume"], paper["issue"], paper["start"], paper["year"]) == ("Journal of Engineering Mechanics", 119, 11, 2317, 1993)
