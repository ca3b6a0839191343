//! Magic-formula tires with a friction circle (docs/model.md §3).
//!
//! The force direction comes from the slip velocity (V_x − ω r, V_y) and the slip magnitude
//! from |slip velocity| / d(ω r), d = max(|ω r|, ε) smoothed below ε ([`slip_denominator`];
//! docs/model.md §3, choice). For ω r ≥ ε these are exactly the
//! theoretical slips s_x = (V_x − ω r)/(ω r), s_y = V_y/(ω r). The edge cases:
//!
//! * s → 0: μ(s)/s → D C B, so μ_x = −s_x μ(s)/s → 0 smoothly (no direction is needed);
//! * locked wheel (ω = 0): the slip is |slip velocity| / ε, large, and μ → D sin(C π/2),
//!   opposing the slip velocity;
//! * ω < 0: the slip velocity still sets the direction, |ω r| the magnitude; the force stays
//!   continuous (and twice differentiable) through ω = 0 because d is;
//! * V_x ≤ 0: nothing special: the slip velocity is finite and the force opposes it.
//!
//! |μ| = |D sin(C atan(B s − E(B s − atan(B s))))| ≤ D always, so |f| ≤ D f_z and never NaN for
//! finite inputs.

use crate::Scalar;

/// Floor ε of the slip-magnitude denominator (see [`slip_denominator`]), m/s.
pub const SLIP_SPEED_FLOOR: f64 = 0.1;

/// Below this slip magnitude μ(s)/s is evaluated by its Taylor series (exact to 1e-13).
pub(crate) const SMALL_SLIP: f64 = 1e-4;

/// The slip denominator: |ω r| where |ω r| ≥ ε, and below it the even quartic
/// 3ε/8 + 3w²/(4ε) − w⁴/(8ε³), which meets |w| at ±ε with equal value, slope and curvature.
/// A plain max(|ω r|, ε) has a kink there that costs RK4 its order whenever a wheel locks or
/// reverses; the blend keeps the theoretical slips exact wherever |ω r| ≥ ε.
#[inline(always)]
pub fn slip_denominator<T: Scalar>(rim_speed: T) -> T {
    let eps = SLIP_SPEED_FLOOR;
    T::branch(
        rim_speed.abs().at_least(eps),
        || rim_speed.abs(),
        || {
            let w2 = rim_speed * rim_speed;
            w2 * (w2 * (-1.0 / (8.0 * eps * eps * eps)) + 3.0 / (4.0 * eps)) + 3.0 * eps / 8.0
        },
    )
}

/// Magic-formula coefficients: μ(s) = D sin(C atan(B s − E(B s − atan(B s)))), as numbers
/// (`MagicFormula`, the default) or one tire per SIMD lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MagicFormula<T = f64> {
    /// Stiffness factor B.
    pub b: T,
    /// Shape factor C, in (0, 2).
    pub c: T,
    /// Peak friction D.
    pub d: T,
    /// Curvature factor E, in [0, 1] (0: the paper's formula D sin(C atan(B s))).
    pub e: T,
}

impl MagicFormula {
    /// The same tire with its coefficients as `T` (for dual-number states or SIMD lanes).
    #[inline(always)]
    pub fn lift<T: Scalar>(&self) -> MagicFormula<T> {
        MagicFormula { b: T::splat(self.b), c: T::splat(self.c), d: T::splat(self.d), e: T::splat(self.e) }
    }

    /// dμ/ds = D C cos(C atan x) / (1 + x²) · dx/ds, dx/ds = B (1 − E + E / (1 + B² s²)).
    pub fn mu_slope(&self, s: f64) -> f64 {
        let bs = self.b * s;
        let x = self.curved(bs);
        let dx_ds = self.b * (1.0 - self.e + self.e / (1.0 + bs * bs));
        self.d * self.c * (self.c * x.atan()).cos() / (1.0 + x * x) * dx_ds
    }
}

impl<T: Scalar> MagicFormula<T> {
    /// The argument of the outer atan, x = B s − E(B s − atan(B s)); B s itself when E = 0.
    #[inline(always)]
    fn curved(&self, bs: T) -> T {
        T::branch(self.e.is_zero(), || bs, || bs - (bs - bs.atan()) * self.e)
    }

