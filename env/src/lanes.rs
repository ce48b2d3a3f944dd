//! `Lanes<L>`: L independent f64 values operated on together, so the compiler can vectorize the
//! physics across environments (SSE2 / AVX2).
//!
//! Every operation is the same IEEE-754 operation applied to each lane, with no fused multiply-add,
//! so lane `i` of any computation is bit-identical to the same computation on `Lanes<1>`. This is what
//! lets the single env (one lane) and the batch engine (four) share one substep function and agree bit
//! for bit. The exponential is computed here from those same operations, not by libm, for the same
//! reason.

// Lane-index loops are the point here: the same operation on lane i of every operand.
#![allow(clippy::needless_range_loop)]

use std::ops::{Add, Div, Mul, Neg, Sub};

/// L values in lock-step.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// A per-lane boolean.
pub type Mask<const L: usize> = [bool; L];

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Lanes<L>;
            #[inline(always)]
            fn $f(self, o: Lanes<L>) -> Lanes<L> {
                let mut r = [0.0; L];
                for i in 0..L {
                    r[i] = self.0[i] $op o.0[i];
                }
                Lanes(r)
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Lanes<L>;
    #[inline(always)]
    fn neg(self) -> Lanes<L> {
        self.map(|x| -x)
    }
}

impl<const L: usize> Lanes<L> {
    #[inline(always)]
    pub fn splat(x: f64) -> Lanes<L> {
        Lanes([x; L])
    }

    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Lanes<L> {
        let mut r = [0.0; L];
        for i in 0..L {
            r[i] = f(self.0[i]);
        }
        Lanes(r)
    }

    #[inline(always)]
    pub fn abs(self) -> Lanes<L> {
        self.map(f64::abs)
    }

    #[inline(always)]
    pub fn min(self, o: Lanes<L>) -> Lanes<L> {
        let mut r = [0.0; L];
        for i in 0..L {
            r[i] = if self.0[i] < o.0[i] { self.0[i] } else { o.0[i] };
        }
        Lanes(r)
    }

    #[inline(always)]
    pub fn max(self, o: Lanes<L>) -> Lanes<L> {
        let mut r = [0.0; L];
        for i in 0..L {
            r[i] = if self.0[i] > o.0[i] { self.0[i] } else { o.0[i] };
        }
        Lanes(r)
    }

    /// Clamp to `[-lim, lim]` lane-wise (`lim >= 0`).
    #[inline(always)]
    pub fn clamp_sym(self, lim: Lanes<L>) -> Lanes<L> {
        self.min(lim).max(-lim)
    }

    #[inline(always)]
    pub fn gt(self, o: Lanes<L>) -> Mask<L> {
        let mut r = [false; L];
        for i in 0..L {
            r[i] = self.0[i] > o.0[i];
        }
        r
    }

    #[inline(always)]
    pub fn eq(self, o: Lanes<L>) -> Mask<L> {
        let mut r = [false; L];
        for i in 0..L {
            r[i] = self.0[i] == o.0[i];
        }
        r
    }

    /// `mask ? a : b` lane-wise.
    #[inline(always)]
    pub fn select(mask: Mask<L>, a: Lanes<L>, b: Lanes<L>) -> Lanes<L> {
        let mut r = [0.0; L];
        for i in 0..L {
            r[i] = if mask[i] { a.0[i] } else { b.0[i] };
        }
        Lanes(r)
    }

    /// `exp(x)` for `x` in `[-40, 0]` (inputs below are clamped to -40), within 2 ulp.
    ///
    /// Cody-Waite reduction `x = k ln2 + r`, `|r| <= ln2/2`, a degree-13 Taylor polynomial for `e^r`
    /// (truncation error < 4e-18) evaluated by Estrin's scheme, and `2^k` built from its bits.
    #[inline(always)]
    pub fn exp_nonpositive(self) -> Lanes<L> {
        const LOG2E: f64 = std::f64::consts::LOG2_E;
        // ln 2 split as in fdlibm: the high part has trailing zero bits, so k * LN2_HI is exact.
        const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
        const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
        const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52: adding it rounds to an integer
        let x = self.max(Lanes::splat(-40.0));
        let t = x * Lanes::splat(LOG2E) + Lanes::splat(MAGIC);
        let k = t - Lanes::splat(MAGIC);
        let r = x - k * Lanes::splat(LN2_HI) - k * Lanes::splat(LN2_LO);
        // sum r^n / n!, n = 0..13, by Estrin's scheme: four dependent levels instead of Horner's
        // thirteen, which matters because the four RK stages need their exponentials one after another.
        const C: [f64; 14] = [
            1.0,
            1.0,
            0.5,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 720.0,
            1.0 / 5_040.0,
            1.0 / 40_320.0,
            1.0 / 362_880.0,
            1.0 / 3_628_800.0,
            1.0 / 39_916_800.0,
            1.0 / 479_001_600.0,
            1.0 / 6_227_020_800.0,
        ];
        let c = |k: usize| Lanes::<L>::splat(C[k]);
        let r2 = r * r;
        let r4 = r2 * r2;
        let r8 = r4 * r4;
        let q = |k: usize| c(k) + c(k + 1) * r;
        let s0 = q(0) + q(2) * r2;
        let s1 = q(4) + q(6) * r2;
        let s2 = q(8) + q(10) * r2;
        let s3 = q(12);
        let p = (s0 + s1 * r4) + (s2 + s3 * r4) * r8;
        // 2^k from the bits: k sits in the low mantissa bits of t (two's complement around MAGIC).
        let mut scale = [0.0; L];
        for i in 0..L {
            let ki = (t.0[i].to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64);
            scale[i] = f64::from_bits(((ki + 1023) as u64) << 52);
        }
        p * Lanes(scale)
    }
}

impl<const L: usize> Default for Lanes<L> {
    fn default() -> Self {
        Lanes::splat(0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_accurate_on_its_range() {
        let mut worst = 0.0f64;
        for i in 0..=400_000 {
            let x = -40.0 * i as f64 / 400_000.0;
            let got = Lanes::<1>([x]).exp_nonpositive().0[0];
            let want = x.exp();
            worst = worst.max(((got - want) / want).abs());
        }
        assert!(worst < 4.5e-16, "relative error {worst}");
        assert_eq!(Lanes::<1>([0.0]).exp_nonpositive().0[0], 1.0);
        assert!(Lanes::<1>([-1e9]).exp_nonpositive().0[0] > 0.0);
    }

    #[test]
    fn lanes_agree_with_one_lane_bit_for_bit() {
        let xs = [-0.0, -1e-300, -0.3466, -3.7, -39.99];
        let four = Lanes::<4>([xs[0], xs[1], xs[2], xs[3]]).exp_nonpositive();
        for i in 0..4 {
            assert_eq!(four.0[i].to_bits(), Lanes::<1>([xs[i]]).exp_nonpositive().0[0].to_bits());
        }
    }
}
