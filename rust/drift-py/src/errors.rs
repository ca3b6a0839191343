//! The one mapping from core errors to Python exceptions (defined in `drift_env/errors.py`).

use drift_core::DriftError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// A core error on its way to Python.
pub struct PyDriftError(pub DriftError);

impl From<DriftError> for PyDriftError {
    fn from(e: DriftError) -> Self {
        Self(e)
    }
}

impl From<PyDriftError> for PyErr {
    fn from(PyDriftError(e): PyDriftError) -> Self {
        let class = match e {
            DriftError::InvalidParameter { .. } => "InvalidParameterError",
            DriftError::InvalidArgument { .. } => "InvalidArgumentError",
            DriftError::NoSteadyState { .. } => "NoSteadyStateError",
            DriftError::NonFinite { .. } | DriftError::StepTooSmall { .. } => "SimulationError",
            DriftError::ControllerDesign { .. } => "ControllerDesignError",
        };
        let message = e.to_string();
        Python::attach(|py| {
            let lookup = || -> PyResult<Bound<'_, PyType>> {
                Ok(py.import("drift_env.errors")?.getattr(class)?.cast_into::<PyType>()?)
            };
            match lookup() {
                Ok(ty) => PyErr::from_type(ty, message),
                Err(_) => PyRuntimeError::new_err(message),
            }
        })
    }
}

/// Result whose error converts to the Python hierarchy.
pub type PyDriftResult<T> = Result<T, PyDriftError>;

/// A [`DriftError::InvalidArgument`] for argument checks in the bindings.
pub fn invalid(name: &str, reason: impl Into<String>) -> PyDriftError {
    PyDriftError(DriftError::invalid(name, reason))
}
