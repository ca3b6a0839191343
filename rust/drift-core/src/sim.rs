//! Open-loop rollouts in the paper's coordinates, for tests, scripts and the Python API.

use crate::error::{DriftError, Result};
use crate::integrate::Integrator;
use crate::model::{
    BaseModel, Dynamics, FourWheelModel, Steered, SteeringServo, SuspensionModel, BASE_STATES, STEERED_BASE_STATES,
    STEERED_SUSPENSION_STATES, SUSPENSION_STATES,
};
use crate::params::VehicleParams;

/// Which equations of motion to integrate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// Static load transfer (docs/model.md §4–5): output columns (V, β, r, ω_F, ω_R, X, Y, ψ).
    Base,
    /// Heave and pitch (docs/model.md §7): the base columns then (z, ż, θ, θ̇).
    Suspension,
    /// A tire at each corner with longitudinal and lateral load transfer (docs/model.md §15):
    /// the base model's columns.
    FourWheel,
}

/// The models by name (the Python keyword `model`).
pub const MODELS: [(&str, ModelKind); 3] =
    [("base", ModelKind::Base), ("suspension", ModelKind::Suspension), ("four_wheel", ModelKind::FourWheel)];

impl ModelKind {
    /// Parses a name of [`MODELS`].
    pub fn parse(name: &str) -> Result<Self> {
        MODELS.iter().find(|(n, _)| *n == name).map(|&(_, kind)| kind).ok_or_else(|| {
            let names: Vec<String> = MODELS.iter().map(|(n, _)| format!("{n:?}")).collect();
            DriftError::invalid("model", format!("got {name:?}, expected one of {}", names.join(", ")))
        })
    }

    /// Number of output columns per row.
    pub fn columns(self) -> usize {
        match self {
            Self::Base | Self::FourWheel => BASE_STATES,
            Self::Suspension => SUSPENSION_STATES,
        }
    }

    /// `integrator` as this model needs it, `steered` or not: with the steering as an input the
    /// suspension model runs at [`STEERED_SUSPENSION_TOLERANCE_SCALE`] times its tolerance,
    /// every other plant at the tolerance given.
    pub fn integrator(self, steered: bool, integrator: &Integrator) -> Integrator {
        match (self, steered, *integrator) {
            (Self::Suspension, true, Integrator::Adaptive { tolerance, first_step, pose }) => {
                Integrator::Adaptive { tolerance: tolerance * STEERED_SUSPENSION_TOLERANCE_SCALE, first_step, pose }
            }
            _ => *integrator,
        }
    }

    /// Runs `job` on this model of `plant`'s car (a suspension model holds every plant's
    /// parameters): with the steering angle as the last state, following `servo` toward the
    /// command, when `steering` is given, else held at the plant's angle. The one place where
    /// the plant's equations are chosen.
    pub fn on_plant<J: OnPlant>(
        self,
        plant: &SuspensionModel,
        steering: Option<(SteeringServo, f64)>,
        job: J,
    ) -> J::Output {
        let base = plant.base.clone();
        match (self, steering) {
            (Self::Base, None) => job.run::<BASE_STATES, _>(base),
            (Self::Suspension, None) => job.run::<SUSPENSION_STATES, _>(SuspensionModel { base }),
            (Self::FourWheel, None) => job.run::<BASE_STATES, _>(FourWheelModel { base }),
            (Self::Base, Some((servo, command))) => {
                job.run::<STEERED_BASE_STATES, _>(Steered { plant: base, servo, command })
            }
            (Self::Suspension, Some((servo, command))) => {
                job.run::<STEERED_SUSPENSION_STATES, _>(Steered { plant: SuspensionModel { base }, servo, command })
            }
            (Self::FourWheel, Some((servo, command))) => {
                job.run::<STEERED_BASE_STATES, _>(Steered { plant: FourWheelModel { base }, servo, command })
            }
        }
    }
}

/// Work that runs on whichever plant a config chooses ([`ModelKind::on_plant`]): `run`
/// receives the plant's equations and their number of states `N` (the steering angle the last
/// of them when [`Dynamics::STEERED`]).
pub trait OnPlant {
    /// What the work returns.
    type Output;
    /// Does the work on `model`.
    fn run<const N: usize, M: Dynamics<N>>(self, model: M) -> Self::Output;
}

/// The steered suspension model's tolerance over the one given (docs/model.md §13): at the
/// default 1e-9 one start of the accuracy test missed the bound.
pub const STEERED_SUSPENSION_TOLERANCE_SCALE: f64 = 0.5;

