//! Physics checked against things nobody can tune: closed-form linear response, an exact equivalence
//! that only holds if the delay-0 algebraic loop is solved, energy balance, convergence in the step,
//! the delay line at physics resolution.

use isobridge_env::*;

use crate::common;

fn linear_params() -> BridgeParams {
    BridgeParams { fmax: 0.0, df: 0.0, incline_deg: 0.0, tail_s: 0.0, stroke_limit_m: 10.0, ..BridgeParams::analytical() }
}

fn run(p: &BridgeParams, m: &GroundMotion, c: Controller) -> (EpisodeMetrics, History) {
    let (metrics, h) = simulate(p, m, c, 0, true).unwrap();
    (metrics, h.unwrap())
}

/// Closed-form response of a damped SDOF from rest to a constant table acceleration `a0` (m/s^2).
fn step_response(t: f64, a0: f64, omega: f64, zeta: f64) -> f64 {
    let wd = omega * (1.0 - zeta * zeta).sqrt();
    let env = (-zeta * omega * t).exp();
    -(a0 / (omega * omega)) * (1.0 - env * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()))
}

#[test]
fn linear_sdof_matches_closed_form_step() {
    let mut p = linear_params();
    p.damping_ratio = 0.05;
    let a0 = 1.5;
    // A constant record is represented exactly by linear interpolation: the only error is RK4's.
    let m = GroundMotion::new("step", 0.01, vec![a0; 1000]).unwrap();
    let (_, h) = run(&p, &m, Controller::Passive);
    let omega = std::f64::consts::PI;
    let mut worst: f64 = 0.0;
    for (t, x) in h.time.iter().zip(&h.rel_disp) {
        if *t < 9.99 {
            worst = worst.max((x - step_response(*t, a0, omega, 0.05)).abs());
        }
    }
    let scale = 2.0 * a0 / (omega * omega);
    assert!(worst < 1e-9 * scale, "max error {worst} m vs scale {scale} m");
}

#[test]
fn linear_sdof_matches_closed_form_harmonic() {
    // Steady-state amplitude of x under x0'' = A sin(W t), after transients die out (zeta = 0.2).
    let mut p = linear_params();
    p.damping_ratio = 0.2;
    let (amp, w) = (1.0, 2.0 * std::f64::consts::PI * 0.8);
    let dt = 0.001;
    let n = 40_000;
    let rec: Vec<f64> = (0..n).map(|i| amp * (w * i as f64 * dt).sin()).collect();
    let m = GroundMotion::new("sine", dt, rec).unwrap();
    let (_, h) = run(&p, &m, Controller::Passive);
    let omega = std::f64::consts::PI;
    let r = w / omega;
    let expect = amp / (omega * omega) / ((1.0 - r * r).powi(2) + (2.0 * 0.2 * r).powi(2)).sqrt();
    let late = h.time.iter().zip(&h.rel_disp).filter(|(t, _)| **t > 25.0 && **t < 39.0).map(|(_, x)| x.abs()).fold(0.0, f64::max);
    // Sampled at 100 Hz the peak is caught within (1 - cos(pi 0.8/100)) ~ 3e-4.
    assert!((late / expect - 1.0).abs() < 1e-3, "amplitude {late} vs closed form {expect}");
}

#[test]
fn zero_delay_law_is_exact_equivalent_mass() {
    // With delay 0, u = -alpha z'' gives (m + alpha) z'' = -k x - c v - F_f exactly, i.e. a passive
    // bridge of weight W (1 + r), friction mu / (1 + r), period T sqrt(1 + r), damping zeta / sqrt(1 + r)
    // (r = alpha / m). Only an exactly solved algebraic loop reproduces it to round-off.
    let p = BridgeParams { incline_deg: 0.0, tail_s: 2.0, ..BridgeParams::analytical() };
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 3).unwrap();
    let c = Controller::paper(100.62, 1.0, p.weight_n).unwrap();
    let r = c.gain_kg() / p.mass_kg();
    let q = BridgeParams {
        weight_n: p.weight_n * (1.0 + r),
        fmax: p.fmax / (1.0 + r),
        df: p.df / (1.0 + r),
        period_s: p.period_s * (1.0 + r).sqrt(),
        damping_ratio: p.damping_ratio / (1.0 + r).sqrt(),
        ..p.clone()
    };
    let (hm, hh) = run(&p, &m, c);
    let (pm, ph) = run(&q, &m, Controller::Passive);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-12);
    assert!(rel(hm.peak_abs_accel, pm.peak_abs_accel) < 1e-9, "{} vs {}", hm.peak_abs_accel, pm.peak_abs_accel);
    assert!(rel(hm.peak_rel_disp, pm.peak_rel_disp) < 1e-9);
    for (a, b) in hh.rel_disp.iter().zip(&ph.rel_disp) {
        assert!((a - b).abs() < 1e-9 * hm.peak_rel_disp);
    }
    // The control force is -alpha z''.
    for (u, a) in hh.control_force.iter().zip(&hh.abs_accel) {
        assert!((u + c.gain_kg() * a).abs() < 1e-6 * p.weight_n);
    }
}

