//! The exact Wen map's retakes: the physics steps that reversed, crossed friction's notch or
//! touched the restraint, taken again in substeps, lanes gathered across groups; and the steps
//! within which a held command changes, taken in two parts on either side of the change.

use crate::episode::Episode;
use crate::group::{Group, Split};
use crate::lanes::Lanes;
use crate::physics::{self, DriveLanes, ModelLanes, Retakes, StateLanes};

/// Retake the current physics step of every lane of `groups` that asked for it, `R` lanes at a time:
/// lanes to retake as the same number of substeps share a retake, the count of the first lane left
/// first, each count's lanes in the order of the rows (the last two to `R - 1` on `R` lanes, the
/// rest idle; a last one alone). Each width is one call of [`retake_lanes`], so that its code is
/// inlined once.
#[inline(always)]
pub(crate) fn retake_near<const L: usize, const G: usize, const R: usize>(eps: &mut [&mut Episode], groups: &mut [Group<L>; G], dt: f64) {
    for g in 0..G {
        for i in 0..L {
            if let Some(sp) = groups[g].split[i] {
                split_step(eps, groups, (g, i), sp, dt);
            }
        }
    }
    let mut left: [Retakes<L>; G] = std::array::from_fn(|g| std::array::from_fn(|i| if groups[g].split[i].is_some() { 0 } else { groups[g].near[i] }));
    // Lanes before `first` (row order, group by group) have nothing left to retake.
    let mut first = 0;
    loop {
        while first < G * L && left[first / L][first % L] == 0 {
            first += 1;
        }
        if first == G * L {
            return;
        }
        let n = left[first / L][first % L];
        let mut at = first;
        loop {
            let mut picks = [(0usize, 0usize); R];
            let mut k = 0;
            while k < R && at < G * L {
                let (g, i) = (at / L, at % L);
                if left[g][i] == n {
                    picks[k] = (g, i);
                    left[g][i] = 0;
                    k += 1;
                }
                at += 1;
            }
            if k == 0 {
                break;
            }
            if k == 1 && R > 1 {
                retake_lanes::<L, G, 1>(eps, groups, [picks[0]], [true], n, dt);
                break;
            }
            // The idle lanes repeat the first pick and are not taken (nothing of theirs is kept).
            let take: [bool; R] = std::array::from_fn(|q| q < k);
            for q in k..R {
                picks[q] = picks[0];
            }
            retake_lanes::<L, G, R>(eps, groups, picks, take, n, dt);
            if k < R {
                break;
            }
        }
    }
}

/// [`retake`] of lanes `picks` (group, lane) of `groups` on K lanes as `n` substeps, and the results
/// put back.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane k of every per-lane array
fn retake_lanes<const L: usize, const G: usize, const K: usize>(eps: &mut [&mut Episode], groups: &mut [Group<L>; G], picks: [(usize, usize); K], take: [bool; K], n: usize, dt: f64) {
    let rows = picks.map(|(g, i)| g * L + i);
    let model = ModelLanes::gather(rows.map(|r| &eps[r].model));
    let starts = picks.map(|(g, i)| groups[g].start.lane(i));
    let start = StateLanes::gather(std::array::from_fn(|k| &starts[k]));
    let d = DriveLanes::gather(picks.map(|(g, i)| groups[g].d.lane(i)));
    let mut cost = picks.map(|(g, i)| groups[g].cost[i]);
    let mut mean = [0.0; K];
    let part = Part { from: 0.0, to: 1.0, adjust: [0.0; K], jump: picks.map(|(g, i)| groups[g].jump[i]) };
    let fine = retake(eps, rows, take, &model, &start, &d, part, n, dt, &mut cost, &mut mean);
    for k in 0..K {
        if take[k] {
            let (g, i) = picks[k];
            let group = &mut groups[g];
            group.cost[i] = cost[k];
            group.mean_accel.0[i] = mean[k];
            group.st.set_lane(i, &fine.lane(k));
        }
    }
}

