//! The actuator and the sensors' dynamics, as the shake table had them.
//!
//! The chain from the controller's command to the force on the deck (each stage optional):
//!
//! ```text
//! command (+ virtual spring -k x) --[transport delay delay_s]--> demand --[limit]-->
//!   servo / force loop  sf'' + 2 zeta w sf' + w^2 sf = w^2 demand   (servo_freq_hz, servo_damping_ratio)
//!   --[limit]--> first-order lag  T f' = sf - f                       (actuator_lag_s)  --> force u
//!   --> load cells  lf'' + 2 zeta_b w_c lf' + w_c^2 lf = w_c^2 u      (load_cell_filter_hz; recorded, not fed back)
//! ```
//!
//! The servo loop is a valve and the oil column: the spool opens `s` (in N of the force error it
//! answers) at the rate `w_v (e - s)`, `e = demand - sf`, and the force follows the valve's flow,
//! `sf' = w_f q(s)`, with `w_v = 2 zeta w` and `w_f = w / (2 zeta)`: for a linear flow `q(s) = s`
//! this is the second-order loop above. A spool with an overlap `d` (`valve_overlap_n`) passes only
//! its leakage within it, `q(s) = r s` for `|s| <= d` and `s - (1 - r) d sgn(s)` beyond
//! (`r` = `valve_leak_ratio`): errors well within the overlap see a loop of frequency `w sqrt(r)`
//! and damping `zeta / sqrt(r)`, large ones the full `w` (their response is amplitude-dependent,
//! as a servo-valve's near null is). The state is the force and its rate `sr = w_f q(s)`, so
//! `s = q^-1(sr / w_f)` and `sr' = w_f q'(s) w_v (e - s)`.
//!
//! The transport delay is a [`DelayLine`] at physics-step resolution; the loop and the lag are states
//! integrated by the same RK4 substep as the deck (the physics module), so the lanes stay bit-identical
//! and the actuator's work `int u v` enters the energy balance. The accelerometers' low-pass filter
//! (second-order Butterworth, `accel_filter_hz`) is integrated there too.
//!
//! [`equivalent_delay_s`] is the delay a white-noise identification sees: the phase slope of the
//! command-to-force frequency response over 0.5-5 Hz, as the paper measured its 48 ms.

use crate::lanes::{Lanes, Mask};
use crate::params::BridgeParams;
use crate::model_lanes::{DriveLanes, ModelLanes, StateLanes};

/// The actuator's force on the deck and the rates of its states at one RK stage, L environments.
#[derive(Clone, Copy, Debug)]
pub struct ForceLanes<const L: usize> {
    /// Force on the deck, N.
    pub force: Lanes<L>,
    /// The demand, or the servo loop's output, reached or exceeded the limit.
    pub saturated: Mask<L>,
    /// d/dt of the servo loop's force and of its rate, N/s and N/s^2 (0 without the loop).
    pub servo_force_rate: Lanes<L>,
    pub servo_rate_rate: Lanes<L>,
    /// d/dt of the lag's force, N/s (0 without the lag).
    pub lag_rate: Lanes<L>,
}

/// A demand at or beyond the limit (a zero demand never saturates, even with a zero limit).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
fn saturates<const L: usize>(demand: Lanes<L>, lim: Lanes<L>) -> Mask<L> {
    let mut r = [false; L];
    for i in 0..L {
        // `&`, not `&&`: no branch, so the comparison vectorizes.
        r[i] = (demand.0[i] != 0.0) & (demand.0[i].abs() >= lim.0[i]);
    }
    r
}

/// Which parts of [`force_lanes`] any lane of a group needs: read once per physics step from its
/// model and drive, not at every RK stage (they hold for the whole step). Where every lane takes
/// the same path the other is skipped; each lane's select would pick the same value.
#[derive(Clone, Copy, Debug)]
pub struct ForceParts {
    /// No lane has an undelayed gain on the true acceleration.
    pub no_gain: bool,
    pub any_direct: bool,
    pub all_direct: bool,
    pub any_servoed: bool,
    pub any_lagged: bool,
    pub any_valved: bool,
}

impl ForceParts {
    #[inline(always)]
    pub fn of<const L: usize>(m: &ModelLanes<L>, d: &DriveLanes<L>) -> ForceParts {
        ForceParts {
            no_gain: d.instant_gain.0.iter().all(|g| *g == 0.0),
            any_direct: m.direct.iter().any(|l| *l),
            all_direct: m.direct.iter().all(|l| *l),
            any_servoed: m.servoed.iter().any(|l| *l),
            any_lagged: m.lagged.iter().any(|l| *l),
            any_valved: m.valved.iter().any(|l| *l),
        }
    }
}

