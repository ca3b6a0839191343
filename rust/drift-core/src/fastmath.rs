//! sin(C atan(x)) for the magic formula in the hot loop, from the Cephes polynomials
//! (S. L. Moshier's Cephes Math Library): within a few ulp of libm's atan and sin. Sampled by
//! perf, libm's pair took 44 % of the integrator's time and these 38 %.

// The constants are written as published, with more digits than a double holds.
#![allow(clippy::excessive_precision)]

use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
use std::ops::{Add, Mul};

use crate::Scalar;

/// π/2 − f64(π/2): the bits of π/2 a double drops.
pub(crate) const PI_2_LOW: f64 = 6.123233995736765886130e-17;
/// π − f64(π).
pub(crate) const PI_LOW: f64 = 1.2246467991473531772e-16;
/// tan(3π/8).
pub(crate) const TAN_3PI_8: f64 = 2.41421356237309504880;

/// Numerator of atan's rational on the reduced argument, in t² (highest power first).
pub(crate) const ATAN_P: [f64; 5] = [
    -8.750608600031904122785e-1,
    -1.615753718733365076637e1,
    -7.500855792314704667340e1,
    -1.228866684490136173410e2,
    -6.485021904942025371773e1,
];
/// Its denominator, monic.
pub(crate) const ATAN_Q: [f64; 6] = [
    1.0,
    2.485846490142306297962e1,
    1.650270098316988542046e2,
    4.328810604912902668951e2,
    4.853903996359136964868e2,
    1.945506571482613964425e2,
];
/// cos t = 1 − t²/2 + t⁴ P(t²) on [0, π/4].
pub(crate) const COS_P: [f64; 6] = [
    -1.13585365213876817300e-11,
    2.08757008419747316778e-9,
    -2.75573141792967388112e-7,
    2.48015872888517045348e-5,
    -1.38888888888730564116e-3,
    4.16666666666665929218e-2,
];
/// sin t = t + t³ P(t²) on [0, π/4].
pub(crate) const SIN_P: [f64; 6] = [
    1.58962301576546568060e-10,
    -2.50507477628578072866e-8,
    2.75573136213857245213e-6,
    -1.98412698295895385996e-4,
    8.33333333332211858878e-3,
    -1.66666666666666307295e-1,
];

/// The polynomial with coefficients `c` (highest power first) at `z`, by Horner's rule: the
/// scalar and the SIMD-lane kernels share it, so both round alike.
#[inline(always)]
pub(crate) fn horner<T: Copy + Mul<Output = T> + Mul<f64, Output = T> + Add<f64, Output = T>>(z: T, c: &[f64]) -> T {
    let mut acc = z * c[0] + c[1];
    for &k in &c[2..] {
        acc = acc * z + k;
    }
    acc
}

/// atan x (Cephes atan: reduction to |t| ≤ 0.66, then a 4/5 rational in t²).
#[inline(always)]
pub fn atan<T: Scalar>(x: T) -> T {
    let a = x.abs();
    let (far, mid) = (a.above(TAN_3PI_8), a.above(0.66));
    let pick = |far_v: f64, mid_v: f64, near_v: f64| {
        T::select(far, || T::splat(far_v), || T::select(mid, || T::splat(mid_v), || T::splat(near_v)))
    };
    let (base, low) = (pick(FRAC_PI_2, FRAC_PI_4, 0.0), pick(PI_2_LOW, 0.5 * PI_2_LOW, 0.0));
    let t = T::select(far, || T::splat(-1.0) / a, || T::select(mid, || (a - 1.0) / (a + 1.0), || a));
    let z = t * t;
    let r = base + ((t * (z * horner(z, &ATAN_P) / horner(z, &ATAN_Q)) + t) + low);
    T::select(x.below(0.0), || -r, || r)
}

/// sin θ for θ in [0, π] (Cephes sin and cos kernels on [0, π/4]). The folds π − θ and
/// π/2 − θ are exact (Sterbenz) and the dropped bits of π are added back.
#[inline(always)]
pub fn sin_0_pi<T: Scalar>(theta: T) -> T {
    let t = T::select(theta.above(FRAC_PI_2), || (T::splat(PI) - theta) + PI_LOW, || theta);
    T::select(
        t.above(FRAC_PI_4),
        || {
            let c = (T::splat(FRAC_PI_2) - t) + PI_2_LOW;
            let z = c * c;
            T::splat(1.0) - z * 0.5 + z * z * horner(z, &COS_P)
        },
        || {
            let z = t * t;
            t + t * z * horner(z, &SIN_P)
        },
    )
}

/// sin(c atan x) for c in (0, 2), the magic formula's shape.
#[inline(always)]
pub fn sin_c_atan<T: Scalar>(x: T, c: T) -> T {
    let s = sin_0_pi(c * atan(x.abs()));
    T::select(x.below(0.0), || -s, || s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// |a − b| in units of the last place of b.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        (a - b).abs() / (b.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)
    }

    #[test]
    fn atan_is_within_two_ulp_of_libm() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut worst: f64 = 0.0;
        for _ in 0..1_000_000 {
            // Log-uniform magnitudes from 1e-8 to 1e8 cover every branch.
            let x = 10f64.powf(rng.random_range(-8.0..8.0)) * if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            worst = worst.max(ulps(atan(x), x.atan()));
        }
        for x in [0.0, 0.66, 0.6600000000000001, TAN_3PI_8, 1.0, 1e300, f64::INFINITY] {
            worst = worst.max(ulps(atan(x), x.atan()));
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        assert!(atan(f64::NAN).is_nan());
    }

    #[test]
    fn sin_is_within_two_ulp_of_libm_on_zero_to_pi() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut worst: f64 = 0.0;
        for _ in 0..1_000_000 {
            let t = rng.random_range(0.0..PI);
            worst = worst.max(ulps(sin_0_pi(t), t.sin()));
        }
        for t in [0.0, 1e-300, FRAC_PI_4, FRAC_PI_2, 3.0, PI] {
            // Near π the result is tiny and carries the rounding of f64(π): compare absolutely.
            let err = (sin_0_pi(t) - t.sin()).abs();
            assert!(err <= 2.0 * f64::EPSILON * t.sin().max(f64::EPSILON), "t {t}: {err:e}");
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
    }

    #[test]
    fn sin_c_atan_matches_libm_over_the_tire_domain() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..200_000 {
            let x = 10f64.powf(rng.random_range(-8.0..6.0));
            let c = rng.random_range(0.05..1.99);
            let theta = c * x.atan();
            let want = theta.sin();
            let got = sin_c_atan(x, c);
            // Near θ = π a few ulp of θ are many ulp of sin θ: allow for the conditioning.
            let scale = want.abs() + theta * theta.cos().abs();
            assert!((got - want).abs() <= 4.0 * f64::EPSILON * scale, "x {x}, c {c}: {got} vs {want}");
            assert_eq!(sin_c_atan(-x, c), -got);
        }
    }
}