#[test]
fn tiny_delay_is_continuous_with_zero_delay() {
    // One and two physics steps of delay take the special and general delay paths; both must stay
    // close to the undelayed loop (the law is stable for alpha/m < 1).
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 5).unwrap();
    let base = BridgeParams { tail_s: 1.0, ..BridgeParams::analytical() };
    let c = Controller::paper(100.62, 1.0, base.weight_n).unwrap();
    let (m0, _) = run(&base, &m, c);
    for steps in [1.0, 2.0] {
        let p = BridgeParams { delay_s: steps * base.physics_dt_s, ..base.clone() };
        let (md, _) = run(&p, &m, c);
        assert!((md.peak_rel_disp / m0.peak_rel_disp - 1.0).abs() < 0.02, "{steps} steps: {} vs {}", md.peak_rel_disp, m0.peak_rel_disp);
        assert!(md.peak_abs_accel < 1.5 * m0.peak_abs_accel);
    }
}

#[test]
fn delay_line_delays_commands_by_exact_physics_steps() {
    // Control at physics resolution so the history shows every step. A unit action issued at step k
    // reaches the deck exactly round(delay/dt) steps later.
    let dt = 1e-4;
    for delay in [0.0, 1e-4, 0.0483, 0.05] {
        let p = BridgeParams { physics_dt_s: dt, control_dt_s: dt, delay_s: delay, tail_s: 0.0, ..linear_params() };
        let m = GroundMotion::new("quiet", dt, vec![0.0; 1000]).unwrap();
        let cfg = EpisodeConfig { record_history: true, stop_at_stroke: false, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), m, Controller::Passive, cfg, 0).unwrap();
        let k = 10;
        for i in 0..1000 {
            ep.step(if i >= k { 0.5 } else { 0.0 }).unwrap();
        }
        let h = ep.history().unwrap();
        let n = p.delay_steps();
        // History entry i is the left limit at the end of step i: the command of step i - n.
        for (i, u) in h.control_force.iter().enumerate() {
            let expect = if i >= k + n { 0.5 * p.force_limit_n } else { 0.0 };
            assert_eq!(*u, expect, "delay {delay}: step {i}");
        }
    }
}

#[test]
fn force_limit_and_lag() {
    let dt = 1e-4;
    let lag = 0.02;
    let p = BridgeParams { physics_dt_s: dt, control_dt_s: 0.001, delay_s: 0.0, actuator_lag_s: lag, tail_s: 0.0, ..linear_params() };
    let m = GroundMotion::new("quiet", 0.01, vec![0.0; 100]).unwrap();
    let cfg = EpisodeConfig { record_history: true, ..EpisodeConfig::default() };
    let mut ep = Episode::new(p.clone(), m, Controller::Passive, cfg, 0).unwrap();
    // Actions beyond [-1, 1] are clipped to the limit; the lag approaches it as 1 - exp(-t/T).
    while !ep.is_done() {
        ep.step(3.0).unwrap();
    }
    let h = ep.history().unwrap();
    for (t, u) in h.time.iter().zip(&h.control_force) {
        let expect = p.force_limit_n * (1.0 - (-t / lag).exp());
        assert!((u - expect).abs() < 1e-6 * p.force_limit_n, "t={t}: {u} vs {expect}");
    }
    assert!(ep.metrics().saturated_fraction > 0.99);
}

