//! `drift_env._core`: the Python face of drift-core. Conversions only; no physics here.

mod errors;

use drift_core::sim::{rollout as core_rollout, ModelKind};
use drift_core::{steady_states as core_steady_states, Equilibrium as CoreEquilibrium, Integrator};
use numpy::{Complex64, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use errors::{invalid, PyDriftResult};

/// Vehicle parameters of the single-track model (SI units).
///
/// `VehicleParams(**overrides)` is the physical default (g = 9.81 m/s²);
/// `VehicleParams.paper(**overrides)` the paper's Table I with g = 10 m/s².
#[pyclass(name = "VehicleParams", module = "drift_env", frozen, eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PyVehicleParams {
    pub(crate) inner: drift_core::VehicleParams,
}

fn with_overrides(mut p: drift_core::VehicleParams, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<PyVehicleParams> {
    if let Some(kw) = overrides {
        for (key, value) in kw.iter() {
            let name: String = key.extract()?;
            let value: f64 = value.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!("VehicleParams: {name} must be a real number"))
            })?;
            p.set(&name, value).map_err(errors::PyDriftError)?;
        }
    }
    p.validate().map_err(errors::PyDriftError)?;
    Ok(PyVehicleParams { inner: p })
}

#[pymethods]
impl PyVehicleParams {
    #[new]
    #[pyo3(signature = (**overrides))]
    fn new(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        with_overrides(drift_core::VehicleParams::physical(), overrides)
    }

    /// The paper's Table I with g = 10 m/s² (reproduces its Table II).
    #[staticmethod]
    #[pyo3(signature = (**overrides))]
    fn paper(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        with_overrides(drift_core::VehicleParams::paper(), overrides)
    }

    /// The same car with g = 9.81 m/s² (what `VehicleParams()` gives).
    #[staticmethod]
    #[pyo3(signature = (**overrides))]
    fn physical(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        with_overrides(drift_core::VehicleParams::physical(), overrides)
    }

    /// A copy with some fields changed (validated).
    #[pyo3(signature = (**overrides))]
    fn replace(&self, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        with_overrides(self.inner.clone(), overrides)
    }

    /// All fields as a dict of floats.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in self.inner.fields() {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// Names of the fields.
    #[classattr]
    fn field_names() -> Vec<&'static str> {
        drift_core::params::FIELD_NAMES.to_vec()
    }

    fn __getattr__(&self, name: &str) -> PyResult<f64> {
        self.inner
            .get(name)
            .ok_or_else(|| pyo3::exceptions::PyAttributeError::new_err(format!("VehicleParams has no attribute {name:?}")))
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut names = drift_core::params::FIELD_NAMES.to_vec();
        names.extend(["paper", "physical", "replace", "to_dict", "field_names"]);
        names
    }

    fn __repr__(&self) -> String {
        let fields: Vec<String> = self.inner.fields().iter().map(|(n, v)| format!("{n}={v}")).collect();
        format!("VehicleParams({})", fields.join(", "))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let py = slf.py();
        let rebuild = py.import("drift_env.errors")?.getattr("_rebuild_params")?;
        Ok((rebuild, (slf.get().to_dict(py)?,)))
    }
}

fn params_or_default(params: Option<&PyVehicleParams>) -> drift_core::VehicleParams {
    params.map(|p| p.inner.clone()).unwrap_or_default()
}

/// One steady drifting state of a triple (R, V, β), with everything that holds it.
#[pyclass(name = "Equilibrium", module = "drift_env", frozen)]
pub struct PyEquilibrium {
    pub(crate) inner: CoreEquilibrium,
    pub(crate) params: drift_core::VehicleParams,
}

fn complex_array<'py>(py: Python<'py>, values: &[nalgebra::Complex<f64>]) -> Bound<'py, PyArray1<Complex64>> {
    PyArray1::from_vec(py, values.iter().map(|c| Complex64::new(c.re, c.im)).collect())
}

