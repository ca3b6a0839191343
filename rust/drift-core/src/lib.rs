//! # drift-core
//!
//! The single-track drift model of Velenis, Frazzoli and Tsiotras, "On steady-state
//! cornering equilibria for wheeled vehicles with drift" (IEEE CDC 2009), in pure Rust:
//! magic-formula tires with a friction circle ([`tire`]), static longitudinal load transfer
//! and the torque-driven equations of motion ([`model`]), a suspension extension, a
//! stiffness-aware integrator ([`integrate`]) and the steady-state solver ([`equilibrium`]).
//! Equations and conventions follow the project's SPEC; units are SI, angles radians.

pub mod control;
pub mod env;
pub mod equilibrium;
pub mod error;
pub mod integrate;
pub mod model;
pub mod params;
mod roots;
pub mod sim;
pub mod tire;

pub use control::{LqrWeights, SlidingModeController, SlipLqr};
pub use equilibrium::{steady_states, Drivetrain, Equilibrium};
pub use error::{DriftError, Result};
pub use integrate::Integrator;
pub use model::{BaseModel, Dynamics, Steering, SuspensionModel};
pub use params::VehicleParams;
pub use num_dual::DualStruct;

/// The scalar the physics is written in: `f64` in the hot loop, a dual number where exact
/// derivatives are needed (Jacobians for eigenvalues and the LQR).
pub trait Real: num_dual::DualNum<Primitive = f64> + Copy {}
impl<T: num_dual::DualNum<Primitive = f64> + Copy> Real for T {}
