//! Stepping episodes: one control period of L episodes at once on `Lanes<L>` ([`step_lanes`]), of
//! G such groups in lock-step with the exact Wen map's retakes gathered across them
//! ([`step_groups`]), and the single episode's step, which is the same code at L = 1.

use std::mem::MaybeUninit;

use crate::actuator::DelayLine;
use crate::controller;
use crate::episode::{Episode, StepResult};
use crate::lanes::Lanes;
use crate::metrics::Accum;
use crate::physics::{self, DriveLanes, ModelLanes, Retakes, State, StateLanes};

impl Episode {
    /// Advance one control period with the normalized `action` (clipped to [-1, 1]) times the force
    /// limit as the command, plus the in-loop controller. Errors on a non-finite action or a finished
    /// episode.
    pub fn step(&mut self, action: f64) -> Result<StepResult, String> {
        self.check_step(action)?;
        Ok(step_lanes::<1>([self], [action])[0])
    }

    /// Run to the end with zero external command (the in-loop controller acts alone).
    pub fn run_to_end(&mut self) -> Result<(), String> {
        while !self.done {
            self.step(0.0)?;
        }
        Ok(())
    }

    /// Step with zero actions until done or until about `budget` physics substeps have run (whole
    /// control steps); true when done. Lets a caller run a long episode in chunks and check for an
    /// interrupt between them.
    pub fn run_for(&mut self, budget: u64) -> Result<bool, String> {
        let mut used = 0u64;
        while !self.done && used < budget {
            self.step(0.0)?;
            used += self.n_sub as u64;
        }
        Ok(self.done)
    }
}

/// Advance L episodes one control period together: their physics runs on `Lanes<L>` (vectorized
/// across episodes), everything per-episode (record, delay lines, metrics) per lane. Lane `i` computes
/// exactly what `eps[i].step(actions[i])` alone would. The caller guarantees every episode passes
/// `check_step` and all are `lanes_compatible`.
#[inline(always)]
pub fn step_lanes<const L: usize>(mut eps: [&mut Episode; L], actions: [f64; L]) -> [StepResult; L] {
    let [r] = step_groups::<L, 1, L>(&mut eps, &actions);
    r
}

/// Advance `G` groups of `L` episodes (`eps[g * L + i]` is lane `i` of group `g`) one control period
/// in lock-step: each group's physics on `Lanes<L>` as [`step_lanes`] does, and the exact map's
/// retakes (the steps that reversed or crossed the notch, `retake`) gathered across the groups
/// into groups of `R` lanes, so that a lane retaking alone does not cost a whole group's
/// substeps. Every lane computes exactly what its episode would alone (the lanes of a computation
/// never mix), whichever lanes it shares a retake with. The caller guarantees `eps.len() == L * G`,
/// that every episode passes `check_step` and that all are `lanes_compatible`.
#[inline(always)]
pub fn step_groups<const L: usize, const G: usize, const R: usize>(eps: &mut [&mut Episode], actions: &[f64]) -> [[StepResult; L]; G] {
    assert!(eps.len() == L * G && actions.len() == L * G, "step_groups: {} episodes and {} actions for {G} groups of {L}", eps.len(), actions.len());
    let dt = eps[0].dt;
    let n_sub = eps[0].n_sub;
    let wen_map = eps[0].model.wen_map;
    if L * G > 1 {
        // Every row's record and delay lines asked for at once, so that their cache misses overlap.
        for e in eps.iter() {
            e.prefetch();
        }
    }
    // Each group built in its slot: `std::array::from_fn` built each one apart and then moved it and
    // the whole array (about 3.4 KB a group; two `memcpy` per chunk and control step, 5 % of the raw
    // loop's time at 2 ms, sampled by `perf`).
    let mut slots: [MaybeUninit<Group<L>>; G] = [const { MaybeUninit::uninit() }; G];
    for (g, slot) in slots.iter_mut().enumerate() {
        slot.write(Group::begin(&mut eps[g * L..(g + 1) * L], &actions[g * L..(g + 1) * L]));
    }
    // SAFETY: every slot was written just above, and `[MaybeUninit<T>; G]` has the layout of
    // `[T; G]`; `Group` has no drop glue, so nothing is leaked when `slots` goes out of scope.
    let groups: &mut [Group<L>; G] = unsafe { &mut *slots.as_mut_ptr().cast::<[Group<L>; G]>() };
    for _ in 0..n_sub {
        for (g, group) in groups.iter_mut().enumerate() {
            let rows = &mut eps[g * L..(g + 1) * L];
            group.drive(rows);
            group.take_step(rows, wen_map, dt);
        }
        if wen_map {
            retake_near::<L, G, R>(eps, groups, dt);
        }
        for (g, group) in groups.iter_mut().enumerate() {
            group.end_substep(&mut eps[g * L..(g + 1) * L], wen_map);
        }
    }
    std::array::from_fn(|g| groups[g].finish(&mut eps[g * L..(g + 1) * L]))
}

