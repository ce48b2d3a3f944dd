"""The experiment scripts run and write the tables they document."""

from __future__ import annotations

import csv
import os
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
    # Each scheme's own step halved: the exact map's 0.5 ms (the default) and RK4's 0.1 ms.
    halved_from_default = [r for r in rows if (r["scheme"], float(r["physics_dt_s"])) in (("exact map", 2.5e-4), ("RK4", 5e-5))]
    assert len(halved_from_default) == 8  # passive, ideal, calibrated and pure-delay actuators, two schemes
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


def test_cold_step_benchmark_times_each_kind_of_work(tmp_path):
    import json

    run_script("experiments/benchmarks/bench_cold_step.py", tmp_path)
    res = json.loads((tmp_path / "bench_cold_step.json").read_text())["steps"]
    assert {"back to back", "policy forward pass", "reading 1 MiB", "one read per 4 KiB page"} <= set(res)
    for k, r in res.items():
        assert 0 < r["min_us"] <= r["median_us"] <= r["max_us"], k


def test_ppo_benchmark_times_the_env_inside_each_run():
    # The quick benchmark run skips PPO; here its two readings on a short run: the share of PPO's
    # wall time spent inside the env (timed within the run) and the cost against a zero-cost VecEnv.
    sys.path[:0] = [str(ROOT / "experiments"), str(ROOT / "experiments/benchmarks")]
    try:
        from bench_vector import EXACT_MAP_2MS, bench_ppo
    finally:
        del sys.path[:2]
    r = bench_ppo(timesteps=4 * 256, n_envs=4, repeats=2, params=EXACT_MAP_2MS)
    share = r["env_time_fraction"]
    assert 0.0 < share < 1.0, r
    assert r["env_time_range"]["min"] <= share <= r["env_time_range"]["max"], r
    assert r["env_cost_range"]["min"] <= r["env_cost_fraction"] <= r["env_cost_range"]["max"], r
    assert r["isobridge_fps"] > 0 and r["zero_cost_fps"] > 0, r


def test_paper_reproduction_quick(tmp_path):
    run_script("experiments/paper/reproduce.py", tmp_path)
    t2 = read_rows(tmp_path / "table2.csv")
    assert list(t2[0]) == ["motion", "system", "table_accel_g", "table_disp_in", "deck_accel_g", "deck_rel_disp_in", "residual_disp_in", "peak_force_lb",
                           "deck_accel_measured_g", "tail_rms_g"]
    assert len(t2) == 9 and {r["motion"] for r in t2} == {"Pacoima Dam S16E 50%", "Hachinohe EW 100%", "Artificial motion"}
    assert len(read_rows(tmp_path / "table1.csv")) == 9
    lf = read_rows(tmp_path / "lowfriction_search.csv")
    assert len(lf) == 3 and all(0 < float(r["fmax"]) <= 0.22 for r in lf)
    sm = read_rows(tmp_path / "stability_map.csv")
    assert list(sm[0])[:4] == ["alpha", "delay_s", "equivalent_delay_s", "stable"]
    # Under the calibrated servo: 0.3 stable, the paper's 1.3 oscillating; the describing-function
    # boundary at the calibrated delay lies between (near the paper's marginal 1.0).
    by = {(float(r["alpha"]), float(r["delay_s"])): r for r in sm}
    assert by[(0.3, 0.0088)]["stable"] == "1" and by[(1.3, 0.0088)]["stable"] == "0"
    assert 0.9 < float(by[(1.3, 0.0088)]["alpha_limit_cycle"]) < 1.2
    assert float(by[(1.3, 0.0)]["alpha_limit_cycle"]) > 1.3 and by[(1.3, 0.0)]["stable"] == "1"
    for fig in ("fig478_time_histories.png", "fig5_frequency_response.png", "fig6_gains_with_delay.png", "stability_map.png"):
        assert (tmp_path / fig).stat().st_size > 10_000, fig
    text = (tmp_path / "REPRODUCTION.md").read_text()
    assert "Where the model agrees" in text and "stand-in" in text and "What the slow loop's acceleration gap is not" in text
    assert "The `table` actuator is" in text


def test_identified_delay_of_the_default_actuator_is_48_ms():
    sys.path.insert(0, str(ROOT / "experiments" / "paper"))
    from identify_actuator import identify

    r = identify(seconds=120.0)
    assert abs(r["identified_delay_s"] - 0.048) < 0.003, r["identified_delay_s"]
    assert abs(r["identified_delay_s"] - r["model_equivalent_delay_s"]) < 0.002
    lag = identify({"delay_s": 0.018, "actuator_lag_s": 0.03, "servo_freq_hz": 0.0, "spring_through_actuator": 0.0}, seconds=60.0)
    assert abs(lag["identified_delay_s"] - lag["model_equivalent_delay_s"]) < 0.002


