//! The floor of a structure-of-arrays engine: what a row's per-step work would cost at
//! the least, with every row's state, delay lines and accumulators kept in arrays over the rows, four
//! rows to a vector, first with a stand-in for the physics, then with the engine's own physics.
//!
//!     cargo run --release -p isobridge-env --example bench_floor -- N CONTROL_STEPS [--rounds=K] [--dt=S] RECORD.AT2 [RECORD.AT2 ...]
//!
//! Each row reads its own record (shared, as the vector env's rows share theirs, each at its own
//! scale) at a physics step of `--dt` (2 ms unless told, as the exact map's 2 ms contender; 0.0005
//! for the default's step, 0.0001 for RK4's), with the default bridge, control step and transport delay
//! (`BridgeParams::default()`).
//! What it does per row and physics step, as the engine does it for a passive row (the virtual
//! spring through the delayed actuator):
//! - the record at the step's middle and end (two linear interpolations of a scaled record; its
//!   start is the last step's end);
//! - the delayed command and the delayed virtual spring: a push into two delay lines, the command
//!   read `n` pushes back and the displacement at the three fractional lags of a step;
//! - a stand-in for the physics (a few multiply-adds, so that the state moves; not the physics);
//! - the sample of the metrics and the cost (peaks, the trapezoidal sums, the instantaneous cost).
//!
//! and per row and control step: the action read, clamped and pushed into the pending-actions line,
//! the command-rate cost, the observation (6 measured entries, clamped, and the 6 pending actions
//! as float32), the reward and the end flags.
//!
//! It is optimistic by design, so that it bounds from below: the lines share one head (a row's
//! reset would clear its columns), and their columns for four rows are contiguous, so a line read is
//! one vector load; no divergence handling, no window checks beyond the tail's; the observations'
//! filter and noise are absent. The same loop with only the stand-in prints what the stand-in
//! itself costs (the floor is the difference), and without each part in turn, what that part costs.
//!
//! The `with_physics` case is the same loop (the record read by segment) with the engine's own
//! physics in place of the stand-in: `physics::substep_wen_lanes` on each quad's lanes (the exact
//! map; at 0.1 ms `substep_lanes`, RK4, as the default), each quad's model and state kept as
//! lanes, every step that reversed or crossed the notch retaken lane by lane as the engine's
//! `retake` takes it (the record at the substeps' fractions, the command linear over the step, each
//! substep sampled with its share). `with_physics_no_retakes` skips the retakes (timing only: the
//! motion is then not the engine's), so the two give what the kept steps and the retakes cost.
//! The rows are the benchmark's (distinct records and scales, stuck and sliding), so the physics
//! costs what it costs there, not what `bench_physics`'s uniformly sliding lanes cost.
//!
//! Prints one JSON object: ns per row and physics step of each case (median, min and max of K
//! alternating rounds, 5 unless told), `floor_ns` (the faster of the two record reads, less the
//! stand-in), and from `with_physics` the share of row-steps retaken and their mean substeps.
use std::path::Path;
use std::time::Instant;

use isobridge_env::ground::GroundMotion;
use isobridge_env::records;
use isobridge_env::lanes::Lanes;
use isobridge_env::physics::{self, DriveLanes, Model, ModelLanes, State, StateLanes};
use isobridge_env::{units, BridgeParams};

const LANES: usize = 4;
/// Physics steps the sweep's cursor runs through before it starts again at the records' start.
const CURSOR_STEPS: u64 = 6000;
const PENDING: usize = 6;
const OBS: usize = 6 + PENDING;

/// The physics step and what follows from it, with the project's default bridge and actuator.
#[derive(Clone, Copy)]
struct Clock {
    dt: f64,
    /// Physics steps per control step.
    n_sub: usize,
    /// Whole physics steps of the default transport delay, and its fraction of a step beyond.
    delay: usize,
    delay_frac: f64,
    /// The delay lines' slots (a power of two above `delay + 2`), less one.
    mask: usize,
    /// The pending actions' line (one push per control step, read `n_sub` slots apart), less one.
    pending_mask: usize,
    force_limit: f64,
    weight: f64,
    mass: f64,
    stroke: f64,
    /// The virtual recentering spring, N/m.
    k_virtual: f64,
    /// The default bridge at this step, with the exact map above 0.1 ms (the `with_physics` cases).
    model: Model,
}