/// One group of L episodes through a control step: what its lanes carry from one physics step to
/// the next ([`step_groups`]).
struct Group<const L: usize> {
    model: ModelLanes<L>,
    st: StateLanes<L>,
    /// The state at the start of the current physics step (where a retake starts from).
    start: StateLanes<L>,
    d: DriveLanes<L>,
    /// The external command, N.
    ext: [f64; L],
    before: [State; L],
    acc_before: [Accum; L],
    /// Lanes whose delayed law needs z'' at the step's start before the step (see [`Group::begin`]).
    needs_now: [bool; L],
    any_now: bool,
    cost: [f64; L],
    /// The table acceleration at the start of the current physics step.
    ag_start: [f64; L],
    /// The current physics step's z'' at its start, and its mean (the exact map's coarse steps).
    accel_start: Lanes<L>,
    mean_accel: Lanes<L>,
    /// Per lane, the substeps the current physics step is to be retaken as (0: kept).
    near: Retakes<L>,
}

// `step_groups` leaves its groups in `MaybeUninit` slots, which never drop what they hold.
const _: () = assert!(!std::mem::needs_drop::<Group<1>>(), "a Group must not need dropping");

#[allow(clippy::needless_range_loop)] // lane i of every per-lane array
impl<const L: usize> Group<L> {
    /// Take the actions (rows `eps`, `eps.len() == L`) and gather the lanes.
    #[inline(always)]
    fn begin(eps: &mut [&mut Episode], actions: &[f64]) -> Group<L> {
        let mut ext = [0.0; L];
        let mut before = [State::default(); L];
        let mut acc_before = [Accum::default(); L];
        let mut inst = [0.0; L];
        let mut inst_spring = [0.0; L];
        for i in 0..L {
            let e = &mut *eps[i];
            let a = actions[i].clamp(-1.0, 1.0);
            let jump = (a - e.action) * e.model.force_limit / e.params.weight_n;
            e.rate_cost = e.config.reward.command_rate * jump * jump;
            e.action = a;
            e.actions.push(a);
            ext[i] = a * e.model.force_limit;
            before[i] = e.state;
            acc_before[i] = e.acc;
            (inst[i], inst_spring[i]) = e.instant_law();
        }
        let model = ModelLanes::gather(std::array::from_fn(|i| &eps[i].model));
        let st = StateLanes::gather(std::array::from_fn(|i| &eps[i].state));
        // The delayed law reads the measured acceleration at step boundaries. Filtered, it is a state,
        // known at the start of a step; unfiltered, it is z'' at the start of the step, which a delay of
        // one step needs before the step is taken (evaluated up front).
        let needs_now: [bool; L] = std::array::from_fn(|i| eps[i].gain > 0.0 && eps[i].n_delay == 1 && !eps[i].model.filtered() && !eps[i].model.wen_map);
        let mut d = DriveLanes::default();
        d.set_instant(&model, Lanes(inst), Lanes(inst_spring));
        Group {
            model,
            st,
            start: st,
            d,
            ext,
            before,
            acc_before,
            any_now: needs_now.iter().any(|b| *b),
            needs_now,
            cost: [0.0; L],
            // The end of one substep is the start of the next: (j + 1.0) and ((j + 1) + 0.0) are the
            // same float for j < 2^53, so the table acceleration there is reused bit for bit.
            ag_start: std::array::from_fn(|i| eps[i].ground(eps[i].substep, 0.0)),
            accel_start: Lanes::splat(0.0),
            mean_accel: Lanes::splat(0.0),
            near: [0; L],
        }
    }

