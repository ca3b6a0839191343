//! The batched DriftCornering core (`drift_core::env::BatchEnv`) for the Python envs.

use drift_core::env::{BatchEnv, EnvConfig, FixedTarget, ResetOptions, Target, INFO_WIDTH};
use drift_core::integrate::PoseMethod;
use drift_core::Integrator;
use numpy::{
    PyArray1, PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use crate::errors::{invalid, PyDriftResult};
use crate::records::{PyCourseView, PySnapshot, PyTarget};
use crate::PyVehicleParams;

/// N episodes of DriftCornering stepped in one call, writing into caller-owned NumPy buffers.
#[pyclass(name = "BatchEnv", module = "drift_env")]
pub struct PyBatchEnv {
    inner: BatchEnv,
}

fn rows_of<T: numpy::Element>(name: &str, a: &PyReadwriteArray2<'_, T>, n: usize, cols: usize) -> PyDriftResult<()> {
    if a.shape() != [n, cols] || !a.is_c_contiguous() {
        return Err(invalid(
            name,
            format!("buffer must be C-contiguous with shape ({n}, {cols}), got {:?}", a.shape()),
        ));
    }
    Ok(())
}

fn vec_of<T: numpy::Element>(name: &str, a: &PyReadwriteArray1<'_, T>, n: usize) -> PyDriftResult<()> {
    if a.shape() != [n] || !a.is_c_contiguous() {
        return Err(invalid(name, format!("buffer must be C-contiguous with shape ({n},), got {:?}", a.shape())));
    }
    Ok(())
}

#[pymethods]
impl PyBatchEnv {
    /// A batch of `len(seeds)` envs. `config` is the mapping that
    /// `drift_env.envs.config.DriftConfig.core_settings()` builds; it is read by field name
    /// (`drift_core::env::EnvConfig`), so a missing or unknown key is an error that names it.
    #[new]
    fn new(config: &Bound<'_, PyAny>, seeds: Vec<u64>) -> PyDriftResult<Self> {
        let config: EnvConfig = pythonize::depythonize(config).map_err(|e| invalid("config", e.to_string()))?;
        Ok(Self { inner: BatchEnv::new(config, &seeds)? })
    }

    /// Number of envs.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Values per observation: 13, and 14 when the steering is an action.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.inner.obs_dim()
    }

    /// Values per action: 2 (T_F, T_R), or 3 (delta, T_F, T_R) when the steering is an action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.config().action_dim()
    }

    /// Env `index`'s course as it stands (its arcs, the car's distance along it, the corridor);
    /// None off a course.
    fn course(&self, index: usize) -> PyDriftResult<Option<PyCourseView>> {
        let corridor = self.inner.config().course().map_or(0.0, |c| c.corridor);
        Ok(self.inner.course(index)?.map(|(course, progress)| PyCourseView {
            course: course.clone(),
            distance: progress.distance,
            corridor,
        }))
    }

    /// Steering angle of env `index`, rad.
    fn steering(&self, index: usize) -> PyDriftResult<f64> {
        Ok(self.inner.steering(index)?)
    }

    /// Allow (default) or forbid multithreaded steps for large batches.
    fn set_threads(&mut self, allowed: bool) {
        self.inner.set_threads(allowed);
    }

    /// Allow (default) or forbid the SIMD-lane integrator of the base model; the trajectories
    /// are the same either way, bit for bit (for benchmarks).
    fn set_lanes(&mut self, allowed: bool) {
        self.inner.set_lanes(allowed);
    }

    /// How the integrator advances the pose: "stages" (in the error control; the default on a
    /// course) or "quadrature" (the default elsewhere; docs/model.md §12), for benchmarks.
    fn set_pose_method(&mut self, method: &str) -> PyDriftResult<()> {
        let pose = match method {
            "stages" => PoseMethod::Stages,
            "quadrature" => PoseMethod::Quadrature,
            _ => return Err(invalid("method", format!("got {method:?}, expected \"stages\" or \"quadrature\""))),
        };
        self.inner.set_integrator(Integrator::with_pose(pose));
        Ok(())
    }

    /// Starts a new episode in env `index` (reseeded with `seed` if given); writes its
    /// observation into `obs` (shape (obs_dim,), float32). `target` (a mapping read as
    /// `drift_core::env::FixedTarget`) and `start` (V, beta, r) fix this episode's target and
    /// exact start.
    #[pyo3(signature = (index, obs, seed=None, target=None, start=None))]
    fn reset(
        &mut self,
        index: usize,
        mut obs: PyReadwriteArray1<'_, f32>,
        seed: Option<u64>,
        target: Option<&Bound<'_, PyAny>>,
        start: Option<[f64; 3]>,
    ) -> PyDriftResult<()> {
        vec_of("obs", &obs, self.inner.obs_dim())?;
        let target = match target {
            None => None,
            Some(mapping) => {
                let fixed: FixedTarget =
                    pythonize::depythonize(mapping).map_err(|e| invalid("target", e.to_string()))?;
                let config = self.inner.config();
                let eq = fixed.equilibrium(&config.params, config.target_model)?;
                Some((Target::of(&eq), fixed.start))
            }
        };
        self.inner.reset_with(index, seed, &ResetOptions { target, start })?;
        self.inner.observe(index, obs.as_slice_mut().expect("checked contiguous"))?;
        Ok(())
    }

    /// Steps every env; see `drift_core::env::BatchEnv::step`. `autoreset` is "same_step",
    /// "next_step" or "disabled". Buffers: obs and final_obs
    /// (N, obs_dim) float32; reward (N,) float64; terminated, truncated (N,) bool; info
    /// (N, INFO_WIDTH) float64, its fields as `INFO_FIELDS` lists them.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (actions, obs, reward, terminated, truncated, final_obs, info, autoreset))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut final_obs: PyReadwriteArray2<'_, f32>,
        mut info: PyReadwriteArray2<'_, f64>,
        autoreset: &str,
    ) -> PyDriftResult<()> {
        let autoreset = drift_core::env::Autoreset::parse(autoreset)?;
        let n = self.inner.len();
        let (action_dim, obs_dim) = (self.inner.config().action_dim(), self.inner.obs_dim());
        if actions.shape() != [n, action_dim] {
            return Err(invalid("actions", format!("must have shape ({n}, {action_dim}), got {:?}", actions.shape())));
        }
        rows_of("obs", &obs, n, obs_dim)?;
        rows_of("final_obs", &final_obs, n, obs_dim)?;
        rows_of("info", &info, n, INFO_WIDTH)?;
        vec_of("reward", &reward, n)?;
        vec_of("terminated", &terminated, n)?;
        vec_of("truncated", &truncated, n)?;
        // Row-major order whatever the memory layout: as_slice would also accept a
        // Fortran-ordered array and hand over its columns as rows.
        let actions: Vec<f32> = if actions.is_c_contiguous() {
            actions.as_slice().expect("C-contiguous").to_vec()
        } else {
            actions.as_array().iter().copied().collect()
        };
        let buffers = drift_core::env::StepBuffers {
            obs: obs.as_slice_mut().expect("checked contiguous"),
            reward: reward.as_slice_mut().expect("checked contiguous"),
            terminated: terminated.as_slice_mut().expect("checked contiguous"),
            truncated: truncated.as_slice_mut().expect("checked contiguous"),
            final_obs: final_obs.as_slice_mut().expect("checked contiguous"),
            info: info.as_slice_mut().expect("checked contiguous"),
        };
        let inner = &mut self.inner;
        py.detach(move || inner.step(&actions, buffers, autoreset))?;
        Ok(())
    }

    /// Steps a batch of one env (`step` without the caller's buffers, for a single env whose
    /// step is short enough that seven buffer arguments are a visible share of it). Returns
    /// (obs, reward, terminated, truncated, info): obs (obs_dim,) float32 and info
    /// (INFO_WIDTH,) float64 are new arrays.
    #[allow(clippy::type_complexity)]
    fn step_one<'py>(
        &mut self,
        py: Python<'py>,
        action: PyReadonlyArray1<'py, f32>,
        autoreset: &str,
    ) -> PyDriftResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyArray1<f64>>)> {
        let autoreset = drift_core::env::Autoreset::parse(autoreset)?;
        if self.inner.len() != 1 {
            return Err(invalid("step_one", format!("needs a batch of one env, this one has {}", self.inner.len())));
        }
        let dim = self.inner.config().action_dim();
        let actions: Vec<f32> = action.as_array().iter().copied().collect();
        if actions.len() != dim {
            return Err(invalid("action", format!("must have shape ({dim},), got {:?}", action.shape())));
        }
        let mut out = drift_core::env::StepOutputs::new(1, self.inner.obs_dim());
        let inner = &mut self.inner;
        py.detach(|| inner.step(&actions, out.buffers(), autoreset))?;
        let (reward, terminated, truncated) = (out.reward[0], out.terminated[0], out.truncated[0]);
        Ok((PyArray1::from_vec(py, out.obs), reward, terminated, truncated, PyArray1::from_vec(py, out.info)))
    }

    /// Target of env `index`.
    fn target(&self, index: usize) -> PyDriftResult<PyTarget> {
        Ok(PyTarget { inner: self.inner.target(index)? })
    }

    /// Full integrator state of env `index`: (V_x, V_y, r, omega_F, omega_R, X, Y, psi, z, z_dot, theta, theta_dot).
    fn full_state<'py>(&self, py: Python<'py>, index: usize) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, self.inner.full_state(index)?.to_vec()))
    }

    /// (V, beta, r, omega_F, omega_R) of env `index`.
    fn state<'py>(&self, py: Python<'py>, index: usize) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(py, drift_core::sim::planar_state(&self.inner.full_state(index)?).to_vec()))
    }

    /// The plant of env `index`'s episode (friction and mass as sampled).
    fn plant_params(&self, index: usize) -> PyDriftResult<PyVehicleParams> {
        Ok(PyVehicleParams { inner: self.inner.plant(index)?.params.clone() })
    }

    /// Tire forces of env `index` in the body frame, N: ((front x, y), (rear x, y)), with the
    /// normal loads of the env's model (for rendering).
    fn body_forces(&self, index: usize) -> PyDriftResult<((f64, f64), (f64, f64))> {
        let [front, rear] = self.inner.body_forces(index)?;
        Ok((front.into(), rear.into()))
    }

    /// Model evaluations the integrator took over every step of every env since the batch was
    /// built or restored (the integrator's cost as a count, for benchmarks).
    fn evaluations(&self) -> u64 {
        self.inner.evaluations()
    }

    /// The raw Rust kernel for benchmarks: one autoresetting step per row of `actions`
    /// (shape (steps, N, action_dim)), with no Python in between; returns the seconds spent
    /// stepping (GIL released).
    fn bench(&mut self, py: Python<'_>, actions: numpy::PyReadonlyArray3<'_, f32>) -> PyDriftResult<f64> {
        let n = self.inner.len();
        let dim = self.inner.config().action_dim();
        let shape = actions.shape();
        if shape.len() != 3 || shape[1] != n || shape[2] != dim {
            return Err(invalid("actions", format!("must have shape (steps, {n}, {dim}), got {shape:?}")));
        }
        let flat: Vec<f32> = actions.as_array().iter().copied().collect();
        let inner = &mut self.inner;
        Ok(py.detach(move || inner.bench(&flat))?)
    }

    /// Bytes of Rust state per env (buffers on the Python side come on top).
    #[staticmethod]
    fn bytes_per_env() -> usize {
        BatchEnv::bytes_per_env()
    }

    /// Every env's episode and random-stream position, for pickling.
    fn snapshot(&self) -> PySnapshot {
        PySnapshot { slots: self.inner.snapshot() }
    }

    /// Restores what `snapshot` returned.
    fn restore(&mut self, snapshot: &PySnapshot) -> PyDriftResult<()> {
        self.inner.restore(&snapshot.slots)?;
        Ok(())
    }
}
