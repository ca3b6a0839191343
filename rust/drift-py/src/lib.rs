//! `drift_env._core`: the Python face of drift-core. Conversions only; no physics here.

mod args;
mod env;
mod errors;
mod records;

use drift_core::sim::{closed_loop, rolling_wheel_speeds as core_rolling, rollout_checked, ModelKind, OnPlant};
use drift_core::{
    BaseModel, Dynamics, Equilibrium as CoreEquilibrium, Integrator, LqrWeights, Planar, SlidingModeController,
    SuspensionModel, TorqueLqr, TorqueLqrWeights,
};
use numpy::{Complex64, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use errors::{invalid, PyDriftError, PyDriftResult};

/// Vehicle parameters of the single-track model (SI units).
///
/// `VehicleParams(**overrides)` is the physical default (g = 9.81 m/s²);
/// `VehicleParams.paper(**overrides)` the paper's Table I with g = 10 m/s²;
/// `VehicleParams.tenth_scale(**overrides)` a 1/10-scale drift car.
#[pyclass(name = "VehicleParams", module = "drift_env", frozen, eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PyVehicleParams {
    pub(crate) inner: drift_core::VehicleParams,
}

fn with_overrides(
    mut p: drift_core::VehicleParams,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<PyVehicleParams> {
    if let Some(kw) = overrides {
        for (key, value) in kw.iter() {
            let name: String = key.extract()?;
            let not_real =
                || pyo3::exceptions::PyTypeError::new_err(format!("VehicleParams: {name} must be a real number"));
            if value.is_instance_of::<pyo3::types::PyBool>() {
                return Err(not_real());
            }
            let value: f64 = value.extract().map_err(|_| not_real())?;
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

    /// A 1/10-scale drift car (the XCAR platform; docs/model.md §16 gives the source).
    #[staticmethod]
    #[pyo3(signature = (**overrides))]
    fn tenth_scale(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        with_overrides(drift_core::VehicleParams::tenth_scale(), overrides)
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
        self.inner.get(name).ok_or_else(|| {
            pyo3::exceptions::PyAttributeError::new_err(format!("VehicleParams has no attribute {name:?}"))
        })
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
        let rebuild = slf.get_type().getattr("_from_fields")?;
        Ok((rebuild, (slf.get().to_dict(slf.py())?,)))
    }

    /// Unpickling (`__reduce__`): the params with every field of `fields`.
    #[staticmethod]
    fn _from_fields(fields: &Bound<'_, PyDict>) -> PyResult<Self> {
        with_overrides(drift_core::VehicleParams::physical(), Some(fields))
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
        self.inner.torque_front
    }
    /// Rear wheel torque T_R, N m.
    #[getter]
    fn torque_rear(&self) -> f64 {
        self.inner.torque_rear
    }
    /// Front longitudinal slip s_Fx.
    #[getter]
    fn slip_front(&self) -> f64 {
        self.inner.slip_front
    }
    /// Rear longitudinal slip s_Rx.
    #[getter]
    fn slip_rear(&self) -> f64 {
        self.inner.slip_rear
    }
    /// Front lateral slip s_Fy.
    #[getter]
    fn lateral_slip_front(&self) -> f64 {
        self.inner.lateral_slip_front
    }
    /// Rear lateral slip s_Ry.
    #[getter]
    fn lateral_slip_rear(&self) -> f64 {
        self.inner.lateral_slip_rear
    }
    /// The front tire's combined slip √(s_Fx² + s_Fy²), what a family's `max_front_slip` bounds.
    #[getter]
    fn front_slip(&self) -> f64 {
        self.inner.front_slip()
    }
    /// The rear wheels' speed over their free-rolling speed, 1 / (1 + s_Rx), what a family's
    /// `max_rear_spin` bounds.
    #[getter]
    fn rear_spin(&self) -> f64 {
        self.inner.rear_spin()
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
        self.inner.load_front
    }
    /// Rear normal load f_Rz, N.
    #[getter]
    fn load_rear(&self) -> f64 {
        self.inner.load_rear
    }
    /// Front wheel speed ω_F, rad/s.
    #[getter]
    fn omega_front(&self) -> f64 {
        self.inner.omega_front
    }
    /// Rear wheel speed ω_R, rad/s.
    #[getter]
    fn omega_rear(&self) -> f64 {
        self.inner.omega_rear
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
    /// The equations it is a steady state of: "base" (the single track) or "four_wheel".
    #[getter]
    fn model(&self) -> &'static str {
        self.inner.model.name()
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
            e.torque_front,
            e.torque_rear,
            if e.is_stable() { "stable" } else { "unstable" }
        )
    }
}

/// Every equilibrium of (radius m, speed m/s, sideslip rad), ordered by steering angle, of the
/// `model` equations: "base" (the single track) or "four_wheel" (each single-track steady
/// state carried to the four-wheel model by continuation, docs/model.md section 15).
#[pyfunction]
#[pyo3(signature = (radius, speed, sideslip, params=None, model="base"))]
fn steady_states(
    radius: f64,
    speed: f64,
    sideslip: f64,
    params: Option<PyVehicleParams>,
    model: &str,
) -> PyDriftResult<Vec<PyEquilibrium>> {
    let params = params_or_default(params.as_ref());
    let model = Planar::parse("model", model)?;
    Ok(drift_core::steady_states_of(model, radius, speed, sideslip, &params)?
        .into_iter()
        .map(|inner| PyEquilibrium { inner, params: params.clone() })
        .collect())
}

/// The drifting equilibrium of (radius m, speed m/s, sideslip rad): T_R > 0, |steering| < 45
/// deg, open-loop unstable and LQR-designable, the smallest |steering| of those. It picks the
/// paper's cases (a) and (b) and the targets of the "random" scenario; of the `model`
/// equations ("base" or "four_wheel", as in `steady_states`).
#[pyfunction]
#[pyo3(signature = (radius, speed, sideslip, params=None, model="base"))]
fn drifting_equilibrium(
    radius: f64,
    speed: f64,
    sideslip: f64,
    params: Option<PyVehicleParams>,
    model: &str,
) -> PyDriftResult<PyEquilibrium> {
    let params = params_or_default(params.as_ref());
    let model = Planar::parse("model", model)?;
    let inner = drift_core::drifting_equilibrium_of(model, radius, speed, sideslip, &params)?;
    Ok(PyEquilibrium { inner, params })
}

/// Long calls release the GIL; every this many control steps they take it back for a moment
/// to see whether Ctrl-C (or another signal) is pending.
const SIGNAL_CHECK_STEPS: usize = 1000;

/// For a long call's per-step closure: at every `SIGNAL_CHECK_STEPS`-th step, stops it with
/// an error if a signal handler raised, keeping that exception in `pending` for the caller.
fn check_signals(step: usize, pending: &mut Option<PyErr>) -> drift_core::Result<()> {
    if step > 0 && step % SIGNAL_CHECK_STEPS == 0 {
        if let Err(e) = Python::attach(|py| py.check_signals()) {
            *pending = Some(e);
            return Err(drift_core::DriftError::invalid("call", "interrupted by a signal"));
        }
    }
    Ok(())
}

/// Open-loop rollout; see `drift_env.rollout` for the contract.
#[pyfunction]
#[pyo3(signature = (params, steering, initial_state, torques, dt, model="base"))]
fn rollout<'py>(
    py: Python<'py>,
    params: PyVehicleParams,
    steering: f64,
    initial_state: &Bound<'py, PyAny>,
    torques: &Bound<'py, PyAny>,
    dt: f64,
    model: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let kind = ModelKind::parse(model).map_err(PyDriftError)?;
    let (initial_state, torques) = (float_array("initial_state", initial_state)?, float_array("torques", torques)?);
    let shape = torques.shape();
    if shape.len() != 2 || shape[1] != 2 {
        return Err(invalid("torques", format!("must have shape (n, 2) = (T_F, T_R) per step, got {shape:?}")).into());
    }
    let start = state5("initial_state", &initial_state)?;
    let steps: Vec<[f64; 2]> = torques.as_array().rows().into_iter().map(|r| [r[0], r[1]]).collect();
    let inner = params.inner;
    let mut pending = None;
    let result = py.detach(|| {
        let check = |k| check_signals(k, &mut pending);
        rollout_checked(&inner, steering, start, &steps, dt, kind, &Integrator::default(), check)
    });
    if let Some(interrupt) = pending {
        return Err(interrupt);
    }
    let rows = result.map_err(PyDriftError)?;
    let columns = kind.columns();
    let n = rows.len() / columns;
    Ok(PyArray1::from_vec(py, rows).reshape([n, columns]).map_err(|e| invalid("torques", e.to_string()))?)
}

/// Time derivative of the integrator's state under torques (T_F, T_R): the model's right-hand
/// side, for cross-checks and model-based control. `state` is (V_x, V_y, r, omega_F, omega_R,
/// X, Y, psi) for "base" and that then (z, z_dot, theta, theta_dot) for "suspension".
#[pyfunction]
#[pyo3(signature = (params, steering, state, torques, model="base"))]
fn rates<'py>(
    py: Python<'py>,
    params: PyVehicleParams,
    steering: f64,
    state: &Bound<'py, PyAny>,
    torques: (f64, f64),
    model: &str,
) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
    let kind = ModelKind::parse(model)?;
    let state = float_array("state", state)?;
    let columns = kind.columns();
    if state.shape() != [columns] {
        return Err(invalid(
            "state",
            format!("must have shape ({columns},) for model {model:?}, got {:?}", state.shape()),
        ));
    }
    let x: Vec<f64> = state.as_array().iter().copied().collect();
    if let Some(bad) = x.iter().chain([&torques.0, &torques.1]).find(|v| !v.is_finite()) {
        return Err(invalid("state", format!("state and torques must be finite, got {bad}")));
    }
    let plant = SuspensionModel { base: BaseModel::new(params.inner, steering)? };
    let out = kind.on_plant(&plant, None, Rates { state: &x, torques: [torques.0, torques.1] });
    Ok(PyArray1::from_vec(py, out))
}