def test_actuator_calibration_quick(tmp_path):
    run_script("experiments/paper/calibrate_actuator.py", tmp_path)
    rows = read_rows(tmp_path / "actuator_calibration.csv")
    sys.path.insert(0, str(ROOT / "experiments" / "paper"))
    import calibrate_actuator

    classes = calibrate_actuator.classes(quick=True)
    assert len(rows) == sum(len(c) for c in classes.values()) >= 12
    assert {r["class"] for r in rows} == set(classes)
    from isobridge.env import equivalent_delay_s
    from isobridge.params import make_params

    for r in rows:  # the linear candidates' delay or load-cell filter is set for the 48 ms identification
        if float(r["valve_overlap_n"]) == 0 and ("transport" in r["class"] or "load cells" in r["class"]):
            p = make_params({k: float(r[k]) for k in calibrate_actuator.FIELDS})
            assert abs(equivalent_delay_s(p) - 0.048) < 1e-4 + 0.5 * p["physics_dt_s"], r
    assert {"table1_worst", "fig6_ok", "identified_ok", "tail_100_g", "tail_217_g", "pac_accel_measured_g", "misses"} <= set(rows[0])
    # the valve class is identified by simulating the white-noise test, at two amplitudes
    valve = [r for r in rows if float(r["valve_overlap_n"]) > 0]
    assert valve and all(float(r["identified_ms"]) != float(r["identified_small_ms"]) for r in valve)
    text = (tmp_path / "actuator_calibration.md").read_text()
    assert "Chosen" in text and "what it misses" in text


def test_the_simulated_white_noise_test_reads_the_closed_form_delay():
    # A linear chain: the calibration's simulated identification and the closed form agree.
    sys.path.insert(0, str(ROOT / "experiments" / "paper"))
    import calibrate_actuator
    from isobridge.env import equivalent_delay_s
    from isobridge.params import make_params

    for c in ({}, {"delay_s": 0.001, "servo_freq_hz": 120.0, "servo_damping_ratio": 0.7, "load_cell_filter_hz": 6.0, "control_dt_s": 0.005,
               "physics_dt_s": 0.00025}):
        got = calibrate_actuator.identified_delays([c], 0.08, seconds=120.0)[0]
        assert abs(got - equivalent_delay_s(make_params(c))) < 0.002, (c, got)


