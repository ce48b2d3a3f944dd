//! The actuator and the sensors' dynamics, as the shake table had them.
//!
//! The chain from the controller's command to the force on the deck (each stage optional):
//!
//! ```text
//! command (+ virtual spring -k x) --[transport delay delay_s]--> demand --[limit]-->
//!   servo / force loop  sf'' + 2 zeta w sf' + w^2 sf = w^2 demand   (servo_freq_hz, servo_damping_ratio)
//!   --[limit]--> first-order lag  T f' = sf - f                       (actuator_lag_s)  --> force u
//! ```
//!
//! The transport delay is a [`DelayLine`] at physics-step resolution; the loop and the lag are states
//! integrated by the same RK4 substep as the deck ([`crate::physics`]), so the lanes stay bit-identical
//! and the actuator's work `int u v` enters the energy balance. The accelerometers' low-pass filter
//! (second-order Butterworth, `accel_filter_hz`) is integrated there too.
//!
//! [`equivalent_delay_s`] is the delay a white-noise identification sees: the phase slope of the
//! command-to-force frequency response over 0.5-5 Hz, as the paper measured its 48 ms.

use crate::params::BridgeParams;

/// Damping ratio of a second-order Butterworth low-pass, 1/sqrt(2).
pub const BUTTERWORTH_DAMPING: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Band over which [`equivalent_delay_s`] fits the phase slope, Hz (the paper's white-noise test).
pub const IDENTIFICATION_BAND_HZ: (f64, f64) = (0.5, 5.0);

/// Coefficients `(w^2, 2 zeta w)` of a second-order system of natural frequency `freq_hz`; `(0, 0)`
/// for `freq_hz = 0` (the stage is off).
pub fn second_order(freq_hz: f64, zeta: f64) -> (f64, f64) {
    if freq_hz > 0.0 {
        let w = 2.0 * std::f64::consts::PI * freq_hz;
        (w * w, 2.0 * zeta * w)
    } else {
        (0.0, 0.0)
    }
}

/// Phase of the command-to-force response at angular frequency `w` (rad/s), radians, continuous in
/// `w` (no wrapping): the zero-order hold of the control period (`-w T/2`), the transport delay, the
/// servo loop and the lag. The force limit is not active in a small-signal test.
pub fn phase_rad(p: &BridgeParams, w: f64) -> f64 {
    let mut phase = -w * (p.effective_delay_s() + 0.5 * p.control_dt_s);
    if p.servo_freq_hz > 0.0 {
        let wn = 2.0 * std::f64::consts::PI * p.servo_freq_hz;
        phase -= (2.0 * p.servo_damping_ratio * wn * w).atan2(wn * wn - w * w);
    }
    if p.actuator_lag_s > 0.0 {
        phase -= (w * p.actuator_lag_s).atan();
    }
    phase
}

/// Gain of the command-to-force response at angular frequency `w` (rad/s): the hold's
/// `sinc(w T / 2)`, the servo loop's and the lag's magnitudes (a delay has unit gain).
pub fn gain(p: &BridgeParams, w: f64) -> f64 {
    let x = 0.5 * w * p.control_dt_s;
    let mut g = if x == 0.0 { 1.0 } else { x.sin() / x };
    if p.servo_freq_hz > 0.0 {
        let wn = 2.0 * std::f64::consts::PI * p.servo_freq_hz;
        g *= wn * wn / ((wn * wn - w * w).powi(2) + (2.0 * p.servo_damping_ratio * wn * w).powi(2)).sqrt();
    }
    if p.actuator_lag_s > 0.0 {
        g /= (1.0 + (w * p.actuator_lag_s).powi(2)).sqrt();
    }
    g.abs()
}

/// The equivalent delay of the actuator chain, s: minus the least-squares slope of the phase of the
/// command-to-force response against angular frequency over [`IDENTIFICATION_BAND_HZ`] (uniform in
/// frequency, with an intercept), including the zero-order hold of the control period. This is
/// what `experiments/paper/identify_actuator.py` estimates from white-noise commands through the
/// gymnasium API, and what the paper's "48 ms, measured in the white-noise tests" is taken to be.
pub fn equivalent_delay_s(p: &BridgeParams) -> f64 {
    let (lo, hi) = IDENTIFICATION_BAND_HZ;
    let n = 451;
    let (mut sw, mut sp, mut sww, mut swp) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let w = 2.0 * std::f64::consts::PI * (lo + (hi - lo) * i as f64 / (n - 1) as f64);
        let ph = phase_rad(p, w);
        sw += w;
        sp += ph;
        sww += w * w;
        swp += w * ph;
    }
    let nf = n as f64;
    -(nf * swp - sw * sp) / (nf * sww - sw * sw)
}