/// [`rates`]' work on its plant.
struct Rates<'a> {
    state: &'a [f64],
    torques: [f64; 2],
}

impl OnPlant for Rates<'_> {
    type Output = Vec<f64>;

    fn run<const N: usize, M: Dynamics<N>>(self, model: M) -> Vec<f64> {
        model.rates(&std::array::from_fn(|k| self.state[k]), self.torques).to_vec()
    }
}

/// Free-rolling wheel speeds (omega_F, omega_R) = (V_Fx / r_F, V_Rx / r_R) at (V, beta, r), rad/s.
#[pyfunction]
fn rolling_wheel_speeds(
    params: PyVehicleParams,
    steering: f64,
    speed: f64,
    sideslip: f64,
    yaw_rate: f64,
) -> PyDriftResult<(f64, f64)> {
    let [wf, wr] = core_rolling(&params.inner, steering, speed, sideslip, yaw_rate)?;
    Ok((wf, wr))
}

fn matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &nalgebra::SMatrix<f64, R, C>,
) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..R).map(|i| (0..C).map(|j| m[(i, j)]).collect()).collect();
    PyArray2::from_vec2(py, &rows).expect("rows of equal length")
}

fn weights<const N: usize>(name: &str, given: Option<Vec<f64>>, default: [f64; N]) -> PyDriftResult<[f64; N]> {
    match given {
        None => Ok(default),
        Some(v) => <[f64; N]>::try_from(v.as_slice())
            .map_err(|_| invalid(name, format!("must hold {N} diagonal weights, got {}", v.len()))),
    }
}

