//! The records the core hands to Python, as named, frozen classes: a target, a course's legs and
//! arcs (with course.rs's geometry), an env's course as it stands, and a batch's snapshot.

use drift_core::env::course::{Arc, Course, Leg, Progress};
use drift_core::env::{SlotSnapshot, Target};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::errors::{invalid, PyDriftResult};
use crate::PyVehicleParams;

/// An episode's target: the equilibrium the env asks the car to hold.
#[pyclass(name = "Target", module = "drift_env._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTarget {
    pub inner: Target,
}

#[pymethods]
impl PyTarget {
    /// (V*, beta*, r*, omega_F*, omega_R*): m/s, rad, rad/s, rad/s, rad/s.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.state)
    }

    /// Steering angle delta*, rad.
    #[getter]
    fn steering(&self) -> f64 {
        self.inner.steering
    }

    /// (T_F*, T_R*), N m.
    #[getter]
    fn torques(&self) -> (f64, f64) {
        self.inner.torques.into()
    }

    /// Radius R, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }

    fn __repr__(&self) -> String {
        let t = &self.inner;
        format!("Target(state={:?}, steering={}, torques={:?}, radius={})", t.state, t.steering, t.torques, t.radius)
    }
}

/// One leg of a course: a circular arc driven at a target drift.
#[pyclass(name = "Leg", module = "drift_env._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyLeg {
    pub inner: Leg,
}

#[pymethods]
impl PyLeg {
    /// Radius, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }

    /// 1 counter-clockwise (turning left), -1 clockwise.
    #[getter]
    fn direction(&self) -> f64 {
        self.inner.direction
    }

    /// Target speed V*, m/s.
    #[getter]
    fn speed(&self) -> f64 {
        self.inner.speed
    }

    /// Target sideslip beta* of the counter-clockwise drift, rad.
    #[getter]
    fn sideslip(&self) -> f64 {
        self.inner.sideslip
    }

    /// Angle turned, rad.
    #[getter]
    fn turn(&self) -> f64 {
        self.inner.turn
    }

    /// The leg as the env's `course` keyword takes it: {radius, direction, speed, sideslip, turn}.
    fn as_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = &self.inner;
        let out = PyDict::new(py);
        for (key, value) in [
            ("radius", l.radius),
            ("direction", l.direction),
            ("speed", l.speed),
            ("sideslip", l.sideslip),
            ("turn", l.turn),
        ] {
            out.set_item(key, value)?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        let l = &self.inner;
        format!(
            "Leg(radius={}, direction={}, speed={}, sideslip={}, turn={})",
            l.radius, l.direction, l.speed, l.sideslip, l.turn
        )
    }
}

/// One arc of a course, its geometry solved: a leg, or a piece of the ramp into one.
#[pyclass(name = "Arc", module = "drift_env._core", frozen)]
#[derive(Clone)]
pub struct PyArc {
    pub inner: Arc,
}

#[pymethods]
impl PyArc {
    /// The leg it drives (for a ramp arc, its own radius, direction, speed and sideslip).
    #[getter]
    fn leg(&self) -> PyLeg {
        PyLeg { inner: self.inner.leg }
    }

    /// Index of the course's leg it belongs to (a ramp belongs to the leg it leads into).
    #[getter]
    fn leg_index(&self) -> usize {
        self.inner.leg_index
    }

    /// Whether it is an arc of a transition ramp.
    #[getter]
    fn ramp(&self) -> bool {
        self.inner.ramp
    }

    /// Its equilibrium (mirrored for a clockwise leg).
    #[getter]
    fn target(&self) -> PyTarget {
        PyTarget { inner: self.inner.target }
    }

    /// Centre of its circle, m.
    #[getter]
    fn centre(&self) -> (f64, f64) {
        self.inner.centre.into()
    }

    /// Polar angle of its start about the centre, rad.
    #[getter]
    fn start_angle(&self) -> f64 {
        self.inner.start_angle()
    }

    /// Length, m.
    #[getter]
    fn length(&self) -> f64 {
        self.inner.length
    }

