//! The Wen variable advanced exactly along the displacement path (n = 2).
//!
//! With `n = 2`, eq. (3), `Y y' = v - gamma |v| y |y| - beta v y^2`, does not involve time except through
//! the displacement: `Y dy = (1 - (beta + gamma sgn(y dx)) y^2) dx`. For a displacement increment `dx`
//! of one sign, write `z = sgn(dx) y` and `u = |dx| / Y`; then `dz/du = 1 - c z^2`, with `c = beta + gamma`
//! while `z >= 0` (loading) and `c = beta - gamma` while `z < 0` (unloading), and each piece has a closed
//! form: `tanh` / `coth` for `c > 0`, a straight line for `c = 0`, `tan` for `c < 0`. The map switches
//! pieces where `z` crosses 0. [`advance`] is that map; it is exact to rounding for any `dx`, where an
//! explicit integrator of (3) is held to `h < ~1.4 Y / |v|` by the equation's stiffness (docs/MODEL.md).
//!
//! [`advance_lanes`] is the same map on L lanes, as the physics uses it: one exponential per lane where
//! `y` moves toward the direction of motion (the common case), [`advance`] per lane otherwise.

use crate::lanes::Lanes;

/// `z` after `u` more of `dz/du = 1 - c z^2` from `z0`, on one piece (no switch of `c`), and `None` if
/// the solution leaves every bound first (`c < 0`, or `c > 0` below `-1/sqrt(c)`: not reached from the
/// physical range `|y| <= 1/sqrt(beta + gamma)`).
fn piece(z0: f64, u: f64, c: f64) -> Option<f64> {
    if c == 0.0 {
        return Some(z0 + u);
    }
    let k = c.abs().sqrt();
    if c > 0.0 {
        let kz = k * z0;
        if kz.abs() < 1.0 {
            Some((k * u + kz.atanh()).tanh() / k)
        } else if kz == 1.0 || kz == -1.0 {
            Some(z0) // a fixed point
        } else {
            // |k z| > 1: coth(a) = 1 / tanh(a), a = acoth(k z0) + k u = atanh(1 / (k z0)) + k u.
            let a = (1.0 / kz).atanh() + k * u;
            if kz < 0.0 && a >= 0.0 {
                None // below -1/k it runs off to -infinity at a = 0
            } else {
                Some(1.0 / (a.tanh() * k))
            }
        }
    } else {
        let a = k * u + (k * z0).atan();
        if a >= std::f64::consts::FRAC_PI_2 {
            None
        } else {
            Some(a.tan() / k)
        }
    }
}

/// How much `u` the piece with `c` takes to bring `z0 < 0` up to 0 (`dz/du > 0` there when `z0`
/// is in the physical range), or infinity if it never does.
fn to_zero(z0: f64, c: f64) -> f64 {
    if c == 0.0 {
        return -z0;
    }
    let k = c.abs().sqrt();
    if c > 0.0 {
        let kz = k * z0;
        if kz <= -1.0 {
            f64::INFINITY
        } else {
            -kz.atanh() / k
        }
    } else {
        -(k * z0).atan() / k
    }
}

/// The Wen variable after a displacement `dx` from `y0`, exactly (see the module doc). `inv_y` is
/// `1 / Y`. Returns `None` when no bounded solution exists over `dx` (parameters or a starting
/// value outside the model's range).
pub fn advance(y0: f64, dx: f64, inv_y: f64, beta: f64, gamma: f64) -> Option<f64> {
    if dx == 0.0 {
        return Some(y0);
    }
    let s = dx.signum();
    let mut z = s * y0;
    let mut u = dx.abs() * inv_y;
    if z < 0.0 {
        let c = beta - gamma;
        let need = to_zero(z, c);
        if u < need {
            return piece(z, u, c).map(|z| s * z);
        }
        u -= need;
        z = 0.0;
    }
    piece(z, u, beta + gamma).map(|z| s * z)
}