def test_tuned_classical_gains_reproduce():
    r = subprocess.run([sys.executable, str(ROOT / "baselines/tune_classical.py"), "--check"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr + r.stdout
    assert "reproduce" in r.stdout


def test_design_table_is_built_from_the_runs(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "experiments/comparison/designs.py"), "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "DESIGNS.md").read_text()
    for cfg in (ROOT / "baselines" / "designs").glob("*.yml"):
        assert f"| {cfg.stem} |" in text
    assert "not run" not in text  # every design listed has its curve


def test_return_noise_decomposes_the_return_term_by_term(tmp_path):
    import json

    r = subprocess.run([sys.executable, str(ROOT / "experiments/learning/return_noise.py"), "--episodes", "3", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    res = json.loads((tmp_path / "return_noise.json").read_text())
    assert res["episodes"] == 3 and res["return_std_across_episodes"] > 0
    # the return is linear in the reward weights: the terms, each run alone, add up to the whole
    assert set(res["terms"]) == {k for k, v in res["reward_weights"].items() if v}
    assert abs(res["terms_sum_check"]) < 1e-6 * max(1.0, abs(res["return_mean_predictor"]))
    assert "Term by term" in (tmp_path / "return_noise.md").read_text()


def test_careful_numpy_script_computes_what_the_plain_one_does(gm_dir):
    """bench_accuracy.py times the user's NumPy script in two forms and holds isobridge against the
    faster: the careful form must be the same model and scheme, so the same metrics to rounding,
    on rows whose records have different sample steps (their segments renew at different times),
    under the three loops (the virtual spring through the delayed servo actuator, the law through
    it, and the law at delay 0 on the ideal actuator with the physical spring)."""
    sys.path.insert(0, str(ROOT / "experiments/benchmarks"))
    import isobridge
    import plain_numpy
    from isobridge.controllers import paper_gain_kg

    ms = [isobridge.read_at2(gm_dir / r).window(0.0, 3.0).scaled_to_pga(pga) for r, pga in [("RSN77_SFERN_PUL164.AT2", 0.54), ("RSN1244_CHICHI_CHY101-N.AT2", 0.3)]]
    assert len({m.dt for m in ms}) == 2
    ideal = {"delay_s": 0.0, "servo_freq_hz": 0.0, "spring_through_actuator": 0.0}
    for extra, q22 in [({}, 0.0), ({}, 100.62), (ideal, 100.62)]:
        p = isobridge.make_params(dict(extra, tail_s=0.5))
        gain = paper_gain_kg(q22, 1.0, p["weight_n"]) if q22 else 0.0
        plain = plain_numpy.simulate(ms, p, gain, 1e-4)
        careful = plain_numpy.simulate(ms, p, gain, 1e-4, careful=True)
        for k in plain:
            assert plain[k].min() > 0, (extra, q22, k)
            assert abs(careful[k] / plain[k] - 1).max() < 1e-9, (extra, q22, k, careful[k], plain[k])


def test_accuracy_benchmark_script_runs(tmp_path):
    """bench_accuracy.py in its quick form: every contender's errors and rates are there, the
    default (the exact map at 0.5 ms) and RK4 at 0.1 ms are within 0.1 % of the reference, the map
    at 2 ms too outside the bare delay, the user's plain NumPy script within a few percent (it is
    the same model, integrated crudely) and closer at a smaller step; OpenSees where it is installed."""
    import json

    run_script("experiments/benchmarks/bench_accuracy.py", tmp_path)
    res = json.loads((tmp_path / "accuracy.json").read_text())
    assert {"machine", "accuracy", "numpy_scan", "cost", "threads"} <= set(res)
    assert len(res["accuracy"]) == 5  # one record, one PGA, five loops
    for row in res["accuracy"]:
        worst = {name: max(abs(e) for e in errs.values()) for name, errs in row["errors"].items()}
        assert worst["isobridge RK4 0.1 ms"] < 1e-3, row
        if row["loop"] == "law, bare 48 ms delay":
            # Its peak on this 6 s window is the map's known miss (docs/MODEL.md): 0.17 % at 0.5 ms and at
            # 0.25 ms alike; on the whole records the table holds 0.1 %.
            assert worst["isobridge exact map 0.5 ms"] < 3e-3, row
        else:
            assert worst["isobridge exact map 0.5 ms"] < 1e-3, row
            assert worst["isobridge exact map 2 ms"] < 1e-3, row
        assert 0 < worst["plain NumPy, semi-implicit Euler 0.1 ms"] < 0.05, row
    ej = res["episodes_j1"]
    assert ej["episodes"] == 4 and 0 < ej["j1_reference"]
    # Four episodes: single peaks of these limit cycles move by a few 0.1 % with either scheme's step
    # (RK4 at 0.1 ms: 0.25 % here); over the full 130 both are within 0.01 % (accuracy.md).
    for name in ("isobridge exact map 0.5 ms", "isobridge RK4 0.1 ms"):
        assert abs(ej["schemes"][name]["j1_error"]) < 1e-2, (name, ej)
    scan = res["numpy_scan"]
    assert [r["dt"] for r in scan][:1] == [1e-4] and all(r["worst"] > 0 for r in scan)
    if len(scan) == 2:
        assert scan[1]["worst"] < scan[0]["worst"]
    for k, r in res["cost"]["bridge_s_per_s"].items():
        assert r["median"] > 0 and res["cost"]["bridge_s_per_cpu_s"][k]["median"] > 0, k
    assert res["cost"]["careful_over_plain"]["median"] > 0
    assert res["threads"]["speedup"]["median"] > 0
    if hasattr(os, "sched_getaffinity") and len(os.sched_getaffinity(0)) >= 2:  # the ceiling needs two cores to pin to, as the script does
        assert res["threads"]["two_processes"]["median"] > 0 and res["threads"]["of_ceiling"]["median"] > 0
    if "opensees" in res:  # Wen's model in OpenSees is close; its flat slider is a different model (docs/SPEED.md)
        for form, rows in res["opensees"]["forms"].items():
            for r in rows:
                assert r["worst"] > 0 and r["bridge_s_per_cpu_s"] > 0, (form, r)
                assert form != "boucwen" or r["worst"] < 0.05, r
    else:
        assert "openseespy" in res["opensees_skipped"]
    md = (tmp_path / "accuracy.md").read_text()
    assert "Targets, at equal accuracy" in md and "The NumPy script's step for 0.1 %" in md
    assert (tmp_path / "accuracy.png").stat().st_size > 0


def test_ceiling_benchmark_script_runs(tmp_path, gm_dir):
    """bench_ceiling.py in its quick form: every part is measured, the ceiling lies above
    what make_vec makes now (it is the least every part could cost), the floor kernel times each of
    its cases, and it refuses a bad argument by name."""
    import json

    run_script("experiments/benchmarks/bench_ceiling.py", tmp_path)
    res = json.loads((tmp_path / "ceiling.json").read_text())
    s = res["summary"]
    for k in ("numpy", "numpy careful", "make_vec_step_us", "make_vec_rust_us", "make_vec_python_us", "physics_ns", "floor_ns", "physics_default_ns", "floor_default_ns", "soa_ns", "soa_kept_ns", "soa_least_ns", "soa_default_ns", "soa_over_plain"):
        assert s[k]["median"] > 0, k
    assert res["ppo"] is None  # the quick form runs no PPO
    least = s["default_least_env_us"]["median"]
    assert least > 16 * 20 * s["physics_default_ns"]["min"] * 1e-3 * 0.99, s
    assert s["make_vec_rust_us"]["median"] < s["make_vec_step_us"]["median"]
    for r in res["rounds"]:
        assert r["ceiling_over_best"] > r["make_vec_over_best"], r
        assert r["ceiling_over_best_free_python"] > r["ceiling_over_best"], r
        assert r["ceiling_over_plain"] >= r["ceiling_over_best"], r
        # The prototype's least keeps its kept steps as measured and adds the retakes' physics.
        assert r["soa_least_ns"] >= r["soa_kept_ns"] and 0.0 <= r["retaken_counted"] <= 1.0, r
        assert r["retaken_counted"] == 0.0 or 2.0 <= r["retake_substeps_counted"] <= 4.0, r
        assert r["soa_least_over_plain_free_python"] > r["soa_least_over_plain"], r
    assert "prototype" in (tmp_path / "ceiling.md").read_text()
    assert "ceiling" in (tmp_path / "ceiling.md").read_text()
    sys.path.insert(0, str(ROOT / "experiments" / "benchmarks"))
    from bench_vector import EXAMPLES

    floor = EXAMPLES / "bench_floor"
    rec = str(gm_dir / "RSN1111_KOBE_NIS000.AT2")
    out = json.loads(subprocess.run([str(floor), "8", "20", "--rounds=1", rec], capture_output=True, text=True, timeout=120, check=True).stdout)
    assert set(out["ns_per_row_step"]) == {"all", "all_record_cursor", "stand_in_only", "without_record", "without_lines", "without_sample", "without_control", "with_physics", "with_physics_no_retakes"}
    assert all(p["min"] > 0 for p in out["ns_per_row_step"].values()) and out["sink_finite"], out
    for bad, named in ((["6", "20", rec], "N"), (["8", "0", rec], "CONTROL_STEPS"), (["8", "20", "--rounds=0", rec], "--rounds"), (["8", "20", "--dt=0.003", rec], "--dt"), (["8", "20", "--rate=1", rec], "--rate=1"), (["8", "20"], "too few"), (["8", "20", "--rounds=2"], "no record")):
        r = subprocess.run([str(floor), *bad], capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and named in r.stderr and "usage" in r.stderr, (bad, r.stderr)


def test_raw_loop_runs_a_fixed_number_of_steps_and_names_a_bad_flag(gm_dir):
    """bench_batch --steps=K runs exactly K batch steps, whatever SECONDS says (paired builds then
    simulate the same work), and a bad option is refused by name with exit code 2."""
    import json

    sys.path.insert(0, str(ROOT / "experiments" / "benchmarks"))
    from bench_vector import RUST_BENCH, ensure_rust_bench

    ensure_rust_bench()
    rec = str(gm_dir / "RSN1111_KOBE_NIS000.AT2")
    run = lambda *a: subprocess.run([str(RUST_BENCH), "16", "0", *a, rec], capture_output=True, text=True, timeout=120)  # noqa: E731
    for args in (["--steps=7"], ["--params={\"wen_map\":1,\"physics_dt_s\":0.002,\"control_dt_s\":0.01,\"servo_freq_hz\":8}", "--steps=7", "--same-rows"]):
        r = run(*args)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["batch_steps"] == 7, r.stdout
    for bad, named in (("--steps=0", "--steps"), ("--steps=x", "--steps"), ("--step=3", "--step=3"), ("--params=[1]", "--params"), ("--params={\"physics_dt_s\":-1}", "physics_dt_s")):
        r = run(bad)
        assert r.returncode == 2 and named in r.stderr and "usage" in r.stderr, (bad, r.stderr)