/// A closed-loop run: states (steps + 1, k) and torques (steps, 2).
type StatesAndTorques<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// The paper's sliding-mode wheel-torque controller on the slip-input LQR of one equilibrium.
#[pyclass(name = "SlidingModeController", module = "drift_env", frozen)]
pub struct PySlidingModeController {
    inner: SlidingModeController,
    equilibrium: Py<PyEquilibrium>,
}

#[pymethods]
impl PySlidingModeController {
    #[new]
    #[pyo3(signature = (equilibrium, params=None, q=None, r=None, lam=1000.0, torque_limit=5000.0))]
    fn new(
        #[pyo3(from_py_with = args::equilibrium)] equilibrium: Bound<'_, PyEquilibrium>,
        #[pyo3(from_py_with = args::params)] params: Option<PyVehicleParams>,
        #[pyo3(from_py_with = args::q)] q: Option<Vec<f64>>,
        #[pyo3(from_py_with = args::r)] r: Option<Vec<f64>>,
        #[pyo3(from_py_with = args::lam)] lam: f64,
        #[pyo3(from_py_with = args::torque_limit)] torque_limit: f64,
    ) -> PyDriftResult<Self> {
        let eq = equilibrium.get();
        let nominal = params.map(|p| p.inner).unwrap_or_else(|| eq.params.clone());
        let defaults = LqrWeights::default();
        let w = LqrWeights { q: weights("q", q, defaults.q)?, r: weights("r", r, defaults.r)? };
        let inner = SlidingModeController::new(&eq.inner, &nominal, w, lam, torque_limit)?;
        Ok(Self { inner, equilibrium: equilibrium.unbind() })
    }