/// [`advance`] on L lanes: `y0 + Y-map(dx)` per lane, `NaN` where no bounded solution exists.
///
/// `k_load` is `sqrt(beta + gamma)`, `k_unload` is `sqrt(gamma - beta)` (each 0 where its square is
/// not positive; see [`rates`]). The two common cases are done with the addition theorems, in
/// vectorizable arithmetic:
/// - loading (`z0 = sgn(dx) y0 >= 0`: `y` grows toward the direction of motion), `tanh(atanh(k z0) +
///   k u) = (k z0 + T) / (1 + k z0 T)`, `T = tanh(k u) = (1 - e) / (1 + e)`, `e = exp(-2 k u)`: one
///   exponential, no `atanh`, valid above saturation too (the coth piece has the same theorem);
/// - unloading without reaching 0 (`z0 < 0`, the creep of a stuck deck back and forth),
///   `tan(atan(k z0) + k u) = (k z0 + T) / (1 - k z0 T)`, `T = tan(k u)` by its Taylor series for
///   `k u <= 1/4` (eleven terms, within 1e-16), which stays on this piece exactly while `T <= -k z0`.
///
/// Other lanes (crossing 0 within `dx`, longer unloading, unusual `beta` and `gamma`) take
/// [`advance`]. Each lane computes what it would alone.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // lane-wise
#[allow(clippy::too_many_arguments)] // the map's constants, lane-wise
pub fn advance_lanes<const L: usize>(y0: Lanes<L>, dx: Lanes<L>, inv_y: Lanes<L>, beta: Lanes<L>, gamma: Lanes<L>, k_load: Lanes<L>, k_unload: Lanes<L>) -> Lanes<L> {
    let one = Lanes::splat(1.0);
    let mut s = [0.0; L];
    for i in 0..L {
        s[i] = if dx.0[i] < 0.0 { -1.0 } else { 1.0 };
    }
    let s = Lanes(s);
    let z0 = s * y0;
    let u = dx.abs() * inv_y;
    let load: [bool; L] = std::array::from_fn(|i| (z0.0[i] >= 0.0) & (k_load.0[i] > 0.0));
    if load.iter().all(|l| *l) {
        // Every lane loads (the common case while the decks slide): the unloading piece would be
        // computed and not picked, and no lane takes the general map (it needs a lane off both
        // pieces), so the result is the same bits without them.
        let (num, den) = loading(s, z0, u, k_load);
        return Lanes::select(dx.eq(Lanes::splat(0.0)), y0, num / den);
    }
    // Unloading, short of 0.
    let w = k_unload * u;
    let t = tan_small(w);
    let kzu = k_unload * z0;
    // Which piece each lane is on, without branches (`&`, not `&&`), so that the choice below is a
    // blend of whole registers and one division serves both pieces: the quotient a lane keeps is
    // the same two operands divided, so the same bits, as when each piece had its own division.
    // Crossing 0 within `dx`, longer unloading, unusual `beta` and `gamma`: the general map.
    let mut general = [false; L];
    for i in 0..L {
        let (zi, ti, wi) = (z0.0[i], t.0[i], w.0[i]);
        let unload = (zi < 0.0) & (k_unload.0[i] > 0.0) & (wi <= 0.25) & (ti <= -kzu.0[i]);
        general[i] = !(load[i] | unload) & (dx.0[i] != 0.0);
    }
    let (unum, uden) = (s * (kzu + t), k_unload * (one - kzu * t));
    // No lane loads: the loading piece (its exponential) would not be picked.
    let (num, den) = if load.iter().any(|l| *l) {
        let (lnum, lden) = loading(s, z0, u, k_load);
        (Lanes::select(load, lnum, unum), Lanes::select(load, lden, uden))
    } else {
        (unum, uden)
    };
    let mut y = Lanes::select(dx.eq(Lanes::splat(0.0)), y0, num / den).0;
    if general.iter().any(|g| *g) {
        for i in 0..L {
            if general[i] {
                y[i] = advance(y0.0[i], dx.0[i], inv_y.0[i], beta.0[i], gamma.0[i]).unwrap_or(f64::NAN);
            }
        }
    }
    Lanes(y)
}

