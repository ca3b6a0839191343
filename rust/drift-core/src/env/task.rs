//! The DriftCornering task: what an episode aims for, how it starts, what the agent sees, how
//! it is rewarded and when it ends (docs/model.md §10).
//!
//! This is the file to edit for a new observation entry or reward term: the tables here
//! ([`OBSERVATION`], [`REWARD_TERMS`], [`info_fields`]) are what the Python side builds its
//! buffers, `info` dicts, named observation slices and docstrings from.

use std::sync::{Arc, Mutex};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Deserialize;

use crate::equilibrium::{drifting_equilibrium_of, Equilibrium};
use crate::error::{require_non_negative, DriftError, Result};
use crate::params::VehicleParams;
use crate::sim::rolling_wheel_speeds;

use super::config::{EnvConfig, RandomFamily, Scenario};
use super::course::{Course, CourseScenario, CourseSpec, PathErrors};

/// The target of an episode, as the observation and `info["target"]` report it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// (V*, β*, r*, ω_F*, ω_R*).
    pub state: [f64; 5],
    /// Steering angle δ (held), rad.
    pub steering: f64,
    /// Equilibrium torques (T_F*, T_R*), N m.
    pub torques: [f64; 2],
    /// Radius R, m.
    pub radius: f64,
}

impl Target {
    /// The target of equilibrium `eq`.
    pub fn of(eq: &Equilibrium) -> Self {
        Self { state: eq.state(), steering: eq.steering, torques: eq.torques(), radius: eq.radius }
    }
}

/// One entry of the observation vector: observation = value / scale, as float32.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationField {
    /// Name (the key of `observation_structure` in Python).
    pub name: &'static str,
    /// What it is, in symbols.
    pub meaning: &'static str,
    /// Unit of the value before scaling.
    pub unit: &'static str,
    /// The value is divided by this.
    pub scale: f64,
}

const fn obs(name: &'static str, meaning: &'static str, unit: &'static str, scale: f64) -> ObservationField {
    ObservationField { name, meaning, unit, scale }
}

/// Length of the observation vector.
pub const OBS_DIM: usize = 13;

/// The observation, entry by entry: the errors from the target, then the target itself, so a
/// policy (or the sliding-mode controller) can act on the observation alone. The equilibrium
/// torques have a fixed scale so that the observation does not depend on `torque_limit`.
pub const OBSERVATION: [ObservationField; OBS_DIM] = [
    obs("speed_error", "V - V*", "m/s", 1.0),
    obs("sideslip_error", "beta - beta*", "rad", 0.1),
    obs("yaw_rate_error", "r - r*", "rad/s", 0.2),
    obs("omega_front_error", "omega_F - omega_F*", "rad/s", 10.0),
    obs("omega_rear_error", "omega_R - omega_R*", "rad/s", 10.0),
    obs("target_speed", "V*", "m/s", 10.0),
    obs("target_sideslip", "beta*", "rad", 1.0),
    obs("target_yaw_rate", "r* = V*/R", "rad/s", 1.0),
    obs("target_omega_front", "omega_F*", "rad/s", 30.0),
    obs("target_omega_rear", "omega_R*", "rad/s", 30.0),
    obs("steering", "delta (held)", "rad", 1.0),
    obs("target_torque_front", "T_F* (equilibrium torque)", "N m", 5000.0),
    obs("target_torque_rear", "T_R*", "N m", 5000.0),
];

/// Entries that follow [`OBSERVATION`] on a course (`Scenario::Course`): the path errors
/// ([`PathErrors`]), then the course ahead at [`super::course::PREVIEW_DISTANCES`] (2, 5 and 10 m).
pub const COURSE_OBSERVATION: [ObservationField; 11] = [
    obs("lateral_error", "offset from the path, left positive", "m", 1.0),
    obs("heading_error", "psi - (path tangent - beta*)", "rad", 1.0),
    obs("preview_curvature_2m", "signed curvature 2 m ahead (left positive)", "1/m", 0.1),
    obs("preview_speed_2m", "V* 2 m ahead", "m/s", 10.0),
    obs("preview_sideslip_2m", "beta* 2 m ahead", "rad", 1.0),
    obs("preview_curvature_5m", "signed curvature 5 m ahead", "1/m", 0.1),
    obs("preview_speed_5m", "V* 5 m ahead", "m/s", 10.0),
    obs("preview_sideslip_5m", "beta* 5 m ahead", "rad", 1.0),
    obs("preview_curvature_10m", "signed curvature 10 m ahead", "1/m", 0.1),
    obs("preview_speed_10m", "V* 10 m ahead", "m/s", 10.0),
    obs("preview_sideslip_10m", "beta* 10 m ahead", "rad", 1.0),
];