    /// Total friction coefficient μ(s) = D sin(C atan(x)), x = B s − E(B s − atan(B s)).
    #[inline(always)]
    pub fn mu(&self, s: T) -> T {
        self.curved(s * self.b).sin_c_atan(self.c) * self.d
    }

    /// k of the small-slip series μ(s)/s ≈ D B (C − k s²): sin(C atan x)/(B s) =
    /// C − (B s)² (C/3 + C³/6 + E C/3) + O(s⁴), as x = B s − E (B s)³/3 + O(s⁵).
    #[inline(always)]
    pub(crate) fn series_coefficient(&self) -> T {
        let c = self.c;
        self.b * self.b * (c / 3.0 + c * c * c / 6.0 + self.e * c / 3.0)
    }

    /// μ(s)/s, finite at s = 0 (where it is D C B), from s² so that it is smooth there.
    #[inline(always)]
    pub fn mu_over_slip(&self, slip_sq: T) -> T {
        // The exact side is computed first, outside the branch, so that it is compiled inline
        // (on lanes, where every call computes it; the series is the rare side).
        let s = slip_sq.sqrt();
        let exact = self.mu(s) / s;
        T::branch(
            slip_sq.below(SMALL_SLIP * SMALL_SLIP),
            || (self.c - slip_sq * self.series_coefficient()) * (self.d * self.b),
            || exact,
        )
    }

    /// Friction coefficients (μ_x, μ_y) = −(s_x, s_y) μ(s)/s for given theoretical slips.
    #[inline(always)]
    pub fn friction_from_slips(&self, slip_x: T, slip_y: T) -> [T; 2] {
        let g = self.mu_over_slip(slip_x * slip_x + slip_y * slip_y);
        [-slip_x * g, -slip_y * g]
    }

    /// Slips (s_x, s_y) of a wheel with contact-point velocity (v_x, v_y) in its own frame and
    /// circumferential speed ω r, with the slip-magnitude floor ε (module docs).
    #[inline(always)]
    pub fn slips(v_x: T, v_y: T, rim_speed: T) -> [T; 2] {
        let denom = slip_denominator(rim_speed);
        [(v_x - rim_speed) / denom, v_y / denom]
    }