#[test]
fn energy_balances() {
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 11).unwrap();
    for (delay, q22, lag) in [(0.0, 0.0, 0.0), (0.0, 100.62, 0.0), (0.048, 100.62, 0.0), (0.048, 217.88, 0.0), (0.048, 100.62, 0.01)] {
        let p = BridgeParams { delay_s: delay, actuator_lag_s: lag, ..BridgeParams::pure_delay() };
        let (r, _) = simulate(&p, &m, Controller::paper(q22, 1.0, p.weight_n).unwrap(), 0, false).unwrap();
        assert!(r.energy.input > 0.0);
        assert!(r.energy.friction > 0.0 && r.energy.damping > 0.0);
        assert!(r.energy_balance_error < 0.01, "delay {delay} q22 {q22}: balance error {}", r.energy_balance_error);
    }
    // The calibrated actuator: servo loop, virtual spring (its work is the actuator's), filter, lag;
    // stable gains must balance as tightly as the pure delay does.
    let cal = BridgeParams::default();
    for (q22, extra, tol) in [(0.0, BridgeParams::default(), 1e-6), (100.62, BridgeParams::default(), 1e-6),
                              (100.62, BridgeParams { accel_filter_hz: 20.0, actuator_lag_s: 0.005, ..cal.clone() }, 1e-6),
                              (100.62, BridgeParams { delay_s: 0.0, ..cal.clone() }, 1e-6), (217.88, BridgeParams::default(), 1e-2)] {
        let (r, _) = simulate(&extra, &m, Controller::paper(q22, 1.0, extra.weight_n).unwrap(), 0, false).unwrap();
        assert!(r.energy.control != 0.0, "the virtual spring works through the actuator");
        assert!(r.energy_balance_error < tol, "calibrated q22 {q22}: balance error {}", r.energy_balance_error);
    }
}

#[test]
fn converges_as_the_step_halves() {
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 2).unwrap().scaled_to_pga(0.8).unwrap();
    for (delay, q22, servo) in [(0.0, 0.0, false), (0.0, 100.62, false), (0.048, 100.62, false), (0.0, 100.62, true), (0.015, 100.62, true)] {
        let p = if servo { BridgeParams { delay_s: delay, accel_filter_hz: 25.0, ..BridgeParams::default() } } else { BridgeParams { delay_s: delay, ..BridgeParams::pure_delay() } };
        let half = BridgeParams { physics_dt_s: p.physics_dt_s / 2.0, ..p.clone() };
        let c = Controller::paper(q22, 1.0, p.weight_n).unwrap();
        let (a, _) = simulate(&p, &m, c, 0, false).unwrap();
        let (b, _) = simulate(&half, &m, c, 0, false).unwrap();
        for (name, x, y) in [
            ("peak_abs_accel", a.peak_abs_accel, b.peak_abs_accel),
            ("rms_abs_accel", a.rms_abs_accel, b.rms_abs_accel),
            ("peak_rel_disp", a.peak_rel_disp, b.peak_rel_disp),
            ("peak_force", a.peak_force, b.peak_force),
        ] {
            if y > 0.0 {
                assert!((x / y - 1.0).abs() < 0.005, "delay {delay} q22 {q22} {name}: {x} vs {y}");
            }
        }
        assert!((a.residual_disp - b.residual_disp).abs() < 0.005 * a.peak_rel_disp);
    }
}

#[test]
fn rest_stays_at_rest_and_friction_holds_the_deck() {
    // No motion: nothing moves. A small table acceleration below the friction level: the deck sticks
    // (only the Wen pre-sliding displacement, below Y).
    let p = BridgeParams { incline_deg: 0.0, ..BridgeParams::default() };
    let quiet = GroundMotion::new("quiet", 0.01, vec![0.0; 200]).unwrap();
    let (r, _) = simulate(&p, &quiet, Controller::Passive, 0, false).unwrap();
    assert_eq!((r.peak_rel_disp, r.peak_abs_accel), (0.0, 0.0));
    let weak: Vec<f64> = (0..500).map(|i| 0.02 * 9.81 * (i as f64 * 0.05).sin()).collect();
    let weak = GroundMotion::new("weak", 0.01, weak).unwrap();
    let (r, _) = simulate(&p, &weak, Controller::Passive, 0, false).unwrap();
    assert!(r.peak_rel_disp < p.wen_y_m, "{} m", r.peak_rel_disp);
}