/// Entries that follow (on a course, after [`COURSE_OBSERVATION`]) when the steering is an
/// action (`EnvConfig::steering`).
pub const STEERING_OBSERVATION: [ObservationField; 1] = [obs("steering_error", "delta - delta*", "rad", 0.1)];

/// The observation entries of `config`, in order.
pub fn observation_fields(config: &EnvConfig) -> impl Iterator<Item = &'static ObservationField> {
    let course: &[ObservationField] = if config.course().is_some() { &COURSE_OBSERVATION } else { &[] };
    let steering: &[ObservationField] = if config.steering.is_some() { &STEERING_OBSERVATION } else { &[] };
    OBSERVATION.iter().chain(course).chain(steering)
}

/// Length of the observation vector of `config`.
pub fn obs_dim(config: &EnvConfig) -> usize {
    observation_fields(config).count()
}

/// Most entries any observation has.
pub const MAX_OBS_DIM: usize = OBS_DIM + COURSE_OBSERVATION.len() + STEERING_OBSERVATION.len();

/// The unscaled values of [`OBSERVATION`], in its order.
fn observation_values(target: &Target, planar: &[f64; 5]) -> [f64; OBS_DIM] {
    let [v, beta, r, wf, wr] = std::array::from_fn(|k| planar[k] - target.state[k]);
    let [v_t, beta_t, r_t, wf_t, wr_t] = target.state;
    let [tf, tr] = target.torques;
    [v, beta, r, wf, wr, v_t, beta_t, r_t, wf_t, wr_t, target.steering, tf, tr]
}

/// Every observation is clipped to ±OBS_LIMIT (the observation space's bounds). Only the
/// wheel-speed errors reach it before a spin-out: past ±1000 rad/s, where full torque takes a
/// wheel.
pub const OBS_LIMIT: f32 = 100.0;

/// Writes the observation of a car at `planar` = (V, β, r, ω_F, ω_R) aiming for `target`:
/// `course` holds the [`COURSE_OBSERVATION`] values on a course, `steering` the angle δ when
/// it is a state ([`STEERING_OBSERVATION`]); `out` has [`obs_dim`] entries.
pub fn write_observation(
    config: &EnvConfig,
    target: &Target,
    planar: &[f64; 5],
    course: Option<&[f64; COURSE_OBSERVATION.len()]>,
    steering: Option<f64>,
    out: &mut [f32],
) {
    let steering_error = steering.map(|delta| delta - target.steering);
    let values = observation_values(target, planar)
        .into_iter()
        .chain(course.into_iter().flatten().copied())
        .chain(steering_error);
    for ((o, value), field) in out.iter_mut().zip(values).zip(observation_fields(config)) {
        *o = ((value / field.scale) as f32).clamp(-OBS_LIMIT, OBS_LIMIT);
    }
}

/// Reward weights and scales (each weight ≥ 0, summing to at most 1).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RewardWeights {
    /// Weight of the narrow Gaussian.
    pub narrow: f64,
    /// Weight of the wide Gaussian.
    pub wide: f64,
    /// Weight of the effort bonus.
    pub effort: f64,
    /// Weight of the path term (courses).
    pub path: f64,
    /// σ of the path term, m.
    pub path_scale: f64,
    /// σ of the narrow Gaussian (m/s, rad, rad/s).
    pub narrow_scale: [f64; 3],
    /// σ of the wide Gaussian (m/s, rad, rad/s).
    pub wide_scale: [f64; 3],
}

impl RewardWeights {
    /// Checks the weights and scales; `Err` names the Python keyword.
    pub fn validate(&self) -> Result<()> {
        let weights = [
            ("reward_narrow", self.narrow),
            ("reward_wide", self.wide),
            ("reward_effort", self.effort),
            ("reward_path", self.path),
        ];
        for (name, v) in weights {
            require_non_negative(name, v)?;
        }
        let sum = self.narrow + self.wide + self.effort + self.path;
        if sum > 1.0 + 1e-12 {
            return Err(DriftError::invalid(
                "reward weights",
                format!("sum to {sum}, must sum to at most 1 so that rewards stay in [0, 1]"),
            ));
        }
        for (name, scale) in [("reward_narrow_scale", self.narrow_scale), ("reward_wide_scale", self.wide_scale)] {
            if scale.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(DriftError::invalid(name, format!("got {scale:?}, must be finite and > 0")));
            }
        }
        if !(self.path_scale.is_finite() && self.path_scale > 0.0) {
            return Err(DriftError::invalid_argument("reward_path_scale", self.path_scale, "must be finite and > 0"));
        }
        Ok(())
    }
}