/// Lane `(g, i)` of `groups` retaken as the two parts of its step on either side of the change of
/// its held command `sp` ([`Split`]): each part as the step's retake count of substeps (at least
/// one), the value just before the change sampled for the peaks and sums ([`crate::metrics::Accum::before_jump`]).
fn split_step<const L: usize, const G: usize>(eps: &mut [&mut Episode], groups: &mut [Group<L>; G], (g, i): (usize, usize), sp: Split, dt: f64) {
    let row = g * L + i;
    let model = ModelLanes::gather([&eps[row].model]);
    let start = StateLanes::gather([&groups[g].start.lane(i)]);
    let d = DriveLanes::gather([groups[g].d.lane(i)]);
    let n = groups[g].near[i].max(1);
    let (mut cost, mut mean) = ([groups[g].cost[i]], [0.0]);
    let before = Part { from: 0.0, to: sp.at, adjust: [sp.old - sp.mean], jump: [groups[g].jump[i]] };
    let mid = retake(eps, [row], [true], &model, &start, &d, before, n, dt, &mut cost, &mut mean);
    let e = &mut *eps[row];
    let ag = Lanes([e.ground(e.substep, sp.at)]);
    let cmd = command_at(&d, sp.at) + Lanes([sp.old - sp.mean]);
    let left = physics::outputs_lanes(&model, &mid, ag, cmd, &d);
    e.acc.before_jump(left.abs_accel.0[0], left.accel_measured.0[0], left.saturated[0]);
    let after = Part { from: sp.at, to: 1.0, adjust: [sp.new - sp.mean], jump: [true] };
    let end = retake(eps, [row], [true], &model, &mid, &d, after, n, dt, &mut cost, &mut mean);
    let group = &mut groups[g];
    group.cost[i] = cost[0];
    group.mean_accel.0[i] = mean[0];
    group.st.set_lane(i, &end.lane(0));
    // What the step ends with (the sensors read it): the new command.
    group.d.command[2].0[i] += sp.new - sp.mean;
}

/// A part of a physics step that [`retake`] takes: fractions `from` to `to` of the step, each lane's
/// command its step's parabola plus `adjust`; `jump`: the lane's command jumps at `from`.
struct Part<const K: usize> {
    from: f64,
    to: f64,
    adjust: [f64; K],
    jump: [bool; K],
}

/// The command on the parabola through the step's start, middle and end values (a line where the
/// middle is the ends' mean) at fraction `t` of the step: its mean over the step is RK4's. Its
/// weights at `t` are the same for every lane.
#[inline(always)]
fn command_at<const K: usize>(d: &DriveLanes<K>, t: f64) -> Lanes<K> {
    let (w0, wm, w1) = ((1.0 - t) * (1.0 - 2.0 * t), 4.0 * t * (1.0 - t), t * (2.0 * t - 1.0));
    d.command[0] * Lanes::splat(w0) + d.command[1] * Lanes::splat(wm) + d.command[2] * Lanes::splat(w1)
}

/// Retake one physics step of the lanes of `take` as `n` substeps (the exact Wen map's steps that
/// reversed or crossed the notch; see [`physics::substep_wen_lanes`]): the drive at their fractions
/// of the step (the record; the command, on the parabola through its start, middle and end values),
/// each substep sampled with its share of the step (which also catches the peaks at the cusps); or
/// the part of it `part` says, from `start`. Lane `k` is episode `rows[k]` of `eps`; its cost and
/// its step's mean acceleration accumulate into `cost[k]` and `mean[k]`. Returns the lanes' states
/// after the part.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // one step's inputs and outputs, lane-wise
#[allow(clippy::needless_range_loop)] // lane k of every per-lane array
fn retake<const K: usize>(eps: &mut [&mut Episode], rows: [usize; K], take: [bool; K], model: &ModelLanes<K>, start: &StateLanes<K>, d: &DriveLanes<K>, part: Part<K>, n: usize, dt: f64, cost: &mut [f64], mean: &mut [f64]) -> StateLanes<K> {
    let w = (part.to - part.from) / n as f64;
    let mut fine = *start;
    let mut di = *d;
    if part.from == 0.0 {
        di.ground_accel[2] = d.ground_accel[0];
    } else {
        for k in 0..K {
            let e = &*eps[rows[k]];
            di.ground_accel[2].0[k] = e.ground(e.substep, part.from);
        }
    }
    let adjust = Lanes(part.adjust);
    for q in 0..n {
        let f = [part.from + q as f64 * w, part.from + (q as f64 + 0.5) * w, if q + 1 == n { part.to } else { part.from + (q + 1) as f64 * w }];
        for s in 0..3 {
            di.command[s] = command_at(d, f[s]) + adjust;
        }
        for k in 0..K {
            let e = &*eps[rows[k]];
            // A substep starts where the one before ended (at q = 0, where the step starts): the
            // same fraction of the same step, so the same table acceleration, read once.
            di.ground_accel[0].0[k] = di.ground_accel[2].0[k];
            for s in 1..3 {
                di.ground_accel[s].0[k] = e.ground(e.substep, f[s]);
            }
        }
        let (x, v) = (fine.x, fine.v);
        // A substep is not retaken again: its retake counts (capped at 1) are not read.
        let (o, m, _) = physics::substep_wen_lanes(model, &mut fine, &di, dt * w, 1, 1);
        for k in 0..K {
            if take[k] {
                mean[k] += w * m.0[k];
                let e = &mut *eps[rows[k]];
                let j = e.substep;
                cost[k] += w * e.sample(j, w, x.0[k], v.0[k], o.abs_accel.0[k], o.accel_measured.0[k], o.control_force.0[k], o.force_measured.0[k], o.saturated[k], part.jump[k] && q == 0);
            }
        }
    }
    fine
}