    /// LQR gain K (2 x 3): slips u = -K (V - V*, beta - beta*, r - r*).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.inner.lqr.k)
    }
    /// Slip-input model state Jacobian A (3 x 3).
    #[getter]
    fn a<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.inner.lqr.a)
    }
    /// Slip-input model input Jacobian B (3 x 2).
    #[getter]
    fn b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.inner.lqr.b)
    }
    /// Stabilising Riccati solution P (3 x 3).
    #[getter]
    fn riccati_solution<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.inner.lqr.p)
    }
    /// Relative residual of the Riccati equation at P.
    #[getter]
    fn riccati_residual(&self) -> f64 {
        self.inner.lqr.riccati_residual()
    }
    /// State weights Q = diag(q).
    #[getter]
    fn q(&self) -> (f64, f64, f64) {
        self.inner.lqr.weights.q.into()
    }
    /// Input weights R = diag(r).
    #[getter]
    fn r(&self) -> (f64, f64) {
        self.inner.lqr.weights.r.into()
    }
    /// Eigenvalues of A - BK (complex array, 1/s).
    #[getter]
    fn closed_loop_eigenvalues<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<Complex64>> {
        complex_array(py, &self.inner.lqr.closed_loop_eigenvalues())
    }
    /// Sliding gain lambda, 1/s.
    #[getter]
    fn lam(&self) -> f64 {
        self.inner.lambda[0]
    }
    /// Output clip, N m.
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.inner.torque_limit
    }
    /// The equilibrium it holds.
    #[getter]
    fn equilibrium(&self, py: Python<'_>) -> Py<PyEquilibrium> {
        self.equilibrium.clone_ref(py)
    }

    /// Torques (T_F, T_R) in N m for a state (V, beta, r, omega_F, omega_R): shape (5,) gives
    /// (2,), shape (n, 5) gives (n, 2).
    fn torques<'py>(&self, py: Python<'py>, state: &Bound<'py, PyAny>) -> PyDriftResult<Bound<'py, PyAny>> {
        let state = float_array("state", state)?;
        let shape = state.shape().to_vec();
        let single = shape == [5];
        if !(single || (shape.len() == 2 && shape[1] == 5)) {
            return Err(invalid(
                "state",
                format!("must have shape (5,) or (n, 5) = (V, beta, r, omega_F, omega_R), got {shape:?}"),
            ));
        }
        let flat: Vec<f64> = state.as_array().iter().copied().collect();
        let ctrl = &self.inner;
        let out = py.detach(|| -> drift_core::Result<Vec<f64>> {
            let mut out = Vec::with_capacity(flat.len() / 5 * 2);
            for s in flat.chunks_exact(5) {
                out.extend(ctrl.torques([s[0], s[1], s[2], s[3], s[4]])?);
            }
            Ok(out)
        })?;
        let n = out.len() / 2;
        let array = PyArray1::from_vec(py, out);
        Ok(if single {
            array.into_any()
        } else {
            array.reshape([n, 2]).map_err(|e| invalid("state", e.to_string()))?.into_any()
        })
    }

    /// Closed loop from `initial_state` for `steps` control steps of `control_dt` s, the
    /// torques evaluated at each step's start and held. `params` is the plant (default: the
    /// controller's nominal model); `model` is "base" or "suspension".
    /// Returns (states (steps + 1, k) as `rollout`, torques (steps, 2)).
    #[pyo3(
        signature = (initial_state, steps, control_dt, model="base".to_owned(), params=None),
        text_signature = "($self, initial_state, steps, control_dt, model='base', params=None)"
    )]
    fn simulate<'py>(
        &self,
        py: Python<'py>,
        initial_state: &Bound<'py, PyAny>,
        #[pyo3(from_py_with = args::steps)] steps: usize,
        #[pyo3(from_py_with = args::control_dt)] control_dt: f64,
        #[pyo3(from_py_with = args::model)] model: String,
        #[pyo3(from_py_with = args::params)] params: Option<PyVehicleParams>,
    ) -> PyResult<StatesAndTorques<'py>> {
        let kind = ModelKind::parse(&model).map_err(PyDriftError)?;
        let start = state5("initial_state", &float_array("initial_state", initial_state)?)?;
        let plant = params.map(|p| p.inner).unwrap_or_else(|| self.inner.model.base().params.clone());
        let ctrl = &self.inner;
        let steering = ctrl.model.base().steering.angle;
        let mut pending = None;
        let result = py.detach(|| {
            closed_loop(&plant, steering, start, kind, control_dt, steps, &Integrator::default(), |k, s| {
                check_signals(k, &mut pending)?;
                ctrl.torques(s)
            })
        });
        if let Some(interrupt) = pending {
            return Err(interrupt);
        }
        let (rows, torques) = result.map_err(PyDriftError)?;
        let columns = kind.columns();
        let states = PyArray1::from_vec(py, rows)
            .reshape([steps + 1, columns])
            .map_err(|e| PyErr::from(invalid("steps", e.to_string())))?;
        let flat: Vec<f64> = torques.into_iter().flatten().collect();
        let torques = PyArray1::from_vec(py, flat)
            .reshape([steps, 2])
            .map_err(|e| PyErr::from(invalid("steps", e.to_string())))?;
        Ok((states, torques))
    }

    fn __repr__(&self) -> String {
        let e = self.equilibrium.get();
        format!(
            "SlidingModeController(lam={}, torque_limit={}, equilibrium={})",
            self.inner.lambda[0],
            self.inner.torque_limit,
            e.__repr__()
        )
    }
}