/// The loading piece of [`advance_lanes`] (`z0 >= 0`): the numerator and denominator of its tanh
/// form, with `s` the sign of `dx`, `z0 = s y0` and `u = |dx| / Y`. A function, not a closure, so
/// that it is inlined into the caller's AVX2 code: as a closure it was compiled apart, without
/// AVX2 (callgrind, the raw loop at 2 ms: 7 % of the step's instructions).
#[inline(always)]
fn loading<const L: usize>(s: Lanes<L>, z0: Lanes<L>, u: Lanes<L>, k_load: Lanes<L>) -> (Lanes<L>, Lanes<L>) {
    let one = Lanes::splat(1.0);
    let kz = k_load * z0;
    let e = (Lanes::splat(-2.0) * k_load * u).exp_nonpositive();
    let (p, q) = (one + e, one - e);
    (s * (kz * p + q), k_load * (p + kz * q))
}

/// `tan(w)` for `0 <= w <= 1/4` by its Taylor series to `w^21` (the next term is below 3e-19 w;
/// within 1 ulp of libm, tested); meaningless beyond.
#[inline(always)]
fn tan_small<const L: usize>(w: Lanes<L>) -> Lanes<L> {
    // Coefficients of w^(2k+1), k = 0..10: 2^(2n) (2^(2n) - 1) |B_2n| / (2n)!.
    const C: [f64; 11] = [
        1.0,
        1.0 / 3.0,
        2.0 / 15.0,
        17.0 / 315.0,
        62.0 / 2835.0,
        1382.0 / 155_925.0,
        21_844.0 / 6_081_075.0,
        929_569.0 / 638_512_875.0,
        6_404_582.0 / 10_854_718_875.0,
        443_861_162.0 / 1_856_156_927_625.0,
        18_888_466_084.0 / 194_896_477_400_625.0,
    ];
    let w2 = w * w;
    let mut acc = Lanes::splat(C[10]);
    for k in (0..10).rev() {
        acc = acc * w2 + Lanes::splat(C[k]);
    }
    acc * w
}

