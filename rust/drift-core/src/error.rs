//! The one error type of the core crate.

use thiserror::Error;

/// Everything that can go wrong in the core, with the data needed to say why.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DriftError {
    /// A vehicle parameter is out of its physical range.
    #[error("invalid vehicle parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter, as in [`crate::VehicleParams`].
        name: String,
        /// The rejected value.
        value: f64,
        /// The allowed range, in words.
        reason: String,
    },
    /// A function argument (not a vehicle parameter) is out of range or of the wrong shape.
    #[error("invalid argument {name}: {reason}")]
    InvalidArgument {
        /// Name of the argument.
        name: String,
        /// What was given and what is allowed, in words.
        reason: String,
    },
    /// The triple (R, V, β) has no steady state; `reason` names the condition that failed.
    #[error("no steady state at R = {radius} m, V = {speed} m/s, beta = {sideslip_deg:.3} deg: {reason}")]
    NoSteadyState {
        /// Turn radius R, m.
        radius: f64,
        /// Speed V, m/s.
        speed: f64,
        /// Sideslip β, degrees (for the message only).
        sideslip_deg: f64,
        /// The condition that failed.
        reason: String,
    },
    /// A controller cannot be designed (weights not positive definite, no stabilising
    /// Riccati solution).
    #[error("controller design failed: {reason}")]
    ControllerDesign {
        /// What failed.
        reason: String,
    },
    /// The integrator would need a step below its floor to hold its tolerance: the model is
    /// too stiff for it (for example wheel inertias many orders below a car's).
    #[error("the integrator would need a step below {min_step} s to hold its tolerance: {reason}")]
    StepTooSmall {
        /// The floor, s.
        min_step: f64,
        /// What made the model that stiff.
        reason: String,
    },
    /// The state left the finite numbers during a simulation.
    #[error("simulation produced a non-finite state at t = {time} s: {reason}")]
    NonFinite {
        /// Simulated time at which it happened, s.
        time: f64,
        /// What was non-finite.
        reason: String,
    },
}

impl DriftError {
    /// [`DriftError::InvalidArgument`] for a rejected number: "got {value}, {rule}".
    pub fn invalid_argument(name: &str, value: f64, rule: &str) -> Self {
        Self::InvalidArgument { name: name.to_owned(), reason: format!("got {value}, {rule}") }
    }

    /// [`DriftError::InvalidArgument`] with a free-form reason (shapes, names).
    pub fn invalid(name: &str, reason: impl Into<String>) -> Self {
        Self::InvalidArgument { name: name.to_owned(), reason: reason.into() }
    }

    /// The same error, its reason saying which env of a batch raised it.
    #[must_use]
    pub fn in_env(mut self, index: usize) -> Self {
        let reason = match &mut self {
            Self::InvalidParameter { reason, .. }
            | Self::InvalidArgument { reason, .. }
            | Self::NoSteadyState { reason, .. }
            | Self::ControllerDesign { reason }
            | Self::StepTooSmall { reason, .. }
            | Self::NonFinite { reason, .. } => reason,
        };
        *reason = format!("{reason} (env {index})");
        self
    }
}

/// Result with [`DriftError`].
pub type Result<T> = std::result::Result<T, DriftError>;

/// Fails with [`DriftError::InvalidArgument`] unless `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DriftError::invalid_argument(name, value, "must be finite and > 0"))
    }
}

/// Fails with [`DriftError::InvalidArgument`] unless `value` is finite and at least 0.
pub fn require_non_negative(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(DriftError::invalid_argument(name, value, "must be finite and >= 0"))
    }
}