/// One term of the reward; its weight is the keyword `reward_<name>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardTerm {
    /// Name.
    pub name: &'static str,
    /// Its formula before weighting.
    pub formula: &'static str,
}

/// Number of reward terms.
pub const N_REWARD_TERMS: usize = 4;

/// The reward's terms, in the order [`reward_terms`] computes them.
pub const REWARD_TERMS: [RewardTerm; N_REWARD_TERMS] = [
    RewardTerm { name: "narrow", formula: "G(reward_narrow_scale)" },
    RewardTerm { name: "wide", formula: "G(reward_wide_scale)" },
    RewardTerm { name: "effort", formula: "1 - |a|^2 / 2" },
    RewardTerm { name: "path", formula: "exp(-(lateral_error / reward_path_scale)^2 / 2), courses only" },
];

/// G(σ) = exp(−½ Σ (e_k / σ_k)²) of the (V, β, r) errors.
fn gaussian(err: [f64; 3], scale: [f64; 3]) -> f64 {
    let q: f64 = (0..3).map(|k| (err[k] / scale[k]).powi(2)).sum();
    (-0.5 * q).exp()
}

/// The weighted reward terms of a step that did not terminate, for the (V, β, r) errors, the
/// lateral offset from the path (0 off a course) and the clipped torque actions `a` (the
/// steering command costs nothing); the reward is their sum, in [0, 1].
pub fn reward_terms(w: &RewardWeights, err: [f64; 3], lateral: f64, a: [f64; 2]) -> [f64; N_REWARD_TERMS] {
    [
        w.narrow * gaussian(err, w.narrow_scale),
        w.wide * gaussian(err, w.wide_scale),
        w.effort * (1.0 - 0.5 * (a[0] * a[0] + a[1] * a[1])),
        w.path * (-0.5 * (lateral / w.path_scale).powi(2)).exp(),
    ]
}

/// What a step reports besides observation, reward and flags (Python's `info`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepInfo {
    /// (V, β, r, ω_F, ω_R) at the end of the step.
    pub state: [f64; 5],
    /// (V*, β*, r*, ω_F*, ω_R*) of the step's target.
    pub target: [f64; 5],
    /// Applied torques (T_F, T_R), N m.
    pub torques: [f64; 2],
    /// Steering angle δ at the end of the step (the target's when it is held), rad.
    pub steering: f64,
    /// [`REWARD_TERMS`], weighted.
    pub reward_terms: [f64; N_REWARD_TERMS],
    /// Planar pose (X, Y, ψ) at the end of the step: m, m, rad.
    pub pose: [f64; 3],
    /// On a course: (lateral, heading) errors from the path (m, rad); zero otherwise.
    pub path_errors: [f64; 2],
    /// On a course: the path point the car is nearest, (X, Y) in m, and its distance from the
    /// course's start along the path, m; zero otherwise.
    pub path_point: [f64; 3],
    /// 1 on the step that truncates an episode whose last [`success_window`] steps were all
    /// in the band, else 0.
    pub is_success: f64,
    /// Index in [`TERMINATIONS`]: why the step terminated the episode (0 if it did not).
    pub termination: f64,
}

/// Values per env in one row of the info buffer.
pub const INFO_WIDTH: usize = 5 + 5 + 2 + 1 + N_REWARD_TERMS + 3 + 2 + 3 + 2;

impl StepInfo {
    /// The row's values, field by field in buffer order (no allocation: this runs every step).
    fn columns(&self) -> impl Iterator<Item = &[f64]> {
        [&self.state[..], &self.target[..], &self.torques[..], std::slice::from_ref(&self.steering)]
            .into_iter()
            .chain(self.reward_terms.iter().map(std::slice::from_ref))
            .chain([
                &self.pose[..],
                &self.path_errors[..],
                &self.path_point[..],
                std::slice::from_ref(&self.is_success),
                std::slice::from_ref(&self.termination),
            ])
    }