impl Clock {
    fn new(dt: f64) -> Clock {
        let p = BridgeParams { physics_dt_s: dt, wen_map: if dt > 1.0e-4 { 1.0 } else { 0.0 }, ..BridgeParams::default() };
        let model = Model::new(&p);
        let n_sub = (p.control_dt_s / dt).round() as usize;
        let steps = p.delay_s / dt;
        let delay = (steps.floor() as usize).max(1);
        Clock {
            dt,
            n_sub,
            delay,
            delay_frac: (steps - delay as f64).max(0.0),
            mask: (delay + 2).next_power_of_two() - 1,
            pending_mask: (n_sub * PENDING + 1).next_power_of_two() - 1,
            force_limit: model.force_limit,
            weight: p.weight_n,
            mass: model.mass,
            stroke: p.stroke_limit_m,
            k_virtual: model.virtual_stiffness,
            model,
        }
    }
}

const RECORD: u32 = 1;
const LINES: u32 = 2;
const SAMPLE: u32 = 4;
const CONTROL: u32 = 8;
const ALL: u32 = RECORD | LINES | SAMPLE | CONTROL;
/// The record read through a per-row segment instead of interpolated at each point.
const CURSOR: u32 = 16;
/// The real physics instead of the stand-in: the engine's own step on each quad's lanes (the exact
/// map above 0.1 ms, RK4 at 0.1 ms, as the default), its retakes lane by lane as the engine takes
/// them, each substep sampled with its share.
const PHYSICS: u32 = 32;
/// With the physics, its retakes skipped (timing only: a step to retake is kept as it came, so the
/// motion is not the engine's): what the kept steps cost, and by difference the retakes.
const NO_RETAKES: u32 = 64;

/// Every row's columns, `[field][row]` (a delay line `[slot][row]`).
struct Rows {
    n: usize,
    // The record each row reads: its start in `samples`, its length, its scale.
    rec_start: Vec<usize>,
    rec_len: Vec<f64>,
    scale: Vec<f64>,
    samples_per_step: Vec<f64>,
    ag_end: Vec<f64>,
    // The record's current segment per row (the cursor form): `slope s + intercept` for samples
    // `s` below `seg_end`, from `seg_start` on.
    seg_start: Vec<f64>,
    seg_end: Vec<f64>,
    slope: Vec<f64>,
    intercept: Vec<f64>,
    // The state (stand-in) and the last command.
    x: Vec<f64>,
    v: Vec<f64>,
    y: Vec<f64>,
    action: Vec<f64>,
    // Lines.
    ext_line: Vec<f64>,
    x_line: Vec<f64>,
    act_line: Vec<f64>,
    // Accumulators.
    last_share: Vec<f64>,
    peak_accel: Vec<f64>,
    peak_disp: Vec<f64>,
    peak_vel: Vec<f64>,
    peak_force: Vec<f64>,
    sum_sq: Vec<f64>,
    n_rms: Vec<f64>,
    tail_sq: Vec<f64>,
    n_tail: Vec<f64>,
    n_samples: Vec<f64>,
    // The real physics (the PHYSICS case): each quad's model and state in lanes, each row's model
    // alone (for its retakes), and what was retaken.
    models: Vec<ModelLanes<LANES>>,
    model_one: Vec<ModelLanes<1>>,
    quads: Vec<StateLanes<LANES>>,
    row_steps: u64,
    retaken: u64,
    retake_substeps: u64,
}

