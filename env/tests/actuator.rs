//! The servo valve's overlap and the load cells' filter, against closed forms and the linear loop
//! they reduce to.

use isobridge_env::*;

use crate::common;

/// A quiet table, the deck on frictionless bearings far from its stroke: the actuator alone.
fn bench(p: BridgeParams) -> BridgeParams {
    BridgeParams { fmax: 0.0, df: 0.0, incline_deg: 0.0, tail_s: 0.0, stroke_limit_m: 10.0, spring_through_actuator: 0.0, physics_dt_s: 1e-4,
                   control_dt_s: 0.001, wen_map: 0.0, ..p }
}

/// The force (true, and as the load cells record it) after a step command `level` (of the limit).
fn step_forces(p: &BridgeParams, level: f64, seconds: f64) -> (Vec<f64>, Vec<f64>) {
    let m = GroundMotion::new("quiet", 0.01, vec![0.0; (seconds / 0.01) as usize + 1]).unwrap();
    let cfg = EpisodeConfig { record_history: true, stop_at_stroke: false, ..EpisodeConfig::default() };
    let mut ep = Episode::new(p.clone(), m, Controller::Passive, cfg, 0).unwrap();
    let mut obs = vec![0.0f32; ep.config().obs.size()];
    let mut measured = Vec::new();
    while !ep.is_done() {
        ep.step(level).unwrap();
        ep.observe(&mut obs).unwrap();
        measured.push(obs[4] as f64 * p.force_limit_n);
    }
    (ep.history().unwrap().control_force.clone(), measured)
}

fn servo(freq: f64, zeta: f64) -> BridgeParams {
    bench(BridgeParams { delay_s: 0.0, servo_freq_hz: freq, servo_damping_ratio: zeta, ..BridgeParams::slow_loop() })
}

/// The first time the force reaches half the step, s.
fn half_time(force: &[f64], target: f64, dt: f64) -> f64 {
    force.iter().position(|f| *f >= 0.5 * target).expect("the force reaches half the step") as f64 * dt
}

#[test]
fn a_valve_with_its_full_gain_in_the_overlap_is_the_linear_loop() {
    let linear = servo(120.0, 0.7);
    let valve = BridgeParams { valve_overlap_n: 500.0, valve_leak_ratio: 1.0, ..linear.clone() };
    let (a, _) = step_forces(&linear, 0.3, 0.3);
    let (b, _) = step_forces(&valve, 0.3, 0.3);
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9 * linear.force_limit_n, "worst {worst} N");
}

#[test]
fn within_its_overlap_the_valve_is_the_slower_more_damped_loop() {
    // Errors that never leave the overlap: the loop of frequency w sqrt(r) and damping zeta / sqrt(r).
    let r = 0.25;
    let valve = BridgeParams { valve_overlap_n: 1.0e6, valve_leak_ratio: r, ..servo(120.0, 0.7) };
    let slow = servo(120.0 * r.sqrt(), 0.7 / r.sqrt());
    let (a, _) = step_forces(&valve, 0.02, 0.3);
    let (b, _) = step_forces(&slow, 0.02, 0.3);
    let worst = a.iter().zip(&b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst < 1e-9 * valve.force_limit_n, "worst {worst} N");
}

#[test]
fn the_valve_answers_large_errors_fast_and_small_ones_slowly() {
    let p = BridgeParams { valve_overlap_n: 1000.0, valve_leak_ratio: 0.05, ..servo(120.0, 0.7) };
    let lim = p.force_limit_n;
    let (small, _) = step_forces(&p, 200.0 / lim, 0.5);
    let (large, _) = step_forces(&p, 20000.0 / lim, 0.5);
    let (linear, _) = step_forces(&servo(120.0, 0.7), 20000.0 / lim, 0.5);
    let (t_small, t_large, t_linear) = (half_time(&small, 200.0, 1e-4), half_time(&large, 20000.0, 1e-4), half_time(&linear, 20000.0, 1e-4));
    // Both settle at the command (the leak keeps the valve's small-signal gain above zero).
    assert!((small.last().unwrap() / 200.0 - 1.0).abs() < 1e-3 && (large.last().unwrap() / 20000.0 - 1.0).abs() < 1e-3);
    assert!(t_small > 5.0 * t_large, "half-rise {t_small} s small vs {t_large} s large");
    assert!(t_large < 1.6 * t_linear, "a large step {t_large} s vs the linear loop's {t_linear} s");
}