/// Torques (n, 2) in N m of n controllers, row i of `states` (n, 5) given to `controllers[i]`:
/// one call for a batch of envs that each hold their own target.
#[pyfunction]
fn sliding_mode_torques<'py>(
    py: Python<'py>,
    controllers: Vec<PyRef<'py, PySlidingModeController>>,
    states: &Bound<'py, PyAny>,
) -> PyDriftResult<Bound<'py, PyArray2<f64>>> {
    per_row_torques(py, &float_array("states", states)?, controllers.len(), |i, x| controllers[i].inner.torques(x))
}

/// Torques (n, 2) from `torques(i, row i)` for each row of `states`, which must be (n, 5).
fn per_row_torques<'py>(
    py: Python<'py>,
    states: &PyReadonlyArrayDyn<'py, f64>,
    n: usize,
    torques: impl Fn(usize, [f64; 5]) -> drift_core::Result<[f64; 2]>,
) -> PyDriftResult<Bound<'py, PyArray2<f64>>> {
    if states.shape() != [n, 5] {
        return Err(invalid(
            "states",
            format!("must have shape ({n}, 5), one row per controller, got {:?}", states.shape()),
        ));
    }
    let rows = states.as_array();
    let mut out = Vec::with_capacity(2 * n);
    for (i, s) in rows.outer_iter().enumerate() {
        out.extend(torques(i, [s[0], s[1], s[2], s[3], s[4]])?);
    }
    PyArray1::from_vec(py, out).reshape([n, 2]).map_err(|e| invalid("states", e.to_string()))
}

/// A torque LQR at the control rate on one equilibrium (docs/vehicles.md): torques
/// T = T* - K (x - x*) from the full state x = (V, beta, r, omega_F, omega_R), K the discrete LQR
/// gain of the torque-driven model's exact linearisation held over `dt` s, clipped to
/// +-torque_limit. `q` (5 weights) and `r` (2) are the diagonal weights.
#[pyclass(name = "TorqueLqrController", module = "drift_env", frozen)]
pub struct PyTorqueLqr {
    inner: TorqueLqr,
}