impl Rows {
    /// With `physics`, the physics' lanes too (empty otherwise, so that the stand-in's cases lay
    /// their columns out in memory as they did before the physics was added).
    fn new(n: usize, records: &[GroundMotion], samples: &mut Vec<f64>, clock: Clock, physics: bool) -> Rows {
        let mut starts = Vec::new();
        for r in records {
            starts.push(samples.len());
            samples.extend_from_slice(&r.accel);
        }
        let golden = 0.5 * (1.0 + 5f64.sqrt());
        let z = || vec![0.0; n];
        let model = &clock.model;
        Rows {
            n,
            rec_start: (0..n).map(|i| starts[i % records.len()]).collect(),
            rec_len: (0..n).map(|i| records[i % records.len()].accel.len() as f64).collect(),
            scale: (0..n).map(|i| (0.2 + 0.4 * (i as f64 / golden).fract()) * units::G / records[i % records.len()].pga()).collect(),
            samples_per_step: (0..n).map(|i| clock.dt / records[i % records.len()].dt).collect(),
            ag_end: z(),
            seg_start: z(),
            seg_end: z(),
            slope: z(),
            intercept: z(),
            x: z(),
            v: z(),
            y: z(),
            action: z(),
            ext_line: vec![0.0; n * (clock.mask + 1)],
            x_line: vec![0.0; n * (clock.mask + 1)],
            act_line: vec![0.0; n * (clock.pending_mask + 1)],
            last_share: z(),
            peak_accel: z(),
            peak_disp: z(),
            peak_vel: z(),
            peak_force: z(),
            sum_sq: z(),
            n_rms: z(),
            tail_sq: z(),
            n_tail: z(),
            n_samples: z(),
            models: if physics { vec![ModelLanes::gather([model; LANES]); n / LANES] } else { Vec::new() },
            model_one: if physics { vec![ModelLanes::gather([model]); n] } else { Vec::new() },
            quads: if physics { vec![StateLanes::gather([&State::default(); LANES]); n / LANES] } else { Vec::new() },
            row_steps: 0,
            retaken: 0,
            retake_substeps: 0,
        }
    }
}

#[inline(always)]
fn load(a: &[f64], r: usize) -> [f64; LANES] {
    a[r..r + LANES].try_into().unwrap()
}

#[inline(always)]
fn store(a: &mut [f64], r: usize, v: [f64; LANES]) {
    a[r..r + LANES].copy_from_slice(&v);
}

/// The record of rows `r..r + 4` at fractional sample `s` (per lane), scaled.
#[inline(always)]
fn record(samples: &[f64], rows: &Rows, r: usize, s: [f64; LANES]) -> [f64; LANES] {
    std::array::from_fn(|i| record_one(samples, rows, r + i, s[i]))
}

/// The record of row `row` at fractional sample `s`, scaled (0 outside it).
#[inline(always)]
fn record_one(samples: &[f64], rows: &Rows, row: usize, s: f64) -> f64 {
    if !(s >= 0.0 && s < rows.rec_len[row]) {
        return 0.0;
    }
    let k = s as usize;
    let f = s - k as f64;
    let base = rows.rec_start[row] + k;
    let a0 = samples[base] * rows.scale[row];
    let a1 = samples[base + 1] * rows.scale[row];
    a0 + f * (a1 - a0)
}

/// The record of rows `r..r + 4` at fractional sample `s` (per lane), scaled, read through each
/// row's current segment (renewed, lane by lane, where `s` left it): the careful NumPy script's
/// incremental read, in lanes.
#[inline(always)]
fn record_cursor(samples: &[f64], rows: &mut Rows, r: usize, s: [f64; LANES]) -> [f64; LANES] {
    let (start, end) = (load(&rows.seg_start, r), load(&rows.seg_end, r));
    let outside: [bool; LANES] = std::array::from_fn(|i| !(s[i] >= start[i] && s[i] < end[i]));
    if outside.iter().any(|o| *o) {
        for i in 0..LANES {
            if outside[i] {
                let (m, c, a, b) = if s[i] >= 0.0 && s[i] < rows.rec_len[r + i] {
                    let k = s[i] as usize;
                    let base = rows.rec_start[r + i] + k;
                    let (a0, a1) = (samples[base] * rows.scale[r + i], samples[base + 1] * rows.scale[r + i]);
                    (a1 - a0, a0 - (a1 - a0) * k as f64, k as f64, k as f64 + 1.0)
                } else {
                    (0.0, 0.0, f64::NEG_INFINITY, f64::INFINITY)
                };
                rows.slope[r + i] = m;
                rows.intercept[r + i] = c;
                rows.seg_start[r + i] = a;
                rows.seg_end[r + i] = b;
            }
        }
    }
    let (m, c) = (load(&rows.slope, r), load(&rows.intercept, r));
    std::array::from_fn(|i| m[i] * s[i] + c[i])
}