#[test]
fn the_load_cells_filter_the_record_not_the_deck() {
    // The force is the delayed command itself; the load cells read its Butterworth step response.
    let fc = 6.0;
    let direct = bench(BridgeParams { delay_s: 0.0, servo_freq_hz: 0.0, ..BridgeParams::slow_loop() });
    let filtered = BridgeParams { load_cell_filter_hz: fc, ..direct.clone() };
    let (u0, m0) = step_forces(&direct, 0.5, 1.0);
    let (u1, m1) = step_forces(&filtered, 0.5, 1.0);
    assert_eq!(u0, u1, "the force on the deck does not see the load cells");
    assert!(m0.iter().all(|f| (*f / (0.5 * direct.force_limit_n) - 1.0).abs() < 1e-6), "unfiltered, the reading is the force");
    let (w, z) = (2.0 * std::f64::consts::PI * fc, std::f64::consts::FRAC_1_SQRT_2);
    let wd = w * (1.0 - z * z).sqrt();
    let mut worst: f64 = 0.0;
    for (k, f) in m1.iter().enumerate() {
        // The observation after step k reads the force at the step's end, t = (k + 1) 1 ms; the
        // command steps at t = 0.
        let t = (k + 1) as f64 * 1e-3;
        let unit = 1.0 - (-z * w * t).exp() * ((wd * t).cos() + z * w / wd * (wd * t).sin());
        worst = worst.max((f - 0.5 * direct.force_limit_n * unit).abs());
    }
    assert!(worst < 1e-6 * direct.force_limit_n, "load cells vs the closed form: worst {worst} N");
    // The metrics: the true peak and the recorded one.
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 3).unwrap();
    let law = Controller::paper(100.62, 1.0, direct.weight_n).unwrap();
    let base = BridgeParams { tail_s: 1.0, ..BridgeParams::slow_loop() };
    let (a, _) = simulate(&base, &m, law, 0, false).unwrap();
    let (b, _) = simulate(&BridgeParams { load_cell_filter_hz: fc, ..base }, &m, law, 0, false).unwrap();
    assert_eq!((a.peak_abs_accel, a.peak_rel_disp, a.peak_force), (b.peak_abs_accel, b.peak_rel_disp, b.peak_force));
    assert_eq!(a.peak_force_measured, a.peak_force);
    assert!(b.peak_force_measured < b.peak_force, "{} vs {}", b.peak_force_measured, b.peak_force);
}

#[test]
fn valves_and_load_cells_share_a_lane_group_bit_for_bit() {
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 5).unwrap();
    for rk4 in [false, true] {
        let scheme = |p: BridgeParams| if rk4 { p.rk4() } else { p };
        let table = scheme(BridgeParams { tail_s: 0.5, ..BridgeParams::slow_loop() }.with_actuator("table").unwrap());
        let params = [
            BridgeParams { valve_overlap_n: 800.0, valve_leak_ratio: 0.2, ..table.clone() },
            BridgeParams { delay_s: 0.0088, servo_freq_hz: 8.0, servo_damping_ratio: 0.9, load_cell_filter_hz: 0.0, ..table.clone() },
            BridgeParams { load_cell_filter_hz: 0.0, ..table.clone() },
            BridgeParams { valve_overlap_n: 3000.0, valve_leak_ratio: 0.05, load_cell_filter_hz: 9.0, ..table.clone() },
        ];
        let gain = Controller::paper(100.62, 1.0, table.weight_n).unwrap();
        assert!(common::group_matches_alone(&params, &m, gain, 0.1) > 100, "rk4 {rk4}");
    }
}