    /// Distance along the path from the course's start to the arc's start, m.
    #[getter]
    fn offset(&self) -> f64 {
        self.inner.offset
    }

    /// Signed curvature, 1/m (positive turning left).
    #[getter]
    fn curvature(&self) -> f64 {
        self.inner.curvature()
    }

    /// The point `along` m from the arc's start, `left` m to the left of the path, m.
    #[pyo3(signature = (along, left = 0.0))]
    fn point(&self, along: f64, left: f64) -> (f64, f64) {
        self.inner.point(along, left).into()
    }
}

/// An env's course as it stands: its arcs, the car's distance along it and the corridor.
#[pyclass(name = "CourseView", module = "drift_env._core", frozen)]
pub struct PyCourseView {
    pub course: Course,
    /// The car's distance along the path, m.
    #[pyo3(get)]
    pub distance: f64,
    /// Half-width of the corridor, m.
    #[pyo3(get)]
    pub corridor: f64,
}

#[pymethods]
impl PyCourseView {
    /// The arcs, in the order driven.
    #[getter]
    fn arcs(&self) -> Vec<PyArc> {
        self.course.arcs.iter().map(|&inner| PyArc { inner }).collect()
    }

    /// The legs the course was built from.
    #[getter]
    fn legs(&self) -> Vec<PyLeg> {
        self.course.legs.iter().map(|&inner| PyLeg { inner }).collect()
    }

    /// Length of the path, m.
    #[getter]
    fn length(&self) -> f64 {
        self.course.length()
    }

    /// The path point `distance` m from the start (the end past it), `left` m to its left.
    #[pyo3(signature = (distance, left = 0.0))]
    fn point_at(&self, distance: f64, left: f64) -> (f64, f64) {
        self.course.point_at(distance, left).into()
    }

    /// (k, 2) points along the whole path, `left` m to its left: each arc's ends and evenly
    /// spaced points between, at most `step` m apart.
    #[pyo3(signature = (step, left = 0.0))]
    fn points<'py>(&self, py: Python<'py>, step: f64, left: f64) -> PyDriftResult<Bound<'py, PyArray2<f64>>> {
        if !(step.is_finite() && step > 0.0) {
            return Err(invalid("step", format!("must be finite and > 0, got {step}")));
        }
        let mut rows = Vec::new();
        for arc in &self.course.arcs {
            let n = ((arc.length / step).ceil() as usize).max(1); // pieces of at most `step`
            rows.extend((0..=n).map(|k| arc.point(arc.length * k as f64 / n as f64, left).to_vec()));
        }
        Ok(PyArray2::from_vec2(py, &rows).expect("rows of two"))
    }
}

/// A course in a snapshot: its legs (radius, direction, speed, sideslip, turn) and the car's
/// progress (arc, along, distance, angle).
type CourseState = (Vec<(f64, f64, f64, f64, f64)>, (usize, f64, f64, f64));
/// One env's slot as a snapshot pickles it: (seed, stream, word position, state, steering,
/// course, target, plant, (torque gain, torque lag, applied torques, measurement noise, wheel
/// disturbance), steps, steps in the band, done). Private to the pickle: Python reads a
/// snapshot through its methods.
type SlotState = (
    Vec<u8>,
    u64,
    u128,
    Vec<f64>,
    f64,
    Option<CourseState>,
    (Vec<f64>, f64, (f64, f64), f64),
    PyVehicleParams,
    (f64, f64, (f64, f64), Vec<f64>, Vec<f64>),
    usize,
    usize,
    bool,
);

/// Every episode of a batch and the position in its random stream: `BatchEnv.restore` continues
/// from it exactly. It pickles (a copied env continues identically).
#[pyclass(name = "Snapshot", module = "drift_env._core", frozen)]
pub struct PySnapshot {
    pub slots: Vec<SlotSnapshot>,
}

#[pymethods]
impl PySnapshot {
    /// Number of envs.
    fn __len__(&self) -> usize {
        self.slots.len()
    }