/// The sample of rows `r..r + 4` at physics step `j`, each lane with its share of a step (0: not
/// sampled, left as it was): the metrics' peaks and trapezoidal sums; returns the instantaneous cost
/// times the share.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sample<const MASKED: bool>(rows: &mut Rows, clock: Clock, r: usize, j: f64, share: [f64; LANES], acc: [f64; LANES], x: [f64; LANES], v: [f64; LANES], force: [f64; LANES]) -> [f64; LANES] {
    let Clock { weight, stroke, k_virtual, .. } = clock;
    let mut la = load(&rows.last_share, r);
    let mut pa = load(&rows.peak_accel, r);
    let mut pd = load(&rows.peak_disp, r);
    let mut pv = load(&rows.peak_vel, r);
    let mut pf = load(&rows.peak_force, r);
    let mut ss = load(&rows.sum_sq, r);
    let mut nr = load(&rows.n_rms, r);
    let mut ts = load(&rows.tail_sq, r);
    let mut nt = load(&rows.n_tail, r);
    let mut ns = load(&rows.n_samples, r);
    let mut cost = [0.0; LANES];
    for i in 0..LANES {
        if !MASKED || share[i] > 0.0 {
            let w = 0.5 * (la[i] + share[i]);
            la[i] = share[i];
            pa[i] = pa[i].max(acc[i].abs());
            pd[i] = pd[i].max(x[i].abs());
            pv[i] = pv[i].max(v[i].abs());
            pf[i] = pf[i].max(force[i].abs());
            let sq = acc[i] * acc[i] * w;
            if j >= 1000.0 {
                ts[i] += sq;
                nt[i] += w;
            }
            ss[i] += sq;
            nr[i] += w;
            ns[i] += w;
            let (an, xn, un) = (acc[i] / units::G, x[i] / stroke, (force[i] + k_virtual * x[i]) / weight);
            cost[i] = share[i] * (an * an + 0.1 * xn * xn + 0.01 * un * un);
        }
    }
    store(&mut rows.last_share, r, la);
    store(&mut rows.peak_accel, r, pa);
    store(&mut rows.peak_disp, r, pd);
    store(&mut rows.peak_vel, r, pv);
    store(&mut rows.peak_force, r, pf);
    store(&mut rows.sum_sq, r, ss);
    store(&mut rows.n_rms, r, nr);
    store(&mut rows.tail_sq, r, ts);
    store(&mut rows.n_tail, r, nt);
    store(&mut rows.n_samples, r, ns);
    cost
}

/// Retake physics step `j` of row `r + i` alone from `start` as `n` substeps, as the engine's
/// `retake` does: the record at the substeps' fractions of the step, the command linear over it
/// (`drive`: the table acceleration at the step's start, the command at its start and end), each
/// substep sampled with its share, its cost added to `cost`. Returns the state after the step.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn retake(samples: &[f64], rows: &mut Rows, clock: Clock, r: usize, i: usize, j: f64, sps: f64, start: &State, drive: [f64; 3], n: usize, cost: &mut f64) -> State {
    let model = rows.model_one[r + i];
    let mut fine = StateLanes::<1>::gather([start]);
    let mut d = DriveLanes::<1>::default();
    d.set_instant(&model, Lanes::splat(0.0), Lanes::splat(0.0));
    let [ag_start, c0, c1] = drive;
    let w = 1.0 / n as f64;
    let mut ag_prev = ag_start;
    let one = |x: f64| -> [f64; LANES] { std::array::from_fn(|k| if k == i { x } else { 0.0 }) };
    for q in 0..n {
        let f = [q as f64 * w, (q as f64 + 0.5) * w, (q + 1) as f64 * w];
        let ag = [ag_prev, record_one(samples, rows, r + i, (j + f[1]) * sps), record_one(samples, rows, r + i, (j + f[2]) * sps)];
        ag_prev = ag[2];
        d.ground_accel = ag.map(|a| Lanes([a]));
        d.command = f.map(|f| Lanes([c0 + f * (c1 - c0)]));
        let (x, v) = (fine.x.0[0], fine.v.0[0]);
        let (o, _, _) = physics::substep_wen_lanes(&model, &mut fine, &d, clock.dt * w, 1, 1);
        let mut share = [0.0; LANES];
        share[i] = w;
        *cost += sample::<true>(rows, clock, r, j, share, one(o.abs_accel.0[0]), one(x), one(v), one(o.control_force.0[0]))[i];
    }
    fine.lane(0)
}

