//! The equations of motion and the one substep function everything else calls.
//!
//! Relative coordinates: `x = z - x0` (deck relative to table), `v = x'`. With `z'' = x'' + x0''`,
//! equation (1) of the paper becomes
//!
//! ```text
//! m z'' = -c v - k x - mu(v) N y - W sin(theta) + u,      N = W cos(theta)
//! mu(v) = fmax - df exp(-a |v|)                            (15)
//! Y y'  = v - gamma |v| y |y| - beta v y^2                 (3)
//! x''   = z'' - x0''
//! ```
//!
//! and the actuator and sensor states of [`crate::actuator`] (servo loop, lag, accelerometer filters).
//! The state also carries the work integrals (input, friction, damping, control), integrated by the same
//! RK4 stages as the motion, so the energy balance checks the integrator itself.

use crate::actuator;
use crate::lanes::{Lanes, Mask};
use crate::wen;

pub use crate::model::{contact_substeps, reversal_substeps, Energy, Model, Outputs, State, NOTCH_SPAN, NOTCH_WIDTHS, REVERSAL_SUBSTEP_S, CONTACT_SUBSTEP_S};
pub use crate::model_lanes::{DriveLanes, ModelLanes, OutputsLanes, StateLanes};

/// The lanes whose deck at `x` is in the restraint's contact (beyond the stroke, with a stop).
#[inline(always)]
pub fn touching<const L: usize>(m: &ModelLanes<L>, x: Lanes<L>) -> Mask<L> {
    std::array::from_fn(|i| m.stopped[i] & (x.0[i].abs() > m.stroke.0[i]))
}

/// The restraint's force added to `rest` in the lanes of `engaged`, and the power its damping
/// dissipates. Hunt-Crossley on the penetration `p = |x| - stroke` ([`Model::stop_penetration`]):
/// `k p (1 + beta p')` towards the centre, never pulling (at most the spring's force is taken
/// back while the deck leaves), so the force is continuous at first touch and the step resolves the
/// contact to the order of a kink, not a jump. Out of line: contacts are rare, and the hot stages
/// stay as small as they were without a stop.
#[cold]
#[inline(never)]
fn stop_force<const L: usize>(m: &ModelLanes<L>, x: Lanes<L>, v: Lanes<L>, engaged: Mask<L>, rest: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
    let zero = Lanes::splat(0.0);
    let pen = x - x.clamp_sym(m.stroke);
    let positive = x.gt(zero);
    // The penetration's rate and the restoring force's magnitude, then the force on the deck.
    let rate = Lanes::select(positive, v, -v);
    let push = (m.stop_stiffness * pen.abs() * (Lanes::splat(1.0) + m.stop_beta * rate)).max(zero);
    let force = Lanes::select(positive, -push, push);
    // What the damping does beyond the spring's -k p; the deck's power into it, dissipated.
    let damping = force + m.stop_stiffness * pen;
    (Lanes::select(engaged, rest + force, rest), Lanes::select(engaged, -(damping * v), zero))
}

/// Coefficient of friction, equation (15). For `a|v| > 40` the term `df exp(-a|v|)` is below half an
/// ulp of `fmax` (as `df <= fmax`), so `fmax` is the exactly rounded value.
#[inline(always)]
pub fn mu<const L: usize>(m: &ModelLanes<L>, v: Lanes<L>) -> Lanes<L> {
    let x = m.rate * v.abs();
    let fast = x.gt(Lanes::splat(40.0));
    if fast.iter().all(|f| *f) {
        return m.fmax; // what the select below picks in every lane
    }
    let slow = m.fmax - m.df * (-x).exp_nonpositive();
    Lanes::select(fast, m.fmax, slow)
}

/// Which optional terms of [`rates`] any lane of a group needs, read once per physics step from its
/// model and drive (they hold for the whole step), not at every RK stage. Where every lane takes
/// the same path the other is skipped: each lane's select would pick the same value, so the result
/// is identical either way.
#[derive(Clone, Copy, Debug)]
struct Parts {
    instant_spring: bool,
    measured_gain: bool,
    filtered: bool,
    load_cell_filtered: bool,
    /// A lane has a displacement restraint.
    stopped: bool,
    force: actuator::ForceParts,
}

