//! Ground motions: a uniformly sampled acceleration record in m/s^2 ([`GroundMotion`]), its checks,
//! scaling and interpolation, and a view of a shared record ([`MotionView`]: a window, scaled)
//! that many episodes read without copying. The record files' readers are the records module.

use std::fmt;
use std::sync::Arc;

use crate::units::{show as num, G};

/// A uniformly sampled table (ground) acceleration record. Sample `i` is at time `i * dt`.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundMotion {
    /// Human-readable name (file name, suite id, or generator preset).
    pub name: String,
    /// Sampling interval, s.
    pub dt: f64,
    /// Acceleration samples, m/s^2.
    pub accel: Vec<f64>,
}

/// An error reading or building a record: which source, which line (1-based, 0 = not line-specific).
#[derive(Clone, Debug, PartialEq)]
pub struct MotionError {
    pub source: String,
    pub line: usize,
    pub message: String,
}

impl fmt::Display for MotionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line > 0 {
            write!(f, "{}, line {}: {}", self.source, self.line, self.message)
        } else {
            write!(f, "{}: {}", self.source, self.message)
        }
    }
}

impl std::error::Error for MotionError {}

pub(crate) fn err(source: &str, line: usize, message: impl Into<String>) -> MotionError {
    MotionError { source: source.to_string(), line, message: message.into() }
}

/// The smallest accepted sampling interval, s (1 MHz; strong-motion records are sampled at 50-1000 Hz).
pub const MIN_DT_S: f64 = 1.0e-6;
/// The largest accepted sampling interval, s (1 Hz: coarser is not a record of shaking).
pub const MAX_DT_S: f64 = 1.0;
/// The longest accepted record, s (one day; the longest strong-motion records are minutes).
pub const MAX_DURATION_S: f64 = 86_400.0;

impl GroundMotion {
    /// Build from samples in m/s^2, checking `dt` and every value.
    pub fn new(name: impl Into<String>, dt: f64, accel: Vec<f64>) -> Result<GroundMotion, MotionError> {
        let m = GroundMotion { name: name.into(), dt, accel };
        m.check_window(0, m.accel.len())?;
        Ok(m)
    }

    /// Check `dt` and the samples `start..start + len` (the fields are public: a record built
    /// field by field is checked where it is used).
    pub fn check_window(&self, start: usize, len: usize) -> Result<(), MotionError> {
        let (name, dt) = (&self.name, self.dt);
        if !(dt.is_finite() && dt > 0.0) {
            return Err(err(name, 0, format!("time step dt = {} must be a finite number > 0", num(dt))));
        }
        if !(MIN_DT_S..=MAX_DT_S).contains(&dt) {
            return Err(err(name, 0, format!("time step dt = {} s must be within [{MIN_DT_S}, {MAX_DT_S}] s", num(dt))));
        }
        self.check_bounds(start, len)?;
        if len as f64 * dt > MAX_DURATION_S {
            return Err(err(name, 0, format!("record is {} s long ({len} samples at dt = {} s): at most {MAX_DURATION_S} s", num(len as f64 * dt), num(dt))));
        }
        if let Some(i) = self.accel[start..start + len].iter().position(|a| !a.is_finite()) {
            return Err(err(name, 0, format!("sample {} is not a finite number ({})", start + i, self.accel[start + i])));
        }
        Ok(())
    }

    /// Check that `start..start + len` is a non-empty window of the samples.
    fn check_bounds(&self, start: usize, len: usize) -> Result<(), MotionError> {
        let n = self.accel.len();
        if n == 0 {
            return Err(err(&self.name, 0, "record has no samples"));
        }
        if len == 0 || start >= n || len > n - start {
            return Err(err(&self.name, 0, format!("a window of {len} samples from sample {start} is not within the record's {n} samples")));
        }
        Ok(())
    }

    /// Build from samples in g.
    pub fn from_g(name: impl Into<String>, dt: f64, accel_g: &[f64]) -> Result<GroundMotion, MotionError> {
        GroundMotion::new(name, dt, accel_g.iter().map(|a| a * G).collect())
    }

