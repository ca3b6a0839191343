//! The paper's controllers: the slip-input LQR (docs/model.md §8) and the sliding-mode wheel-torque
//! controller built on it (docs/model.md §9); and a torque LQR at the control rate for cars whose
//! wheels cannot follow the paper's wheel-speed loop ([`torque_lqr`]).

pub mod lqr;
pub mod smc;
pub mod torque_lqr;

pub use lqr::{care, LqrWeights, SlipLqr};
pub use smc::SlidingModeController;
pub use torque_lqr::{TorqueLqr, TorqueLqrWeights};