impl Parts {
    #[inline(always)]
    fn of<const L: usize>(m: &ModelLanes<L>, d: &DriveLanes<L>) -> Parts {
        Parts {
            instant_spring: d.instant_spring.0.iter().any(|k| *k != 0.0),
            measured_gain: d.measured_gain.0.iter().any(|g| *g != 0.0),
            filtered: m.filtered.iter().any(|l| *l),
            load_cell_filtered: m.load_cell_filtered.iter().any(|l| *l),
            stopped: m.stopped.iter().any(|l| *l),
            force: actuator::ForceParts::of(m, d),
        }
    }
}

/// State derivative and instantaneous outputs at state `s` with table acceleration `ag` and command
/// `cmd` (N), under the undelayed law of `d`; `parts` is [`Parts::of`] the same `m` and `d`.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
#[allow(clippy::too_many_arguments)] // one stage's inputs, lane-wise
fn rates<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, ag: Lanes<L>, cmd: Lanes<L>, d: &DriveLanes<L>, parts: Parts) -> (StateLanes<L>, OutputsLanes<L>) {
    let v = s.v;
    let y = s.y;
    let friction = mu(m, v) * m.normal_force * y;
    // Every force on the deck but the actuator's.
    let mut rest = -(m.damping * v) - m.stiffness * s.x - friction - m.incline_force;
    let zero = Lanes::splat(0.0);
    let mut stop_power = zero;
    if parts.stopped {
        // The displacement restraint: a spring and a dashpot on the penetration beyond the stroke.
        // Added only where a lane is in contact, so that motion within the stroke computes
        // exactly what it did without a stop.
        let engaged = touching(m, s.x);
        if engaged.iter().any(|e| *e) {
            (rest, stop_power) = stop_force(m, s.x, v, engaged, rest);
        }
    }
    let mut cmd = cmd;
    if parts.instant_spring {
        cmd = cmd - d.instant_spring * s.x;
    }
    if parts.measured_gain {
        cmd = cmd - d.measured_gain * s.af;
    }
    let f = actuator::force_lanes(m, s, cmd, rest, d, parts.force);
    let (u, saturated) = (f.force, f.saturated);
    let abs_accel = (rest + u) * m.inv_mass;
    // Accelerometers: second-order low-pass of the deck's and the table's absolute accelerations.
    let filtered = parts.filtered;
    let (daf, dar, dgf, dgr) = if filtered {
        (s.ar, m.filter_w2 * (abs_accel - s.af) - m.filter_2zw * s.ar, s.gr, m.filter_w2 * (ag - s.gf) - m.filter_2zw * s.gr)
    } else {
        (zero, zero, zero, zero)
    };
    let accel_measured = if filtered { Lanes::select(m.filtered, s.af, abs_accel) } else { abs_accel };
    // Load cells: a second-order low-pass of the force, outside the loop (what the force is recorded as).
    let (dlf, dlr, force_measured) = if parts.load_cell_filtered {
        (s.lr, m.load_cell_w2 * (u - s.lf) - m.load_cell_2zw * s.lr, Lanes::select(m.load_cell_filtered, s.lf, u))
    } else {
        (zero, zero, u)
    };
    let r = StateLanes {
        x: v,
        v: abs_accel - ag,
        y: m.inv_wen_y * (v - m.gamma * v.abs() * y * y.abs() - m.beta * v * y * y),
        f: f.lag_rate,
        sf: f.servo_force_rate,
        sr: f.servo_rate_rate,
        af: daf,
        ar: dar,
        gf: dgf,
        gr: dgr,
        lf: dlf,
        lr: dlr,
        e_in: -(m.mass * ag * v),
        e_fric: friction * v,
        e_damp: m.damping * v * v,
        e_ctrl: u * v,
        e_stop: stop_power,
    };
    (r, OutputsLanes { abs_accel, control_force: u, friction_force: friction, saturated, accel_measured, force_measured })
}

/// Outputs at `s` without advancing (a sensor reading).
#[inline(always)]
pub fn outputs_lanes<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, ag: Lanes<L>, cmd: Lanes<L>, d: &DriveLanes<L>) -> OutputsLanes<L> {
    rates(m, s, ag, cmd, d, Parts::of(m, d)).1
}