/// The actuator at state `s` with the (delayed) command `cmd`, N, and every other force on the deck
/// `rest`, N: the limit, the servo loop, the lag, and an undelayed gain on the true acceleration
/// (`d.instant_gain`). Where the force is the command itself (no loop, no lag) that gain is an
/// algebraic loop, `u = clamp(cmd - gain (rest + u) / m)`, solved exactly (its unique root); where
/// the force is a state, the command only drives it.
///
/// `parts` says which of these any lane needs ([`ForceParts::of`] of the same `m` and `d`).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
pub fn force_lanes<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, cmd: Lanes<L>, rest: Lanes<L>, d: &DriveLanes<L>, parts: ForceParts) -> ForceLanes<L> {
    let lim = m.force_limit;
    let zero = Lanes::splat(0.0);
    let gain = d.instant_gain;
    let ForceParts { no_gain, any_direct, all_direct, any_servoed, any_lagged, any_valved } = parts;
    // Where every lane takes the same path the other is skipped (each lane's select would pick the
    // same value, so the result is identical either way).
    let (mut u, mut demand_c, mut saturated) = (zero, zero, [false; L]);
    if any_direct {
        let free = if no_gain { cmd } else { Lanes::select(gain.eq(zero), cmd, (m.mass * cmd - gain * rest) * d.inv_mass_plus_gain) };
        u = free.clamp_sym(lim);
        demand_c = u;
        saturated = saturates(free, lim);
    }
    if !all_direct {
        let u_state = Lanes::select(m.lagged, s.f, s.sf.clamp_sym(lim));
        let demand = if no_gain { cmd } else { cmd - gain * (rest + u_state) * m.inv_mass };
        // The demand, or the loop's output overshooting it, at the limit.
        let (sat_demand, sat_loop) = (saturates(demand, lim), saturates(s.sf, lim));
        let sat_state: Mask<L> = std::array::from_fn(|i| sat_demand[i] | (m.servoed[i] & sat_loop[i]));
        u = Lanes::select(m.direct, u, u_state);
        demand_c = Lanes::select(m.direct, demand_c, demand.clamp_sym(lim));
        for i in 0..L {
            if !m.direct[i] {
                saturated[i] = sat_state[i];
            }
        }
    }
    // Servo loop: sf'' + 2 zeta w sf' + w^2 sf = w^2 demand; then the lag on its (limited) output.
    let (dsf, mut dsr) = if any_servoed { (s.sr, m.servo_w2 * (demand_c - s.sf) - m.servo_2zw * s.sr) } else { (zero, zero) };
    if any_valved {
        dsr = Lanes::select(m.valved, valve_rate(m, s, demand_c), dsr);
    }
    let df = if any_lagged { m.inv_lag * (Lanes::select(m.servoed, s.sf.clamp_sym(lim), demand_c) - s.f) } else { zero };
    ForceLanes { force: u, saturated, servo_force_rate: dsf, servo_rate_rate: dsr, lag_rate: df }
}


/// The servo loop's `sr'` through an overlapped valve (see the module's notes): the spool's opening
/// `s` from the flow `sr / w_f`, the flow characteristic's slope there, and the spool's rate.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
fn valve_rate<const L: usize>(m: &ModelLanes<L>, s: &StateLanes<L>, demand: Lanes<L>) -> Lanes<L> {
    let mut r = [0.0; L];
    for i in 0..L {
        let (d, leak, wf) = (m.valve_overlap.0[i], m.valve_leak.0[i], m.valve_flow.0[i]);
        if wf == 0.0 {
            continue; // a lane without the valve: its select takes the linear loop's rate
        }
        let q = s.sr.0[i] / wf;
        let (spool, slope) = if q.abs() <= leak * d { (q / leak, leak) } else { (q + (1.0 - leak) * d * q.signum(), 1.0) };
        r[i] = wf * m.servo_2zw.0[i] * slope * (demand.0[i] - s.sf.0[i] - spool);
    }
    Lanes(r)
}

/// Band over which [`equivalent_delay_s`] fits the phase slope, Hz (the paper's white-noise test).
pub const IDENTIFICATION_BAND_HZ: (f64, f64) = (0.5, 5.0);

