//! One group of L episodes through a control period's physics steps (the lock-step loop drives
//! it): the lanes gathered, each step's drive (the record, the delayed command and law), the step
//! taken and sampled, and the states and sensors put back.

use crate::actuator::DelayLine;
use crate::controller;
use crate::episode::{Episode, StepResult};
use crate::lanes::Lanes;
use crate::metrics::Accum;
use crate::physics::{self, DriveLanes, ModelLanes, Retakes, State, StateLanes};

/// The smallest change of the command, as a fraction of the force limit, taken for a jump.
const JUMP_TOLERANCE: f64 = 1.0e-9;

/// One group of L episodes through a control step: what its lanes carry from one physics step to
/// the next (the lock-step loop drives it, a physics step at a time).
pub(crate) struct Group<const L: usize> {
    pub(crate) model: ModelLanes<L>,
    pub(crate) st: StateLanes<L>,
    /// The state at the start of the current physics step (where a retake starts from).
    pub(crate) start: StateLanes<L>,
    pub(crate) d: DriveLanes<L>,
    /// The external command, N.
    pub(crate) ext: [f64; L],
    pub(crate) before: [State; L],
    pub(crate) acc_before: [Accum; L],
    /// Lanes whose delayed law needs z'' at the step's start before the step (see [`Group::begin`]).
    pub(crate) needs_now: [bool; L],
    pub(crate) any_now: bool,
    pub(crate) cost: [f64; L],
    /// The table acceleration at the start of the current physics step.
    pub(crate) ag_start: [f64; L],
    /// The current physics step's z'' at its start, and its mean (the exact map's coarse steps).
    pub(crate) accel_start: Lanes<L>,
    pub(crate) mean_accel: Lanes<L>,
    /// Per lane, the substeps the current physics step is to be retaken as (0: kept).
    pub(crate) near: Retakes<L>,
    /// The command at the end of the current step and of the one before, and whether the current
    /// step's command starts elsewhere than the one before ended: a held command's change passing a
    /// bare delay is a jump in z'' (see [`crate::metrics::Accum::before_jump`]).
    pub(crate) cmd_end: [f64; L],
    pub(crate) cmd_before: [f64; L],
    pub(crate) jump: [bool; L],
    /// Per lane, where the current step's held command changes (the exact map; see [`Split`]).
    pub(crate) split: [Option<Split>; L],
}

/// A physics step within which the delayed held command changes (a delay that ends between step
/// boundaries, under the exact map): from `old` to `new` at fraction `at` of the step. The coarse
/// step drives it with their mean over the step (`mean`, exact in impulse); it is retaken in two
/// parts, so that the jump of z'' falls on a sample and its values on either side are sampled
/// (with the mean alone the peaks at such jumps were 0.4 % low at every step from 0.5 ms down).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Split {
    pub(crate) at: f64,
    pub(crate) old: f64,
    pub(crate) new: f64,
    pub(crate) mean: f64,
}

// `step_groups` leaves its groups in `MaybeUninit` slots, which never drop what they hold.
const _: () = assert!(!std::mem::needs_drop::<Group<1>>(), "a Group must not need dropping");