    /// The drive of the coming physics step: the record, the delayed command and the delayed law.
    #[inline(always)]
    fn drive(&mut self, eps: &mut [&mut Episode]) {
        let st = &self.st;
        let d = &mut self.d;
        let mut cmd0 = [0.0; L];
        let mut a0s = [0.0; L];
        let mut spring_terms = [[0.0; 3]; L];
        for i in 0..L {
            let e = &mut *eps[i];
            let j = e.substep;
            let n = e.n_delay;
            let phi = e.delay_frac;
            e.ext_line.push(self.ext[i]);
            // The command is constant within a physics step; delayed by a fraction of a step more, its
            // step mean (exact in impulse) mixes two steps.
            let ext_d = if phi == 0.0 { e.ext_line.get(n) } else { (1.0 - phi) * e.ext_line.get(n) + phi * e.ext_line.get(n + 1) };
            let ga = [self.ag_start[i], e.ground(j, 0.5), e.ground(j, 1.0)];
            self.ag_start[i] = ga[2];
            let mut cmd = [ext_d; 3];
            if e.model.wen_map && n > 0 && (e.gain > 0.0 || e.model.virtual_stiffness > 0.0) {
                // The delayed signals under the coarse steps of the exact Wen map (the delay may end
                // between step boundaries, phi > 0; then n >= 1, so every value read is known).
                let mut u = [0.0; 3];
                if e.gain > 0.0 {
                    if e.model.filtered() {
                        // The measured acceleration is a state: its boundary samples, linear between.
                        e.acc_line.push(st.af.0[i]);
                        for (uq, a) in u.iter_mut().zip(e.acc_line.get_frac_halves(n as f64 + phi)) {
                            *uq -= e.gain * a;
                        }
                    } else {
                        // The true z'' has cusps far narrower than a step at velocity reversals; the
                        // line holds each step's mean (its exact impulse, from the RK4 stages), and the
                        // delayed command's impulse over the step is the mean over the delayed step,
                        // so the impulse the law gives is the impulse it saw. Newest: the mean over
                        // step j - 1. Its ends are the delayed step's boundary values (a delay of two
                        // steps or more: both are known), so that what is sampled at a step's start
                        // (the metrics, the sensors) is the law's command there, not a mean centred
                        // half a step later; the middle value is what makes RK4's weights (1, 4, 1) / 6
                        // give the mean, and the retakes follow the parabola through the three.
                        let lerp = |line: &DelayLine, k: usize| if phi == 0.0 { line.get(k) } else { (1.0 - phi) * line.get(k) + phi * line.get(k + 1) };
                        let mean = lerp(&e.acc_line, n - 1);
                        u = if n >= 2 {
                            let (a0, a1) = (lerp(&e.acc_points, n - 1), lerp(&e.acc_points, n - 2));
                            [-e.gain * a0, -e.gain * ((6.0 * mean - a0 - a1) * 0.25), -e.gain * a1]
                        } else {
                            [-e.gain * mean; 3]
                        };
                    }
                }
                let k = e.model.virtual_stiffness;
                if k > 0.0 {
                    e.x_line.push(st.x.0[i]);
                    for (uq, x) in u.iter_mut().zip(e.x_line.get_frac_halves(n as f64 + phi)) {
                        *uq -= k * x;
                    }
                }
                for q in 0..3 {
                    cmd[q] = ext_d + u[q];
                }
            } else if n > 0 && e.gain > 0.0 {
                // u(t) = -gain a_m(t - tau): the measured z'' at boundaries j - n and j - n + 1, lerp'd.
                let (a0, a1) = if e.model.filtered() {
                    e.acc_line.push(st.af.0[i]);
                    (e.acc_line.get(n), Some(e.acc_line.get(n - 1)))
                } else {
                    (e.acc_line.get(n - 1), if n >= 2 { Some(e.acc_line.get(n - 2)) } else { None })
                };
                a0s[i] = a0;
                cmd0[i] = ext_d - e.gain * a0;
                if let Some(a1) = a1 {
                    cmd = controller::delayed_law_commands(ext_d, e.gain, a0, a1);
                }
            }
            if !e.model.wen_map && n > 0 && e.model.virtual_stiffness > 0.0 {
                // The virtual spring -k x(t - tau), through the same delay.
                let k = e.model.virtual_stiffness;
                e.x_line.push(st.x.0[i]);
                let (x0, x1) = (e.x_line.get(n), e.x_line.get(n - 1));
                let terms = [k * x0, k * 0.5 * (x0 + x1), k * x1];
                cmd0[i] -= terms[0];
                for (c, t) in cmd.iter_mut().zip(terms) {
                    *c -= t;
                }
                spring_terms[i] = terms;
            }
            for k in 0..3 {
                d.ground_accel[k].0[i] = ga[k];
                d.command[k].0[i] = cmd[k];
            }
        }
        if self.any_now {
            // One step of delay: z''(t_j) is needed before this step, so evaluate it now.
            let mut d0 = DriveLanes::default();
            d0.set_instant(&self.model, Lanes::splat(0.0), Lanes::splat(0.0));
            let now = physics::outputs_lanes(&self.model, st, d.ground_accel[0], Lanes(cmd0), &d0).abs_accel;
            for i in 0..L {
                if self.needs_now[i] {
                    let e = &mut *eps[i];
                    let ext_d = e.ext_line.get(e.n_delay);
                    let (a0, a1) = (a0s[i], now.0[i]);
                    e.acc_line.push(a1);
                    let c = controller::delayed_law_commands(ext_d, e.gain, a0, a1);
                    for k in 0..3 {
                        d.command[k].0[i] = c[k] - spring_terms[i][k];
                    }
                }
            }
        }
    }

