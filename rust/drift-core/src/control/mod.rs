//! The paper's controllers: the slip-input LQR (docs/model.md §8) and the sliding-mode wheel-torque
//! controller built on it (docs/model.md §9).

pub mod lqr;
pub mod smc;

pub use lqr::{care, LqrWeights, SlipLqr};
pub use smc::SlidingModeController;