#[allow(clippy::needless_range_loop)] // lane i of every per-lane array
impl<const L: usize> Group<L> {
    /// Take the actions (rows `eps`, `eps.len() == L`) and gather the lanes.
    #[inline(always)]
    pub(crate) fn begin(eps: &mut [&mut Episode], actions: &[f64]) -> Group<L> {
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
            cmd_end: std::array::from_fn(|i| eps[i].left_cmd),
            cmd_before: [0.0; L],
            jump: [false; L],
            split: [None; L],
        }
    }

    /// The drive of the coming physics step: the record, the delayed command and the delayed law.
    #[inline(always)]
    pub(crate) fn drive(&mut self, eps: &mut [&mut Episode]) {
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
            // step mean (exact in impulse) mixes two steps. Under the exact map a step whose held
            // command changes there is retaken in two parts, split where it changes (see `split`).
            let (new, old) = (e.ext_line.get(n), if phi == 0.0 { 0.0 } else { e.ext_line.get(n + 1) });
            let ext_d = if phi == 0.0 || new == old { new } else { (1.0 - phi) * new + phi * old };
            self.split[i] = if e.model.wen_map && phi != 0.0 && new != old { Some(Split { at: phi, old, new, mean: ext_d }) } else { None };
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
                        debug_assert!(e.keeps_points());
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
        for i in 0..L {
            // A split step's command starts at its old value and ends at its new one.
            let (c0, c2) = match self.split[i] {
                Some(sp) => (sp.old + (d.command[0].0[i] - sp.mean), sp.new + (d.command[2].0[i] - sp.mean)),
                None => (d.command[0].0[i], d.command[2].0[i]),
            };
            // (Tolerant of the rounding of the sums above: a jump is a change of the held command.)
            self.jump[i] = eps[i].model.wen_map && (c0 - self.cmd_end[i]).abs() > JUMP_TOLERANCE * eps[i].model.force_limit;
            self.cmd_before[i] = self.cmd_end[i];
            self.cmd_end[i] = c2;
        }
    }

    /// Take the physics step (RK4, or the exact map's coarse step) and sample the lanes that keep it.
    #[inline(always)]
    pub(crate) fn take_step(&mut self, eps: &mut [&mut Episode], wen_map: bool, dt: f64) {
        self.start = self.st;
        let start = &self.start;
        if wen_map && self.jump.iter().any(|j| *j) {
            // The exact map's peaks are interpolated between samples; where the command jumps, z''
            // does, and its value just before the jump (the last step's command at this step's start)
            // is a sample of the segment that ends there, which may hold the peak.
            let left = physics::outputs_lanes(&self.model, start, self.d.ground_accel[0], Lanes(self.cmd_before), &self.d);
            for i in 0..L {
                if self.jump[i] {
                    eps[i].acc.before_jump(left.abs_accel.0[i], left.accel_measured.0[i], left.saturated[i]);
                }
            }
        }
        let (out, mean_accel, near) = if wen_map {
            physics::substep_wen_lanes(&self.model, &mut self.st, &self.d, dt, eps[0].model.reversal_substeps, eps[0].model.contact_substeps)
        } else {
            let out = physics::substep_lanes(&self.model, &mut self.st, &self.d, dt);
            (out, out.abs_accel, [0; L])
        };
        for i in 0..L {
            if near[i] == 0 && self.split[i].is_none() {
                let e = &mut *eps[i];
                let j = e.substep;
                self.cost[i] += e.sample(j, 1.0, start.x.0[i], start.v.0[i], out.abs_accel.0[i], out.accel_measured.0[i], out.control_force.0[i], out.force_measured.0[i], out.saturated[i], self.jump[i]);
            }
        }
        (self.accel_start, self.mean_accel, self.near) = (out.abs_accel, mean_accel, near);
    }

    /// After the physics step (and its retakes): the delayed law's line, the step count.
    #[inline(always)]
    pub(crate) fn end_substep(&mut self, eps: &mut [&mut Episode], wen_map: bool) {
        for i in 0..L {
            let e = &mut *eps[i];
            // The delayed law's line: the acceleration at the step's start (RK4 on eq. (3)) or the
            // step's mean (the exact map's coarse steps; see above); a filtered measurement is pushed
            // as a state before the step. Without a gain nothing reads the line.
            if !self.needs_now[i] && !e.model.filtered() && e.gain > 0.0 {
                e.acc_line.push(if wen_map { self.mean_accel.0[i] } else { self.accel_start.0[i] });
                if e.keeps_points() {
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
    pub(crate) fn finish(&self, eps: &mut [&mut Episode]) -> [StepResult; L] {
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