    /// Take the physics step (RK4, or the exact map's coarse step) and sample the lanes that keep it.
    #[inline(always)]
    fn take_step(&mut self, eps: &mut [&mut Episode], wen_map: bool, dt: f64) {
        self.start = self.st;
        let start = &self.start;
        let (out, mean_accel, near) = if wen_map {
            physics::substep_wen_lanes(&self.model, &mut self.st, &self.d, dt, eps[0].model.reversal_substeps, eps[0].model.contact_substeps)
        } else {
            let out = physics::substep_lanes(&self.model, &mut self.st, &self.d, dt);
            (out, out.abs_accel, [0; L])
        };
        for i in 0..L {
            if near[i] == 0 {
                let e = &mut *eps[i];
                let j = e.substep;
                self.cost[i] += e.sample(j, 1.0, start.x.0[i], start.v.0[i], out.abs_accel.0[i], out.accel_measured.0[i], out.control_force.0[i], out.saturated[i]);
            }
        }
        (self.accel_start, self.mean_accel, self.near) = (out.abs_accel, mean_accel, near);
    }

    /// After the physics step (and its retakes): the delayed law's line, the step count.
    #[inline(always)]
    fn end_substep(&mut self, eps: &mut [&mut Episode], wen_map: bool) {
        for i in 0..L {
            let e = &mut *eps[i];
            // The delayed law's line: the acceleration at the step's start (RK4 on eq. (3)) or the
            // step's mean (the exact map's coarse steps; see above); a filtered measurement is pushed
            // as a state before the step. Without a gain nothing reads the line.
            if !self.needs_now[i] && !e.model.filtered() && e.gain > 0.0 {
                e.acc_line.push(if wen_map { self.mean_accel.0[i] } else { self.accel_start.0[i] });
                if wen_map {
                    e.acc_points.push(self.accel_start.0[i]);
                }
            }
            e.substep += 1;
        }
    }

