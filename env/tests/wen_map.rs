//! The exact-Wen-map scheme (`wen_map = 1`): coarse steps against the converged RK4 reference on
//! real near-fault records, its convergence as the step halves, lane groups bit for bit, the
//! fractional delay, the energy balance. Records come from `../shared` (ISOBRIDGE_SHARED overrides).

use std::path::PathBuf;

use isobridge_env::*;

use crate::common;

fn record(name: &str, pga_g: f64) -> GroundMotion {
    let p = std::env::var_os("ISOBRIDGE_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
        .join("ground_motions")
        .join(name);
    records::read_at2(&p, records::DEFAULT_MAX_PGA_G).unwrap().scaled_to_pga(pga_g).unwrap()
}

fn exact(p: &BridgeParams, dt: f64) -> BridgeParams {
    BridgeParams { wen_map: 1.0, physics_dt_s: dt, ..p.clone() }
}

/// The largest relative difference of the three metrics.
fn worst(a: &EpisodeMetrics, b: &EpisodeMetrics) -> f64 {
    [(a.peak_abs_accel, b.peak_abs_accel), (a.rms_abs_accel, b.rms_abs_accel), (a.peak_rel_disp, b.peak_rel_disp)]
        .iter()
        .map(|(x, y)| (x / y - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn coarse_steps_meet_the_converged_reference_and_converge() {
    // Passive (the virtual spring through the calibrated, delayed actuator), the paper's law at delay
    // 0 with the ideal actuator, and the paper's law through the delayed actuator; two near-fault
    // pulses at 0.54 g and at 1.0 g. The reference: RK4 on eq. (3) at 10 us.
    let law = |p: &BridgeParams| Controller::paper(100.62, 1.0, p.weight_n).unwrap();
    // Without the stop: at 1.0 g the passive deck slides past the stroke, and this measures the Wen
    // map's sliding alone (tests/restraint/mod.rs measures the scheme on the same pulse with the stop).
    let cal = BridgeParams { stop_stiffness_n_per_m: 0.0, ..BridgeParams::slow_loop() };
    let ideal = BridgeParams { delay_s: 0.0, servo_freq_hz: 0.0, spring_through_actuator: 0.0, ..cal.clone() };
    for (name, pga) in [("RSN77_SFERN_PUL164.AT2", 0.54), ("RSN1086_NORTHR_SYL_032.AT2", 1.0)] {
        let m = record(name, pga);
        for (what, p, c) in [("passive", &cal, Controller::Passive), ("law at delay 0", &ideal, law(&ideal)), ("delayed law", &cal, law(&cal))] {
            let reference = BridgeParams { physics_dt_s: 1e-5, ..p.clone() };
            let (r, _) = simulate(&reference, &m, c, 0, false).unwrap();
            let errs: Vec<f64> = [2e-3, 1e-3, 5e-4].iter().map(|&h| worst(&simulate(&exact(p, h), &m, c, 0, false).unwrap().0, &r)).collect();
            assert!(errs[0] < 1e-3, "{name} at {pga} g, {what}: {:.4} % off at 2 ms", 100.0 * errs[0]);
            // Halving twice cuts the error at least in half (below 2e-5 the reference's own
            // sampling is the limit); from one halving to the next it need not fall, as errors of
            // opposite sign cancel at some steps.
            assert!(errs[2] < (0.5 * errs[0].max(errs[1])).max(2e-5), "{name} at {pga} g, {what}: no convergence as the step halves: {errs:?}");
        }
    }
}

#[test]
fn the_default_table_actuator_meets_the_converged_reference_at_its_step() {
    // The default (the `table` preset: a 100 Hz force loop, load cells through 6 Hz, the computer at
    // 5 ms) at its step, 0.25 ms, the largest its loop's pole allows: passive and the paper's law on
    // a near-fault pulse at 0.54 g, against the same model at 10 us; and converging as it halves.
    let p = BridgeParams { stop_stiffness_n_per_m: 0.0, tail_s: 2.0, ..BridgeParams::default() };
    assert_eq!((p.physics_dt_s, p.control_dt_s), (2.5e-4, 5e-3));
    let m = record("RSN77_SFERN_PUL164.AT2", 0.54);
    for (what, c) in [("passive", Controller::Passive), ("the paper's law", Controller::paper(100.62, 1.0, p.weight_n).unwrap())] {
        let (r, _) = simulate(&BridgeParams { physics_dt_s: 1e-5, ..p.clone() }, &m, c, 0, false).unwrap();
        let errs: Vec<f64> = [2.5e-4, 1.25e-4].iter().map(|&h| worst(&simulate(&exact(&p, h), &m, c, 0, false).unwrap().0, &r)).collect();
        assert!(errs[0] < 1e-3, "{what}: {:.4} % off at 0.25 ms", 100.0 * errs[0]);
        assert!(errs[1] < errs[0].max(2e-5), "{what}: no convergence as the step halves: {errs:?}");
    }
}

#[test]
fn the_delayed_law_on_the_raw_acceleration_converges_in_its_rms() {
    // The paper's law behind the bare 48 ms delay (friction limit cycles at 11-13 Hz): the command
    // over a coarse step has the delayed step's mean as its impulse and the delayed step's boundary
    // values at its ends, so what is sampled at a step's start is the law's command there. With the
    // mean alone (the ends equal to it) the RMS acceleration was 1.2 % off at 1 ms and 2 % at 2 ms,
    // first order in the step; now it is second order.
    let p = BridgeParams { stop_stiffness_n_per_m: 0.0, ..BridgeParams::pure_delay() };
    let law = Controller::paper(100.62, 1.0, p.weight_n).unwrap();
    for (name, pga) in [("RSN77_SFERN_PUL164.AT2", 0.54), ("RSN1111_KOBE_NIS000.AT2", 0.54)] {
        let m = record(name, pga);
        let (r, _) = simulate(&BridgeParams { physics_dt_s: 1e-5, ..p.clone() }, &m, law, 0, false).unwrap();
        let rms: Vec<f64> = [2e-3, 1e-3, 5e-4].iter().map(|&h| (simulate(&exact(&p, h), &m, law, 0, false).unwrap().0.rms_abs_accel / r.rms_abs_accel - 1.0).abs()).collect();
        assert!(rms[1] < 1e-3, "{name} at {pga} g: RMS {:.4} % off at 1 ms", 100.0 * rms[1]);
        assert!(rms[1] < 0.4 * rms[0] && rms[2] < 0.4 * rms[1], "{name} at {pga} g: the RMS error is not second order: {rms:?}");
    }
}

#[test]
fn a_held_commands_jumps_through_the_bare_delay_keep_the_peaks_converged() {
    // The paper's law sampled as on the table: each control step holds `-gain a` of the sensor at
    // its start, which arrives through the bare delay as a jump of z'' (up to 1 m/s^2 in the limit
    // cycles of sticky bearings). A parabola through samples across a jump of size J overshoots by
    // about J / 8 at every step: the peak was 3.5 % high at 0.1 ms on this loop and did not
    // converge; the samples just before each jump, which may hold the peak, were missed too.
    let p = BridgeParams { stop_stiffness_n_per_m: 0.0, fmax: 0.183489, df: 0.171441, delay_s: 0.0353, ..BridgeParams::pure_delay() };
    let gain = controller::paper_gain_kg(100.62, 1.0, p.weight_n).unwrap();
    let m = record("RSN77_SFERN_PUL164.AT2", 0.54);
    let sampled = |p: &BridgeParams| {
        let mut e = Episode::new(p.clone(), m.clone(), Controller::Passive, EpisodeConfig::default(), 0).unwrap();
        while !e.is_done() {
            let a = e.signals()[1];
            e.step(-gain * a / p.force_limit_n).unwrap();
        }
        e.metrics()
    };
    let reference = sampled(&BridgeParams { physics_dt_s: 1e-5, ..p.clone() });
    let errs: Vec<f64> = [1e-3, 5e-4, 2.5e-4].iter().map(|&h| sampled(&exact(&p, h)).peak_abs_accel / reference.peak_abs_accel - 1.0).collect();
    assert!(errs[1].abs() < 1e-3, "peak {:.4} % off at 0.5 ms: {errs:?}", 100.0 * errs[1]);
    assert!(errs[2].abs() < 0.6 * errs[0].abs().max(2e-5), "the peak does not converge as the step halves: {errs:?}");
}

/// The lane-group tests' four loops at 2 ms with a `tail_s` tail: the calibrated actuator with a
/// delay between step boundaries, the law at delay 0, a filtered accelerometer with a lag, and a
/// pure delay; and the paper's law they run.
fn four_loops(tail_s: f64) -> ([BridgeParams; 4], Controller) {
    let base = BridgeParams { tail_s, wen_map: 1.0, physics_dt_s: 2e-3, ..BridgeParams::slow_loop() };
    let gain = Controller::paper(100.62, 1.0, base.weight_n).unwrap();
    let params = [
        base.clone(),
        BridgeParams { delay_s: 0.0, servo_freq_hz: 0.0, spring_through_actuator: 0.0, ..base.clone() },
        BridgeParams { accel_filter_hz: 15.0, actuator_lag_s: 0.005, delay_s: 0.0071, ..base.clone() },
        BridgeParams { wen_map: 1.0, physics_dt_s: 2e-3, ..BridgeParams::pure_delay() },
    ];
    (params, gain)
}

/// What the user sees of an episode, as bits: its signals and its observation.
fn seen(e: &Episode) -> ([u64; episode::N_SIGNALS], Vec<u32>) {
    let mut obs = vec![0.0f32; e.config().obs.size()];
    e.observe(&mut obs).unwrap();
    (e.signals().map(f64::to_bits), obs.iter().map(|o| o.to_bits()).collect())
}

#[test]
fn lane_groups_compute_what_each_row_computes_alone() {
    // Four rows of one group: the calibrated actuator with a delay between step boundaries, the law
    // at delay 0, a filtered accelerometer with a lag, and a pure delay; each must compute bit for
    // bit what it computes alone, substeps and all.
    let m = record("RSN1244_CHICHI_CHY101-N.AT2", 0.8);
    let (params, gain) = four_loops(2.0);
    assert!(common::group_matches_alone(&params, &m, gain, 0.2) > 1000);
}

#[test]
fn lock_step_chunks_compute_what_each_row_computes_alone() {
    // A batch of one full task (batch::TASK_ROWS rows: one lock-step chunk of four groups of eight
    // where the processor has AVX-512, else two of four groups of four), then a task of one full
    // lock-step chunk (batch::CHUNK_ROWS) and 5 rows more: two records, the four loops above and a
    // jittery command per row, so that steps reverse in many rows at once and are retaken (lane by
    // lane; the next test also gathers them four at a time across the groups). Every row must
    // compute, bit for bit, what it computes alone.
    let records = [record("RSN1244_CHICHI_CHY101-N.AT2", 0.8), record("RSN77_SFERN_PUL164.AT2", 0.5)];
    let (params, gain) = four_loops(1.0);
    let n = batch::TASK_ROWS + batch::CHUNK_ROWS + 5;
    let config = EpisodeConfig::default();
    let make = |i: usize| Episode::new(params[i % 4].clone(), records[(i / 4) % 2].clone(), gain, config, i as u64).unwrap();
    let mut alone: Vec<Episode> = (0..n).map(make).collect();
    let d = config.obs.size();
    let mut b = Batch::new(n, d);
    for i in 0..n {
        b.set(i, make(i)).unwrap();
    }
    let (mut obs, mut signals, mut rew) = (vec![0.0f32; n * d], vec![0.0; n * episode::N_SIGNALS], vec![0.0; n]);
    let (mut term, mut trunc, mut div, mut stroke) = (vec![false; n], vec![false; n], vec![false; n], vec![false; n]);
    let skip = vec![false; n];
    let mut k = 0u32;
    while !alone.iter().any(|e| e.is_done()) {
        let actions: Vec<f64> = (0..n).map(|i| 0.3 * (0.37 * f64::from(k) + i as f64).sin() + 0.2 * (2.9 * f64::from(k)).cos()).collect();
        let bufs = StepBuffers { obs: &mut obs, signals: &mut signals, rewards: &mut rew, terminated: &mut term, truncated: &mut trunc, diverged: &mut div, stroke_exceeded: &mut stroke };
        b.step(&actions, &skip, bufs).unwrap();
        for (i, e) in alone.iter_mut().enumerate() {
            let r = e.step(actions[i]).unwrap();
            assert_eq!(r.reward.to_bits(), rew[i].to_bits(), "row {i} step {k}");
            assert_eq!(e.state(), b.get(i).unwrap().state(), "row {i} step {k}");
            assert_eq!(seen(e), seen(b.get(i).unwrap()), "row {i} step {k}");
        }
        k += 1;
    }
    assert!(k > 1000, "only {k} steps");
    for (i, e) in alone.iter().enumerate() {
        assert_eq!(e.metrics(), b.get(i).unwrap().metrics(), "row {i}");
    }
}

#[test]
fn every_lane_width_computes_what_each_row_computes_alone() {
    // The batch steps rows as four groups of four lanes in lock-step (portable code, or AVX2), or,
    // where the processor has AVX-512, as two groups of eight (a chunk) or a whole task as one group
    // of 32. Every kernel this processor runs, each called by itself (the batch's own compiled
    // kernels, `batch::kernels`), must compute every row bit for bit as it computes alone.
    let records = [record("RSN1244_CHICHI_CHY101-N.AT2", 0.8), record("RSN77_SFERN_PUL164.AT2", 0.5)];
    let (params, gain) = four_loops(1.0);
    let n = batch::TASK_ROWS;
    assert_eq!((batch::TASK_LANES, n % batch::CHUNK_ROWS), (n, 0));
    let make = |i: usize| Episode::new(params[i % 4].clone(), records[(i / 4) % 2].clone(), gain, EpisodeConfig::default(), i as u64).unwrap();
    type Kernel = fn(&mut [&mut Episode], &[f64]) -> Option<Vec<StepResult>>;
    let kernels: [(&str, usize, Kernel); 4] = [
        ("four, portable", batch::CHUNK_ROWS, |e, a| Some(batch::kernels::chunk_portable(e, a))),
        ("four, AVX2", batch::CHUNK_ROWS, batch::kernels::chunk_avx2),
        ("eight, AVX-512", batch::CHUNK_ROWS, batch::kernels::chunk_avx512),
        ("32, AVX-512", batch::TASK_ROWS, batch::kernels::task_avx512),
    ];
    let mut alone: Vec<Episode> = (0..n).map(make).collect();
    let mut copies: Vec<Vec<Episode>> = kernels.iter().map(|_| (0..n).map(make).collect()).collect();
    let mut ran = [false; 4];
    let mut k = 0u32;
    while !alone.iter().any(|e| e.is_done()) {
        let actions: Vec<f64> = (0..n).map(|i| 0.3 * (0.53 * f64::from(k) + i as f64).sin() + 0.2 * (3.1 * f64::from(k)).cos()).collect();
        let mut results: Vec<Option<Vec<StepResult>>> = Vec::new();
        for ((_, rows, kernel), eps) in kernels.iter().zip(copies.iter_mut()) {
            let mut got = Vec::new();
            for q in 0..n / rows {
                let span = q * rows..(q + 1) * rows;
                match kernel(&mut eps[span.clone()].iter_mut().collect::<Vec<_>>(), &actions[span]) {
                    Some(r) => got.extend(r),
                    None => break,
                }
            }
            results.push((got.len() == n).then_some(got));
        }
        for (i, e) in alone.iter_mut().enumerate() {
            let r = e.step(actions[i]).unwrap();
            for (w, ((what, _, _), got)) in kernels.iter().zip(&results).enumerate() {
                let Some(got) = got else { continue };
                ran[w] = true;
                let ep = &copies[w][i];
                assert_eq!(r.reward.to_bits(), got[i].reward.to_bits(), "{what} lanes: row {i} step {k}");
                assert_eq!(e.state(), ep.state(), "{what} lanes: row {i} step {k}");
                assert_eq!(seen(e), seen(ep), "{what} lanes: row {i} step {k}");
            }
        }
        k += 1;
    }
    assert!(k > 1000, "only {k} steps");
    assert!(ran[0], "the portable kernel always runs");
    for (w, (what, _, _)) in kernels.iter().enumerate() {
        if !ran[w] {
            eprintln!("{what}: this processor lacks it, not checked here");
            continue;
        }
        for (i, e) in alone.iter().enumerate() {
            assert_eq!(e.metrics(), copies[w][i].metrics(), "{what} lanes: row {i}");
        }
    }
}

#[test]
fn a_delay_between_step_boundaries_is_simulated_as_given() {
    // 8.8 ms at 2 ms steps is 4.4 steps: not rounded to 8 ms, and the same loop as at 0.4 ms steps,
    // where it is 22 whole steps; rounding it would move the equivalent delay by 0.8 ms.
    let p = BridgeParams::slow_loop();
    let coarse = exact(&p, 2e-3);
    assert_eq!((coarse.delay_steps(), coarse.effective_delay_s()), (4, p.delay_s));
    assert!((coarse.delay_fraction() - 0.4).abs() < 1e-9);
    assert_eq!(exact(&p, 4e-4).delay_fraction(), 0.0);
    assert_eq!(BridgeParams { physics_dt_s: 2e-3, wen_map: 0.0, ..p.clone() }.effective_delay_s(), 0.008, "RK4 on eq. (3) rounds, as before");
    let m = record("RSN77_SFERN_PUL164.AT2", 0.54);
    let law = Controller::paper(100.62, 1.0, p.weight_n).unwrap();
    let (a, _) = simulate(&coarse, &m, law, 0, false).unwrap();
    let (b, _) = simulate(&exact(&p, 4e-4), &m, law, 0, false).unwrap();
    assert!(worst(&a, &b) < 1e-3, "{}", worst(&a, &b));
    assert_eq!(a.delay, p.delay_s);
    let (rounded, _) = simulate(&BridgeParams { delay_s: 0.008, ..coarse.clone() }, &m, law, 0, false).unwrap();
    assert!(worst(&rounded, &b) > 3.0 * worst(&a, &b), "the fraction matters: {} vs {}", worst(&rounded, &b), worst(&a, &b));
    // Between one and two steps too (a randomized draw can be that short): 1.5 ms at 1 ms steps
    // against 6 whole steps of 0.25 ms; below one step the delay is rounded.
    let short = BridgeParams { delay_s: 0.0015, ..p.clone() };
    assert!((exact(&short, 1e-3).delay_fraction() - 0.5).abs() < 1e-9);
    assert_eq!(exact(&short, 2e-3).delay_fraction(), 0.0);
    let (a, _) = simulate(&exact(&short, 1e-3), &m, law, 0, false).unwrap();
    let (b, _) = simulate(&exact(&short, 2.5e-4), &m, law, 0, false).unwrap();
    assert!(worst(&a, &b) < 3e-4, "{}", worst(&a, &b));
    assert_eq!(a.delay, 0.0015);
}

#[test]
fn energy_balances_and_rest_stays_at_rest() {
    // Without the stop, as above (the pulse drives the deck past the stroke; the stop's contacts
    // under the map balance to their own order, tests/restraint/mod.rs).
    let m = record("RSN1086_NORTHR_SYL_032.AT2", 1.0);
    let free = |p: BridgeParams| exact(&BridgeParams { stop_stiffness_n_per_m: 0.0, ..p }, 2e-3);
    let cal = free(BridgeParams::slow_loop());
    for (p, q22) in [(cal.clone(), 0.0), (cal.clone(), 100.62), (free(BridgeParams::analytical()), 100.62)] {
        let (r, _) = simulate(&p, &m, Controller::paper(q22, 1.0, p.weight_n).unwrap(), 0, false).unwrap();
        assert!(r.energy.friction > 0.0 && r.energy.input > 0.0);
        assert!(r.energy_balance_error < 1e-6, "q22 {q22}: balance error {}", r.energy_balance_error);
    }
    let quiet = GroundMotion::new("quiet", 0.01, vec![0.0; 200]).unwrap();
    let p = BridgeParams { incline_deg: 0.0, ..cal };
    let (r, _) = simulate(&p, &quiet, Controller::Passive, 0, false).unwrap();
    assert_eq!((r.peak_rel_disp, r.peak_abs_accel), (0.0, 0.0));
    let weak: Vec<f64> = (0..500).map(|i| 0.02 * 9.81 * (i as f64 * 0.05).sin()).collect();
    let (r, _) = simulate(&p, &GroundMotion::new("weak", 0.01, weak).unwrap(), Controller::Passive, 0, false).unwrap();
    assert!(r.peak_rel_disp < p.wen_y_m, "{} m", r.peak_rel_disp);
}
