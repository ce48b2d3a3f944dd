//! What the policy sees: the sensors' readings at a control instant and their encoding as the
//! observation vector (scaled to O(1), clipped to the sensors' ranges), plus the commands still in
//! the delay line; and the names of the physical signals reported beside it.

use serde::{Deserialize, Serialize};

use crate::actuator::DelayLine;
use crate::units::G;

/// How observations are scaled. Every entry ends up O(1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObsConfig {
    /// Number of past commands included (most recent first); set it to `ceil(max_delay / control_dt)`
    /// so every command still in the delay line is observed (default: 5).
    pub n_pending: usize,
    /// Relative velocity scale, m/s (default: 0.5).
    pub vel_scale_m_s: f64,
    /// Delay scale, s (default: 0.1).
    pub delay_scale_s: f64,
}

impl Default for ObsConfig {
    fn default() -> Self {
        ObsConfig { n_pending: 5, vel_scale_m_s: 0.5, delay_scale_s: 0.1 }
    }
}

impl ObsConfig {
    pub fn size(&self) -> usize {
        OBS_MEASURED + self.n_pending
    }
}


/// Number of measured entries at the start of the observation, before the pending commands.
pub const OBS_MEASURED: usize = 6;
/// The most past commands an observation may carry (`ObsConfig::n_pending`).
pub const MAX_PENDING: usize = 10_000;

/// Names of the measured entries of the observation, in order, with their scaling: the deck's
/// absolute acceleration / g, the relative displacement / stroke limit, the relative velocity /
/// `vel_scale_m_s`, the table acceleration / g, the actuator force / force limit, the equivalent
/// delay / `delay_scale_s`. Pending commands follow (most recent first).
pub const OBS_FIELDS: [&str; OBS_MEASURED] = ["abs_accel_g", "rel_disp_stroke", "rel_vel_scaled", "ground_accel_g", "control_force_limit", "equivalent_delay_scaled"];

/// Names of an episode's signals (`Episode::signals`), SI: time s, abs_accel m/s^2, rel_disp m, rel_vel m/s,
/// ground_accel m/s^2, control_force N, friction_force N, wen_y.
pub const SIGNALS: [&str; N_SIGNALS] = ["time", "abs_accel", "rel_disp", "rel_vel", "ground_accel", "control_force", "friction_force", "wen_y"];
pub const N_SIGNALS: usize = 8;

/// Sensor ranges of the measured entries, in their scaled units (accel g, disp/stroke, vel/scale,
/// table g, force/limit, delay/scale); readings are clipped to `[-high, high]` (`[0, high]` for the
/// delay). Pending commands are within [-1, 1] by construction.
pub const OBS_HIGH: [f32; OBS_MEASURED] = [10.0, 2.0, 10.0, 10.0, 1.0, 100.0];

/// Sensor readings at a control instant, SI (what the paper's computer measured, plus the table
/// accelerometer and the load cells).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Sensors {
    pub abs_accel: f64,
    pub rel_disp: f64,
    pub rel_vel: f64,
    pub ground_accel: f64,
    pub control_force: f64,
}

/// Write the observation of `sensors` into `out` (see the gymnasium env's docstring for the table):
/// the measured entries of [`OBS_FIELDS`], scaled and clipped to [`OBS_HIGH`], then the last
/// `n_pending` commands (most recent first) from `actions`.
pub fn encode(s: &Sensors, stroke_m: f64, force_limit_n: f64, equivalent_delay_s: f64, c: &ObsConfig, actions: &DelayLine, out: &mut [f32]) -> Result<(), String> {
    if out.len() != c.size() {
        return Err(format!("observation buffer has {} entries, expected {}", out.len(), c.size()));
    }
    out[0] = (s.abs_accel / G) as f32;
    out[1] = (s.rel_disp / stroke_m) as f32;
    out[2] = (s.rel_vel / c.vel_scale_m_s) as f32;
    out[3] = (s.ground_accel / G) as f32;
    out[4] = if force_limit_n > 0.0 { (s.control_force / force_limit_n) as f32 } else { 0.0 };
    out[5] = (equivalent_delay_s / c.delay_scale_s) as f32;
    for (o, hi) in out.iter_mut().zip(OBS_HIGH) {
        *o = o.clamp(-hi, hi);
    }
    for k in 0..c.n_pending {
        out[OBS_MEASURED + k] = actions.get(k) as f32;
    }
    Ok(())
}
