//! The reward: minus the paper-style instantaneous cost at every physics step, and the optional terms
//! that pay the rises of the episode's peaks (see [`RewardWeights`]).

use crate::config::RewardWeights;
use crate::metrics::Accum;
use crate::units::G;

/// The instantaneous cost at one physics step: `w_accel (z''/g)^2 + w_disp (x/stroke)^2 +
/// w_force (u/W)^2` plus the optional high-order acceleration term. `effort` is the control force
/// (the actuator's force beyond the ideal recentering spring), N.
#[inline(always)]
pub(crate) fn instant_cost(w: &RewardWeights, accel: f64, x: f64, effort: f64, stroke_m: f64, weight_n: f64) -> f64 {
    let an = accel / G;
    let xn = x / stroke_m;
    let un = effort / weight_n;
    let high = if w.accel_high > 0.0 { w.accel_high * (an.abs() / w.accel_high_ref_g).powf(w.accel_high_power) } else { 0.0 };
    w.accel * an * an + w.disp * xn * xn + w.force * un * un + high
}

/// The cost of the rises of the episode's peak acceleration and displacement since they were last
/// paid, and mark them paid (the rises sum to the peaks: the return then holds the peaks themselves).
pub(crate) fn pay_peak_rises(w: &RewardWeights, a: &mut Accum, stroke_m: f64) -> f64 {
    let cost = w.peak_accel * (a.peak_accel - a.paid_peak_accel) / G + w.peak_disp * (a.peak_disp - a.paid_peak_disp) / stroke_m;
    a.paid_peak_accel = a.peak_accel;
    a.paid_peak_disp = a.peak_disp;
    cost
}