#[pymethods]
impl PyTorqueLqr {
    #[new]
    #[pyo3(signature = (equilibrium, q, r, dt, torque_limit, params=None))]
    fn new(
        #[pyo3(from_py_with = args::equilibrium)] equilibrium: Bound<'_, PyEquilibrium>,
        #[pyo3(from_py_with = args::q)] q: Option<Vec<f64>>,
        #[pyo3(from_py_with = args::r)] r: Option<Vec<f64>>,
        #[pyo3(from_py_with = args::dt)] dt: f64,
        #[pyo3(from_py_with = args::torque_limit)] torque_limit: f64,
        #[pyo3(from_py_with = args::params)] params: Option<PyVehicleParams>,
    ) -> PyDriftResult<Self> {
        let eq = equilibrium.get();
        let nominal = params.map(|p| p.inner).unwrap_or_else(|| eq.params.clone());
        let (q, r) = (
            q.ok_or_else(|| invalid("q", "must hold 5 diagonal weights, got None"))?,
            r.ok_or_else(|| invalid("r", "must hold 2 diagonal weights, got None"))?,
        );
        let w = TorqueLqrWeights { q: weights("q", Some(q), [0.0; 5])?, r: weights("r", Some(r), [0.0; 2])? };
        Ok(Self { inner: TorqueLqr::new(&eq.inner, &nominal, w, dt, torque_limit)? })
    }

    /// Gain K (2 x 5).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix(py, &self.inner.k)
    }
    /// Moduli of the discrete closed loop's eigenvalues, descending (all below 1).
    #[getter]
    fn closed_loop_radii(&self) -> Vec<f64> {
        self.inner.closed_loop_radii().to_vec()
    }
    /// Output clip, N m.
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.inner.torque_limit
    }
}

/// Torques (n, 2) of n torque LQRs, controller i at row i of `states` (n, 5).
#[pyfunction]
fn torque_lqr_torques<'py>(
    py: Python<'py>,
    controllers: Vec<PyRef<'py, PyTorqueLqr>>,
    states: &Bound<'py, PyAny>,
) -> PyDriftResult<Bound<'py, PyArray2<f64>>> {
    per_row_torques(py, &float_array("states", states)?, controllers.len(), |i, x| controllers[i].inner.torques(x))
}

/// `value` as a float64 array, from any array-like of real numbers (a list, a float32 or int
/// array, ...), or an error naming `name`; nothing else is converted (not strings, not
/// booleans, not objects).
fn float_array<'py>(name: &str, value: &Bound<'py, PyAny>) -> PyDriftResult<PyReadonlyArrayDyn<'py, f64>> {
    let py = value.py();
    let refused = |reason: String| invalid(name, format!("must be an array of real numbers, {reason}"));
    let numpy = py.import("numpy").map_err(|e| refused(e.to_string()))?;
    let array = numpy.call_method1("asarray", (value,)).map_err(|e| refused(format!("got {e}")))?;
    let dtype = array.getattr("dtype").and_then(|d| d.str()).map_err(|e| refused(e.to_string()))?;
    let kind: String =
        array.getattr("dtype").and_then(|d| d.getattr("kind")?.extract()).map_err(|e| refused(e.to_string()))?;
    if !matches!(kind.as_str(), "i" | "u" | "f") {
        return Err(refused(format!(
            "got {} of dtype {dtype}",
            value.get_type().name().map_or_else(|_| "?".into(), |n| n.to_string())
        )));
    }
    numpy
        .call_method1("ascontiguousarray", (array, "float64"))
        .and_then(|a| Ok(a.cast_into::<PyArrayDyn<f64>>()?.readonly()))
        .map_err(|e| refused(e.to_string()))
}

