//! Seeded synthetic ground motions: enveloped white noise through a Kanai-Tajimi filter followed by a
//! Clough-Penzien high-pass filter.
//!
//! ```text
//! w(t)  = e(t) n(t)                          n: unit Gaussian white noise, held over each sample
//! xg'' + 2 zg wg xg' + wg^2 xg = -w          Kanai-Tajimi (ground layer)
//! aKT   = -(xg'' + w) = 2 zg wg xg' + wg^2 xg
//! xf'' + 2 zf wf xf' + wf^2 xf = aKT         Clough-Penzien (removes the low frequencies)
//! a(t)  = xf''                               table acceleration; its velocity xf' and displacement
//!                                            xf return to zero after the shaking, as a table must
//! ```
//! The envelope is Jennings-type: `(t/t1)^2` up to `t1`, 1 up to `t2`, then `exp(-c (t - t2))`. The result
//! is scaled to the target PGA exactly.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::ground::{GroundMotion, MotionError};

/// Parameters of the synthetic generator. All SI (rad/s, s, g for the PGA).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SyntheticSpec {
    /// Sampling interval of the generated record, s (default: 0.005).
    pub dt_s: f64,
    /// Length of the record, s (default: 20).
    pub duration_s: f64,
    /// Kanai-Tajimi ground frequency, rad/s (default: 2 pi x 2.5 Hz).
    pub omega_g: f64,
    /// Kanai-Tajimi ground damping ratio (default: 0.3).
    pub zeta_g: f64,
    /// Clough-Penzien high-pass frequency, rad/s (default: 2 pi x 0.3 Hz).
    pub omega_f: f64,
    /// Clough-Penzien damping ratio (default: 0.9).
    pub zeta_f: f64,
    /// End of the quadratic rise of the envelope, s (default: 2).
    pub rise_s: f64,
    /// End of the strong-motion plateau, s (default: 10).
    pub strong_end_s: f64,
    /// Exponential decay rate after the plateau, 1/s (default: 0.4).
    pub decay_per_s: f64,
    /// Target peak ground acceleration, g (default: 0.416, the paper's artificial motion).
    pub pga_g: f64,
}

impl Default for SyntheticSpec {
    fn default() -> Self {
        SyntheticSpec::paper_artificial()
    }
}

impl SyntheticSpec {
    /// The paper's "artificial motion": PGA 0.416 g, predominant frequencies 0.5-6 Hz.
    pub fn paper_artificial() -> SyntheticSpec {
        let two_pi = 2.0 * std::f64::consts::PI;
        SyntheticSpec {
            dt_s: 0.005,
            duration_s: 20.0,
            omega_g: two_pi * 2.5,
            zeta_g: 0.3,
            omega_f: two_pi * 0.3,
            zeta_f: 0.9,
            rise_s: 2.0,
            strong_end_s: 10.0,
            decay_per_s: 0.4,
            pga_g: 0.416,
        }
    }

    fn validate(&self) -> Result<(), MotionError> {
        let fields = [
            ("dt_s", self.dt_s),
            ("duration_s", self.duration_s),
            ("omega_g", self.omega_g),
            ("zeta_g", self.zeta_g),
            ("omega_f", self.omega_f),
            ("zeta_f", self.zeta_f),
            ("rise_s", self.rise_s),
            ("strong_end_s", self.strong_end_s),
            ("decay_per_s", self.decay_per_s),
            ("pga_g", self.pga_g),
        ];
        for (name, v) in fields {
            if !(v.is_finite() && v > 0.0) {
                return Err(MotionError { source: "synthetic".into(), line: 0, message: format!("`{name}` = {v} must be a finite number > 0") });
            }
        }
        let checks = [
            (self.strong_end_s < self.rise_s, "strong_end_s must be >= rise_s"),
            (self.duration_s < self.dt_s * 2.0, "duration_s must cover at least two samples"),
            (self.duration_s / self.dt_s > 1.0e7, "duration_s / dt_s must be <= 1e7 samples"),
        ];
        for (bad, msg) in checks {
            if bad {
                return Err(MotionError { source: "synthetic".into(), line: 0, message: msg.into() });
            }
        }
        Ok(())
    }

    fn envelope(&self, t: f64) -> f64 {
        if t < self.rise_s {
            (t / self.rise_s).powi(2)
        } else if t <= self.strong_end_s {
            1.0
        } else {
            (-self.decay_per_s * (t - self.strong_end_s)).exp()
        }
    }
}

/// Generate a record from `spec` with noise seeded by `seed`. Same seed, same record, bit for bit.
pub fn generate(spec: &SyntheticSpec, seed: u64) -> Result<GroundMotion, MotionError> {
    let mut g = Generator::new(spec, seed)?;
    while !g.advance(usize::MAX) {}
    g.finish()
}

