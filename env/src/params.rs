//! Physical and numerical parameters of the bridge model (SI units throughout).
//!
//! [`BridgeParams`] is plain data: serde-serializable, with [`Default`] giving the shake-table bridge
//! of Nagarajaiah, Riley & Reinhorn (1993), and [`BridgeParams::validate`] returning an error that names
//! the offending field. The constants the hot loop derives from them are the model module's `Model`.

use serde::{Deserialize, Serialize};
use std::fmt;

use crate::units::{G, INCH, LBF};

/// Parameters of the sliding-isolated bridge, its actuator, sensors and the numerical scheme.
///
/// Every field is in SI units. Defaults reproduce the paper's test bridge; see `docs/MODEL.md` for the
/// calibration of `friction_rate_s_per_m` against the paper's Table 2.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeParams {
    /// Weight of the rigid deck, N (default: 22241.1 = 5000 lbf, the paper's 22.24 kN).
    pub weight_n: f64,
    /// Isolation period of the recentering spring alone, s (default: 2.0, i.e. omega = pi rad/s).
    pub period_s: f64,
    /// Viscous damping ratio of the isolation mode, dimensionless (default: 0.001).
    pub damping_ratio: f64,
    /// Coefficient of friction at high sliding velocity, dimensionless (default: 0.22; measured 0.17-0.22;
    /// the default is the best fit to the paper's Table 2, see docs/MODEL.md).
    pub fmax: f64,
    /// Difference between the high- and low-velocity coefficients of friction, dimensionless
    /// (default: 0.16; measured 0.16-0.19; Table 2 barely depends on it). Must not exceed `fmax`.
    pub df: f64,
    /// Rate `a` in `mu = fmax - df exp(-a |v|)`, s/m (default: 236.22 = 6 s/in; see docs/MODEL.md).
    pub friction_rate_s_per_m: f64,
    /// Wen yield displacement `Y` of the Teflon interface before sliding, m (default: 0.000254 = 0.01 in).
    pub wen_y_m: f64,
    /// Wen shape parameter gamma, dimensionless (default: 0.9).
    pub wen_gamma: f64,
    /// Wen shape parameter beta, dimensionless (default: 0.1).
    pub wen_beta: f64,
    /// Bearing inclination in the testing direction, degrees (default: -0.55). Positive: gravity pulls
    /// the deck towards negative relative displacement with a force `W sin(theta)`. The paper gives
    /// 0.55 deg without a direction; the sign that fits Table 2 with the PEER Pacoima record is the default.
    pub incline_deg: f64,
    /// Actuator force limit, N (default: 24465.2 = 5500 lbf, the paper's 24.46 kN).
    pub force_limit_n: f64,
    /// Transport (pure) delay between the controller's command and the actuator's force loop, s
    /// (default: 0.0005, the `table` preset; see docs/MODEL.md). Rounded to the nearest multiple of
    /// `physics_dt_s`. The paper's 48 ms is the *equivalent* delay of the whole chain (this delay, the
    /// servo loop, the lag and the computer's zero-order hold), as a white-noise test identifies it:
    /// see `equivalent_delay_s` in the actuator module.
    pub delay_s: f64,
    /// Natural frequency of the second-order servo / force loop that follows the transport delay, Hz
    /// (default: 100, the `table` preset). 0 disables the loop: the force is then the delayed
    /// command itself (the harder "pure delay" variant).
    pub servo_freq_hz: f64,
    /// Damping ratio of the servo / force loop, dimensionless (default: 0.7, the `table` preset).
    pub servo_damping_ratio: f64,
    /// Time constant of an optional first-order actuator lag after the servo loop, s (default: 0.0 = no lag).
    pub actuator_lag_s: f64,
    /// Half-width of the servo-valve spool's overlap, expressed as the force error that opens the
    /// spool that far, N (default: 0 = a linear loop). Within it the valve passes only its leakage
    /// flow (`valve_leak_ratio` of the full flow gain), so the force loop answers small errors slowly
    /// and large ones at the full speed `servo_freq_hz` sets (the actuator module's valve). Needs the
    /// servo loop.
    pub valve_overlap_n: f64,
    /// Flow gain of the valve within its overlap relative to the full gain, in (0, 1] (default: 1 =
    /// no overlap effect). Small signals then see a loop of natural frequency
    /// `servo_freq_hz sqrt(ratio)` and damping `servo_damping_ratio / sqrt(ratio)`.
    pub valve_leak_ratio: f64,
    /// Cut-off of the load cells' low-pass filter (second-order Butterworth) on the *recorded*
    /// force, Hz (default: 6.007, the `table` preset; 0 = none). The force loop closes on the Delta-p cell, not on the load
    /// cells, so this filter is outside the loop: it changes what the observation's force channel,
    /// the metrics' `peak_force_measured` and a white-noise identification read, not the force on
    /// the deck.
    pub load_cell_filter_hz: f64,
    /// 1: the recentering spring is virtual, as on the shake table ("implemented through the
    /// actuator"): its force `-k x` is added to the command, passes through the same delay and
    /// dynamics and counts against the force limit. 0: a physical spring acts on the deck directly
    /// (default: 1, as on the table).
    pub spring_through_actuator: f64,
    /// Cut-off of the accelerometers' low-pass filter (second-order Butterworth) on the *measured*
    /// deck and table accelerations, Hz (default: 0: a filter low enough to change the
    /// measured peak destabilizes the loop; 0 = no filter).
    /// The observation and the in-loop law read the filtered signals; the benchmark's peak is the raw one.
    pub accel_filter_hz: f64,
    /// Integration step of the physics, s (default: 0.00025, what the `table` preset's 100 Hz force
    /// loop needs; 0.0005 is the largest step at which the exact Wen map holds every cell of the
    /// accuracy table within 0.1 % with the slower presets: `experiments/benchmarks/bench_accuracy.py`).
    /// With `wen_map = 0` RK4's stiff Wen equation needs 0.0001.
    pub physics_dt_s: f64,
    /// How the Wen variable `y` is advanced. 0: eq. (3) is integrated by RK4 with the rest, which its
    /// stiffness holds to steps of about `1.4 Y / |v|` (0.1 ms). 1: `y` comes from its exact map along
    /// the displacement ([`crate::wen`]) at every RK4 stage, RK4 integrates the rest, and a step whose
    /// velocity changes sign is retaken in substeps of at most `REVERSAL_SUBSTEP_S`
    /// (the path of `x` must be monotone within a substep), one that crosses the steep part of
    /// friction's notch near `v = 0` in 2 or more (the physics module's retakes); steps of
    /// 0.5 ms then hold every metric of the accuracy table within 0.1 % of the converged reference,
    /// about twice the rate of RK4 at 0.1 ms (default: 1; `wen_map = 0` with `physics_dt_s = 0.0001`
    /// is the RK4 scheme, kept bit for bit).
    pub wen_map: f64,
    /// Control period: commands are held constant (zero-order hold) for this long, s (default: 0.005,
    /// the `table` preset's computer; 0.01 in the other presets).
    /// Must be an integer multiple of `physics_dt_s`.
    pub control_dt_s: f64,
    /// Free-vibration tail simulated after the record ends, s (default: 10.0).
    pub tail_s: f64,
    /// Stroke (relative displacement) limit of the bearings, m (default: 0.3): where the deck meets
    /// its displacement restraint (the stop). Episodes report reaching it as `stroke_exceeded`.
    pub stroke_limit_m: f64,
    /// Stiffness of the displacement restraint the deck meets beyond the stroke, N/m (default: 4e7,
    /// about 1800 times the recentering spring: the deck of 22.24 kN rings on it at 21 Hz, and a
    /// contact at 0.3 m/s peaks near 4 W). The stop is a Hunt-Crossley impact element on the
    /// penetration `p = |x| - stroke`: a force `k p (1 + beta p')` towards the centre, continuous at
    /// first touch and never pulling; 0 = no stop (the deck slides on freely past the stroke).
    pub stop_stiffness_n_per_m: f64,
    /// Hunt-Crossley damping factor `beta` of the stop, s/m (default: 2.5: a contact returns 0.86 of
    /// the deck's speed at 0.1 m/s, 0.66 at 0.3 m/s, 0.35 at 1 m/s). Its work is `energy.restraint`
    /// in the energy balance.
    pub stop_damping_s_per_m: f64,
    /// Standard deviation of white noise on the measured absolute deck acceleration, m/s^2 (default: 0).
    pub accel_noise_m_s2: f64,
    /// Standard deviation of white noise on the measured relative displacement, m (default: 0).
    pub disp_noise_m: f64,
    /// Standard deviation of white noise on the measured relative velocity, m/s (default: 0).
    pub vel_noise_m_s: f64,
}