/// Advance `s` by one step `dt` with the classical fourth-order Runge-Kutta scheme.
///
/// Returns the outputs at the start of the step (the right limit at t), where samples are taken.
/// Allocation-free; this is the only place the equations of motion are integrated.
#[inline(always)]
pub fn substep_lanes<const L: usize>(m: &ModelLanes<L>, s: &mut StateLanes<L>, d: &DriveLanes<L>, dt: f64) -> OutputsLanes<L> {
    let half = Lanes::splat(0.5 * dt);
    let parts = Parts::of(m, d);
    let (k1, out) = rates(m, s, d.ground_accel[0], d.command[0], d, parts);
    let (k2, _) = rates(m, &s.advance(&k1, half), d.ground_accel[1], d.command[1], d, parts);
    let (k3, _) = rates(m, &s.advance(&k2, half), d.ground_accel[1], d.command[1], d, parts);
    let (k4, _) = rates(m, &s.advance(&k3, Lanes::splat(dt)), d.ground_accel[2], d.command[2], d, parts);
    let two = Lanes::splat(2.0);
    let sum = StateLanes::rk4_sum(&k1, &k2, &k3, &k4, two);
    *s = s.advance(&sum, Lanes::splat(dt / 6.0));
    out
}

/// An RK stage of the exact-map step from `s`: everything advanced by `h` times the rates `k`,
/// `y` mapped from `s.y` along the stage's displacement. A function, not a closure, so that it is
/// inlined into the caller's AVX2 code (a closure called five times was not, and ran without it).
#[inline(always)]
fn wen_stage<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, k: &StateLanes<L>, h: Lanes<L>) -> StateLanes<L> {
    let mut t = s.advance(k, h);
    t.y = wen::advance_lanes(s.y, t.x - s.x, m.inv_wen_y, m.beta, m.gamma, m.wen_k_load, m.wen_k_unload);
    t
}

/// Advance `s` by one step `dt` with `y` from its exact map along the displacement (`wen_map = 1`):
/// RK4 on everything else, with each stage's `y` mapped from the step's start along that stage's
/// displacement, and the step's end `y` along the step's. That removes eq. (3)'s stiffness, which
/// holds [`substep_lanes`] to `h < ~1.4 Y / |v|`; the motion's own time scales set the step.
///
/// The map is exact only along a monotone path, and `mu(v)` has a notch `1 / a` wide at `v = 0`, so
/// the step also says, per lane, whether its velocity (at the start, the stages or the end) changed
/// sign, or crossed the notch's steep part (speeds below [`Model::notch_speed`] spanning more than
/// [`Model::notch_span`]: sliding into or out of a reversal, not the slow creep of a stuck deck):
/// such a step is to be retaken in substeps ([`retake_substeps`]; at most `max_substeps`, the
/// step's [`Model::reversal_substeps`]), as is a step in the restraint's contact at its start or
/// end (in `contact_substeps`, the step's [`Model::contact_substeps`]). Returns the outputs at the start of the step, the step's
/// mean absolute acceleration (its impulse over `dt`) and, per lane, the substeps to retake the step
/// as (0: it is kept).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
pub fn substep_wen_lanes<const L: usize>(m: &ModelLanes<L>, s: &mut StateLanes<L>, d: &DriveLanes<L>, dt: f64, max_substeps: usize, contact_substeps: usize) -> (OutputsLanes<L>, Lanes<L>, Retakes<L>) {
    let half = Lanes::splat(0.5 * dt);
    let parts = Parts::of(m, d);
    let (k1, out) = rates(m, s, d.ground_accel[0], d.command[0], d, parts);
    let (k2, _) = rates(m, &wen_stage(m, s, &k1, half), d.ground_accel[1], d.command[1], d, parts);
    let (k3, _) = rates(m, &wen_stage(m, s, &k2, half), d.ground_accel[1], d.command[1], d, parts);
    let (k4, _) = rates(m, &wen_stage(m, s, &k3, Lanes::splat(dt)), d.ground_accel[2], d.command[2], d, parts);
    let two = Lanes::splat(2.0);
    let sum = StateLanes::rk4_sum(&k1, &k2, &k3, &k4, two);
    let (v_start, x_start) = (s.v, s.x);
    let next = wen_stage(m, s, &sum, Lanes::splat(dt / 6.0));
    *s = next;
    // The step's mean z'': RK4's weighted mean of the stages' x'' plus Simpson's mean of the table's
    // (the same weights), i.e. the change of the absolute velocity over the step divided by dt.
    let sixth = Lanes::splat(1.0 / 6.0);
    let mean_accel = sum.v * sixth + (d.ground_accel[0] + Lanes::splat(4.0) * d.ground_accel[1] + d.ground_accel[2]) * sixth;
    // k2.x, k3.x, k4.x are the stages' velocities: their range and slowest speed, on whole registers.
    let vs = [k2.x, k3.x, k4.x, s.v];
    let (lo, hi, slow) = vs.iter().fold((v_start, v_start, v_start.abs()), |(lo, hi, slow), &v| (lo.min(v), hi.max(v), slow.min(v.abs())));
    let zero = Lanes::splat(0.0);
    let (neg, pos) = (zero.gt(lo), hi.gt(zero));
    let (in_notch, spans) = (m.notch_speed.gt(slow), (hi - lo).gt(m.notch_span));
    // A step in the restraint's contact at its start or end is retaken in finer substeps: the
    // contact rings at 21 Hz, and its force has a kink where it begins and ends. Contacts last tens
    // of milliseconds, so this costs nothing on the whole.
    let (touch_start, touch_end) = (touching(m, x_start), touching(m, s.x));
    let retakes = std::array::from_fn(|i| {
        if touch_start[i] | touch_end[i] {
            contact_substeps
        } else if neg[i] & pos[i] {
            max_substeps
        } else if in_notch[i] & spans[i] {
            retake_substeps(hi.0[i] - lo.0[i], m.notch_span.0[i], max_substeps)
        } else {
            0
        }
    });
    (out, mean_accel, retakes)
}

