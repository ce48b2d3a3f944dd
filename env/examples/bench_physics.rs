//! The physics alone, no episode around it: ns per lane-step of `substep_wen_lanes` (the exact map,
//! the default's scheme, at 2 ms unless a step is given: `0.0005` for the default's) or, with `rk4`,
//! of `substep_lanes` (RK4 on eq. (3) at 0.1 ms), with the calibrated actuator, on
//! 8 lanes with AVX-512 where the processor has it, else on 4 with AVX2 (as the batch engine's lane
//! groups), driven by a synthetic table motion. The floor the batch engine's per-row work sits on.
//!
//!     cargo run --release -p isobridge-env --example bench_physics -- SECONDS [rk4 | STEP_S]
use std::time::Instant;

use isobridge_env::lanes::Lanes;
use isobridge_env::physics::{self, DriveLanes, Model, ModelLanes, StateLanes};
use isobridge_env::BridgeParams;

#[inline(always)]
fn run<const L: usize>(model: &ModelLanes<L>, table: &[Lanes<L>], dt: f64, rk4: bool) -> (f64, usize) {
    let steps = table.len() / 2 - 1;
    let rest = physics::State::default();
    let mut st = StateLanes::<L>::gather([&rest; L]);
    let mut d = DriveLanes::<L>::default();
    d.set_instant(model, Lanes::splat(0.0), Lanes::splat(0.0));
    let mut near_count = 0;
    let mut sink = 0.0;
    for j in 0..steps {
        d.ground_accel = [table[2 * j], table[2 * j + 1], table[2 * j + 2]];
        if rk4 {
            sink += physics::substep_lanes(model, &mut st, &d, dt).abs_accel.0[0];
        } else {
            let (o, m, near) = physics::substep_wen_lanes(model, &mut st, &d, dt, physics::reversal_substeps(dt), physics::contact_substeps(dt));
            sink += o.abs_accel.0[0] + m.0[1];
            near_count += near.iter().filter(|n| **n > 0).count();
        }
    }
    (sink + st.x.0[0], near_count)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn run512(model: &ModelLanes<8>, table: &[Lanes<8>], dt: f64, rk4: bool) -> (f64, usize) {
    run(model, table, dt, rk4)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run256(model: &ModelLanes<4>, table: &[Lanes<4>], dt: f64, rk4: bool) -> (f64, usize) {
    run(model, table, dt, rk4)
}

/// One lane width's timing: (lane-steps, retaken lane-steps, sink, wall s).
fn time<const L: usize>(p: &BridgeParams, seconds: f64, rk4: bool, step: unsafe fn(&ModelLanes<L>, &[Lanes<L>], f64, bool) -> (f64, usize)) -> (usize, usize, f64, f64) {
    let m = Model::new(p);
    let model = ModelLanes::<L>::gather([&m; L]);
    let steps = 20_000;
    // A table motion of 4 m/s^2 at about 1 Hz per lane (its samples at half steps), read from memory as a record is.
    let table: Vec<Lanes<L>> = (0..2 * steps + 2).map(|h| Lanes(std::array::from_fn(|i| 4.0 * (0.5 * h as f64 * p.physics_dt_s * (6.0 + i as f64)).sin()))).collect();
    let (mut n, mut near) = (0usize, 0usize);
    let mut sink = 0.0;
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        // SAFETY: `main` picks `step` for a processor that has its instructions.
        let (s, k) = unsafe { step(&model, &table, p.physics_dt_s, rk4) };
        sink += s;
        near += k;
        n += steps * L;
    }
    (n, near, sink, t0.elapsed().as_secs_f64())
}

fn main() {
    let seconds: f64 = std::env::args().nth(1).map(|s| s.parse().expect("SECONDS")).unwrap_or(2.0);
    let (rk4, dt) = match std::env::args().nth(2).as_deref() {
        None => (false, 0.002),
        Some("rk4") => (true, 0.0),
        Some(other) => match other.parse::<f64>() {
            Ok(dt) if [0.0005, 0.001, 0.002].contains(&dt) => (false, dt),
            _ => {
                eprintln!("usage: bench_physics SECONDS [rk4 | STEP_S]: the mode must be rk4 or a step of 0.0005, 0.001 or 0.002 (s), not {other:?}");
                std::process::exit(2);
            }
        },
    };
    let p = if rk4 { BridgeParams::default().rk4() } else { BridgeParams { wen_map: 1.0, physics_dt_s: dt, ..BridgeParams::default() } };
    #[cfg(target_arch = "x86_64")]
    let (lanes, (n, near, sink, wall)) = if std::arch::is_x86_feature_detected!("avx512f") && std::arch::is_x86_feature_detected!("avx512dq") && std::arch::is_x86_feature_detected!("avx512vl") {
        (8, time::<8>(&p, seconds, rk4, run512))
    } else if std::arch::is_x86_feature_detected!("avx2") {
        (4, time::<4>(&p, seconds, rk4, run256))
    } else {
        (4, time::<4>(&p, seconds, rk4, run))
    };
    #[cfg(not(target_arch = "x86_64"))]
    let (lanes, (n, near, sink, wall)) = (4, time::<4>(&p, seconds, rk4, run));
    let integrator = if rk4 { "rk4" } else { "exact map" };
    println!("{{\"integrator\": \"{integrator}\", \"physics_dt_s\": {}, \"lanes\": {lanes}, \"ns_per_lane_step\": {:.2}, \"lane_steps\": {n}, \"near_fraction\": {:.4}, \"sink\": {}}}", p.physics_dt_s, wall * 1e9 / n as f64, near as f64 / n as f64, sink.is_finite());
}