    /// Writes the row (INFO_WIDTH values).
    pub fn write(&self, row: &mut [f64]) {
        let mut at = 0;
        for values in self.columns() {
            row[at..at + values.len()].copy_from_slice(values);
            at += values.len();
        }
    }
}

/// (name, width) of each info field, in buffer order ([`StepInfo`]'s fields; each reward term
/// is its own field `reward_<name>`).
pub fn info_fields() -> Vec<(String, usize)> {
    let names = ["state", "target", "torques", "steering"]
        .map(str::to_owned)
        .into_iter()
        .chain(REWARD_TERMS.iter().map(|t| format!("reward_{}", t.name)))
        .chain(["pose", "path_errors", "path_point", "is_success", "termination"].map(str::to_owned));
    // A missing name would drop a column: tests/env.rs checks that the widths sum to INFO_WIDTH.
    names.zip(StepInfo::default().columns()).map(|(name, values)| (name, values.len())).collect()
}

const RANDOM_TRIES: usize = 10_000;

/// Starts are clamped to |β| ≤ 80°, short of the spin-out termination at 90°.
const MAX_START_SIDESLIP: f64 = 80.0 * std::f64::consts::PI / 180.0;

/// A new episode: its target, the plant's parameters and the start (V, β, r, ω_F, ω_R).
pub struct Episode {
    /// What the car should hold.
    pub target: Target,
    /// The plant (the nominal car with the episode's factors, `EnvConfig::plant_factors`).
    pub plant: VehicleParams,
    /// Initial (V, β, r, ω_F, ω_R), wheels rolling freely.
    pub start: [f64; 5],
    /// The course, on a course scenario; the target is its first arc's.
    pub course: Option<Course>,
    /// Factor on the torques the wheels receive.
    pub torque_gain: f64,
    /// Time constant of the torque response, s (0: none).
    pub torque_lag: f64,
}

fn sample(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

/// A draw of the standard normal distribution (Box-Muller).
pub fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let (u, v): (f64, f64) = (1.0 - rng.random::<f64>(), rng.random()); // u in (0, 1]
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

fn symmetric(rng: &mut ChaCha8Rng, half_width: f64) -> f64 {
    if half_width > 0.0 {
        rng.random_range(-half_width..half_width)
    } else {
        0.0
    }
}

/// What one reset fixes instead of drawing it (Python's `reset(options=...)`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ResetOptions {
    /// The target and the centre (V, β, r) of its start distribution.
    pub target: Option<(Target, [f64; 3])>,
    /// The exact start (V, β, r): no start factors, no noise.
    pub start: Option<[f64; 3]>,
}

/// Where a batch's resets take their targets from ([`Targets::of`] its config).
#[derive(Debug, Clone)]
pub enum Targets {
    /// Each reset draws its own: (R, V, β) from the random family with its equilibrium solved,
    /// or a new course.
    Solved,
    /// The fixed scenario's target, solved once.
    Fixed(Target),
    /// The random family's pool ([`EnvConfig::target_pool`]), from which each reset draws one.
    Pool(Arc<[Target]>),
}

impl Targets {
    /// The targets of `config`: its fixed target or its pool solved here (the pool once per
    /// process and config: later batches share it).
    pub fn of(config: &EnvConfig) -> Result<Self> {
        if let Some(eq) = config.fixed_target()? {
            return Ok(Self::Fixed(Target::of(&eq)));
        }
        // A family that holds nothing fails here, when the env is made, not at a later reset:
        // one draw from a fixed stream (cheap when the family holds targets).
        let mut probe = ChaCha8Rng::seed_from_u64(TARGET_POOL_SEED);
        match &config.scenario {
            Scenario::Random(family) if config.target_pool > 0 => Ok(Self::Pool(target_pool(config, family)?)),
            Scenario::Random(family) => random_target(config, family, &mut probe).map(|_| Self::Solved),
            Scenario::Course(CourseScenario { course: CourseSpec::Random(family), transition_ramp, .. }) => {
                let (lock, model) = (config.steering_lock(), config.target_model);
                Course::random(family, &config.params, model, lock, *transition_ramp, &mut probe).map(|_| Self::Solved)
            }
            _ => Ok(Self::Solved),
        }
    }

    /// The fixed scenario's target.
    pub fn fixed(&self) -> Option<&Target> {
        match self {
            Self::Fixed(t) => Some(t),
            _ => None,
        }
    }
}

