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

/// The scalar the physics is written in: `f64` in the hot loop, a dual number where exact
/// derivatives are needed (Jacobians for eigenvalues and the LQR).
pub trait Real: num_dual::DualNum<Primitive = f64> + Copy {
    /// sin(c atan(self)), the magic formula's shape, for c in (0, 2).
    fn sin_c_atan(self, c: f64) -> Self {
        (self.atan() * c).sin()
    }
}

/// The hot loop's `f64` takes the faster polynomial atan and sin (same values to a few ulp).
impl Real for f64 {
    fn sin_c_atan(self, c: f64) -> f64 {
        fastmath::sin_c_atan(self, c)
    }
}

impl<const N: usize> Real for num_dual::DualSVec64<N> {}