impl Default for BridgeParams {
    fn default() -> Self {
        BridgeParams {
            weight_n: 5000.0 * LBF,
            period_s: 2.0,
            damping_ratio: 0.001,
            fmax: 0.22,
            df: 0.16,
            friction_rate_s_per_m: 6.0 / INCH,
            wen_y_m: 0.01 * INCH,
            wen_gamma: 0.9,
            wen_beta: 0.1,
            incline_deg: -0.55,
            force_limit_n: 5500.0 * LBF,
            delay_s: TABLE_DELAY_S,
            servo_freq_hz: TABLE_SERVO_FREQ_HZ,
            servo_damping_ratio: TABLE_SERVO_DAMPING,
            actuator_lag_s: 0.0,
            valve_overlap_n: 0.0,
            valve_leak_ratio: 1.0,
            load_cell_filter_hz: TABLE_LOAD_CELL_FILTER_HZ,
            spring_through_actuator: 1.0,
            accel_filter_hz: 0.0,
            physics_dt_s: TABLE_PHYSICS_DT_S,
            wen_map: 1.0,
            control_dt_s: TABLE_CONTROL_DT_S,
            tail_s: 10.0,
            stroke_limit_m: 0.3,
            stop_stiffness_n_per_m: STOP_STIFFNESS_N_PER_M,
            stop_damping_s_per_m: STOP_DAMPING_S_PER_M,
            accel_noise_m_s2: 0.0,
            disp_noise_m: 0.0,
            vel_noise_m_s: 0.0,
        }
    }
}