#[test]
fn divergence_is_flagged_not_nan() {
    // A step far too coarse for RK4 on the Wen equation's stiffness at high speed: must stop with a
    // flag and finite state. (No stop: its contact would not be resolved by the step either, and the
    // step is refused with it.)
    let p = BridgeParams { physics_dt_s: 0.01, control_dt_s: 0.01, fmax: 0.05, df: 0.04, stop_stiffness_n_per_m: 0.0, ..BridgeParams::analytical().rk4() };
    let rec: Vec<f64> = (0..2000).map(|i| 9.0 * (i as f64 * 0.01 * 2.0).sin()).collect();
    let m = GroundMotion::new("violent", 0.01, rec).unwrap();
    let mut ep = Episode::new(p, m, Controller::Passive, EpisodeConfig::default(), 0).unwrap();
    let mut obs = vec![0.0f32; ep.config().obs.size()];
    let mut last = StepResult::default();
    while !ep.is_done() {
        last = ep.step(0.0).unwrap();
        ep.observe(&mut obs).unwrap();
        assert!(obs.iter().all(|x| x.is_finite()));
    }
    assert!(last.terminated && (last.diverged || last.stroke_exceeded));
    assert!(ep.step(0.0).is_err());
}

#[test]
fn non_finite_action_is_an_error() {
    let m = GroundMotion::new("quiet", 0.01, vec![0.0; 10]).unwrap();
    let mut ep = Episode::new(BridgeParams::default(), m, Controller::Passive, EpisodeConfig::default(), 0).unwrap();
    assert!(ep.step(f64::NAN).unwrap_err().contains("not a finite"));
    assert!(ep.step(f64::INFINITY).is_err());
    assert!(ep.step(0.0).is_ok());
}

#[test]
fn same_seed_same_noise() {
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 1).unwrap();
    let p = BridgeParams { accel_noise_m_s2: 0.1, disp_noise_m: 0.001, vel_noise_m_s: 0.01, tail_s: 0.0, ..BridgeParams::default() };
    let obs_run = |seed: u64| {
        let mut ep = Episode::new(p.clone(), m.clone(), Controller::Passive, EpisodeConfig::default(), seed).unwrap();
        let mut all = Vec::new();
        let mut obs = vec![0.0f32; ep.config().obs.size()];
        for _ in 0..200 {
            ep.step(0.1).unwrap();
            ep.observe(&mut obs).unwrap();
            all.extend_from_slice(&obs);
        }
        all
    };
    assert_eq!(obs_run(4), obs_run(4));
    assert_ne!(obs_run(4), obs_run(5));
}

#[test]
fn peak_reward_terms_sum_to_the_peaks() {
    // Same episode twice, with and without the peak terms: the return differs by exactly
    // peak_accel * peak/g + peak_disp * peak/stroke (the peaks the metrics report).
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 3).unwrap();
    let p = BridgeParams { tail_s: 1.0, ..BridgeParams::default() };
    let run = |peak_accel: f64, peak_disp: f64| {
        let reward = RewardWeights { peak_accel, peak_disp, ..RewardWeights::default() };
        let config = EpisodeConfig { reward, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), m.clone(), Controller::Passive, config, 0).unwrap();
        let mut total = 0.0;
        let mut k = 0u32;
        while !ep.is_done() {
            total += ep.step(0.05 * (f64::from(k) * 0.3).sin()).unwrap().reward;
            k += 1;
        }
        (total, ep.metrics())
    };
    let (base, _) = run(0.0, 0.0);
    let (with, metrics) = run(50.0, 20.0);
    let expected = 50.0 * metrics.peak_abs_accel / 9.80665 + 20.0 * metrics.peak_rel_disp / p.stroke_limit_m;
    assert!(((base - with) - expected).abs() < 1e-9 * expected.max(1.0), "{} vs {}", base - with, expected);
    assert!(expected > 1.0);
}