    /// The control step's end: states back into the episodes, flags, sensors. The outputs the
    /// sensors read are evaluated on the lanes, under the group's undelayed law (set from each
    /// row's [`Episode::instant_law`]), as [`Episode::read_sensors`] evaluates them on one.
    #[inline(always)]
    fn finish(&self, eps: &mut [&mut Episode]) -> [StepResult; L] {
        let mut ag = [0.0; L];
        let mut cmd = [0.0; L];
        for i in 0..L {
            let e = &mut *eps[i];
            e.left_cmd = self.d.command[2].0[i];
            (ag[i], cmd[i]) = e.outputs_now();
        }
        let now = physics::outputs_lanes(&self.model, &self.st, Lanes(ag), Lanes(cmd), &self.d);
        std::array::from_fn(|i| {
            let e = &mut *eps[i];
            e.state = self.st.lane(i);
            e.finish_step(&self.before[i], &self.acc_before[i], self.cost[i], physics::Outputs::lane(&now, i), ag[i])
        })
    }
}

/// Retake the current physics step of every lane of `groups` that asked for it, `R` lanes at a time:
/// lanes to retake as the same number of substeps share a retake, the count of the first lane left
/// first, each count's lanes in the order of the rows (the last two to `R - 1` on `R` lanes, the
/// rest idle; a last one alone). Each width is one call of [`retake_lanes`], so that its code is
/// inlined once.
#[inline(always)]
fn retake_near<const L: usize, const G: usize, const R: usize>(eps: &mut [&mut Episode], groups: &mut [Group<L>; G], dt: f64) {
    let mut left: [Retakes<L>; G] = std::array::from_fn(|g| groups[g].near);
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
    let mut mean = picks.map(|(g, i)| groups[g].mean_accel.0[i]);
    let fine = retake(eps, rows, take, &model, &start, &d, n, dt, &mut cost, &mut mean);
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

/// Retake one physics step of the lanes of `take` as `n` substeps (the exact Wen map's steps that
/// reversed or crossed the notch; see [`physics::substep_wen_lanes`]): the drive at their fractions
/// of the step (the record; the command, on the parabola through its start, middle and end values),
/// each substep sampled with its share of the step (which also catches the peaks at the cusps). Lane `k` is episode `rows[k]` of `eps`; its cost
/// and its step's mean acceleration accumulate into `cost[k]` and `mean[k]`. Returns the lanes'
/// states after the step.
#[inline(always)]
#[allow(clippy::too_many_arguments)] // one step's inputs and outputs, lane-wise
#[allow(clippy::needless_range_loop)] // lane k of every per-lane array
fn retake<const K: usize>(eps: &mut [&mut Episode], rows: [usize; K], take: [bool; K], model: &ModelLanes<K>, start: &StateLanes<K>, d: &DriveLanes<K>, n: usize, dt: f64, cost: &mut [f64], mean: &mut [f64]) -> StateLanes<K> {
    let w = 1.0 / n as f64;
    let mut fine = *start;
    let mut di = *d;
    di.ground_accel[2] = d.ground_accel[0];
    for q in 0..n {
        let f = [q as f64 * w, (q as f64 + 0.5) * w, (q + 1) as f64 * w];
        // The command on the parabola through the step's start, middle and end values (a line
        // where the middle is the ends' mean): its mean over the step is RK4's. Its weights at the
        // substep's fractions are the same for every lane.
        for s in 0..3 {
            let t = f[s];
            let (w0, wm, w1) = ((1.0 - t) * (1.0 - 2.0 * t), 4.0 * t * (1.0 - t), t * (2.0 * t - 1.0));
            di.command[s] = d.command[0] * Lanes::splat(w0) + d.command[1] * Lanes::splat(wm) + d.command[2] * Lanes::splat(w1);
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
                mean[k] = if q == 0 { w * m.0[k] } else { mean[k] + w * m.0[k] };
                let e = &mut *eps[rows[k]];
                let j = e.substep;
                cost[k] += w * e.sample(j, w, x.0[k], v.0[k], o.abs_accel.0[k], o.accel_measured.0[k], o.control_force.0[k], o.saturated[k]);
            }
        }
    }
    fine
}