/// Integrator state from (V, β, r, ω_F, ω_R), pose and suspension at zero.
pub fn initial_state<const N: usize>(planar: [f64; 5]) -> [f64; N] {
    let [v, beta, r, wf, wr] = planar;
    let mut x = [0.0; N];
    x[..5].copy_from_slice(&[v * beta.cos(), v * beta.sin(), r, wf, wr]);
    x
}

/// Writes one output row: (V, β, r, ω_F, ω_R, then every other state as integrated).
pub fn write_row<const N: usize>(x: &[f64; N], row: &mut [f64]) {
    row[..5].copy_from_slice(&planar_state(x));
    row[5..N].copy_from_slice(&x[5..N]);
}

/// Integrates from `initial` = (V, β, r, ω_F, ω_R) under each torque pair held for `dt` s;
/// returns the (n + 1) × columns rows, row-major.
pub fn rollout(
    params: &VehicleParams,
    steering: f64,
    initial: [f64; 5],
    torques: &[[f64; 2]],
    dt: f64,
    kind: ModelKind,
    integrator: &Integrator,
) -> Result<Vec<f64>> {
    rollout_checked(params, steering, initial, torques, dt, kind, integrator, |_| Ok(()))
}

/// [`rollout`], calling `check(step)` before each control step; an error from it stops the
/// rollout (the Python bindings check for Ctrl-C there).
#[allow(clippy::too_many_arguments)]
pub fn rollout_checked(
    params: &VehicleParams,
    steering: f64,
    initial: [f64; 5],
    torques: &[[f64; 2]],
    dt: f64,
    kind: ModelKind,
    integrator: &Integrator,
    mut check: impl FnMut(usize) -> Result<()>,
) -> Result<Vec<f64>> {
    if let Some(bad) = torques.iter().flatten().find(|v| !v.is_finite()) {
        return Err(DriftError::invalid_argument("torques", *bad, "must be finite"));
    }
    let policy = |k: usize, _| check(k).map(|()| torques[k]);
    let (rows, _) = closed_loop(params, steering, initial, kind, dt, torques.len(), integrator, policy)?;
    Ok(rows)
}

/// Integrates `steps` control steps of `dt` s from `initial` = (V, β, r, ω_F, ω_R), asking
/// `policy(step, (V, β, r, ω_F, ω_R))` for the torques at the start of each step and holding
/// them (zero-order hold). Returns the rows (as [`rollout`]) and the applied torques.
#[allow(clippy::too_many_arguments)]
pub fn closed_loop(
    params: &VehicleParams,
    steering: f64,
    initial: [f64; 5],
    kind: ModelKind,
    dt: f64,
    steps: usize,
    integrator: &Integrator,
    policy: impl FnMut(usize, [f64; 5]) -> Result<[f64; 2]>,
) -> Result<(Vec<f64>, Vec<[f64; 2]>)> {
    check_run(dt, &initial, steps)?;
    let plant = SuspensionModel { base: BaseModel::new(params.clone(), steering)? };
    kind.on_plant(&plant, None, ClosedLoop { initial, dt, steps, integrator, policy })
}

/// [`closed_loop`]'s work on its plant.
struct ClosedLoop<'a, P> {
    initial: [f64; 5],
    dt: f64,
    steps: usize,
    integrator: &'a Integrator,
    policy: P,
}

impl<P: FnMut(usize, [f64; 5]) -> Result<[f64; 2]>> OnPlant for ClosedLoop<'_, P> {
    type Output = Result<(Vec<f64>, Vec<[f64; 2]>)>;

    fn run<const N: usize, M: Dynamics<N>>(mut self, model: M) -> Self::Output {
        let mut applied = Vec::with_capacity(self.steps);
        let rows = record(initial_state(self.initial), self.steps, self.dt, |k, x| {
            let u = (self.policy)(k, planar_state(x))?;
            self.integrator.advance(&model, x, u, self.dt)?;
            applied.push(u);
            Ok(())
        })?;
        Ok((rows, applied))
    }
}