    /// Duration of the record, `npts * dt`, s.
    pub fn duration(&self) -> f64 {
        self.accel.len() as f64 * self.dt
    }

    /// Peak absolute acceleration, m/s^2.
    pub fn pga(&self) -> f64 {
        self.accel.iter().fold(0.0_f64, |m, a| m.max(a.abs()))
    }

    /// Multiply every sample by `factor`.
    pub fn scaled(&self, factor: f64) -> Result<GroundMotion, MotionError> {
        if !factor.is_finite() {
            return Err(err(&self.name, 0, format!("scale factor {factor} must be finite")));
        }
        Ok(GroundMotion { name: self.name.clone(), dt: self.dt, accel: self.accel.iter().map(|a| a * factor).collect() })
    }

    /// Scale so the peak absolute acceleration is `pga_g` (in g).
    pub fn scaled_to_pga(&self, pga_g: f64) -> Result<GroundMotion, MotionError> {
        if !(pga_g.is_finite() && pga_g >= 0.0) {
            return Err(err(&self.name, 0, format!("target PGA {pga_g} g must be a finite number >= 0")));
        }
        let pga = self.pga();
        if pga == 0.0 {
            return Err(err(&self.name, 0, "record is all zeros: cannot scale to a PGA"));
        }
        self.scaled(pga_g * G / pga)
    }

    /// Acceleration at time `t` by linear interpolation; zero before 0 and one step after the last
    /// sample (the record ramps to rest over one `dt`), m/s^2.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.at_sample(t / self.dt)
    }

    /// Acceleration at fractional sample position `s = t / dt` (see [`GroundMotion::at`]).
    #[inline]
    pub fn at_sample(&self, s: f64) -> f64 {
        interpolate(self.accel.len(), s, |i| self.accel[i])
    }
}

/// What an episode reads: a window of a shared record, scaled. Rows of a vector env that draw the
/// same record share its samples (one [`Arc`]) instead of each holding a scaled copy: the view
/// holds the scale and the window, and reads sample `i` as `source[start + i] * scale`, the same
/// IEEE product as an element of the scaled copy, so an episode on a view is bit-identical to one on
/// the copy ([`MotionView::to_motion`]).
#[derive(Clone, Debug)]
pub struct MotionView {
    name: String,
    source: Arc<GroundMotion>,
    scale: f64,
    start: usize,
    len: usize,
    /// Peak absolute acceleration of the view, m/s^2 (max |a| of the window times |scale|: rounding
    /// is monotonic, so this is the scaled copy's peak, bit for bit).
    peak: f64,
}

impl MotionView {
    /// The samples `start..start + len` of `source` times `scale`, named `name`. Refused: an empty or
    /// out-of-range window, a non-finite scale, or one that makes a sample infinite. The samples
    /// themselves are checked where they are read ([`MotionView::check`], by [`Episode::new`]), once.
    ///
    /// [`Episode::new`]: crate::Episode::new
    pub fn new(source: Arc<GroundMotion>, scale: f64, start: usize, len: usize, name: impl Into<String>) -> Result<MotionView, MotionError> {
        let name = name.into();
        if !scale.is_finite() {
            return Err(err(&name, 0, format!("scale factor {scale} must be finite")));
        }
        source.check_bounds(start, len)?;
        let window_peak = source.accel[start..start + len].iter().fold(0.0_f64, |m, a| m.max(a.abs()));
        let peak = window_peak * scale.abs();
        if !peak.is_finite() {
            return Err(err(&name, 0, format!("scale factor {} makes the peak {peak} m/s^2: not a finite number", num(scale))));
        }
        Ok(MotionView { name, source, scale, start, len, peak })
    }

    /// Check `dt` and the samples read (see [`GroundMotion::check_window`]; a record's fields are
    /// public, so a view is checked where it is used, not where it is made).
    pub fn check(&self) -> Result<(), MotionError> {
        self.source.check_window(self.start, self.len)
    }