// The default actuator is the `table` preset (the presets module), calibrated to Table 1, the 48 ms
// white-noise identification and Fig. 6 at once: `experiments/paper/calibrate_actuator.py`,
// docs/MODEL.md. Of 375 candidates in five hypothesis classes it is the one with the fewest missed
// targets and the smallest errors; the valve's overlap did not improve on the linear loop, so it is off.
/// The table's transport delay, s.
pub const TABLE_DELAY_S: f64 = 0.0005;
/// The table's force-loop natural frequency, Hz.
pub const TABLE_SERVO_FREQ_HZ: f64 = 100.0;
/// The table's force-loop damping ratio.
pub const TABLE_SERVO_DAMPING: f64 = 0.7;
/// The table's load-cell filter cut-off, Hz (what makes the white-noise test identify 48 ms).
pub const TABLE_LOAD_CELL_FILTER_HZ: f64 = 6.007;
/// The table's computer period, s: at 10 ms even an ideal actuator leaves Pacoima's deck at
/// 0.228 g against the experiment's 0.177 g.
pub const TABLE_CONTROL_DT_S: f64 = 0.005;
/// The physics step the table's fast loop needs with the exact map, s.
pub const TABLE_PHYSICS_DT_S: f64 = 0.00025;

// The `slow-loop` preset (the default of `isobridge/SlidingBridge-v0`): the best linear loop behind
// a delay that identifies as 48 ms, calibrated the same way with the computer at 10 ms.
/// The slow loop's transport delay, s.
pub const SLOW_LOOP_DELAY_S: f64 = 0.0088;
/// The slow loop's natural frequency, Hz.
pub const SLOW_LOOP_SERVO_FREQ_HZ: f64 = 8.0;
/// The slow loop's damping ratio.
pub const SLOW_LOOP_SERVO_DAMPING: f64 = 0.9;

/// The exact Wen map's step (the default): the largest that holds the accuracy table's cells
/// within 0.1 %, s.
pub const MAP_PHYSICS_DT_S: f64 = 5.0e-4;
/// The step RK4 needs for eq. (3) (`wen_map = 0`), s.
pub const RK4_PHYSICS_DT_S: f64 = 1.0e-4;

