//! Argument extractors whose `TypeError` names the argument in its message, for
//! `#[pyo3(from_py_with = args::lam)]`: PyO3 itself names a mistyped argument only in a note
//! (`while processing 'lam'`), which tracebacks print but `str(error)` leaves out.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyBool;

use crate::{PyEquilibrium, PyVehicleParams};

fn refused(name: &str, what: &str, value: &Bound<'_, PyAny>) -> PyErr {
    let got = value.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    PyTypeError::new_err(format!("{name} must be {what}, got {got}"))
}

fn real(name: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    if value.is_instance_of::<PyBool>() {
        return Err(refused(name, "a real number", value));
    }
    value.extract::<f64>().map_err(|_| refused(name, "a real number", value))
}

fn weights(name: &str, value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    if value.is_none() {
        return Ok(None);
    }
    let list: Vec<Bound<'_, PyAny>> = value
        .try_iter()
        .and_then(|items| items.collect())
        .map_err(|_| refused(name, "a sequence of real numbers", value))?;
    list.iter().map(|w| real(name, w)).collect::<PyResult<Vec<f64>>>().map(Some)
}

macro_rules! reals {
    ($($name:ident),*) => {$(
        #[doc = concat!("`", stringify!($name), "`: a real number.")]
        pub fn $name(value: &Bound<'_, PyAny>) -> PyResult<f64> {
            real(stringify!($name), value)
        }
    )*};
}
reals!(lam, torque_limit, dt, control_dt);

/// `q`: None or diagonal weights.
pub fn q(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    weights("q", value)
}

/// `r`: None or diagonal weights.
pub fn r(value: &Bound<'_, PyAny>) -> PyResult<Option<Vec<f64>>> {
    weights("r", value)
}

/// `steps`: a count.
pub fn steps(value: &Bound<'_, PyAny>) -> PyResult<usize> {
    if value.is_instance_of::<PyBool>() {
        return Err(refused("steps", "an int >= 0", value));
    }
    value.extract::<usize>().map_err(|_| refused("steps", "an int >= 0", value))
}

/// `model`: a model's name.
pub fn model(value: &Bound<'_, PyAny>) -> PyResult<String> {
    value.extract::<String>().map_err(|_| refused("model", "a str", value))
}

/// `params`: None or a `VehicleParams`.
pub fn params(value: &Bound<'_, PyAny>) -> PyResult<Option<PyVehicleParams>> {
    if value.is_none() {
        return Ok(None);
    }
    value.extract::<PyVehicleParams>().map(Some).map_err(|_| refused("params", "a VehicleParams or None", value))
}

/// `equilibrium`: an `Equilibrium`.
pub fn equilibrium<'py>(value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyEquilibrium>> {
    value.cast::<PyEquilibrium>().cloned().map_err(|_| refused("equilibrium", "an Equilibrium", value))
}