#[pymethods]
impl PyEquilibrium {
    /// Turn radius R, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }
    /// Speed V, m/s.
    #[getter]
    fn speed(&self) -> f64 {
        self.inner.speed
    }
    /// Sideslip β, rad.
    #[getter]
    fn sideslip(&self) -> f64 {
        self.inner.sideslip
    }
    /// Yaw rate r = V/R, rad/s.
    #[getter]
    fn yaw_rate(&self) -> f64 {
        self.inner.yaw_rate
    }
    /// Front steering angle δ, rad.
    #[getter]
    fn steering(&self) -> f64 {
        self.inner.steering
    }
    /// Front wheel torque T_F, N m.
    #[getter]
    fn torque_front(&self) -> f64 {
        self.inner.torques[0]
    }
    /// Rear wheel torque T_R, N m.
    #[getter]
    fn torque_rear(&self) -> f64 {
        self.inner.torques[1]
    }
    /// Front longitudinal slip s_Fx.
    #[getter]
    fn slip_front(&self) -> f64 {
        self.inner.slip_front[0]
    }
    /// Rear longitudinal slip s_Rx.
    #[getter]
    fn slip_rear(&self) -> f64 {
        self.inner.slip_rear[0]
    }
    /// Front lateral slip s_Fy.
    #[getter]
    fn lateral_slip_front(&self) -> f64 {
        self.inner.slip_front[1]
    }
    /// Rear lateral slip s_Ry.
    #[getter]
    fn lateral_slip_rear(&self) -> f64 {
        self.inner.slip_rear[1]
    }
    /// Front tire force (f_Fx, f_Fy) in the wheel frame, N.
    #[getter]
    fn force_front(&self) -> (f64, f64) {
        self.inner.force_front.into()
    }
    /// Rear tire force (f_Rx, f_Ry) in the wheel frame, N.
    #[getter]
    fn force_rear(&self) -> (f64, f64) {
        self.inner.force_rear.into()
    }
    /// Front normal load f_Fz, N.
    #[getter]
    fn load_front(&self) -> f64 {
        self.inner.loads[0]
    }
    /// Rear normal load f_Rz, N.
    #[getter]
    fn load_rear(&self) -> f64 {
        self.inner.loads[1]
    }
    /// Front wheel speed ω_F, rad/s.
    #[getter]
    fn omega_front(&self) -> f64 {
        self.inner.omega[0]
    }
    /// Rear wheel speed ω_R, rad/s.
    #[getter]
    fn omega_rear(&self) -> f64 {
        self.inner.omega[1]
    }
    /// Open-loop eigenvalues of the torque-driven 5-state model (complex array, 1/s).
    #[getter]
    fn eigenvalues<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        complex_array(py, &self.inner.eigenvalues)
    }
    /// Open-loop eigenvalues of the 3-state slip-input model (complex array, 1/s).
    #[getter]
    fn slip_model_eigenvalues<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        complex_array(py, &self.inner.slip_model_eigenvalues)
    }
    /// Drivetrains that can hold it: drawn from "FWD", "RWD", "AWD".
    #[getter]
    fn drivetrains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.drivetrains.iter().map(|d| d.name()))
    }
    /// Whether the torque-driven model is open-loop stable here.
    #[getter]
    fn is_stable(&self) -> bool {
        self.inner.is_stable()
    }
    /// The state (V, β, r, ω_F, ω_R) as a float64 array.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.inner.state().to_vec())
    }
    /// The parameters it was solved for.
    #[getter]
    fn params(&self) -> PyVehicleParams {
        PyVehicleParams { inner: self.params.clone() }
    }

    fn __repr__(&self) -> String {
        let e = &self.inner;
        format!(
            "Equilibrium(R={} m, V={} m/s, beta={:.3} deg, steering={:.3} deg, T_F={:.1} N m, T_R={:.1} N m, {})",
            e.radius,
            e.speed,
            e.sideslip.to_degrees(),
            e.steering.to_degrees(),
            e.torques[0],
            e.torques[1],
            if e.is_stable() { "stable" } else { "unstable" }
        )
    }
}

/// Every equilibrium of (radius m, speed m/s, sideslip rad), ordered by steering angle.
#[pyfunction]
#[pyo3(signature = (radius, speed, sideslip, params=None))]
fn steady_states(radius: f64, speed: f64, sideslip: f64, params: Option<PyVehicleParams>) -> PyDriftResult<Vec<PyEquilibrium>> {
    let params = params_or_default(params.as_ref());
    Ok(core_steady_states(&params, radius, speed, sideslip)?
        .into_iter()
        .map(|inner| PyEquilibrium { inner, params: params.clone() })
        .collect())
}

/// Open-loop rollout; see `drift_env.rollout` for the contract.
#[pyfunction]
#[pyo3(signature = (params, steering, initial_state, torques, dt, model="base"))]
fn rollout<'py>(
    py: Python<'py>,
    params: PyVehicleParams,
    steering: f64,
    initial_state: PyReadonlyArrayDyn<'py, f64>,
    torques: PyReadonlyArrayDyn<'py, f64>,
    dt: f64,
    model: &str,
) -> PyDriftResult<Bound<'py, PyArray2<f64>>> {
    let kind = ModelKind::parse(model)?;
    if initial_state.shape() != [5] {
        return Err(invalid("initial_state", format!("must have shape (5,) = (V, beta, r, omega_F, omega_R), got {:?}", initial_state.shape())));
    }
    let shape = torques.shape();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid("torques", format!("must have shape (n, 2) = (T_F, T_R) per step, got {shape:?}")));
    }
    let start: [f64; 5] = std::array::from_fn(|i| initial_state.as_array()[[i]]);
    let steps: Vec<[f64; 2]> = torques.as_array().rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let inner = params.inner;
    let rows = py.detach(move || core_rollout(&inner, steering, start, &steps, dt, kind, &Integrator::default()))?;
    let columns = kind.columns();
    let n = rows.len() / columns;
    Ok(PyArray1::from_vec(py, rows).reshape([n, columns]).map_err(|e| invalid("torques", e.to_string()))?)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVehicleParams>()?;
    m.add_class::<PyEquilibrium>()?;
    m.add_function(wrap_pyfunction!(steady_states, m)?)?;
    m.add_function(wrap_pyfunction!(rollout, m)?)?;
    m.add("SLIP_SPEED_FLOOR", drift_core::tire::SLIP_SPEED_FLOOR)?;
    Ok(())
}