    /// The legs of env `index`'s course (None off a course).
    fn course_legs(&self, index: usize) -> PyDriftResult<Option<Vec<PyLeg>>> {
        Ok(self.slot(index)?.course.as_ref().map(|(legs, _)| legs.iter().map(|&inner| PyLeg { inner }).collect()))
    }

    /// Env `index`'s integrator state (as `BatchEnv.full_state`).
    fn full_state<'py>(&self, py: Python<'py>, index: usize) -> PyDriftResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.slot(index)?.state))
    }

    /// The wheel disturbance env `index` applies in its next step: ((front x, y), (rear x, y)), N.
    fn disturbance(&self, index: usize) -> PyDriftResult<((f64, f64), (f64, f64))> {
        let [front, rear] = self.slot(index)?.disturbance;
        Ok((front.into(), rear.into()))
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let rebuild = py.get_type::<Self>().getattr("_from_state")?;
        let state: Vec<SlotState> = self.slots.iter().map(slot_state).collect();
        Ok((rebuild, PyTuple::new(py, [state])?))
    }

    /// The inverse of `__reduce__` (for pickle).
    #[staticmethod]
    fn _from_state(state: Vec<SlotState>) -> PyDriftResult<Self> {
        Ok(Self { slots: state.into_iter().map(slot_of).collect::<PyDriftResult<_>>()? })
    }
}

impl PySnapshot {
    fn slot(&self, index: usize) -> PyDriftResult<&SlotSnapshot> {
        self.slots
            .get(index)
            .ok_or_else(|| invalid("index", format!("must be below the {} envs, got {index}", self.slots.len())))
    }
}

fn slot_state(s: &SlotSnapshot) -> SlotState {
    let t = s.target;
    (
        s.seed.to_vec(),
        s.stream,
        s.word_pos,
        s.state.to_vec(),
        s.steering,
        s.course.as_ref().map(|(legs, p)| {
            let legs = legs.iter().map(|l| (l.radius, l.direction, l.speed, l.sideslip, l.turn)).collect();
            (legs, (p.arc, p.along, p.distance, p.angle))
        }),
        (t.state.to_vec(), t.steering, t.torques.into(), t.radius),
        PyVehicleParams { inner: s.plant.clone() },
        (
            s.torque_gain,
            s.torque_lag,
            s.applied.into(),
            s.measurement_noise.to_vec(),
            s.disturbance.as_flattened().to_vec(),
        ),
        s.steps,
        s.in_band_steps,
        s.done,
    )
}

fn slot_of(state: SlotState) -> PyDriftResult<SlotSnapshot> {
    let bad = |what: &str| invalid("snapshot", format!("malformed {what}"));
    let (
        seed,
        stream,
        word_pos,
        state,
        slot_steering,
        course,
        (ts, steering, torques, radius),
        plant,
        (torque_gain, torque_lag, applied, measurement_noise, disturbance),
        steps,
        in_band_steps,
        done,
    ) = state;
    Ok(SlotSnapshot {
        seed: seed.try_into().map_err(|_| bad("seed"))?,
        stream,
        word_pos,
        state: state.try_into().map_err(|_| bad("state"))?,
        steering: slot_steering,
        course: course.map(|(legs, (arc, along, distance, angle))| {
            let legs = legs
                .into_iter()
                .map(|(radius, direction, speed, sideslip, turn)| Leg { radius, direction, speed, sideslip, turn })
                .collect();
            (legs, Progress { arc, along, distance, angle })
        }),
        target: Target { state: ts.try_into().map_err(|_| bad("target"))?, steering, torques: torques.into(), radius },
        plant: plant.inner,
        torque_gain,
        torque_lag,
        applied: applied.into(),
        measurement_noise: measurement_noise.try_into().map_err(|_| bad("measurement noise"))?,
        disturbance: match disturbance[..] {
            [fx, fy, rx, ry] => [[fx, fy], [rx, ry]],
            _ => return Err(bad("disturbance")),
        },
        steps,
        in_band_steps,
        done,
    })
}