/// The seed of every pool's random stream: a pool depends on its config alone, never on the
/// envs' seeds, so runs seeded differently share it and one seeded alike repeats it.
pub const TARGET_POOL_SEED: u64 = 20_091_216;

/// A target of the random family: (R, V, β) drawn uniformly until one has a drifting
/// equilibrium within the steering lock and the family's bounds.
fn random_target(config: &EnvConfig, family: &RandomFamily, rng: &mut ChaCha8Rng) -> Result<Target> {
    let mut least_steering = f64::INFINITY;
    for _ in 0..RANDOM_TRIES {
        let (r, v, b) = (sample(rng, family.radius), sample(rng, family.speed), sample(rng, family.sideslip));
        let eq = drifting_equilibrium_of(config.target_model, r, v, b, &config.params);
        if let Some(eq) = eq.ok().filter(|eq| eq.within(family.max_front_slip, family.max_rear_spin)) {
            if eq.steering.abs() <= config.steering_lock() {
                return Ok(Target::of(&eq));
            }
            least_steering = least_steering.min(eq.steering.abs());
        }
    }
    Err(no_target_error("scenario", "random_family", least_steering, config.steering_lock()))
}

/// The error of a family that held no target: blamed on the steering lock (`max_steering`) when
/// it held equilibria that all need more steering (the least of them `least_steering`, rad),
/// else on the family's ranges (`family`, the keyword).
pub(crate) fn no_target_error(name: &str, family: &str, least_steering: f64, lock: f64) -> DriftError {
    if least_steering.is_finite() {
        DriftError::invalid(
            "max_steering",
            format!(
                "got {lock} rad, below the steering of every drifting equilibrium {family} gave (the least {least_steering:.4} rad)"
            ),
        )
    } else {
        DriftError::invalid(
            name,
            format!("the ranges of {family} hold no drifting equilibrium (within its max_front_slip and max_rear_spin, if set)"),
        )
    }
}

/// Pools already built in this process, by what they depend on.
static POOLS: Mutex<Vec<(String, Arc<[Target]>)>> = Mutex::new(Vec::new());

/// Pools kept at once (the oldest is dropped first).
const KEPT_POOLS: usize = 16;

/// The random family's pool of `config.target_pool` targets: target k is [`random_target`] on
/// stream k of [`TARGET_POOL_SEED`], so the pool is a sample of the family's distribution,
/// the same whichever threads build it.
fn target_pool(config: &EnvConfig, family: &RandomFamily) -> Result<Arc<[Target]>> {
    // Debug prints every f64 exactly (shortest round trip): equal keys, equal pools.
    let key =
        format!("{:?}", (&config.params, config.target_model, family, config.steering_lock(), config.target_pool));
    let lock = || POOLS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, pool)) = lock().iter().find(|(k, _)| *k == key) {
        return Ok(pool.clone());
    }
    let draw = |k: usize| {
        let mut rng = ChaCha8Rng::seed_from_u64(TARGET_POOL_SEED);
        rng.set_stream(k as u64);
        random_target(config, family, &mut rng)
    };
    let targets: Vec<Target> = if super::thread_pool_usable() {
        (0..config.target_pool).into_par_iter().map(draw).collect::<Result<_>>()?
    } else {
        (0..config.target_pool).map(draw).collect::<Result<_>>()?
    };
    let pool: Arc<[Target]> = targets.into();
    let mut pools = lock();
    if pools.len() >= KEPT_POOLS {
        pools.remove(0);
    }
    pools.push((key, pool.clone()));
    Ok(pool)
}

