//! Unit constants. The model is SI inside; the paper worked in lb, in, s, and g appears at the edges.

/// Standard gravity, m/s^2.
pub const G: f64 = 9.80665;
/// One inch, m (exact).
pub const INCH: f64 = 0.0254;
/// One pound-force, N (exact by definition of the avoirdupois pound and standard gravity).
pub const LBF: f64 = 4.448_221_615_260_5;
/// Standard gravity in in/s^2 (386.0886).
pub const G_IN_S2: f64 = G / INCH;

/// A number as an error message shows it: plain when moderate, in exponent form when huge or tiny
/// (so `1e308` is not printed as 309 digits).
pub fn show(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e7).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
