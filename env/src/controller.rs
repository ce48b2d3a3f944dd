//! Controllers that run inside the physics loop: passive, and the paper's instantaneous-optimal law
//! with absolute-acceleration feedback, equation (14): `u = -(1/R) b^T Q z'(t)`.
//!
//! With `b = {0, 1/m, 0}` and only `Q(2,2)` non-zero, (14) is `u = -(Q22 / (R m)) z''`: a gain
//! `alpha = Q22 / (R m)` on the absolute deck acceleration. The paper's numbers are in lb, in, s, so
//! `m` is in lb s^2/in (5000 lb / 386.09 in/s^2 = 12.95) and `alpha` in lb per in/s^2. For the test
//! bridge `Q22 = 100.62` gives `alpha = 7.77 lb s^2/in = 1360.7 kg`, i.e. `alpha / m = 0.600`; the
//! paper's larger weights 167.59 and 217.88 give `alpha / m = 0.999` and `1.299`.

use serde::{Deserialize, Serialize};

use crate::units::{G_IN_S2, INCH, LBF};

/// The paper's weights Q(2,2) (lb, in, s; R = 1): passive, and the three tested gains (Fig. 6).
pub const PAPER_Q22: [f64; 4] = [0.0, 100.62, 167.59, 217.88];
/// The paper's Q(2,2) of Table 1 and 2.
pub const PAPER_Q22_DEFAULT: f64 = PAPER_Q22[1];

/// A controller evaluated at physics-step resolution.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Controller {
    /// No control force (u = 0).
    Passive,
    /// `u = -gain_kg * z''(t - delay)`: the paper's law once its gain is known.
    AccelFeedback {
        /// Gain on the absolute deck acceleration, N per m/s^2 (= kg).
        gain_kg: f64,
    },
}

/// The gain of equation (14) in SI (kg), for `Q(2,2)` and `R` in the paper's units (lb, in, s) and the
/// deck weight in N.
pub fn paper_gain_kg(q22: f64, r: f64, weight_n: f64) -> Result<f64, String> {
    // Bounded so the gain stays a number (the paper's values are 0-218; 1e6 is far past unstable).
    if !(q22.is_finite() && (0.0..=1.0e6).contains(&q22)) {
        return Err(format!("Q(2,2) = {} must be a finite number within [0, 1e6]", crate::units::show(q22)));
    }
    if !(r.is_finite() && (1.0e-6..=1.0e6).contains(&r)) {
        return Err(format!("R = {} must be a finite number within [1e-6, 1e6]", crate::units::show(r)));
    }
    if !(weight_n.is_finite() && weight_n > 0.0) {
        return Err(format!("weight_n = {weight_n} must be a finite number > 0"));
    }
    let mass_lb_s2_per_in = (weight_n / LBF) / G_IN_S2;
    let alpha_lb_s2_per_in = q22 / (r * mass_lb_s2_per_in);
    // lb s^2/in -> N s^2/m: times (N per lb) / (m per in).
    Ok(alpha_lb_s2_per_in * LBF / INCH)
}

impl Controller {
    /// The paper's law for `Q(2,2)`, `R` in the paper's units; `Q22 = 0` is the passive system.
    pub fn paper(q22: f64, r: f64, weight_n: f64) -> Result<Controller, String> {
        let gain_kg = paper_gain_kg(q22, r, weight_n)?;
        Ok(if gain_kg == 0.0 { Controller::Passive } else { Controller::AccelFeedback { gain_kg } })
    }

    /// Acceleration-feedback gain, kg (0 for passive).
    pub fn gain_kg(&self) -> f64 {
        match *self {
            Controller::Passive => 0.0,
            Controller::AccelFeedback { gain_kg } => gain_kg,
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let g = self.gain_kg();
        if g.is_finite() && g >= 0.0 {
            Ok(())
        } else {
            Err(format!("controller gain_kg = {g} must be a finite number >= 0"))
        }
    }
}

/// The commands at the start, middle and end of a physics step under the delayed law
/// `u(t) = ext(t - tau) - gain a_m(t - tau)`: `ext_d` the delayed external command, `a0`, `a1` the
/// measured acceleration at the step boundaries `tau` earlier (linear in between).
#[inline(always)]
pub fn delayed_law_commands(ext_d: f64, gain: f64, a0: f64, a1: f64) -> [f64; 3] {
    [ext_d - gain * a0, ext_d - gain * 0.5 * (a0 + a1), ext_d - gain * a1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::BridgeParams;

    #[test]
    fn paper_gains() {
        let p = BridgeParams::default();
        let m = p.mass_kg();
        let ratio = |q: f64| paper_gain_kg(q, 1.0, p.weight_n).unwrap() / m;
        assert!((ratio(100.62) - 0.600).abs() < 1e-3, "{}", ratio(100.62));
        assert!((ratio(167.59) - 0.999).abs() < 1e-3);
        assert!((ratio(217.88) - 1.299).abs() < 1e-3);
        let g = paper_gain_kg(100.62, 1.0, p.weight_n).unwrap();
        assert!((g - 1360.7).abs() < 0.5, "{g}");
        // R scales the gain inversely.
        assert!((paper_gain_kg(100.62, 2.0, p.weight_n).unwrap() - g / 2.0).abs() < 1e-9);
        assert_eq!(Controller::paper(0.0, 1.0, p.weight_n).unwrap(), Controller::Passive);
        assert!(paper_gain_kg(-1.0, 1.0, p.weight_n).is_err());
        assert!(paper_gain_kg(1.0, 0.0, p.weight_n).is_err());
    }
}