/// Default stiffness of the displacement restraint, N/m.
pub const STOP_STIFFNESS_N_PER_M: f64 = 4.0e7;
/// Default Hunt-Crossley damping factor of the displacement restraint, s/m.
pub const STOP_DAMPING_S_PER_M: f64 = 2.5;

/// A parameter that failed validation: which field, its value and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub field: String,
    pub value: f64,
    pub reason: String,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid parameter `{}` = {}: {}", self.field, crate::units::show(self.value), self.reason)
    }
}

impl std::error::Error for ParamError {}

/// `zeta + sqrt(zeta^2 - 1)` for an overdamped second-order system, 1 otherwise: its fastest pole over `omega`.
fn z_plus(zeta: f64) -> f64 {
    (zeta + (zeta * zeta - 1.0).max(0.0).sqrt()).max(1.0)
}

fn bad(field: &str, value: f64, reason: impl Into<String>) -> ParamError {
    ParamError { field: field.to_string(), value, reason: reason.into() }
}

/// Damping ratio of the accelerometers' second-order Butterworth low-pass, 1/sqrt(2).
pub const BUTTERWORTH_DAMPING: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// Lowest accepted frequency of the servo loop and of the accelerometer filter when on, Hz (slower
/// is no longer an actuator or a sensor of this bridge).
pub const MIN_LOOP_HZ: f64 = 0.1;

/// Longest accepted delay or lag, s: beyond this the problem is no longer the bridge's.
pub const MAX_DELAY_S: f64 = 10.0;