/// One control step of rows `r..r + 4`; `head` is the lines' shared head before it, `j0` the
/// physics step at its start.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn control_step<const PHYS: bool>(samples: &[f64], rows: &mut Rows, clock: Clock, r: usize, head: usize, j0: u64, actions: &[f32], obs: &mut [f32], rewards: &mut [f32], done: &mut [bool], parts: u32) {
    let n = rows.n;
    let Clock { dt, n_sub, delay, delay_frac, mask, pending_mask, force_limit, weight, mass, stroke, k_virtual, .. } = clock;
    let mut x = load(&rows.x, r);
    let mut v = load(&rows.v, r);
    let mut y = load(&rows.y, r);
    // The physics' lanes (the PHYSICS case only; the stand-in's instance leaves them alone).
    let mut lanes = PHYS.then(|| {
        let (st, model) = (rows.quads[r / LANES], rows.models[r / LANES]);
        let mut d = DriveLanes::<LANES>::default();
        d.set_instant(&model, Lanes::splat(0.0), Lanes::splat(0.0));
        (st, model, d)
    });
    if PHYS {
        let Some((st, _, _)) = &lanes else { unreachable!() };
        (x, v) = (st.x.0, st.v.0);
    }
    let mut cost = [0.0; LANES];
    let mut ext = [0.0; LANES];
    if parts & CONTROL != 0 {
        let old = load(&rows.action, r);
        let mut a = [0.0; LANES];
        for i in 0..LANES {
            a[i] = (actions[r + i] as f64).clamp(-1.0, 1.0);
            let jump = (a[i] - old[i]) * force_limit / weight;
            cost[i] = 0.01 * jump * jump;
            ext[i] = a[i] * force_limit;
        }
        store(&mut rows.action, r, a);
        store(&mut rows.act_line, ((head + 1) & pending_mask) * n + r, a);
    }
    let mut ag0 = load(&rows.ag_end, r);
    let sps = load(&rows.samples_per_step, r);
    let mut acc = [0.0; LANES];
    let mut force = [0.0; LANES];
    for q in 0..n_sub {
        let j = (j0 + q as u64) as f64;
        let h = head + 1 + q;
        let (ag1, ag2) = if parts & RECORD == 0 {
            ([0.5; LANES], [0.25; LANES])
        } else {
            let (s1, s2) = (std::array::from_fn(|i| (j + 0.5) * sps[i]), std::array::from_fn(|i| (j + 1.0) * sps[i]));
            if parts & CURSOR != 0 {
                (record_cursor(samples, rows, r, s1), record_cursor(samples, rows, r, s2))
            } else {
                (record(samples, rows, r, s1), record(samples, rows, r, s2))
            }
        };
        let mut cmd = [[0.0; LANES]; 3];
        if parts & LINES != 0 {
            // The delayed command and the delayed virtual spring at lags n + phi, n + phi - 0.5, n + phi - 1.
            let slot = |lag: usize| ((h + mask + 1 - lag) & mask) * n + r;
            store(&mut rows.ext_line, slot(0), ext);
            store(&mut rows.x_line, slot(0), x);
            let e0 = load(&rows.ext_line, slot(delay));
            let e1 = load(&rows.ext_line, slot(delay + 1));
            let x0 = load(&rows.x_line, slot(delay - 1));
            let x1 = load(&rows.x_line, slot(delay));
            let x2 = load(&rows.x_line, slot(delay + 1));
            for i in 0..LANES {
                let ext_d = (1.0 - delay_frac) * e0[i] + delay_frac * e1[i];
                let xs = [x1[i] + delay_frac * (x2[i] - x1[i]), x0[i] + (delay_frac + 0.5) * (x1[i] - x0[i]), x0[i] + delay_frac * (x1[i] - x0[i])];
                for c in 0..3 {
                    cmd[c][i] = ext_d - k_virtual * xs[c];
                }
            }
        }
        if PHYS {
            let Some((st, model, d)) = &mut lanes else { unreachable!() };
            // The engine's own step on the quad's lanes, sampled where kept; a lane that reversed or
            // crossed the notch is retaken alone in substeps, each sampled with its share.
            d.ground_accel = [Lanes(ag0), Lanes(ag1), Lanes(ag2)];
            d.command = [Lanes(cmd[0]), Lanes(cmd[1]), Lanes(cmd[2])];
            let start = *st;
            let (out, near) = if clock.model.wen_map {
                let (o, _, near) = physics::substep_wen_lanes(model, st, d, dt, clock.model.reversal_substeps, clock.model.contact_substeps);
                (o, near)
            } else {
                (physics::substep_lanes(model, st, d, dt), [0; LANES])
            };
            (acc, force) = (out.abs_accel.0, out.control_force.0);
            let share = near.map(|k| if k == 0 { 1.0 } else { 0.0 });
            let c = sample::<true>(rows, clock, r, j, share, acc, start.x.0, start.v.0, force);
            rows.row_steps += LANES as u64;
            for i in 0..LANES {
                cost[i] += c[i];
                if near[i] > 0 && parts & NO_RETAKES == 0 {
                    rows.retaken += 1;
                    rows.retake_substeps += near[i] as u64;
                    let fine = retake(samples, rows, clock, r, i, j, sps[i], &start.lane(i), [ag0[i], cmd[0][i], cmd[2][i]], near[i], &mut cost[i]);
                    st.set_lane(i, &fine);
                }
            }
            (x, v) = (st.x.0, st.v.0);
        } else {
            // The stand-in: not the physics, a few multiply-adds so that the state moves.
            for i in 0..LANES {
                let u = (cmd[0][i] + 4.0 * cmd[1][i] + cmd[2][i]) / 6.0;
                let f = u - 0.1 * weight * y[i];
                acc[i] = f / mass;
                let dv = (acc[i] - (ag0[i] + 4.0 * ag1[i] + ag2[i]) / 6.0) * dt;
                x[i] += (v[i] + 0.5 * dv) * dt;
                v[i] += dv;
                y[i] = (y[i] + 100.0 * v[i] * dt).clamp(-1.0, 1.0);
                force[i] = u;
            }
            if parts & SAMPLE != 0 {
                let c = sample::<false>(rows, clock, r, j, [1.0; LANES], acc, x, v, force);
                for i in 0..LANES {
                    cost[i] += c[i];
                }
            }
        }
        ag0 = ag2;
    }
    store(&mut rows.ag_end, r, ag0);
    store(&mut rows.x, r, x);
    store(&mut rows.v, r, v);
    store(&mut rows.y, r, y);
    if PHYS {
        let Some((st, _, _)) = lanes else { unreachable!() };
        rows.quads[r / LANES] = st;
    }
    if parts & CONTROL != 0 {
        // The observation, the reward and the flags.
        let last = j0 as f64 + n_sub as f64;
        for i in 0..LANES {
            let o = &mut obs[(r + i) * OBS..(r + i + 1) * OBS];
            o[0] = ((acc[i] / units::G) as f32).clamp(-10.0, 10.0);
            o[1] = ((x[i] / stroke) as f32).clamp(-2.0, 2.0);
            o[2] = ((v[i] / 0.5) as f32).clamp(-10.0, 10.0);
            o[3] = ((ag0[i] / units::G) as f32).clamp(-10.0, 10.0);
            o[4] = ((force[i] / force_limit) as f32).clamp(-1.0, 1.0);
            o[5] = 0.48;
            for k in 0..PENDING {
                o[6 + k] = rows.act_line[((head + 1 + pending_mask + 1 - k * n_sub) & pending_mask) * n + r + i] as f32;
            }
            rewards[r + i] = (-cost[i] / n_sub as f64) as f32;
            done[r + i] = !(x[i].is_finite() && v[i].is_finite()) || last * sps[i] >= rows.rec_len[r + i];
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn sweep_avx2<const PHYS: bool>(samples: &[f64], rows: &mut Rows, clock: Clock, head: usize, j0: u64, actions: &[f32], obs: &mut [f32], rewards: &mut [f32], done: &mut [bool], parts: u32) {
    sweep::<PHYS>(samples, rows, clock, head, j0, actions, obs, rewards, done, parts)
}

/// One control step of every row; `PHYS`: the real physics (its own instance, so that the
/// stand-in's cases run the code they ran before it was added).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn sweep<const PHYS: bool>(samples: &[f64], rows: &mut Rows, clock: Clock, head: usize, j0: u64, actions: &[f32], obs: &mut [f32], rewards: &mut [f32], done: &mut [bool], parts: u32) {
    for r in (0..rows.n).step_by(LANES) {
        control_step::<PHYS>(samples, rows, clock, r, head, j0, actions, obs, rewards, done, parts);
    }
}

/// One control step of every row, by the fastest code the processor runs.
#[allow(clippy::too_many_arguments)]
fn sweep_any<const PHYS: bool>(samples: &[f64], rows: &mut Rows, clock: Clock, head: usize, j0: u64, actions: &[f32], obs: &mut [f32], rewards: &mut [f32], done: &mut [bool], parts: u32) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: only where the processor has AVX2 and FMA.
        unsafe { sweep_avx2::<PHYS>(samples, rows, clock, head, j0, actions, obs, rewards, done, parts) };
        return;
    }
    sweep::<PHYS>(samples, rows, clock, head, j0, actions, obs, rewards, done, parts);
}