#[test]
fn accel_high_term_is_the_high_order_norm_of_the_acceleration() {
    // With only accel_high on (power 2, reference 1 g) the cost is exactly the squared term's.
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 5).unwrap();
    let p = BridgeParams { tail_s: 0.5, ..BridgeParams::default() };
    let total = |reward: RewardWeights| {
        let config = EpisodeConfig { reward, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), m.clone(), Controller::Passive, config, 0).unwrap();
        let mut sum = 0.0;
        while !ep.is_done() {
            sum += ep.step(0.0).unwrap().reward;
        }
        sum
    };
    let zero = RewardWeights { accel: 0.0, disp: 0.0, force: 0.0, ..RewardWeights::default() };
    let squared = total(RewardWeights { accel: 1.0, ..zero });
    let high2 = total(RewardWeights { accel_high: 1.0, accel_high_ref_g: 1.0, accel_high_power: 2.0, ..zero });
    assert!(squared < 0.0 && (squared - high2).abs() < 1e-9 * squared.abs());
    // Power 8 at a reference of 0.1 g: above the reference it outweighs the squared term by far.
    let high8 = total(RewardWeights { accel_high: 1.0, accel_high_ref_g: 0.1, accel_high_power: 8.0, ..zero });
    assert!(high8 < 10.0 * squared);
    let bad = EpisodeConfig { reward: RewardWeights { accel_high_power: 0.0, ..RewardWeights::default() }, ..EpisodeConfig::default() };
    assert!(bad.validate().unwrap_err().contains("accel_high_power"));
}

#[test]
fn command_rate_term_charges_the_squared_jump_of_the_command() {
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 2).unwrap();
    let p = BridgeParams { tail_s: 0.0, ..BridgeParams::default() };
    let run = |command_rate: f64| {
        let config = EpisodeConfig { reward: RewardWeights { command_rate, ..RewardWeights::default() }, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), m.clone(), Controller::Passive, config, 0).unwrap();
        (0..50).map(|k| ep.step(if k % 2 == 0 { 0.1 } else { -0.1 }).unwrap().reward).collect::<Vec<f64>>()
    };
    let (base, with) = (run(0.0), run(3.0));
    let unit = p.force_limit_n / p.weight_n;
    assert!((base[0] - with[0] - 3.0 * (0.1 * unit).powi(2)).abs() < 1e-12); // from the initial 0
    for k in 1..50 {
        assert!((base[k] - with[k] - 3.0 * (0.2 * unit).powi(2)).abs() < 1e-12, "step {k}");
    }
}

#[test]
fn diverged_episode_metrics_stay_finite() {
    // Past the stroke without stopping, into an overflowing table motion: the episode must end
    // diverged with every metric finite (the diverging substeps must not leak into the peaks).
    let p = BridgeParams { tail_s: 0.0, ..BridgeParams::default() };
    // A table acceleration near f64::MAX: the substeps overflow to infinity within a step.
    let rec: Vec<f64> = (0..2000).map(|i| if i < 50 { 9.0 * (i as f64 * 0.01 * 2.0).sin() } else { 1.0e308 }).collect();
    let m = GroundMotion::new("violent", 0.01, rec).unwrap();
    let config = EpisodeConfig { stop_at_stroke: false, ..EpisodeConfig::default() };
    let mut ep = Episode::new(p, m, Controller::Passive, config, 0).unwrap();
    let mut last = StepResult::default();
    while !ep.is_done() {
        last = ep.step(1.0).unwrap();
    }
    assert!(last.terminated && last.diverged);
    let metrics = ep.metrics();
    let json = serde_json::to_string(&metrics).unwrap();
    assert!(!json.contains("null"), "{json}");
    assert!(metrics.peak_abs_accel.is_finite() && metrics.peak_rel_disp.is_finite() && metrics.energy_balance_error.is_finite());
}