/// A record being generated, in chunks (so a caller can check for an interrupt between them).
pub struct Generator {
    spec: SyntheticSpec,
    seed: u64,
    n: usize,
    rng: ChaCha8Rng,
    /// Filter state [xg, xg', xf, xf'], integrated with RK4 on `SUB` substeps per sample, noise held.
    state: [f64; 4],
    accel: Vec<f64>,
}

impl Generator {
    pub fn new(spec: &SyntheticSpec, seed: u64) -> Result<Generator, MotionError> {
        spec.validate()?;
        let n = (spec.duration_s / spec.dt_s).round() as usize;
        Ok(Generator { spec: spec.clone(), seed, n, rng: ChaCha8Rng::seed_from_u64(seed), state: [0.0; 4], accel: Vec::with_capacity(n) })
    }

    /// Generate up to `samples` more samples; true when the record is complete.
    pub fn advance(&mut self, samples: usize) -> bool {
        const SUB: usize = 4;
        let spec = &self.spec;
        let h = spec.dt_s / SUB as f64;
        let (wg, zg, wf, zf) = (spec.omega_g, spec.zeta_g, spec.omega_f, spec.zeta_f);
        let deriv = |s: [f64; 4], w: f64| -> [f64; 4] {
            let akt = 2.0 * zg * wg * s[1] + wg * wg * s[0];
            [s[1], -w - 2.0 * zg * wg * s[1] - wg * wg * s[0], s[3], akt - 2.0 * zf * wf * s[3] - wf * wf * s[2]]
        };
        let output = |s: [f64; 4]| -> f64 {
            let akt = 2.0 * zg * wg * s[1] + wg * wg * s[0];
            akt - 2.0 * zf * wf * s[3] - wf * wf * s[2]
        };
        let add = |a: [f64; 4], b: [f64; 4], k: f64| [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2], a[3] + k * b[3]];
        let end = self.n.min(self.accel.len().saturating_add(samples));
        let mut s = self.state;
        for i in self.accel.len()..end {
            self.accel.push(output(s));
            let noise: f64 = StandardNormal.sample(&mut self.rng);
            let w = spec.envelope(i as f64 * spec.dt_s) * noise;
            for _ in 0..SUB {
                let k1 = deriv(s, w);
                let k2 = deriv(add(s, k1, 0.5 * h), w);
                let k3 = deriv(add(s, k2, 0.5 * h), w);
                let k4 = deriv(add(s, k3, h), w);
                for j in 0..4 {
                    s[j] += h / 6.0 * (k1[j] + 2.0 * (k2[j] + k3[j]) + k4[j]);
                }
            }
        }
        self.state = s;
        self.accel.len() == self.n
    }

    /// The finished record, scaled to the spec's PGA.
    pub fn finish(self) -> Result<GroundMotion, MotionError> {
        let m = GroundMotion::new(format!("synthetic(seed={})", self.seed), self.spec.dt_s, self.accel)?;
        m.scaled_to_pga(self.spec.pga_g)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::G;

    /// Fraction of the one-sided power spectrum between f_lo and f_hi (Hz), by a direct DFT.
    fn band_fraction(m: &GroundMotion, f_lo: f64, f_hi: f64) -> f64 {
        let n = m.accel.len();
        let (mut inside, mut total) = (0.0, 0.0);
        for k in 1..n / 2 {
            let f = k as f64 / (n as f64 * m.dt);
            let (mut re, mut im) = (0.0, 0.0);
            let w = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
            for (j, a) in m.accel.iter().enumerate() {
                let ph = w * j as f64;
                re += a * ph.cos();
                im += a * ph.sin();
            }
            let p = re * re + im * im;
            total += p;
            if f >= f_lo && f <= f_hi {
                inside += p;
            }
        }
        inside / total
    }

    #[test]
    fn paper_artificial_preset() {
        let spec = SyntheticSpec { dt_s: 0.01, ..SyntheticSpec::paper_artificial() };
        for seed in 0..3 {
            let m = generate(&spec, seed).unwrap();
            assert!((m.pga() / G - 0.416).abs() < 1e-12);
            let frac = band_fraction(&m, 0.5, 6.0);
            assert!(frac > 0.85, "seed {seed}: only {frac} of the power lies in 0.5-6 Hz");
        }
    }

    #[test]
    fn seeded_and_reproducible() {
        let spec = SyntheticSpec::paper_artificial();
        let a = generate(&spec, 1).unwrap();
        let b = generate(&spec, 1).unwrap();
        let c = generate(&spec, 2).unwrap();
        assert_eq!(a.accel, b.accel);
        assert_ne!(a.accel, c.accel);
    }

    #[test]
    fn bad_spec_names_field() {
        let spec = SyntheticSpec { zeta_g: -1.0, ..SyntheticSpec::paper_artificial() };
        assert!(generate(&spec, 0).unwrap_err().message.contains("zeta_g"));
    }
}