    /// Friction coefficients (μ_x, μ_y) in the wheel frame; multiply by f_z for the force.
    #[inline(always)]
    pub fn friction(&self, v_x: T, v_y: T, rim_speed: T) -> [T; 2] {
        let [sx, sy] = Self::slips(v_x, v_y, rim_speed);
        self.friction_from_slips(sx, sy)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    const PAPER: MagicFormula = MagicFormula { b: 7.0, c: 1.6, d: 1.0, e: 0.0 };
    // The 1/10-scale car's tire (VehicleParams::tenth_scale): E = 1.
    const TENTH: MagicFormula = MagicFormula { b: 4.5, c: 1.8, d: 0.35, e: 1.0 };

    #[test]
    fn zero_slip_gives_zero_force_and_the_linear_stiffness() {
        assert_eq!(PAPER.friction(5.0, 0.0, 5.0), [0.0, 0.0]);
        assert_relative_eq!(PAPER.mu_over_slip(0.0), 7.0 * 1.6, max_relative = 1e-15);
        // The Taylor branch joins the exact one.
        let s = SMALL_SLIP * 1.000_001;
        let exact = PAPER.mu(s) / s;
        assert_relative_eq!(PAPER.mu_over_slip((SMALL_SLIP * 0.999_999).powi(2)), exact, max_relative = 1e-10);
    }

    #[test]
    fn locked_wheel_slides_at_the_sliding_friction_opposing_the_velocity() {
        let [mx, my] = PAPER.friction(7.0, 0.0, 0.0);
        let sliding = (1.6 * std::f64::consts::FRAC_PI_2).sin();
        assert_relative_eq!(mx, -PAPER.mu(7.0 / slip_denominator(0.0)), max_relative = 1e-14);
        assert_relative_eq!(mx, -sliding, max_relative = 2e-3);
        assert_eq!(my, 0.0);
        let [mx, my] = PAPER.friction(3.0, -4.0, 0.0);
        assert_relative_eq!(mx / my, 3.0 / -4.0, max_relative = 1e-12);
        assert!(mx < 0.0 && my > 0.0);
    }

    #[test]
    fn backward_spinning_wheel_and_reversing_car_oppose_the_slip_velocity() {
        // ω < 0 while moving forwards: the contact patch slides forwards, force backwards.
        let [mx, _] = PAPER.friction(5.0, 0.0, -2.0);
        assert!(mx < -0.5);
        // V_x < 0 with a wheel rolling forwards: slides backwards, force forwards.
        let [mx, _] = PAPER.friction(-1.0, 0.0, 2.0);
        assert!(mx > 0.5);
        // V_x = 0, wheel still: no slip, no force.
        assert_eq!(PAPER.friction(0.0, 0.0, 0.0), [0.0, 0.0]);
    }

    #[test]
    fn peak_is_d_near_slip_0_21() {
        let peak = (std::f64::consts::FRAC_PI_2 / 1.6).tan() / 7.0;
        assert_relative_eq!(peak, 0.2138, epsilon = 1e-4);
        assert_relative_eq!(PAPER.mu(peak), 1.0, max_relative = 1e-14);
        assert!(PAPER.mu_slope(peak).abs() < 1e-12);
    }

    #[test]
    fn curvature_factor_moves_the_peak_and_keeps_the_small_slip_series_exact() {
        // E = 1: x = atan(B s), the peak where C atan(x) = π/2.
        let peak = (std::f64::consts::FRAC_PI_2 / 1.8).tan().tan() / 4.5;
        assert_relative_eq!(peak, 0.5579, epsilon = 1e-4);
        assert_relative_eq!(TENTH.mu(peak), 0.35, max_relative = 1e-14);
        assert!(TENTH.mu_slope(peak).abs() < 1e-12);
        // The slope is the derivative of μ, checked by central differences.
        for s in [0.01, 0.2, 1.0, 5.0] {
            let h = 1e-6;
            let numeric = (TENTH.mu(s + h) - TENTH.mu(s - h)) / (2.0 * h);
            assert_relative_eq!(TENTH.mu_slope(s), numeric, max_relative = 1e-6);
        }
        let s = SMALL_SLIP * 1.000_001;
        let exact = TENTH.mu(s) / s;
        assert_relative_eq!(TENTH.mu_over_slip((SMALL_SLIP * 0.999_999).powi(2)), exact, max_relative = 1e-10);
        // E = 0 is the paper's formula, bit for bit.
        assert_eq!(MagicFormula { e: 0.0, ..TENTH }.mu(0.3), (4.5f64 * 0.3).sin_c_atan(1.8) * 0.35);
    }

    proptest! {
        #[test]
        fn force_is_bounded_and_finite(
            vx in -30.0..30.0f64, vy in -30.0..30.0f64, rim in -60.0..60.0f64,
            d in 0.1..1.5f64, c in 0.5..1.99f64, b in 1.0..20.0f64, e in 0.0..1.0f64,
        ) {
            let tire = MagicFormula { b, c, d, e };
            let [mx, my] = tire.friction(vx, vy, rim);
            prop_assert!(mx.is_finite() && my.is_finite());
            prop_assert!(mx.hypot(my) <= d * (1.0 + 1e-12));
            // Friction opposes the slip velocity (never adds energy).
            prop_assert!(mx * (vx - rim) + my * vy <= 1e-12);
        }

        #[test]
        fn force_is_continuous_across_zero_wheel_speed(
            vx in -20.0..20.0f64, vy in -20.0..20.0f64, rim in -0.2..0.2f64,
        ) {
            let h = 1e-9;
            let a = PAPER.friction(vx, vy, rim - h);
            let b = PAPER.friction(vx, vy, rim + h);
            prop_assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6);
        }

        #[test]
        fn force_is_continuous_across_zero_slip(v in 0.5..30.0f64, ds in -1e-3..1e-3f64, dy in -1e-3..1e-3f64) {
            // Near s = 0 the force is small and linear in the slip: |μ| ≤ D C B s.
            let [mx, my] = PAPER.friction(v * (1.0 + ds), v * dy, v);
            let s = ds.hypot(dy);
            prop_assert!(mx.hypot(my) <= 7.0 * 1.6 * s * (1.0 + 1e-9) + 1e-15);
        }
    }
}