#[test]
fn pure_delay_reproduces_the_former_default_bit_for_bit() {
    // Peak accel, RMS accel, peak displacement and control work, as bits, from the code before the
    // servo loop, the virtual spring and the filter existed (commit 467b003, its default actuator).
    let golden: [(f64, f64, f64, u64, u64, u64, u64); 5] = [
        (0.048, 100.62, 0.0, 0x40104e70ccaef701, 0x3ffdd1766cf84c3d, 0x3fab9c8a8a6a6488, 0x4094cc8a60e2e7d9),
        (0.0, 100.62, 0.0, 0x3ffd4a8b7a59c41f, 0x3feb2cad52d56d4e, 0x3fb19c8179b184b9, 0x408ba8fd7c9555bc),
        (0.048, 0.0, 0.0, 0x4003f5bb7ae6ca77, 0x3ff17500d514a66b, 0x3f9995348f5f4b44, 0x0000000000000000),
        (0.018, 100.62, 0.03, 0x4006902e4fed5ebb, 0x3fed6f0a85285895, 0x3fac567bfbb4590a, 0x407f4035b0f69f5f),
        (0.0001, 100.62, 0.0, 0x3ffd4a1411b3becd, 0x3feb2a4d78b99fb7, 0x3fb19b4c4fd46498, 0x408ba0307384f2d1),
    ];
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 7).unwrap();
    for (delay, q22, lag, a, rms, x, w) in golden {
        let p = BridgeParams { delay_s: delay, actuator_lag_s: lag, tail_s: 3.0, ..BridgeParams::pure_delay().rk4() };
        let (r, _) = simulate(&p, &m, Controller::paper(q22, 1.0, p.weight_n).unwrap(), 0, false).unwrap();
        let got = (r.peak_abs_accel.to_bits(), r.rms_abs_accel.to_bits(), r.peak_rel_disp.to_bits(), r.energy.control.to_bits());
        assert_eq!(got, (a, rms, x, w), "delay {delay} q22 {q22} lag {lag}");
    }
}

#[test]
fn servo_loop_step_response_is_the_closed_form() {
    // Quiet table, a step command: after the transport delay the force is the second-order step
    // response. Critically damped: 1 - (1 + w t) e^{-w t}; underdamped: the textbook formula.
    let dt = 1e-4;
    for (fn_hz, zeta) in [(9.0, 1.0), (12.0, 0.4)] {
        let p = BridgeParams { physics_dt_s: dt, control_dt_s: 0.001, delay_s: 0.01, servo_freq_hz: fn_hz, servo_damping_ratio: zeta,
                               spring_through_actuator: 0.0, accel_filter_hz: 0.0, tail_s: 0.0, ..linear_params() };
        let m = GroundMotion::new("quiet", 0.01, vec![0.0; 50]).unwrap();
        let cfg = EpisodeConfig { record_history: true, stop_at_stroke: false, ..EpisodeConfig::default() };
        let mut ep = Episode::new(p.clone(), m, Controller::Passive, cfg, 0).unwrap();
        while !ep.is_done() {
            ep.step(0.5).unwrap();
        }
        let h = ep.history().unwrap();
        let w = 2.0 * std::f64::consts::PI * fn_hz;
        let mut worst: f64 = 0.0;
        for (t, u) in h.time.iter().zip(&h.control_force) {
            let s = t - 0.01;
            let unit = if s <= 0.0 {
                0.0
            } else if zeta == 1.0 {
                1.0 - (1.0 + w * s) * (-w * s).exp()
            } else {
                let wd = w * (1.0 - zeta * zeta).sqrt();
                1.0 - (-zeta * w * s).exp() * ((wd * s).cos() + zeta * w / wd * (wd * s).sin())
            };
            worst = worst.max((u - 0.5 * p.force_limit_n * unit).abs());
        }
        assert!(worst < 1e-6 * p.force_limit_n, "servo {fn_hz} Hz zeta {zeta}: max error {worst} N");
    }
}

#[test]
fn accelerometer_filter_is_a_butterworth_low_pass() {
    // The deck stuck by friction: the measured table acceleration of a sine is the Butterworth
    // response, amplitude 1 / sqrt(1 + (f / fc)^4), in steady state.
    let dt = 1e-4;
    let (fc, f) = (10.0, 7.0);
    let p = BridgeParams { physics_dt_s: dt, control_dt_s: 0.001, accel_filter_hz: fc, fmax: 0.5, df: 0.0, tail_s: 0.0, ..BridgeParams::analytical() };
    let rec: Vec<f64> = (0..4000).map(|i| 0.5 * (2.0 * std::f64::consts::PI * f * i as f64 * 5e-4).sin()).collect();
    let m = GroundMotion::new("sine", 5e-4, rec).unwrap();
    let mut ep = Episode::new(p, m, Controller::Passive, EpisodeConfig::default(), 0).unwrap();
    let mut obs = vec![0.0f32; ep.config().obs.size()];
    let (mut late, mut late_deck, mut late_true): (f64, f64, f64) = (0.0, 0.0, 0.0);
    while !ep.is_done() {
        ep.step(0.0).unwrap();
        ep.observe(&mut obs).unwrap();
        if ep.time() > 1.0 {
            late = late.max((obs[3] as f64 * 9.80665).abs());
            late_deck = late_deck.max((obs[0] as f64 * 9.80665).abs());
            late_true = late_true.max(ep.signals()[4].abs()); // info's table signal stays the true one
        }
    }
    let expect = 0.5 / (1.0 + (f / fc).powi(4)).sqrt();
    assert!((late / expect - 1.0).abs() < 2e-3, "table {late} vs {expect}");
    // The deck's accelerometer reads through the same filter: the deck is not a closed form here (its
    // Wen pre-sliding spring rings), so tests/test_reference.py checks that channel against NumPy.
    assert!(late_deck > 0.0);
    assert!((late_true / 0.5 - 1.0).abs() < 2e-3, "true table {late_true} vs 0.5");
}

