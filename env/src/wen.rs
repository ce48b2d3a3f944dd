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
//! This is the building block of a step that integrates `(x, v)` and takes `y` from the path (issue 14);
//! the physics does not use it yet.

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
    fn says_when_no_bounded_solution_exists() {
        // gamma > beta with beta + gamma < 0 is outside the model; so is a start below -1/sqrt(c) for c > 0.
        assert_eq!(advance(0.5, 1.0, INV_Y, -0.6, 0.1), None);
        assert_eq!(advance(-2.0, 1.0, INV_Y, 0.7, 0.3), None);
    }
}
