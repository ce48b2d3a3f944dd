//! The exact map's physics alone, no episode around it: ns per lane-step of `substep_wen_lanes` on
//! 8 lanes (AVX-512 where present), driven by a synthetic table motion. The floor the batch engine's
//! per-row work sits on.
//!
//!     cargo run --release -p isobridge-env --example bench_physics -- SECONDS
use std::time::Instant;

use isobridge_env::lanes::Lanes;
use isobridge_env::physics::{self, DriveLanes, Model, ModelLanes, StateLanes};
use isobridge_env::BridgeParams;

const L: usize = 8;

#[inline(always)]
fn run(model: &ModelLanes<L>, table: &[Lanes<L>], dt: f64) -> (f64, usize) {
    let steps = table.len() / 2 - 1;
    let rest = physics::State::default();
    let mut st = StateLanes::<L>::gather([&rest; L]);
    let mut d = DriveLanes::<L>::default();
    d.set_instant(model, Lanes::splat(0.0), Lanes::splat(0.0));
    let mut near_count = 0;
    let mut sink = 0.0;
    for j in 0..steps {
        d.ground_accel = [table[2 * j], table[2 * j + 1], table[2 * j + 2]];
        let (o, m, near) = physics::substep_wen_lanes(model, &mut st, &d, dt, physics::reversal_substeps(dt));
        sink += o.abs_accel.0[0] + m.0[1];
        near_count += near.iter().filter(|n| **n > 0).count();
    }
    (sink + st.x.0[0], near_count)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn run512(model: &ModelLanes<L>, table: &[Lanes<L>], dt: f64) -> (f64, usize) {
    run(model, table, dt)
}

fn main() {
    let seconds: f64 = std::env::args().nth(1).map(|s| s.parse().expect("SECONDS")).unwrap_or(2.0);
    let p = BridgeParams { wen_map: 1.0, physics_dt_s: 0.002, ..BridgeParams::default() };
    let m = Model::new(&p);
    let model = ModelLanes::<L>::gather([&m; L]);
    let steps = 20_000;
    // A table motion of 4 m/s^2 at about 1 Hz per lane (its samples at half steps), read from memory as a record is.
    let table: Vec<Lanes<L>> = (0..2 * steps + 2).map(|h| Lanes(std::array::from_fn(|i| 4.0 * (0.5 * h as f64 * p.physics_dt_s * (6.0 + i as f64)).sin()))).collect();
    let (mut n, mut near) = (0usize, 0usize);
    let mut sink = 0.0;
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < seconds {
        let (s, k) = unsafe { run512(&model, &table, p.physics_dt_s) };
        sink += s;
        near += k;
        n += steps;
    }
    let wall = t0.elapsed().as_secs_f64();
    println!("{{\"ns_per_lane_step\": {:.2}, \"lane_steps\": {}, \"near_fraction\": {:.4}, \"sink\": {}}}", wall * 1e9 / (n * L) as f64, n * L, near as f64 / (n * L) as f64, sink.is_finite());
}