/// Draws an episode from `rng` with targets from `targets`; `options` may fix the target and
/// the start.
pub fn new_episode(
    config: &EnvConfig,
    targets: &Targets,
    options: &ResetOptions,
    rng: &mut ChaCha8Rng,
) -> Result<Episode> {
    let p = &config.params;
    let mut course = None;
    let (target, centre) = match (options.target, &config.scenario, targets.fixed()) {
        (Some(_), Scenario::Course(_), _) => {
            return Err(DriftError::invalid(
                "options",
                "a course's targets are its legs': the option 'target' does not apply",
            ))
        }
        (Some(chosen), _, _) => chosen,
        (None, Scenario::Course(scenario), _) => {
            let (lock, ramp) = (config.steering_lock(), scenario.transition_ramp);
            let built = match &scenario.course {
                CourseSpec::Legs(legs) => Course::new(legs, p, config.target_model, lock, ramp)?,
                CourseSpec::Random(family) => Course::random(family, p, config.target_model, lock, ramp, rng)?,
            };
            let t = built.arcs[0].target;
            course = Some(built);
            (t, [t.state[0], t.state[1], t.state[2]])
        }
        (None, Scenario::Fixed(chosen), Some(target)) => (*target, chosen.start),
        (None, Scenario::Random(family), _) => {
            let t = match targets {
                Targets::Pool(pool) => pool[rng.random_range(0..pool.len())],
                _ => random_target(config, family, rng)?,
            };
            (t, [t.state[0], t.state[1], t.state[2]])
        }
        (None, Scenario::Fixed(_), None) => {
            return Err(DriftError::invalid("scenario", "a fixed scenario needs its target"))
        }
    };
    if target.steering.abs() > config.steering_lock() {
        return Err(DriftError::invalid_argument(
            "max_steering",
            config.steering_lock(),
            &format!("the target's steering ({:.4} rad) lies beyond it", target.steering),
        ));
    }
    let [v, beta, r] = match options.start {
        Some(start) => start,
        None => {
            let centre = match &config.start_factors {
                Some(factors) => {
                    let ranges = factors.ranges();
                    std::array::from_fn(|k| target.state[k] * sample(rng, ranges[k]))
                }
                None => centre,
            };
            let noise = &config.start_noise;
            let v = centre[0] + symmetric(rng, noise.speed);
            let beta = (centre[1] + symmetric(rng, noise.sideslip)).clamp(-MAX_START_SIDESLIP, MAX_START_SIDESLIP);
            [v, beta, centre[2] + symmetric(rng, noise.yaw_rate)]
        }
    };
    // A range of one value draws nothing, so a config without a factor keeps its random stream.
    let plant =
        config.plant_factors().iter().fold(p.clone(), |plant, (_, range, apply)| apply(&plant, sample(rng, *range)));
    let torque_gain = sample(rng, config.torque_gain);
    let torque_lag = sample(rng, config.torque_lag);
    let [wf, wr] = rolling_wheel_speeds(p, target.steering, v, beta, r)?;
    Ok(Episode { target, plant, start: [v, beta, r, wf, wr], course, torque_gain, torque_lag })
}

/// Why an episode terminated; `info["termination"]` holds its index in [`TERMINATIONS`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// |β| ≥ 90°.
    SpunOut = 1,
    /// V below `speed_floor`.
    Stalled = 2,
    /// The state left the finite numbers (it is kept at its last finite value).
    NonFinite = 3,
    /// The car is farther from its course's path than the corridor allows.
    LeftCorridor = 4,
    /// The car has reached its course's end (a success).
    Completed = 5,
}

/// Names of the termination codes, by code (0: the episode goes on or was truncated).
pub const TERMINATIONS: [&str; 6] = ["none", "spun_out", "stalled", "non_finite", "left_corridor", "completed"];

/// Whether a car at `planar` = (V, β, r, ω_F, ω_R) ends its episode, and why; on a course,
/// `path` holds its errors from the path and whether it has passed the course's end.
pub fn termination(
    config: &EnvConfig,
    planar: &[f64; 5],
    finite: bool,
    path: Option<(&PathErrors, bool)>,
) -> Option<Termination> {
    let corridor = config.course().map_or(f64::INFINITY, |c| c.corridor);
    if !finite {
        Some(Termination::NonFinite)
    } else if planar[1].abs() >= std::f64::consts::FRAC_PI_2 {
        Some(Termination::SpunOut)
    } else if planar[0] < config.speed_floor {
        Some(Termination::Stalled)
    } else if path.is_some_and(|(errors, _)| errors.lateral.abs() > corridor) {
        Some(Termination::LeftCorridor)
    } else if path.is_some_and(|(_, completed)| completed) {
        Some(Termination::Completed)
    } else {
        None
    }
}

/// Whether (V, β, r) is within `band` of the target (docs/model.md §11).
pub fn in_band(planar: &[f64; 5], target: &Target, band: &[f64; 3]) -> bool {
    (0..3).all(|k| (planar[k] - target.state[k]).abs() <= band[k])
}

/// Steps of the window at an episode's end that must all be in the band for success: one
/// second, or the whole episode if it is shorter.
pub fn success_window(config: &EnvConfig) -> usize {
    ((1.0 / config.control_dt).round() as usize).clamp(1, config.episode_steps)
}
