//! The one mapping from core errors to Python exceptions. The classes are drift_env's
//! (`drift_env/errors.py`), handed over once when the package is imported (`_use_errors`), so
//! the bindings import nothing from the package.

use drift_core::DriftError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

/// drift_env's exception classes by name.
static CLASSES: PyOnceLock<Py<PyDict>> = PyOnceLock::new();

/// Takes drift_env's exception classes (name -> class); the first hand-over stands.
#[pyfunction]
pub fn _use_errors(classes: Bound<'_, PyDict>) {
    CLASSES.get_or_init(classes.py(), || classes.clone().unbind());
}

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
            let handed_over = CLASSES.get(py).and_then(|classes| classes.bind(py).get_item(class).ok().flatten());
            match handed_over.and_then(|ty| ty.cast_into::<PyType>().ok()) {
                Some(ty) => PyErr::from_type(ty, message),
                None => PyRuntimeError::new_err(message),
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