/// `(sqrt(beta + gamma), sqrt(gamma - beta))`, each 0 where its square is not positive (then
/// [`advance_lanes`] takes [`advance`] on that branch).
pub fn rates(beta: f64, gamma: f64) -> (f64, f64) {
    let root = |c: f64| if c > 0.0 { c.sqrt() } else { 0.0 };
    (root(beta + gamma), root(gamma - beta))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eq. (3) along the displacement by RK4 with `n` steps: the reference the closed forms must meet.
    fn rk4(y0: f64, dx: f64, inv_y: f64, beta: f64, gamma: f64, n: usize) -> f64 {
        let f = |y: f64| inv_y * (1.0 - (beta + gamma * (y * dx).signum()) * y * y);
        let h = dx / n as f64;
        let mut y = y0;
        for _ in 0..n {
            let k1 = f(y);
            let k2 = f(y + 0.5 * h * k1);
            let k3 = f(y + 0.5 * h * k2);
            let k4 = f(y + h * k3);
            y += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        y
    }

    const INV_Y: f64 = 1.0 / 0.000254; // the model's Y, 0.01 in

    #[test]
    fn meets_a_converged_integration_on_every_branch() {
        // (beta, gamma): the model's (unloading by tan), symmetric (unloading linear), and beta > gamma (tanh both ways).
        for (beta, gamma) in [(0.1, 0.9), (0.5, 0.5), (0.7, 0.3)] {
            let ymax = 1.0 / f64::sqrt(beta + gamma);
            for y0 in [-0.999 * ymax, -0.5 * ymax, -1e-3, 0.0, 0.3 * ymax, 0.999 * ymax] {
                for dx in [-3e-3, -2.5e-4, -1e-5, 1e-6, 4e-5, 2e-4, 1e-3] {
                    let exact = advance(y0, dx, INV_Y, beta, gamma).unwrap();
                    let reference = rk4(y0, dx, INV_Y, beta, gamma, 200_000);
                    assert!((exact - reference).abs() < 1e-9, "beta {beta} gamma {gamma} y0 {y0} dx {dx}: {exact} vs {reference}");
                    assert!(exact.abs() <= ymax * (1.0 + 1e-12), "stays within the physical range");
                }
            }
        }
    }

    #[test]
    fn is_a_flow_along_the_path() {
        // Moving a then b in the same direction is moving a + b, across the switch at y = 0 too.
        let (beta, gamma) = (0.1, 0.9);
        for (y0, a, b) in [(-0.8, 1e-4, 3e-4), (0.2, -5e-5, -4e-4), (-0.99, 2e-6, 7e-6), (0.9, -1e-3, -1e-3)] {
            let two = advance(advance(y0, a, INV_Y, beta, gamma).unwrap(), b, INV_Y, beta, gamma).unwrap();
            let one = advance(y0, a + b, INV_Y, beta, gamma).unwrap();
            assert!((two - one).abs() < 1e-12, "{y0} {a} {b}: {two} vs {one}");
        }
        assert_eq!(advance(0.37, 0.0, INV_Y, beta, gamma), Some(0.37));
        // A long slide saturates at the bound, 1/sqrt(beta + gamma) = 1 here, in the direction of motion.
        assert!((advance(-1.0, 0.05, INV_Y, beta, gamma).unwrap() - 1.0).abs() < 1e-15);
        assert!((advance(1.0, -0.05, INV_Y, beta, gamma).unwrap() + 1.0).abs() < 1e-15);
    }

    #[test]
    fn lanes_agree_with_the_scalar_map() {
        // The addition-theorem form of the loading piece against atanh/tanh, on every branch, four
        // lanes at a time; and a lane alone computes what it computes among others.
        for (beta, gamma) in [(0.1, 0.9), (0.5, 0.5), (0.7, 0.3), (-0.6, 0.1)] {
            let (k, ku) = rates(beta, gamma);
            let l4 = |x: f64| Lanes::<4>::splat(x);
            for y0 in [-1.0, -0.5, -1e-3, 0.0, 0.3, 0.999, 1.0] {
                let dxs = [-3e-3, -2.5e-4, -1e-9, 0.0];
                let dxs2 = [1e-9, 4e-5, 2e-4, 5e-2];
                // Short unloading (the series), and just past the switch at 0.
                let dxs3 = [-2e-6, -4e-5, -6e-5, 3e-5];
                // Every lane on one side (for y0 > 0: all unloading), as `dxs2` is all loading:
                // the branches that skip the piece no lane takes.
                let dxs4 = [-2e-6, -4e-5, -6e-5, -1e-9];
                for d in [dxs, dxs2, dxs3, dxs4] {
                    let y = advance_lanes(l4(y0), Lanes(d), l4(INV_Y), l4(beta), l4(gamma), l4(k), l4(ku));
                    for (i, &dx) in d.iter().enumerate() {
                        let want = advance(y0, dx, INV_Y, beta, gamma).unwrap_or(f64::NAN);
                        let got = y.0[i];
                        assert!((got - want).abs() < 1e-14 || (got.is_nan() && want.is_nan()), "beta {beta} gamma {gamma} y0 {y0} dx {dx}: {got} vs {want}");
                        let alone = advance_lanes(Lanes([y0]), Lanes([dx]), Lanes([INV_Y]), Lanes([beta]), Lanes([gamma]), Lanes([k]), Lanes([ku])).0[0];
                        assert!(alone.to_bits() == got.to_bits() || (alone.is_nan() && got.is_nan()));
                    }
                }
            }
        }
    }

    #[test]
    fn tan_series_is_accurate_on_its_range() {
        // The Taylor series by Horner's scheme against libm's tan, on 0 <= w <= 1/4.
        let mut worst = 0.0f64;
        for i in 1..=100_000 {
            let w = 0.25 * i as f64 / 100_000.0;
            let got = tan_small(Lanes::<1>([w])).0[0];
            worst = worst.max((got / w.tan() - 1.0).abs());
        }
        assert!(worst < 2.3e-16, "relative error {worst}");
        assert_eq!(tan_small(Lanes::<1>([0.0])).0[0], 0.0);
    }

    #[test]
    fn says_when_no_bounded_solution_exists() {
        // gamma > beta with beta + gamma < 0 is outside the model; so is a start below -1/sqrt(c) for c > 0.
        assert_eq!(advance(0.5, 1.0, INV_Y, -0.6, 0.1), None);
        assert_eq!(advance(-2.0, 1.0, INV_Y, 0.7, 0.3), None);
    }
}