/// Delay line holding the last `len` pushed values (zeros before anything was pushed).
/// Allocates once, at construction.
#[derive(Clone, Debug)]
pub struct DelayLine {
    buf: Vec<f64>,
    head: usize,
}

impl DelayLine {
    /// A line that can return values pushed up to `max_lag` pushes ago.
    pub fn new(max_lag: usize) -> DelayLine {
        DelayLine { buf: vec![0.0; max_lag + 1], head: 0 }
    }

    /// Append the newest value, dropping the oldest.
    #[inline]
    pub fn push(&mut self, v: f64) {
        self.head += 1;
        if self.head == self.buf.len() {
            self.head = 0;
        }
        self.buf[self.head] = v;
    }

    /// The value pushed `lag` pushes ago (0 = the newest). `lag` must be <= `max_lag`.
    #[inline]
    pub fn get(&self, lag: usize) -> f64 {
        debug_assert!(lag < self.buf.len());
        let i = if lag <= self.head { self.head - lag } else { self.head + self.buf.len() - lag };
        self.buf[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delays_exactly() {
        let mut d = DelayLine::new(3);
        assert_eq!(d.get(3), 0.0);
        for i in 1..=10 {
            d.push(i as f64);
            assert_eq!(d.get(0), i as f64);
            assert_eq!(d.get(3), if i > 3 { (i - 3) as f64 } else { 0.0 });
        }
        let mut z = DelayLine::new(0);
        z.push(5.0);
        assert_eq!(z.get(0), 5.0);
    }

    #[test]
    fn equivalent_delay_of_known_chains() {
        let pure = BridgeParams::pure_delay();
        // A pure delay and the hold: their phase is exactly linear.
        assert!((equivalent_delay_s(&pure) - (0.048 + 0.005)).abs() < 1e-12);
        // A lag T adds ~T at low frequency (atan(wT) ~ wT).
        let lag = BridgeParams { actuator_lag_s: 0.01, ..pure.clone() };
        let d = equivalent_delay_s(&lag) - equivalent_delay_s(&pure);
        assert!(d > 0.009 && d < 0.0101, "{d}");
        // A second-order loop adds about 2 zeta / w_n.
        let servo = BridgeParams { servo_freq_hz: 30.0, servo_damping_ratio: 0.7, ..pure.clone() };
        let d = equivalent_delay_s(&servo) - equivalent_delay_s(&pure);
        let expect = 2.0 * 0.7 / (2.0 * std::f64::consts::PI * 30.0);
        assert!((d / expect - 1.0).abs() < 0.02, "{d} vs {expect}");
        // Gains: 1 at DC; at the loop's natural frequency 1 / (2 zeta) times the hold's sinc.
        assert_eq!(gain(&servo, 0.0), 1.0);
        let wn = 2.0 * std::f64::consts::PI * 30.0;
        let sinc = (0.5 * wn * 0.01).sin() / (0.5 * wn * 0.01);
        assert!((gain(&servo, wn) - sinc / 1.4).abs() < 1e-12);
    }
}