/// [`rollout`] with the steering angle as an input through `servo`: from `initial` and the
/// angle `steering` (rad), each control (δ_cmd, T_F, T_R) held for `dt` s. Rows are those of
/// `kind` with δ as the last column; commands must be within ±`servo.max_angle`.
#[allow(clippy::too_many_arguments)]
pub fn steered_rollout(
    params: &VehicleParams,
    servo: SteeringServo,
    steering: f64,
    initial: [f64; 5],
    controls: &[[f64; 3]],
    dt: f64,
    kind: ModelKind,
    integrator: &Integrator,
) -> Result<Vec<f64>> {
    servo.validate()?;
    check_run(dt, &initial, controls.len())?;
    if let Some(bad) = controls.iter().flatten().find(|v| !v.is_finite()) {
        return Err(DriftError::invalid_argument("controls", *bad, "must be finite"));
    }
    if let Some(bad) = controls.iter().map(|c| c[0]).find(|d| d.abs() > servo.max_angle) {
        return Err(DriftError::invalid_argument("controls", bad, "steering commands must be within +-max_steering"));
    }
    if steering.abs() > servo.max_angle {
        return Err(DriftError::invalid_argument("steering", steering, "must be within +-max_steering"));
    }
    let plant = SuspensionModel { base: BaseModel::new(params.clone(), steering)? };
    let integrator = &kind.integrator(true, integrator);
    kind.on_plant(&plant, Some((servo, steering)), SteeredRun { initial, steering, dt, controls, integrator })
}

/// [`steered_rollout`]'s work on its plant.
struct SteeredRun<'a> {
    initial: [f64; 5],
    steering: f64,
    dt: f64,
    controls: &'a [[f64; 3]],
    integrator: &'a Integrator,
}

impl OnPlant for SteeredRun<'_> {
    type Output = Result<Vec<f64>>;

    fn run<const N: usize, M: Dynamics<N>>(self, mut model: M) -> Self::Output {
        let mut x: [f64; N] = initial_state(self.initial);
        x[N - 1] = self.steering;
        record(x, self.controls.len(), self.dt, |k, x| {
            let [command, tf, tr] = self.controls[k];
            model.command_steering(command);
            self.integrator.advance(&model, x, [tf, tr], self.dt).map(|_| ())
        })
    }
}

/// Refuses a run's settings: a step `dt` that is not positive, a non-finite start, or more
/// steps than [`MAX_STEPS`].
fn check_run(dt: f64, initial: &[f64; 5], steps: usize) -> Result<()> {
    crate::error::require_positive("dt", dt)?;
    if let Some(bad) = initial.iter().find(|v| !v.is_finite()) {
        return Err(DriftError::invalid_argument("initial_state", *bad, "must be finite"));
    }
    if steps > MAX_STEPS {
        return Err(DriftError::invalid(
            "steps",
            format!("got {steps}, at most {MAX_STEPS} per call (the rows are kept in memory)"),
        ));
    }
    Ok(())
}

/// The rows of `steps` control steps of `dt` s from `x`, `step(k, x)` advancing step k; a
/// state that leaves the finite numbers is an error.
fn record<const N: usize>(
    mut x: [f64; N],
    steps: usize,
    dt: f64,
    mut step: impl FnMut(usize, &mut [f64; N]) -> Result<()>,
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; (steps + 1) * N];
    write_row(&x, &mut out[..N]);
    for k in 0..steps {
        step(k, &mut x)?;
        if x.iter().any(|v| !v.is_finite()) {
            return Err(DriftError::NonFinite { time: (k + 1) as f64 * dt, reason: format!("state {x:?}") });
        }
        write_row(&x, &mut out[(k + 1) * N..(k + 2) * N]);
    }
    Ok(out)
}

/// Most control steps one rollout keeps in memory (10⁷ rows, under 1 GB).
pub const MAX_STEPS: usize = 10_000_000;

/// (V, β, r, ω_F, ω_R) of an integrator state.
pub fn planar_state<const N: usize>(x: &[f64; N]) -> [f64; 5] {
    [x[0].hypot(x[1]), x[1].atan2(x[0]), x[2], x[3], x[4]]
}

/// Wheel speeds (ω_F, ω_R) of free rolling (zero longitudinal slip, ω_i = V_ix / r_i) at
/// (V, β, r) with steering δ: the paper's initial wheel speeds.
pub fn rolling_wheel_speeds(params: &VehicleParams, steering: f64, v: f64, beta: f64, r: f64) -> Result<[f64; 2]> {
    for (name, value) in [("speed", v), ("sideslip", beta), ("yaw_rate", r)] {
        if !value.is_finite() {
            return Err(DriftError::invalid_argument(name, value, "must be finite"));
        }
    }
    let model = BaseModel::new(params.clone(), steering)?;
    let axle = model.axle_velocities(v * beta.cos(), v * beta.sin(), r);
    Ok([axle.front[0] / params.wheel_radius_front, axle.rear[0] / params.wheel_radius_rear])
}