/// Returns also the share of row-steps retaken and their mean substeps (the PHYSICS case; 0 else).
fn time(records: &[GroundMotion], n: usize, steps: usize, clock: Clock, parts: u32) -> (f64, f64, [f64; 2]) {
    let mut samples = Vec::new();
    let mut rows = Rows::new(n, records, &mut samples, clock, parts & PHYSICS != 0);
    samples.push(0.0); // one past the last record's end
    let actions = vec![0.0f32; n];
    let (mut obs, mut rewards, mut done) = (vec![0.0f32; n * OBS], vec![0.0f32; n], vec![false; n]);
    let mut sink = 0.0;
    let t0 = Instant::now();
    for c in 0..steps {
        // Rows start again at the records' start when these end (the sweep reads past no end).
        let j0 = (c * clock.n_sub) as u64 % CURSOR_STEPS;
        let head = c * clock.n_sub;
        if parts & PHYSICS != 0 {
            sweep_any::<true>(&samples, &mut rows, clock, head, j0, &actions, &mut obs, &mut rewards, &mut done, parts);
        } else {
            sweep_any::<false>(&samples, &mut rows, clock, head, j0, &actions, &mut obs, &mut rewards, &mut done, parts);
        }
        sink += rewards[c % n] as f64 + obs[c % (n * OBS)] as f64;
    }
    let wall = t0.elapsed().as_secs_f64();
    let retakes = if rows.row_steps > 0 { [rows.retaken as f64 / rows.row_steps as f64, rows.retake_substeps as f64 / rows.retaken.max(1) as f64] } else { [0.0; 2] };
    (wall * 1e9 / (steps * clock.n_sub * n) as f64, sink + rows.x[0] + rows.quads.first().map_or(0.0, |q| q.x.0[0]), retakes)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: bench_floor N CONTROL_STEPS [--rounds=K] [--dt=S] RECORD.AT2 [RECORD.AT2 ...]";
    if args.len() < 4 {
        eprintln!("{usage}: too few arguments");
        std::process::exit(2);
    }
    let n: usize = args[1].parse().ok().filter(|n| *n > 0 && n % LANES == 0).unwrap_or_else(|| {
        eprintln!("{usage}: N must be a positive multiple of {LANES}, not {:?}", args[1]);
        std::process::exit(2)
    });
    let steps: usize = args[2].parse().ok().filter(|k| *k > 0).unwrap_or_else(|| {
        eprintln!("{usage}: CONTROL_STEPS must be a whole number above 0, not {:?}", args[2]);
        std::process::exit(2)
    });
    let (mut rounds, mut dt, mut rest) = (5usize, 0.002f64, 3);
    while let Some(flag) = args.get(rest).filter(|a| a.starts_with("--")) {
        if let Some(k) = flag.strip_prefix("--rounds=") {
            rounds = k.parse::<usize>().ok().filter(|k| *k > 0).unwrap_or_else(|| {
                eprintln!("{usage}: --rounds must be a whole number above 0, not {k:?}");
                std::process::exit(2)
            });
        } else if let Some(d) = flag.strip_prefix("--dt=") {
            // A step that divides the control step and the delay into whole steps.
            dt = d.parse::<f64>().ok().filter(|d| [0.0001, 0.0005, 0.001, 0.002].contains(d)).unwrap_or_else(|| {
                eprintln!("{usage}: --dt must be one of 0.0001, 0.0005, 0.001, 0.002 (s), not {d:?}");
                std::process::exit(2)
            });
        } else {
            eprintln!("{usage}: unknown option {flag:?}");
            std::process::exit(2);
        }
        rest += 1;
    }
    let files = &args[rest..];
    if files.is_empty() {
        eprintln!("{usage}: no record given");
        std::process::exit(2);
    }
    let records: Vec<GroundMotion> = files
        .iter()
        .map(|p| {
            records::read_at2(Path::new(p), records::DEFAULT_MAX_PGA_G).unwrap_or_else(|e| {
                eprintln!("{usage}: {e}");
                std::process::exit(2)
            })
        })
        .collect();
    let clock = Clock::new(dt);
    // Every record must hold the sweep cursor's steps.
    let needed = CURSOR_STEPS as f64 * dt + 0.1;
    for r in &records {
        if (r.accel.len() as f64) * r.dt < needed {
            eprintln!("{usage}: record {} is shorter than {needed} s", r.name);
            std::process::exit(2);
        }
    }
    // Alternately, round by round: everything (the record interpolated, then read by cursor), the
    // stand-in alone, and everything but each part in turn.
    let cases: [(&str, u32); 9] = [
        ("all", ALL),
        ("all_record_cursor", ALL | CURSOR),
        ("stand_in_only", 0),
        ("without_record", ALL & !RECORD),
        ("without_lines", ALL & !LINES),
        ("without_sample", ALL & !SAMPLE),
        ("without_control", ALL & !CONTROL),
        ("with_physics", ALL | CURSOR | PHYSICS),
        ("with_physics_no_retakes", ALL | CURSOR | PHYSICS | NO_RETAKES),
    ];
    let mut runs: Vec<Vec<f64>> = vec![Vec::new(); cases.len()];
    let mut sink = 0.0;
    let mut retakes = [0.0; 2];
    for _ in 0..rounds {
        for (k, (_, parts)) in cases.iter().enumerate() {
            let (t, s, re) = time(&records, n, steps, clock, *parts);
            runs[k].push(t);
            sink += s;
            if parts & PHYSICS != 0 && parts & NO_RETAKES == 0 {
                retakes = re;
            }
        }
    }
    let med: Vec<f64> = runs
        .iter_mut()
        .map(|v| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        })
        .collect();
    let fields: Vec<String> = cases.iter().zip(&med).zip(&runs).map(|(((name, _), m), v)| format!("\"{name}\": {{\"median\": {m:.2}, \"min\": {:.2}, \"max\": {:.2}}}", v[0], v[v.len() - 1])).collect();
    println!("{{\"n\": {n}, \"control_steps\": {steps}, \"physics_dt_s\": {dt}, \"ns_per_row_step\": {{{}}}, \"floor_ns\": {:.2}, \"retaken_share\": {:.5}, \"retake_substeps_mean\": {:.3}, \"sink_finite\": {}}}", fields.join(", "), med[1].min(med[0]) - med[2], retakes[0], retakes[1], sink.is_finite());
}
