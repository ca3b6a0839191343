//! The paper's controllers: the slip-input LQR (SPEC §8) and the sliding-mode wheel-torque
//! controller built on it (SPEC §9).

pub mod lqr;
pub mod smc;

pub use lqr::{care, LqrWeights, SlipLqr};
pub use smc::SlidingModeController;
