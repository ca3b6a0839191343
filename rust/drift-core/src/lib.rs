//! # drift-core
//!
//! The single-track drift model of Velenis, Frazzoli and Tsiotras, "On steady-state
//! cornering equilibria for wheeled vehicles with drift" (IEEE CDC 2009), in pure Rust:
//! magic-formula tires with a friction circle ([`tire`]), static longitudinal load transfer
//! and the torque-driven equations of motion ([`model`]), a suspension extension, an
//! adaptive integrator ([`integrate`]) and the steady-state solver ([`equilibrium`]).
//! Equations and conventions follow docs/model.md; units are SI, angles radians.

pub mod control;
pub mod env;
pub mod equilibrium;
pub mod error;
mod fastmath;
pub mod integrate;
pub mod lanes;
pub mod model;
pub mod paper;
pub mod params;
mod roots;
pub mod sim;
pub mod tire;

pub use control::{LqrWeights, SlidingModeController, SlipLqr, TorqueLqr, TorqueLqrWeights};
pub use equilibrium::{
    drifting_equilibrium, drifting_equilibrium_of, four_wheel_steady_states, steady_states, steady_states_of,
    Drivetrain, Equilibrium,
};
pub use error::{DriftError, Result};
pub use integrate::Integrator;
pub use model::{BaseModel, Dynamics, FourWheelModel, Planar, PlanarModel, Steering, SuspensionModel};
pub use num_dual::DualStruct;
pub use params::VehicleParams;

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number the equations are written over once: `f64` in the hot loop, a dual number where
/// exact derivatives are needed, or [`lanes`]' vector of one `f64` per SIMD lane. A branch on a
/// value is a [`Scalar::select`]: a number takes one side, lanes take each lane's own, so an
/// equation's `f64` and lane instances agree bit for bit.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// One flag per value: a `bool`, or one per lane.
    type Mask: Copy;
    /// `value` as this scalar (in every lane).
    fn splat(value: f64) -> Self;
    /// Where the value (its real part) is below `bound`.
    fn below(self, bound: f64) -> Self::Mask;
    /// Where it is above `bound`.
    fn above(self, bound: f64) -> Self::Mask;
    /// Where it is at least `bound`.
    fn at_least(self, bound: f64) -> Self::Mask;
    /// Where it is zero.
    fn is_zero(self) -> Self::Mask;
    /// `yes()` where `mask` holds, else `no()`. Lanes compute both sides and blend them.
    fn select(mask: Self::Mask, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self;
    /// [`Scalar::select`] for a condition that is mostly the same in every lane (a parameter, a
    /// rare case): lanes compute both sides only when they differ.
    fn branch(mask: Self::Mask, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self {
        Self::select(mask, yes, no)
    }
    /// |x|.
    fn abs(self) -> Self;
    /// √x.
    fn sqrt(self) -> Self;
    /// libm's atan x.
    fn atan(self) -> Self;
    /// libm's (sin x, cos x).
    fn sin_cos(self) -> (Self, Self);
    /// libm's cos x.
    fn cos(self) -> Self;
    /// libm's tanh x.
    fn tanh(self) -> Self;
    /// max(x, bound), as `f64::max`.
    fn max(self, bound: f64) -> Self;
    /// self / `constant`, for a divisor that is a parameter (no derivative part): a dual
    /// number divides its parts by the real value, as it does by a plain `f64`, so that its
    /// derivatives round as they did before the parameters were scalars too.
    fn div_constant(self, constant: Self) -> Self {
        self / constant
    }
    /// sin(c atan(self)), the magic formula's shape, for c in (0, 2): for `f64` and lanes the
    /// Cephes polynomials (a few ulp from libm, and faster), for dual numbers libm's.
    fn sin_c_atan(self, c: Self) -> Self;
}

/// The scalar of the derivatives: `f64` or a dual number, whose branches follow the real part.
pub trait Real: num_dual::DualNum<Primitive = f64> + Scalar<Mask = bool> {}

impl Scalar for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(value: f64) -> Self {
        value
    }
    #[inline(always)]
    fn below(self, bound: f64) -> bool {
        self < bound
    }
    #[inline(always)]
    fn above(self, bound: f64) -> bool {
        self > bound
    }
    #[inline(always)]
    fn at_least(self, bound: f64) -> bool {
        self >= bound
    }
    #[inline(always)]
    fn is_zero(self) -> bool {
        self == 0.0
    }
    #[inline(always)]
    fn select(mask: bool, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self {
        if mask {
            yes()
        } else {
            no()
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        f64::cos(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline(always)]
    fn max(self, bound: f64) -> Self {
        f64::max(self, bound)
    }
    // Kept out of line: with the kernel copied into each tire the single env measured ~6 % slower.
    #[inline(never)]
    fn sin_c_atan(self, c: Self) -> Self {
        fastmath::sin_c_atan(self, c)
    }
}

impl Real for f64 {}

/// `std::array::from_fn` for the equations' arrays, always inlined: in the lanes' AVX2 build a
/// `from_fn` the compiler keeps out of line is compiled without the AVX2 features (perf: 4-5 %
/// of the vector env in the integrator's stage sums).
#[inline(always)]
pub(crate) fn each<T: Scalar, const N: usize>(mut value: impl FnMut(usize) -> T) -> [T; N] {
    let mut out = [T::splat(0.0); N];
    for (i, slot) in out.iter_mut().enumerate() {
        *slot = value(i);
    }
    out
}

impl<const N: usize> Scalar for num_dual::DualSVec64<N> {
    type Mask = bool;
    fn splat(value: f64) -> Self {
        Self::from(value)
    }
    fn below(self, bound: f64) -> bool {
        num_dual::DualStruct::re(&self) < bound
    }
    fn above(self, bound: f64) -> bool {
        num_dual::DualStruct::re(&self) > bound
    }
    fn at_least(self, bound: f64) -> bool {
        num_dual::DualStruct::re(&self) >= bound
    }
    fn is_zero(self) -> bool {
        num_dual::DualStruct::re(&self) == 0.0
    }
    fn select(mask: bool, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self {
        if mask {
            yes()
        } else {
            no()
        }
    }
    fn abs(self) -> Self {
        // num-traits' Signed::abs of a dual number: flipped unless the real part's sign is +.
        if num_dual::DualStruct::re(&self).is_sign_positive() {
            self
        } else {
            -self
        }
    }
    fn sqrt(self) -> Self {
        <Self as num_dual::DualNum>::sqrt(&self)
    }
    fn atan(self) -> Self {
        <Self as num_dual::DualNum>::atan(&self)
    }
    fn sin_cos(self) -> (Self, Self) {
        <Self as num_dual::DualNum>::sin_cos(&self)
    }
    fn cos(self) -> Self {
        <Self as num_dual::DualNum>::cos(&self)
    }
    fn tanh(self) -> Self {
        <Self as num_dual::DualNum>::tanh(&self)
    }
    fn div_constant(self, constant: Self) -> Self {
        self / num_dual::DualStruct::re(&constant)
    }
    fn max(self, bound: f64) -> Self {
        if num_dual::DualStruct::re(&self) >= bound {
            self
        } else {
            Self::from(bound)
        }
    }
    fn sin_c_atan(self, c: Self) -> Self {
        <Self as num_dual::DualNum>::sin(&(<Self as num_dual::DualNum>::atan(&self) * c))
    }
}

impl<const N: usize> Real for num_dual::DualSVec64<N> {}
