//! Episode-level options besides the physics: how observations are scaled, the reward's weights,
//! episode ends, history recording. Plain serde data with validation.

use serde::{Deserialize, Serialize};

pub use crate::observation::ObsConfig;

/// Weights of the instantaneous cost, in the form of the paper's `J(t) = z'^T Q z' + R u^2` on
/// normalized signals: `w_accel (z''/g)^2 + w_disp (x/stroke)^2 + w_force (u/W)^2`, averaged over the
/// control period at physics resolution, `u` the control force (the actuator's force beyond the
/// ideal recentering spring `-k x`, when the spring is virtual). The reward is minus that cost.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardWeights {
    /// Weight on (absolute deck acceleration / g)^2 (default: 1).
    pub accel: f64,
    /// Weight on (relative displacement / stroke limit)^2 (default: 1).
    pub disp: f64,
    /// Weight on (control force / weight)^2 (default: 1/0.6 = 1.667, the ratio `R m^2 / Q22` at the
    /// paper's Q22 = 100.62: with it, the undelayed instantaneous optimum is the paper's law).
    pub force: f64,
    /// Penalty per remaining control step when the episode terminates early (default: 1, the cost of
    /// 1 g of acceleration held for the rest of the episode), so ending early never pays.
    pub termination_per_step: f64,
    /// Weight on each *rise* of the episode's peak |absolute deck acceleration| / g (default: 0). The
    /// rises sum to the episode's peak, so the return then holds `-peak_accel * peak/g`: the
    /// benchmark's peak criterion itself, paid when the peak is made.
    pub peak_accel: f64,
    /// Weight on each rise of the episode's peak |relative displacement| / stroke limit (default: 0).
    pub peak_disp: f64,
    /// Weight on `(|z''| / (accel_high_ref_g g))^accel_high_power` (default: 0): a Markov cost that is
    /// negligible below the reference and steep above it, so it targets the peaks that the squared
    /// term averages away (a high-order norm tends to the maximum).
    pub accel_high: f64,
    /// Reference acceleration of `accel_high`, g (default: 0.2, about the passive system's peak).
    pub accel_high_ref_g: f64,
    /// Exponent of `accel_high` (default: 8).
    pub accel_high_power: f64,
    /// Weight on (change of the external command from the previous step / weight W)^2, once per
    /// control step (default: 0). A held command that jumps by du jumps the deck acceleration by
    /// du/m when it arrives, so this is the squared acceleration jump (in g) a policy causes itself.
    pub command_rate: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights { accel: 1.0, disp: 1.0, force: 1.0 / 0.6, termination_per_step: 1.0, peak_accel: 0.0, peak_disp: 0.0,
            accel_high: 0.0, accel_high_ref_g: 0.2, accel_high_power: 8.0, command_rate: 0.0 }
    }
}

/// Episode-level options besides the physics (default: the default observation and reward, the
/// episode runs on at the stroke, no history).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeConfig {
    pub obs: ObsConfig,
    pub reward: RewardWeights,
    /// End the episode (terminated) when |relative displacement| exceeds the stroke (default: false:
    /// the deck meets its displacement restraint there, and the episode runs on, paying for it).
    pub stop_at_stroke: bool,
    /// Record time histories at the control rate (default: false).
    pub record_history: bool,
}

impl EpisodeConfig {
    pub fn validate(&self) -> Result<(), String> {
        let r = &self.reward;
        for (name, v) in [("reward.accel", r.accel), ("reward.disp", r.disp), ("reward.force", r.force), ("reward.termination_per_step", r.termination_per_step), ("reward.peak_accel", r.peak_accel), ("reward.peak_disp", r.peak_disp), ("reward.accel_high", r.accel_high), ("reward.command_rate", r.command_rate)] {
            // Bounded so a reward stays finite even for a diverging episode (1e6 is far past any design).
            if !(v.is_finite() && (0.0..=1.0e6).contains(&v)) {
                return Err(format!("`{name}` = {} must be a finite number within [0, 1e6]", crate::units::show(v)));
            }
        }
        for (name, v) in [("obs.vel_scale_m_s", self.obs.vel_scale_m_s), ("obs.delay_scale_s", self.obs.delay_scale_s)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("`{name}` = {v} must be a finite number > 0"));
            }
        }
        for (name, v) in [("reward.accel_high_ref_g", r.accel_high_ref_g), ("reward.accel_high_power", r.accel_high_power)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("`{name}` = {v} must be a finite number > 0"));
            }
        }
        if self.obs.n_pending > crate::observation::MAX_PENDING {
            return Err(format!("`obs.n_pending` = {} must be <= {}", self.obs.n_pending, crate::observation::MAX_PENDING));
        }
        Ok(())
    }
}