fn state5(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyDriftResult<[f64; 5]> {
    if a.shape() != [5] {
        return Err(invalid(
            name,
            format!("must have shape (5,) = (V, beta, r, omega_F, omega_R), got {:?}", a.shape()),
        ));
    }
    Ok(std::array::from_fn(|i| a.as_array()[[i]]))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyVehicleParams>()?;
    m.add_class::<PyEquilibrium>()?;
    m.add_function(wrap_pyfunction!(steady_states, m)?)?;
    m.add_function(wrap_pyfunction!(rollout, m)?)?;
    m.add_function(wrap_pyfunction!(drifting_equilibrium, m)?)?;
    m.add_function(wrap_pyfunction!(rolling_wheel_speeds, m)?)?;
    m.add_function(wrap_pyfunction!(rates, m)?)?;
    m.add_class::<PySlidingModeController>()?;
    m.add_function(wrap_pyfunction!(sliding_mode_torques, m)?)?;
    m.add_class::<PyTorqueLqr>()?;
    m.add_function(wrap_pyfunction!(torque_lqr_torques, m)?)?;
    m.add_class::<env::PyBatchEnv>()?;
    m.add_class::<records::PyTarget>()?;
    m.add_class::<records::PyLeg>()?;
    m.add_class::<records::PyArc>()?;
    m.add_class::<records::PyCourseView>()?;
    m.add_class::<records::PySnapshot>()?;
    m.add_function(wrap_pyfunction!(errors::_use_errors, m)?)?;
    m.add("SLIP_SPEED_FLOOR", drift_core::tire::SLIP_SPEED_FLOOR)?;
    let observation: Vec<_> =
        drift_core::env::OBSERVATION.iter().map(|f| (f.name, f.meaning, f.unit, f.scale)).collect();
    m.add("OBSERVATION", observation)?;
    let steering_observation: Vec<_> =
        drift_core::env::STEERING_OBSERVATION.iter().map(|f| (f.name, f.meaning, f.unit, f.scale)).collect();
    m.add("STEERING_OBSERVATION", steering_observation)?;
    let course_observation: Vec<_> =
        drift_core::env::COURSE_OBSERVATION.iter().map(|f| (f.name, f.meaning, f.unit, f.scale)).collect();
    m.add("COURSE_OBSERVATION", course_observation)?;
    let courses: Vec<_> = drift_core::env::course::COURSES
        .iter()
        .map(|(name, meaning, legs)| {
            let legs: Vec<_> = legs.iter().map(|&inner| records::PyLeg { inner }).collect();
            (*name, *meaning, legs)
        })
        .collect();
    m.add("COURSES", courses)?;
    let reward_terms: Vec<_> = drift_core::env::REWARD_TERMS.iter().map(|t| (t.name, t.formula)).collect();
    m.add("REWARD_TERMS", reward_terms)?;
    m.add("INFO_FIELDS", drift_core::env::info_fields())?;
    m.add("INFO_WIDTH", drift_core::env::INFO_WIDTH)?;
    m.add("TERMINATIONS", drift_core::env::TERMINATIONS.to_vec())?;
    m.add("MODELS", drift_core::sim::MODELS.iter().map(|(name, _)| *name).collect::<Vec<_>>())?;
    m.add("TARGET_MODELS", Planar::NAMES.iter().map(|(name, _)| *name).collect::<Vec<_>>())?;
    m.add("OBSERVATION_NOISE_KEYS", drift_core::env::config::OBSERVATION_NOISE_KEYS.to_vec())?;
    m.add("OBS_LIMIT", drift_core::env::OBS_LIMIT)?;
    let cases: Vec<_> = drift_core::paper::PAPER_CASES
        .iter()
        .map(|c| {
            let t = c.table_ii;
            (
                c.name,
                (c.radius, c.speed, c.sideslip_deg),
                c.start_factors.to_vec(),
                (t.steering_deg, t.torque_front, t.torque_rear),
            )
        })
        .collect();
    m.add("PAPER_CASES", cases)?;
    m.add("SUCCESS_BAND", drift_core::paper::SUCCESS_BAND.to_vec())?;
    m.add("PARALLEL_MIN_BATCH", drift_core::env::PARALLEL_MIN_BATCH)?;
    m.add("MAX_ENVS", drift_core::env::MAX_ENVS)?;
    m.add("MAX_TARGET_POOL", drift_core::env::MAX_TARGET_POOL)?;
    Ok(())
}