/// Per lane, the substeps a physics step is to be retaken as; 0: the step is kept.
pub type Retakes<const L: usize> = [usize; L];

/// The substeps a step that crossed the notch's steep part (its speeds spanning `span` > `notch_span`,
/// without a reversal) is retaken as: enough that each spans about `notch_span`, as a kept step may
/// (and is shorter, so no less accurate), at least 2 and at most `max_substeps` (a reversal's).
/// Most such steps span less than twice `notch_span` (the creep of a stuck deck: counted at 2 ms,
/// 0.4 g, passive, 75-96 % of them over 11 records; docs/MODEL.md), so they take half a reversal's
/// 4 substeps.
#[inline(always)]
pub fn retake_substeps(span: f64, notch_span: f64, max_substeps: usize) -> usize {
    let n = (span / notch_span).ceil();
    if n <= 2.0 {
        max_substeps.min(2)
    } else if n < max_substeps as f64 {
        n as usize
    } else {
        max_substeps
    }
}

// ---- One environment ------------------------------------------------------------------------------

impl Outputs {
    /// Lane `i` of `o`.
    #[inline(always)]
    pub fn lane<const L: usize>(o: &OutputsLanes<L>, i: usize) -> Outputs {
        Outputs {
            abs_accel: o.abs_accel.0[i],
            control_force: o.control_force.0[i],
            friction_force: o.friction_force.0[i],
            saturated: o.saturated[i],
            accel_measured: o.accel_measured.0[i],
            force_measured: o.force_measured.0[i],
        }
    }
}

/// Outputs at state `s` under `ag`, `cmd` and an undelayed law (`gain` on the acceleration, kg;
/// virtual `spring`, N/m) without advancing (a sensor reading).
pub fn outputs(m: &Model, s: &State, ag: f64, cmd: f64, gain: f64, spring: f64) -> Outputs {
    let ml = ModelLanes::gather([m]);
    let mut d = DriveLanes::default();
    d.set_instant(&ml, Lanes([gain]), Lanes([spring]));
    Outputs::lane(&outputs_lanes(&ml, &StateLanes::gather([s]), Lanes([ag]), Lanes([cmd]), &d), 0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notch_retakes_split_the_span_into_kept_steps_spans() {
        let w = 1.0e-3;
        // At least 2; as many as bring each substep's span to the kept steps' at most; then a
        // reversal's.
        assert_eq!(retake_substeps(1.0001 * w, w, 4), 2);
        assert_eq!(retake_substeps(2.0 * w, w, 4), 2);
        assert_eq!(retake_substeps(2.0001 * w, w, 4), 3);
        assert_eq!(retake_substeps(3.0 * w, w, 4), 3);
        assert_eq!(retake_substeps(3.5 * w, w, 4), 4);
        assert_eq!(retake_substeps(1.0e9 * w, w, 4), 4);
        assert_eq!(retake_substeps(f64::INFINITY, w, 20), 20);
        assert_eq!(retake_substeps(f64::NAN, w, 4), 4);
        // 1 ms steps: a reversal's 2.
        assert_eq!(retake_substeps(1.5 * w, w, 2), 2);
        assert_eq!(retake_substeps(7.0 * w, w, 2), 2);
        assert_eq!(reversal_substeps(2e-3), 4);
        assert_eq!(reversal_substeps(1e-3), 2);
    }
}