#[test]
fn mixed_actuators_share_a_lane_group_bit_for_bit() {
    // Four rows of one lane group with different actuators (pure delay, servo + virtual spring,
    // filter + in-loop law at delay 0, lag + servo): each must compute exactly what it does alone.
    // Under both schemes: the exact map (the default) and RK4.
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 4).unwrap();
    for rk4 in [false, true] {
        let scheme = |p: BridgeParams| if rk4 { p.rk4() } else { p };
        let base = scheme(BridgeParams { tail_s: 0.5, ..BridgeParams::slow_loop() });
        let params = [
            scheme(BridgeParams::pure_delay()),
            base.clone(),
            BridgeParams { delay_s: 0.0, accel_filter_hz: 20.0, ..base.clone() },
            BridgeParams { actuator_lag_s: 0.004, delay_s: 0.0005, accel_filter_hz: 15.0, ..base.clone() },
        ];
        let gain = Controller::paper(100.62, 1.0, base.weight_n).unwrap();
        assert!(common::group_matches_alone(&params, &m, gain, 0.1) > 100, "rk4 {rk4}");
    }
}

#[test]
fn servo_overshoot_at_the_limit_counts_as_saturation() {
    // An underdamped loop driven to 90 % of the limit overshoots it: the force is clamped there, and
    // the steps it spends clamped count as saturated, though the demand itself never reaches it.
    let p = BridgeParams { servo_damping_ratio: 0.3, spring_through_actuator: 0.0, tail_s: 0.0, ..linear_params() };
    let p = BridgeParams { servo_freq_hz: 8.0, delay_s: 0.005, ..p };
    let m = GroundMotion::new("quiet", 0.01, vec![0.0; 100]).unwrap();
    let cfg = EpisodeConfig { stop_at_stroke: false, ..EpisodeConfig::default() };
    let mut ep = Episode::new(p.clone(), m, Controller::Passive, cfg, 0).unwrap();
    while !ep.is_done() {
        ep.step(0.9).unwrap();
    }
    let r = ep.metrics();
    assert!((r.peak_force - p.force_limit_n).abs() < 1e-9 * p.force_limit_n, "peak {} vs limit", r.peak_force);
    assert!(r.saturated_fraction > 0.02 && r.saturated_fraction < 0.5, "saturated {}", r.saturated_fraction);
}

#[test]
fn reward_charges_the_control_beyond_the_spring() {
    // Ideal actuator: a physical spring and a virtual one without delay give the same motion, and
    // the same reward: the virtual spring's own force is not control effort.
    let m = synthetic::generate(&SyntheticSpec::paper_artificial(), 6).unwrap();
    let run = |spring: f64| {
        let p = BridgeParams { spring_through_actuator: spring, tail_s: 1.0, ..BridgeParams::analytical() };
        let mut ep = Episode::new(p, m.clone(), Controller::paper(100.62, 1.0, 22241.1).unwrap(), EpisodeConfig::default(), 0).unwrap();
        let mut total = 0.0;
        while !ep.is_done() {
            total += ep.step(0.0).unwrap().reward;
        }
        (total, ep.metrics().peak_rel_disp)
    };
    let ((r0, x0), (r1, x1)) = (run(0.0), run(1.0));
    assert!((x0 - x1).abs() < 1e-9 * x0, "{x0} vs {x1}");
    assert!((r0 - r1).abs() < 1e-9 * r0.abs(), "{r0} vs {r1}");
}