/// Phase of the command-to-force response at angular frequency `w` (rad/s), radians, continuous in
/// `w` (no wrapping): the zero-order hold of the control period (`-w T/2`), the transport delay, the
/// servo loop, the lag and the load cells' filter (the force is read where a test reads it). The
/// force limit is not active in a small-signal test; a valve's overlap is not in it either (this is
/// the linear loop: a test whose signals stay within the overlap sees a slower one, which
/// `experiments/paper/identify_actuator.py` measures).
pub fn phase_rad(p: &BridgeParams, w: f64) -> f64 {
    let mut phase = -w * (p.effective_delay_s() + 0.5 * p.control_dt_s);
    if p.servo_freq_hz > 0.0 {
        let wn = 2.0 * std::f64::consts::PI * p.servo_freq_hz;
        phase -= (2.0 * p.servo_damping_ratio * wn * w).atan2(wn * wn - w * w);
    }
    if p.actuator_lag_s > 0.0 {
        phase -= (w * p.actuator_lag_s).atan();
    }
    if p.load_cell_filter_hz > 0.0 {
        let wc = 2.0 * std::f64::consts::PI * p.load_cell_filter_hz;
        phase -= (2.0 * crate::params::BUTTERWORTH_DAMPING * wc * w).atan2(wc * wc - w * w);
    }
    phase
}

/// Gain of the command-to-force response at angular frequency `w` (rad/s): the hold's
/// `sinc(w T / 2)`, the servo loop's, the lag's and the load cells' filter's magnitudes (a delay has
/// unit gain).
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
    if p.load_cell_filter_hz > 0.0 {
        let wc = 2.0 * std::f64::consts::PI * p.load_cell_filter_hz;
        g *= wc * wc / ((wc * wc - w * w).powi(2) + (2.0 * crate::params::BUTTERWORTH_DAMPING * wc * w).powi(2)).sqrt();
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

    /// The value `lag` pushes ago, linear between the neighbouring pushes for a fractional `lag`
    /// (`0 <= lag`, `floor(lag) + 1 <= max_lag`; a whole `lag` returns [`DelayLine::get`] exactly).
    #[inline]
    pub fn get_frac(&self, lag: f64) -> f64 {
        let i = lag.floor();
        let t = lag - i;
        let a = self.get(i as usize);
        if t == 0.0 {
            a
        } else {
            a + t * (self.get(i as usize + 1) - a)
        }
    }

    /// [`DelayLine::get_frac`] at `lag`, `lag - 0.5` and `lag - 1` (`lag >= 1`), the same bits, each
    /// push read once: the three lie within three neighbouring pushes (`lag - 1` and `lag - 0.5` are
    /// exact for `lag >= 1`), so each is a blend of two of them.
    #[inline]
    pub fn get_frac_halves(&self, lag: f64) -> [f64; 3] {
        debug_assert!(lag >= 1.0);
        let lags = [lag, lag - 0.5, lag - 1.0];
        let i2 = lags[2].floor();
        // The pushes i2, i2 + 1 and (where a blend needs it) i2 + 2 ago.
        let first = i2 as usize;
        let (v0, v1) = (self.get(first), self.get(first + 1));
        let mut v2 = None;
        lags.map(|l| {
            let i = l.floor();
            let t = l - i;
            // floor(lag) = i2 + 1; floor(lag - 0.5) is i2 or i2 + 1.
            let (a, hi) = if i == i2 { (v0, false) } else { (v1, true) };
            if t == 0.0 {
                a
            } else {
                let b = if hi { *v2.get_or_insert_with(|| self.get(first + 2)) } else { v1 };
                a + t * (b - a)
            }
        })
    }

    /// Ask for the line's cache lines where it is short (at most 128 values, 16 cache lines; a hint, see
    /// [`crate::prefetch`]): a longer line is read a few slots per step, which the hint would not help.
    #[inline(always)]
    pub fn prefetch(&self) {
        if self.buf.len() <= 128 {
            crate::prefetch::lines(&self.buf);
        }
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
        assert_eq!(d.get_frac(1.0), 9.0);
        assert_eq!(d.get_frac(1.25), 8.75);
        // The three half-step lags, each push read once: the same bits as one by one, whole lags too.
        for lag in [1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 2.9] {
            assert_eq!(d.get_frac_halves(lag), [d.get_frac(lag), d.get_frac(lag - 0.5), d.get_frac(lag - 1.0)], "lag {lag}");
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
