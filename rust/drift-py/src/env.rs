//! The batched DriftCornering core (`drift_core::env::BatchEnv`) for the Python envs.

use drift_core::env::{BatchEnv, EnvConfig, RandomFamily, RewardWeights, Scenario, SlotSnapshot, StartNoise, Target, OBS_DIM};
use drift_core::sim::ModelKind;
use numpy::{PyArray1, PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::{invalid, PyDriftResult};
use crate::{PyEquilibrium, PyVehicleParams};

type Range = (f64, f64);
/// A target as Python sees it: ((V*, beta*, r*, omega_F*, omega_R*), steering, (T_F*, T_R*), R).
type TargetTuple = ((f64, f64, f64, f64, f64), f64, (f64, f64), f64);
/// One env's snapshot: (seed, stream, word position, state, target, plant, steps, done).
type SnapshotTuple = (Vec<u8>, u64, u128, Vec<f64>, (Vec<f64>, f64, (f64, f64), f64), PyVehicleParams, usize, bool);

/// N episodes of DriftCornering stepped in one call, writing into caller-owned NumPy buffers.
#[pyclass(name = "BatchEnv", module = "drift_env")]
pub struct PyBatchEnv {
    inner: BatchEnv,
}

fn rows_of<T: numpy::Element>(name: &str, a: &PyReadwriteArray2<'_, T>, n: usize, cols: usize) -> PyDriftResult<()> {
    if a.shape() != [n, cols] || !a.is_c_contiguous() {
        return Err(invalid(name, format!("buffer must be C-contiguous with shape ({n}, {cols}), got {:?}", a.shape())));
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
    /// Exactly one of `fixed_target` (with `fixed_start` = (V, beta, r)) and `random_family`
    /// = ((R_lo, R_hi), (V_lo, V_hi), (beta_lo, beta_hi)) sets the scenario.
    #[new]
    #[pyo3(signature = (*, params, seeds, model, control_dt, episode_steps, torque_limit, start_noise, friction_scale,
                        mass_scale, reward_weights, narrow_scale, wide_scale, speed_floor, start_factors=None, fixed_target=None,
                        fixed_start=None, random_family=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: PyVehicleParams,
        seeds: Vec<u64>,
        model: &str,
        control_dt: f64,
        episode_steps: usize,
        torque_limit: f64,
        start_noise: (f64, f64, f64),
        friction_scale: Range,
        mass_scale: Range,
        reward_weights: (f64, f64, f64),
        narrow_scale: (f64, f64, f64),
        wide_scale: (f64, f64, f64),
        speed_floor: f64,
        start_factors: Option<(Range, Range, Range)>,
        fixed_target: Option<PyRef<'_, PyEquilibrium>>,
        fixed_start: Option<(f64, f64, f64)>,
        random_family: Option<(Range, Range, Range)>,
    ) -> PyDriftResult<Self> {
        let scenario = match (fixed_target, fixed_start, random_family) {
            (Some(eq), Some(start), None) => Scenario::Fixed { equilibrium: Box::new(eq.inner.clone()), start: start.into() },
            (None, None, Some((radius, speed, sideslip))) => Scenario::Random(RandomFamily { radius, speed, sideslip }),
            _ => return Err(invalid("scenario", "give fixed_target with fixed_start, or random_family")),
        };
        let config = EnvConfig {
            params: params.inner,
            scenario,
            model: ModelKind::parse(model)?,
            control_dt,
            episode_steps,
            torque_limit,
            start_noise: StartNoise { speed: start_noise.0, sideslip: start_noise.1, yaw_rate: start_noise.2 },
            start_factors: start_factors.map(|(v, b, r)| [v, b, r]),
            friction_scale,
            mass_scale,
            reward: RewardWeights {
                narrow: reward_weights.0,
                wide: reward_weights.1,
                effort: reward_weights.2,
                narrow_scale: narrow_scale.into(),
                wide_scale: wide_scale.into(),
            },
            speed_floor,
        };
        Ok(Self { inner: BatchEnv::new(config, &seeds)? })
    }

    /// Number of envs.
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Allow (default) or forbid multithreaded steps for large batches.
    fn set_threads(&mut self, allowed: bool) {
        self.inner.set_threads(allowed);
    }

    /// Starts a new episode in env `index` (reseeded with `seed` if given); writes its
    /// observation into `obs` (shape (OBS_DIM,), float32).
    #[pyo3(signature = (index, obs, seed=None))]
    fn reset(&mut self, index: usize, mut obs: PyReadwriteArray1<'_, f32>, seed: Option<u64>) -> PyDriftResult<()> {
        vec_of("obs", &obs, OBS_DIM)?;
        if index >= self.inner.len() {
            return Err(invalid("index", format!("{index} out of range for {} envs", self.inner.len())));
        }
        self.inner.reset(index, seed)?;
        self.inner.observe(index, obs.as_slice_mut().expect("contiguous"));
        Ok(())
    }

    /// Steps every env; see `drift_core::env::BatchEnv::step`. Buffers: obs and final_obs
    /// (N, OBS_DIM) float32; reward (N,) float64; terminated, truncated (N,) bool; state and
    /// target (N, 5), torques (N, 2), reward_terms (N, 3) float64.
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (actions, obs, reward, terminated, truncated, final_obs, state, target, torques, reward_terms, autoreset))]
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut reward: PyReadwriteArray1<'_, f64>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut final_obs: PyReadwriteArray2<'_, f32>,
        mut state: PyReadwriteArray2<'_, f64>,
        mut target: PyReadwriteArray2<'_, f64>,
        mut torques: PyReadwriteArray2<'_, f64>,
        mut reward_terms: PyReadwriteArray2<'_, f64>,
        autoreset: bool,
    ) -> PyDriftResult<()> {
        let n = self.inner.len();
        if actions.shape() != [n, 2] {
            return Err(invalid("actions", format!("must have shape ({n}, 2), got {:?}", actions.shape())));
        }
        rows_of("obs", &obs, n, OBS_DIM)?;
        rows_of("final_obs", &final_obs, n, OBS_DIM)?;
        rows_of("state", &state, n, 5)?;
        rows_of("target", &target, n, 5)?;
        rows_of("torques", &torques, n, 2)?;
        rows_of("reward_terms", &reward_terms, n, 3)?;
        vec_of("reward", &reward, n)?;
        vec_of("terminated", &terminated, n)?;
        vec_of("truncated", &truncated, n)?;
        let actions: Vec<f32> = match actions.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => actions.as_array().iter().copied().collect(),
        };
        let buffers = drift_core::env::StepBuffers {
            obs: obs.as_slice_mut().expect("checked contiguous"),
            reward: reward.as_slice_mut().expect("checked contiguous"),
            terminated: terminated.as_slice_mut().expect("checked contiguous"),
            truncated: truncated.as_slice_mut().expect("checked contiguous"),
            final_obs: final_obs.as_slice_mut().expect("checked contiguous"),
            state: state.as_slice_mut().expect("checked contiguous"),
            target: target.as_slice_mut().expect("checked contiguous"),
            torques: torques.as_slice_mut().expect("checked contiguous"),
            reward_terms: reward_terms.as_slice_mut().expect("checked contiguous"),
        };
        let inner = &mut self.inner;
        py.detach(move || inner.step(&actions, buffers, autoreset))?;
        Ok(())
    }

    /// Target of env `index`: ((V*, beta*, r*, omega_F*, omega_R*), steering, (T_F*, T_R*), R).
    fn target(&self, index: usize) -> PyDriftResult<TargetTuple> {
        self.check(index)?;
        let t = self.inner.target(index);
        let s = t.state;
        Ok(((s[0], s[1], s[2], s[3], s[4]), t.steering, t.torques.into(), t.radius))
    }

    /// Full integrator state of env `index`: (V_x, V_y, r, omega_F, omega_R, X, Y, psi, z, z_dot, theta, theta_dot).
    fn full_state<'py>(&self, py: Python<'py>, index: usize) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
        self.check(index)?;
        Ok(PyArray1::from_vec(py, self.inner.full_state(index).to_vec()))
    }

    /// (V, beta, r, omega_F, omega_R) of env `index`.
    fn state<'py>(&self, py: Python<'py>, index: usize) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
        self.check(index)?;
        Ok(PyArray1::from_vec(py, drift_core::sim::planar_state(&self.inner.full_state(index)).to_vec()))
    }

    /// The plant of env `index`'s episode (friction and mass as sampled).
    fn plant_params(&self, index: usize) -> PyDriftResult<PyVehicleParams> {
        self.check(index)?;
        Ok(PyVehicleParams { inner: self.inner.plant(index).params.clone() })
    }

    /// Tire forces of env `index` in the body frame, N: ((front x, y), (rear x, y)), for rendering.
    fn body_forces(&self, index: usize) -> PyDriftResult<((f64, f64), (f64, f64))> {
        self.check(index)?;
        let x = self.inner.full_state(index);
        let plant = self.inner.plant(index);
        let mu = plant.friction(x[0], x[1], x[2], [x[3], x[4]]);
        let loads = plant.transfer_loads(mu[0], mu[1]);
        let (s, c) = (plant.steering.sin, plant.steering.cos);
        let (fx, fy) = (mu[0][0] * loads[0], mu[0][1] * loads[0]);
        Ok(((fx * c - fy * s, fx * s + fy * c), (mu[1][0] * loads[1], mu[1][1] * loads[1])))
    }

    /// The raw Rust kernel for benchmarks: one autoresetting step per row of `actions`
    /// (shape (steps, N, 2)), with no Python in between; returns the seconds spent stepping
    /// (GIL released).
    fn bench(&mut self, py: Python<'_>, actions: numpy::PyReadonlyArray3<'_, f32>) -> PyDriftResult<f64> {
        let n = self.inner.len();
        let shape = actions.shape();
        if shape.len() != 3 || shape[1] != n || shape[2] != 2 {
            return Err(invalid("actions", format!("must have shape (steps, {n}, 2), got {shape:?}")));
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
    fn snapshot(&self) -> Vec<SnapshotTuple> {
        self.inner
            .snapshot()
            .into_iter()
            .map(|s| {
                let t = s.target;
                (s.seed.to_vec(), s.stream, s.word_pos, s.state.to_vec(), (t.state.to_vec(), t.steering, t.torques.into(), t.radius), PyVehicleParams { inner: s.plant }, s.steps, s.done)
            })
            .collect()
    }

    /// Restores what `snapshot` returned.
    fn restore(&mut self, snapshot: Vec<SnapshotTuple>) -> PyDriftResult<()> {
        let bad = |what: &str| invalid("snapshot", format!("malformed {what}"));
        let snaps = snapshot
            .into_iter()
            .map(|(seed, stream, word_pos, state, (ts, steering, torques, radius), plant, steps, done)| {
                Ok(SlotSnapshot {
                    seed: seed.try_into().map_err(|_| bad("seed"))?,
                    stream,
                    word_pos,
                    state: state.try_into().map_err(|_| bad("state"))?,
                    target: Target { state: ts.try_into().map_err(|_| bad("target"))?, steering, torques: torques.into(), radius },
                    plant: plant.inner,
                    steps,
                    done,
                })
            })
            .collect::<PyDriftResult<Vec<_>>>()?;
        self.inner.restore(&snaps)?;
        Ok(())
    }

    /// Length of the observation vector.
    #[classattr]
    fn obs_dim() -> usize {
        OBS_DIM
    }
}

impl PyBatchEnv {
    fn check(&self, index: usize) -> PyDriftResult<()> {
        if index >= self.inner.len() {
            return Err(invalid("index", format!("{index} out of range for {} envs", self.inner.len())));
        }
        Ok(())
    }
}