impl BridgeParams {
    /// Every field as (name, value), in declaration order. Used for validation and reporting.
    pub fn fields(&self) -> [(&'static str, f64); 30] {
        [
            ("weight_n", self.weight_n),
            ("period_s", self.period_s),
            ("damping_ratio", self.damping_ratio),
            ("fmax", self.fmax),
            ("df", self.df),
            ("friction_rate_s_per_m", self.friction_rate_s_per_m),
            ("wen_y_m", self.wen_y_m),
            ("wen_gamma", self.wen_gamma),
            ("wen_beta", self.wen_beta),
            ("incline_deg", self.incline_deg),
            ("force_limit_n", self.force_limit_n),
            ("delay_s", self.delay_s),
            ("servo_freq_hz", self.servo_freq_hz),
            ("servo_damping_ratio", self.servo_damping_ratio),
            ("actuator_lag_s", self.actuator_lag_s),
            ("valve_overlap_n", self.valve_overlap_n),
            ("valve_leak_ratio", self.valve_leak_ratio),
            ("load_cell_filter_hz", self.load_cell_filter_hz),
            ("spring_through_actuator", self.spring_through_actuator),
            ("accel_filter_hz", self.accel_filter_hz),
            ("physics_dt_s", self.physics_dt_s),
            ("wen_map", self.wen_map),
            ("control_dt_s", self.control_dt_s),
            ("tail_s", self.tail_s),
            ("stroke_limit_m", self.stroke_limit_m),
            ("stop_stiffness_n_per_m", self.stop_stiffness_n_per_m),
            ("stop_damping_s_per_m", self.stop_damping_s_per_m),
            ("accel_noise_m_s2", self.accel_noise_m_s2),
            ("disp_noise_m", self.disp_noise_m),
            ("vel_noise_m_s", self.vel_noise_m_s),
        ]
    }

    /// Check every field; the first problem found is returned, naming the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in self.fields() {
            if !v.is_finite() {
                return Err(bad(name, v, "must be a finite number"));
            }
        }
        let positive = [
            ("weight_n", self.weight_n),
            ("period_s", self.period_s),
            ("wen_y_m", self.wen_y_m),
            ("physics_dt_s", self.physics_dt_s),
            ("control_dt_s", self.control_dt_s),
            ("stroke_limit_m", self.stroke_limit_m),
        ];
        for (name, v) in positive {
            if v <= 0.0 {
                return Err(bad(name, v, "must be > 0"));
            }
        }
        let non_negative = [
            ("damping_ratio", self.damping_ratio),
            ("fmax", self.fmax),
            ("df", self.df),
            ("friction_rate_s_per_m", self.friction_rate_s_per_m),
            ("force_limit_n", self.force_limit_n),
            ("delay_s", self.delay_s),
            ("servo_freq_hz", self.servo_freq_hz),
            ("servo_damping_ratio", self.servo_damping_ratio),
            ("actuator_lag_s", self.actuator_lag_s),
            ("accel_filter_hz", self.accel_filter_hz),
            ("valve_overlap_n", self.valve_overlap_n),
            ("load_cell_filter_hz", self.load_cell_filter_hz),
            ("tail_s", self.tail_s),
            ("stop_stiffness_n_per_m", self.stop_stiffness_n_per_m),
            ("stop_damping_s_per_m", self.stop_damping_s_per_m),
            ("accel_noise_m_s2", self.accel_noise_m_s2),
            ("disp_noise_m", self.disp_noise_m),
            ("vel_noise_m_s", self.vel_noise_m_s),
        ];
        for (name, v) in non_negative {
            if v < 0.0 {
                return Err(bad(name, v, "must be >= 0"));
            }
        }
        // Physical ranges: beyond them the model is no longer this bridge, and extreme values break the
        // arithmetic later (an infinite metric, a delay line longer than memory, a NaN observation).
        let ranges = [
            ("weight_n", self.weight_n, 1.0, 1.0e9),
            ("period_s", self.period_s, 0.05, 1000.0),
            ("damping_ratio", self.damping_ratio, 0.0, 10.0),
            ("fmax", self.fmax, 0.0, 2.0),
            ("friction_rate_s_per_m", self.friction_rate_s_per_m, 0.0, 1.0e6),
            ("wen_y_m", self.wen_y_m, 1.0e-7, 1.0),
            ("wen_gamma", self.wen_gamma, -100.0, 100.0),
            ("wen_beta", self.wen_beta, -100.0, 100.0),
            ("force_limit_n", self.force_limit_n, 0.0, 1.0e9),
            ("physics_dt_s", self.physics_dt_s, 1.0e-6, 0.01),
            ("control_dt_s", self.control_dt_s, 1.0e-6, 1.0),
            ("stroke_limit_m", self.stroke_limit_m, 1.0e-6, 100.0),
            ("stop_stiffness_n_per_m", self.stop_stiffness_n_per_m, 0.0, 1.0e12),
            ("stop_damping_s_per_m", self.stop_damping_s_per_m, 0.0, 100.0),
            ("accel_noise_m_s2", self.accel_noise_m_s2, 0.0, 1.0e3),
            ("disp_noise_m", self.disp_noise_m, 0.0, 100.0),
            ("vel_noise_m_s", self.vel_noise_m_s, 0.0, 1.0e3),
        ];
        for (name, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return Err(bad(name, v, format!("must be within [{lo}, {hi}]")));
            }
        }
        // One control step of a 1024-row batch then stays under a second on 2 cores, so a vector
        // env's step returns (and Ctrl-C is seen) promptly.
        if self.control_dt_s / self.physics_dt_s > 1.0e4 {
            return Err(bad("control_dt_s", self.control_dt_s, format!("must be at most 1e4 physics steps (physics_dt_s = {})", self.physics_dt_s)));
        }
        if self.df > self.fmax {
            return Err(bad("df", self.df, format!("must not exceed fmax = {} (friction would be negative at rest)", self.fmax)));
        }
        if self.wen_gamma + self.wen_beta <= 0.0 {
            return Err(bad("wen_beta", self.wen_beta, format!("wen_gamma + wen_beta must be > 0 (got {})", self.wen_gamma + self.wen_beta)));
        }
        if self.wen_gamma < self.wen_beta.abs() {
            return Err(bad("wen_gamma", self.wen_gamma, format!("must be >= |wen_beta| = {} for a bounded hysteretic variable", self.wen_beta.abs())));
        }
        if self.incline_deg.abs() >= 45.0 {
            return Err(bad("incline_deg", self.incline_deg, "must be within (-45, 45) degrees"));
        }
        if self.physics_dt_s > 0.01 {
            return Err(bad("physics_dt_s", self.physics_dt_s, "must be <= 0.01 s (the stick-slip dynamics need a fine step)"));
        }
        let ratio = self.control_dt_s / self.physics_dt_s;
        if ratio < 1.0 - 1e-9 || (ratio - ratio.round()).abs() > 1e-6 * ratio.max(1.0) {
            return Err(bad("control_dt_s", self.control_dt_s, format!("must be an integer multiple of physics_dt_s = {}", self.physics_dt_s)));
        }
        if self.delay_s > MAX_DELAY_S {
            return Err(bad("delay_s", self.delay_s, format!("must be <= {MAX_DELAY_S} s")));
        }
        if self.actuator_lag_s > MAX_DELAY_S {
            return Err(bad("actuator_lag_s", self.actuator_lag_s, format!("must be <= {MAX_DELAY_S} s")));
        }
        if self.spring_through_actuator != 0.0 && self.spring_through_actuator != 1.0 {
            return Err(bad("spring_through_actuator", self.spring_through_actuator, "must be 0 (physical spring) or 1 (virtual spring through the actuator)"));
        }
        if self.wen_map != 0.0 && self.wen_map != 1.0 {
            return Err(bad("wen_map", self.wen_map, "must be 0 (eq. (3) integrated by RK4) or 1 (its exact map along the displacement)"));
        }
        if self.servo_freq_hz > 0.0 && !(self.servo_damping_ratio > 0.0 && self.servo_damping_ratio <= 10.0) {
            return Err(bad("servo_damping_ratio", self.servo_damping_ratio, "must be in (0, 10] when the servo loop is on"));
        }
        if !(self.valve_leak_ratio > 0.0 && self.valve_leak_ratio <= 1.0) {
            return Err(bad("valve_leak_ratio", self.valve_leak_ratio, "must be within (0, 1] (the valve's flow gain within its overlap, relative to the full gain)"));
        }
        if self.valve_overlap_n > 0.0 && self.servo_freq_hz == 0.0 {
            return Err(bad("valve_overlap_n", self.valve_overlap_n, "needs the servo loop (servo_freq_hz > 0): the valve is the loop's"));
        }
        if self.valve_overlap_n > 1.0e9 {
            return Err(bad("valve_overlap_n", self.valve_overlap_n, "must be <= 1e9 N"));
        }
        if self.servo_damping_ratio > 10.0 {
            return Err(bad("servo_damping_ratio", self.servo_damping_ratio, "must be <= 10"));
        }
        // RK4 integrates the servo loop and the filter with the physics: their fastest pole must be
        // resolved by the step (|lambda| dt <= 0.3, well inside RK4's stability region, and accurate).
        // A second-order system's fastest pole is w (zeta + sqrt(zeta^2 - 1)) (w for zeta <= 1).
        let fastest = |f: f64, z: f64| 2.0 * std::f64::consts::PI * f * z_plus(z);
        for (name, f, z) in [("servo_freq_hz", self.servo_freq_hz, self.servo_damping_ratio), ("accel_filter_hz", self.accel_filter_hz, BUTTERWORTH_DAMPING), ("load_cell_filter_hz", self.load_cell_filter_hz, BUTTERWORTH_DAMPING)] {
            if f > 0.0 && f < MIN_LOOP_HZ {
                return Err(bad(name, f, format!("must be 0 (off) or >= {MIN_LOOP_HZ} Hz")));
            }
            if fastest(f, z) * self.physics_dt_s > 0.3 {
                return Err(bad(name, f, format!("with damping {z} its fastest pole is too fast for physics_dt_s = {} s (need 2 pi f (zeta + sqrt(zeta^2 - 1)) dt <= 0.3)", self.physics_dt_s)));
            }
        }
        // Within the valve's overlap the loop is slower and more damped (frequency w sqrt(ratio),
        // damping zeta / sqrt(ratio)); its fast pole, near 2 zeta w for a small ratio, must be
        // resolved too.
        if self.valve_overlap_n > 0.0 {
            let small = self.valve_leak_ratio.sqrt();
            if fastest(self.servo_freq_hz * small, self.servo_damping_ratio / small) * self.physics_dt_s > 0.3 {
                return Err(bad("valve_leak_ratio", self.valve_leak_ratio, format!("within the overlap the loop's fast pole is too fast for physics_dt_s = {} s", self.physics_dt_s)));
            }
        }
        // The stop's contact is integrated by the same step: its frequency sqrt(k / m) must be
        // resolved as the servo loop's is.
        let stop_w = (self.stop_stiffness_n_per_m / self.mass_kg()).sqrt();
        if stop_w * self.physics_dt_s > 0.3 {
            return Err(bad("stop_stiffness_n_per_m", self.stop_stiffness_n_per_m, format!(
                "the deck's contact with the stop is too fast for physics_dt_s = {} s (need sqrt(k / m) dt <= 0.3: k <= {:.3e} N/m)",
                self.physics_dt_s, self.mass_kg() * (0.3 / self.physics_dt_s).powi(2))));
        }
        if self.actuator_lag_s > 0.0 && self.actuator_lag_s < 2.0 * self.physics_dt_s {
            return Err(bad("actuator_lag_s", self.actuator_lag_s, format!("must be 0 or >= 2 physics_dt_s = {} s to be integrated accurately", 2.0 * self.physics_dt_s)));
        }
        if self.tail_s > 3600.0 {
            return Err(bad("tail_s", self.tail_s, "must be <= 3600 s"));
        }
        Ok(())
    }

    /// Deck mass, kg.
    pub fn mass_kg(&self) -> f64 {
        self.weight_n / G
    }

    /// Physics substeps per control period.
    pub fn substeps_per_control(&self) -> usize {
        (self.control_dt_s / self.physics_dt_s).round() as usize
    }

    /// The delay in whole physics steps: rounded to nearest, or with `wen_map = 1` and a delay of at
    /// least one step, the whole steps below it (see [`BridgeParams::delay_fraction`]).
    pub fn delay_steps(&self) -> usize {
        self.delay_split().0
    }

    /// The fraction of a physics step the delay has beyond [`BridgeParams::delay_steps`], in [0, 1):
    /// 0 with `wen_map = 0` (the delay is rounded to the step) or below one step; otherwise the
    /// delay is simulated exactly, the delayed signals interpolated between step boundaries (the
    /// coarse steps `wen_map = 1` allows would otherwise move it by up to half a step).
    pub fn delay_fraction(&self) -> f64 {
        self.delay_split().1
    }

    fn delay_split(&self) -> (usize, f64) {
        let r = self.delay_s / self.physics_dt_s;
        let nearest = r.round();
        if self.wen_map != 1.0 || r < 1.0 || (r - nearest).abs() <= 1e-9 * r.max(1.0) {
            return (nearest as usize, 0.0);
        }
        (r.floor() as usize, r - r.floor())
    }

    /// The delay actually simulated, s (after rounding to the physics step where it is rounded).
    pub fn effective_delay_s(&self) -> f64 {
        let (n, frac) = self.delay_split();
        if frac == 0.0 {
            n as f64 * self.physics_dt_s
        } else {
            self.delay_s
        }
    }

    /// The same parameters with the RK4 scheme: eq. (3) integrated with the rest at 0.1 ms
    /// (`wen_map = 0`, `physics_dt_s = 0.0001`), the reference the exact map is checked against.
    pub fn rk4(self) -> Self {
        BridgeParams { wen_map: 0.0, physics_dt_s: RK4_PHYSICS_DT_S, ..self }
    }

    /// Parse from JSON, rejecting unknown fields, then validate.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let p: BridgeParams = serde_json::from_str(text).map_err(|e| format!("bridge parameters: {e}"))?;
        p.validate().map_err(|e| e.to_string())?;
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_match_paper_units() {
        let p = BridgeParams::default();
        p.validate().unwrap();
        assert!((p.weight_n - 22241.1).abs() < 0.1);
        assert!((p.force_limit_n - 24465.2).abs() < 0.1);
        assert!((p.wen_y_m - 0.000254).abs() < 1e-12);
        assert_eq!(p.substeps_per_control(), 20);
        assert_eq!(p.clone().rk4().substeps_per_control(), 50);
        assert_eq!(BridgeParams::slow_loop().substeps_per_control(), 20);
        assert_eq!(BridgeParams::slow_loop().rk4().substeps_per_control(), 100);
        assert_eq!(BridgeParams::pure_delay().delay_steps(), 96);
        assert_eq!(BridgeParams::analytical().delay_steps(), 0);
    }

    #[test]
    fn validation_names_the_field() {
        let d = BridgeParams::default;
        let field = |p: BridgeParams| p.validate().unwrap_err().field;
        assert_eq!(field(BridgeParams { weight_n: -1.0, ..d() }), "weight_n");
        assert_eq!(field(BridgeParams { delay_s: -0.01, ..d() }), "delay_s");
        let e = BridgeParams { fmax: f64::NAN, ..d() }.validate().unwrap_err();
        assert_eq!(e.field, "fmax");
        assert!(e.to_string().contains("finite"));
        assert_eq!(field(BridgeParams { df: 0.3, ..d() }), "df");
        assert_eq!(field(BridgeParams { control_dt_s: 0.01005, ..d() }), "control_dt_s");
        assert_eq!(field(BridgeParams { physics_dt_s: 0.0, ..d() }), "physics_dt_s");
        assert_eq!(field(BridgeParams { incline_deg: 60.0, ..d() }), "incline_deg");
        assert_eq!(field(BridgeParams { spring_through_actuator: 0.5, ..d() }), "spring_through_actuator");
        assert_eq!(field(BridgeParams { wen_map: 0.5, ..d() }), "wen_map");
        assert_eq!(field(BridgeParams { servo_freq_hz: -1.0, ..d() }), "servo_freq_hz");
        assert_eq!(field(BridgeParams { servo_freq_hz: 1000.0, ..d() }), "servo_freq_hz");
        // Separately accepted frequency and damping whose fast pole RK4 cannot integrate.
        assert_eq!(field(BridgeParams { servo_freq_hz: 300.0, servo_damping_ratio: 10.0, ..d() }), "servo_freq_hz");
        assert!(BridgeParams { servo_freq_hz: 300.0, servo_damping_ratio: 1.0, ..d() }.rk4().validate().is_ok());
        assert_eq!(field(BridgeParams { servo_freq_hz: 1e-170, ..d() }), "servo_freq_hz");
        assert_eq!(field(BridgeParams { accel_filter_hz: 0.01, ..d() }), "accel_filter_hz");
        // Extremes that used to pass and break later (an infinite metric, a huge delay line, NaN).
        for (p, name) in [
            (BridgeParams { weight_n: 1e-308, ..d() }, "weight_n"),
            (BridgeParams { physics_dt_s: 1e-12, control_dt_s: 1e-12, ..d() }, "physics_dt_s"),
            (BridgeParams { physics_dt_s: 1e-25, ..d() }, "physics_dt_s"),
            (BridgeParams { period_s: 1e-308, ..d() }, "period_s"),
            (BridgeParams { damping_ratio: 1e308, ..d() }, "damping_ratio"),
            (BridgeParams { fmax: 1e308, ..d() }, "fmax"),
            (BridgeParams { control_dt_s: 1e9, ..d() }, "control_dt_s"),
        ] {
            assert_eq!(field(p), name);
        }
        assert_eq!(field(BridgeParams { servo_freq_hz: 9.0, servo_damping_ratio: 0.0, ..d() }), "servo_damping_ratio");
        assert_eq!(field(BridgeParams { accel_filter_hz: -3.0, ..d() }), "accel_filter_hz");
        assert_eq!(field(BridgeParams { servo_freq_hz: 0.0, servo_damping_ratio: -1.0, ..d() }), "servo_damping_ratio");
    }

    #[test]
    fn json_round_trip_and_unknown_field() {
        let p = BridgeParams::default();
        let s = serde_json::to_string(&p).unwrap();
        assert_eq!(BridgeParams::from_json(&s).unwrap(), p);
        let e = BridgeParams::from_json(r#"{"wieght_n": 1.0}"#).unwrap_err();
        assert!(e.contains("wieght_n"), "{e}");
        let e = BridgeParams::from_json(r#"{"delay_s": -2}"#).unwrap_err();
        assert!(e.contains("delay_s"), "{e}");
    }

    #[test]
    fn fields_lists_every_field() {
        // validate() checks finiteness through fields(): it must name every serialized field, in order.
        let v = serde_json::to_value(BridgeParams::default()).unwrap();
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        let names: Vec<&str> = BridgeParams::default().fields().iter().map(|(n, _)| *n).collect();
        let mut sorted = names.clone();
        sorted.sort();
        let mut ks = keys.clone();
        ks.sort();
        assert_eq!(sorted, ks);
    }
}