    /// The whole of `source`, unscaled.
    pub fn whole(source: Arc<GroundMotion>) -> MotionView {
        let (name, len, peak) = (source.name.clone(), source.accel.len(), source.pga());
        MotionView { name, source, scale: 1.0, start: 0, len, peak }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sampling interval, s.
    pub fn dt(&self) -> f64 {
        self.source.dt
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true: a view has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The record whose samples are read.
    pub fn source(&self) -> &Arc<GroundMotion> {
        &self.source
    }

    /// Duration, `len * dt`, s.
    pub fn duration(&self) -> f64 {
        self.len as f64 * self.source.dt
    }

    /// Peak absolute acceleration, m/s^2.
    pub fn pga(&self) -> f64 {
        self.peak
    }

    /// Sample `i` (`i < len`), m/s^2.
    #[inline]
    fn sample(&self, i: usize) -> f64 {
        self.source.accel[self.start + i] * self.scale
    }

    /// Acceleration at time `t`, as [`GroundMotion::at`] reads the scaled copy.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        self.at_sample(t / self.source.dt)
    }

    /// Acceleration at fractional sample position `s = t / dt`, as [`GroundMotion::at_sample`]
    /// reads the scaled copy (zero before 0 and from one step after the last sample).
    #[inline]
    pub fn at_sample(&self, s: f64) -> f64 {
        interpolate(self.len, s, |i| self.sample(i))
    }

    /// Ask for the record's cache line at fractional sample position `s` (a hint; see [`crate::prefetch`]).
    #[inline(always)]
    pub fn prefetch_sample(&self, s: f64) {
        if s >= 0.0 && s < self.len as f64 {
            // Truncation of 0 <= s < len: a sample of the view, so an index of the source.
            crate::prefetch::line(&self.source.accel[self.start + s as usize]);
        }
    }

    /// The scaled copy this view reads (a new record of `len` samples).
    pub fn to_motion(&self) -> GroundMotion {
        GroundMotion { name: self.name.clone(), dt: self.source.dt, accel: (0..self.len).map(|i| self.sample(i)).collect() }
    }
}

impl From<GroundMotion> for MotionView {
    fn from(m: GroundMotion) -> MotionView {
        MotionView::whole(Arc::new(m))
    }
}

impl From<Arc<GroundMotion>> for MotionView {
    fn from(m: Arc<GroundMotion>) -> MotionView {
        MotionView::whole(m)
    }
}

/// Linear interpolation at fractional sample position `s` in `n` samples: zero before 0 and from one
/// step after the last sample on (the record ramps to rest over one step).
#[inline(always)]
fn interpolate(n: usize, s: f64, sample: impl Fn(usize) -> f64) -> f64 {
    // Also false for NaN.
    if !(s >= 0.0 && s < n as f64) {
        return 0.0;
    }
    // SAFETY: 0 <= s < n <= usize::MAX, so the truncation is in range (and equals floor).
    let i: usize = unsafe { s.to_int_unchecked() };
    let frac = s - i as f64;
    let a0 = sample(i);
    let a1 = if i + 1 < n { sample(i + 1) } else { 0.0 };
    a0 + frac * (a1 - a0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_scaling() {
        let m = GroundMotion::new("m", 0.1, vec![0.0, 1.0, -1.0]).unwrap();
        assert_eq!(m.at(0.05), 0.5);
        assert!((m.at(0.15) - 0.0).abs() < 1e-12);
        assert!((m.at(0.25) - -0.5).abs() < 1e-12);
        assert_eq!(m.at(0.31), 0.0);
        assert_eq!(m.at(-1.0), 0.0);
        let s = m.scaled_to_pga(0.5).unwrap();
        assert!((s.pga() - 0.5 * G).abs() < 1e-12);
        assert!(GroundMotion::new("z", 0.1, vec![0.0]).unwrap().scaled_to_pga(0.3).is_err());
        assert!(GroundMotion::new("n", 0.1, vec![f64::NAN]).is_err());
        assert!(GroundMotion::new("d", -0.1, vec![1.0]).is_err());
    }
}
