//! What is fixed across the episodes of a batch, read by field name.
//!
//! The Python `drift_env.envs.config.DriftConfig` is the one home of the env's keywords, their
//! defaults and their documentation; it hands the core a nested mapping whose keys are the
//! field names below (serde, `deny_unknown_fields`), so a misspelt or missing setting is an
//! error that names it. Nothing here has a default.

use serde::Deserialize;
use std::f64::consts::FRAC_PI_2;

use crate::equilibrium::{drifting_equilibrium_of, steady_states_of, Equilibrium};
use crate::error::{require_non_negative, require_positive, DriftError, Result};
use crate::model::{Planar, SteeringServo};
use crate::params::VehicleParams;
use crate::sim::ModelKind;

use super::course::{CourseScenario, CourseSpec};
use super::task::RewardWeights;

/// The range of every per-episode factor on the plant (`friction_scale`, `mass_scale`, ...):
/// domain randomisation around the car, not another car (a yaw inertia 1e-6 of the car's makes
/// every step too stiff to integrate).
pub const PLANT_FACTOR_RANGE: (f64, f64) = (0.1, 10.0);

/// Everything fixed across the episodes of a batch.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    /// Nominal vehicle: targets are its equilibria.
    pub params: VehicleParams,
    /// Targets.
    pub scenario: Scenario,
    /// Equations of motion of the plant.
    pub model: ModelKind,
    /// The equations whose steady states the targets are (and whose slip-input model a
    /// controller of the targets is designed on).
    pub target_model: Planar,
    /// Control step, s.
    pub control_dt: f64,
    /// Steps before truncation.
    pub episode_steps: usize,
    /// Torque at |action| = 1, N m.
    pub torque_limit: f64,
    /// Half-widths of the uniform start distribution around its centre.
    pub start_noise: StartNoise,
    /// If set, the start distribution's centre is (f_V V*, f_β β*, f_r r*) with each factor
    /// uniform in its range, instead of the scenario's centre.
    pub start_factors: Option<StartFactors>,
    /// Per-episode factor on the plant's D (uniform in the range); (1, 1) for none.
    pub friction_scale: (f64, f64),
    /// Per-episode factor on the plant's mass (uniform in the range); (1, 1) for none.
    pub mass_scale: (f64, f64),
    /// Per-episode factor on the plant's yaw inertia; (1, 1) for none.
    pub yaw_inertia_scale: (f64, f64),
    /// Per-episode factor on the plant's tire stiffness factor B (both axles); (1, 1) for none.
    pub tire_b_scale: (f64, f64),
    /// Per-episode factor on the plant's tire shape factor C (both axles); (1, 1) for none.
    pub tire_c_scale: (f64, f64),
    /// Per-episode factor on the plant's rear tire D alone, on top of `friction_scale`; (1, 1) for none.
    pub rear_friction_scale: (f64, f64),
    /// The same for the rear tire's B, on top of `tire_b_scale`.
    pub rear_tire_b_scale: (f64, f64),
    /// The same for the rear tire's C, on top of `tire_c_scale`.
    pub rear_tire_c_scale: (f64, f64),
    /// Per-episode factor on the torques the wheels receive (a torque gain error); (1, 1) for none.
    pub torque_gain: (f64, f64),
    /// Per-episode time constant τ of the wheels' first-order torque response, s (uniform in the
    /// range); (0, 0) for none: each step applies the command.
    pub torque_lag: (f64, f64),
    /// Random forces on the body at the axles, if any.
    pub disturbance: Option<Disturbance>,
    /// σ of the Gaussian noise on the measured (V, β, r, ω_F, ω_R) the observation is written
    /// from, m/s, rad, rad/s, rad/s, rad/s: a new draw every step; zeros for none.
    pub observation_noise: [f64; 5],
    /// Reward weights and scales.
    pub reward: RewardWeights,
    /// Speed below which the car has stalled (terminates), m/s.
    pub speed_floor: f64,
    /// Half-widths of the success band about the target (V, β, r), m/s, rad, rad/s
    /// (docs/model.md §11; [`crate::paper::SUCCESS_BAND`] for the paper's car).
    pub success_band: [f64; 3],
    /// `None`: the steering is held at the target's angle and the actions are (T_F, T_R).
    /// Some rack: the actions are (δ_cmd, T_F, T_R) and δ is a state (task.rs, [`SteeringServo`]).
    pub steering: Option<SteeringServo>,
    /// Targets of the random family precomputed once, from which each reset draws one
    /// uniformly ([`super::task::Targets::Pool`]); 0: each reset solves its own.
    pub target_pool: usize,
}

/// Largest target pool (2¹⁶ targets, about 5 MB, about 30 s to build on one core).
pub const MAX_TARGET_POOL: usize = 1 << 16;

/// Wheel disturbances: at each axle a body-frame force (x, y), each component an AR(1)
/// process sampled at the control rate, d_{k+1} = φ d_k + σ √(1 − φ²) ε_k with
/// φ = exp(−Δt / τ) and ε_k standard normal, started from its stationary N(0, σ²), held over
/// each step.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbance {
    /// Stationary standard deviation σ of each component, N.
    pub force: f64,
    /// Correlation time τ, s.
    pub correlation_time: f64,
}

/// The measured quantities [`EnvConfig::observation_noise`] perturbs, in its order (the
/// Python keyword's keys).
pub const OBSERVATION_NOISE_KEYS: [&str; 5] = ["speed", "sideslip", "yaw_rate", "omega_front", "omega_rear"];

/// A car with one per-episode factor applied to one of its parameters.
pub type PlantFactor = fn(&VehicleParams, f64) -> VehicleParams;

/// Which target steady states episodes use.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Scenario {
    /// One equilibrium, started around its `start`.
    Fixed(FixedTarget),
    /// A new equilibrium each episode, from [`RandomFamily`], started around itself.
    Random(RandomFamily),
    /// A course: a path of legs, each with its equilibrium (course.rs).
    Course(CourseScenario),
}

/// One equilibrium of the triple (R, V, β): its drifting equilibrium, or the `branch`-th of
/// [`steady_states_of`]. Episodes start around `start` = (V, β, r), wheels rolling freely.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedTarget {
    /// Radius R, m.
    pub radius: f64,
    /// Speed V, m/s.
    pub speed: f64,
    /// Sideslip β, rad.
    pub sideslip: f64,
    /// Index into [`steady_states_of`]; `None` for [`drifting_equilibrium_of`].
    pub branch: Option<usize>,
    /// Centre of the start distribution (V, β, r).
    pub start: [f64; 3],
}

impl FixedTarget {
    /// The equilibrium it names, for the nominal car `params` on the `model` equations.
    pub fn equilibrium(&self, params: &VehicleParams, model: Planar) -> Result<Equilibrium> {
        let FixedTarget { radius, speed, sideslip, branch, .. } = *self;
        match branch {
            None => drifting_equilibrium_of(model, radius, speed, sideslip, params),
            Some(k) => {
                let mut all = steady_states_of(model, radius, speed, sideslip, params)?;
                if k >= all.len() {
                    return Err(DriftError::invalid(
                        "branch",
                        format!("got {k}, the triple has {} steady states", all.len()),
                    ));
                }
                Ok(all.swap_remove(k))
            }
        }
    }
}

/// The random family of targets: (R, V, β) uniform in these ranges, kept when the triple
/// has a drifting equilibrium ([`drifting_equilibrium_of`]) within `max_front_slip` and
/// `max_rear_spin`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomFamily {
    /// Radius range, m.
    pub radius: (f64, f64),
    /// Speed range, m/s.
    pub speed: (f64, f64),
    /// Sideslip range, rad.
    pub sideslip: (f64, f64),
    /// Bound on the front tire's combined slip at the equilibrium
    /// ([`Equilibrium::front_slip`]); `None` keeps every equilibrium.
    #[serde(default)]
    pub max_front_slip: Option<f64>,
    /// Bound on the rear wheels' spin at the equilibrium ([`Equilibrium::rear_spin`]); `None`
    /// keeps every equilibrium.
    #[serde(default)]
    pub max_rear_spin: Option<f64>,
}

/// Half-widths of the uniform start distribution around its centre.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartNoise {
    /// Speed, m/s.
    pub speed: f64,
    /// Sideslip, rad.
    pub sideslip: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

/// Ranges of the factors on (V*, β*, r*) that place the start distribution's centre.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFactors {
    /// Factor on V*.
    pub speed: (f64, f64),
    /// Factor on β*.
    pub sideslip: (f64, f64),
    /// Factor on r*.
    pub yaw_rate: (f64, f64),
}

impl StartFactors {
    /// The ranges in the order (V, β, r).
    pub fn ranges(&self) -> [(f64, f64); 3] {
        [self.speed, self.sideslip, self.yaw_rate]
    }
}

/// The lower end a range's low may take.
#[derive(Clone, Copy)]
enum Low {
    Positive,
    NonNegative,
    Any,
}

fn require_range(name: &str, (lo, hi): (f64, f64), low: Low) -> Result<()> {
    let (ok, rule) = match low {
        Low::Positive => (lo > 0.0, "0 < low <= high"),
        Low::NonNegative => (lo >= 0.0, "0 <= low <= high"),
        Low::Any => (true, "low <= high"),
    };
    if ok && lo.is_finite() && hi.is_finite() && lo <= hi {
        Ok(())
    } else {
        Err(DriftError::invalid(name, format!("got ({lo}, {hi}), must be a finite range {rule}")))
    }
}

impl EnvConfig {
    /// Checks every range; `Err` names the offending setting.
    pub fn validate(&self) -> Result<()> {
        self.params.validate()?;
        require_positive("control_dt", self.control_dt)?;
        require_positive("torque_limit", self.torque_limit)?;
        if self.episode_steps == 0 {
            return Err(DriftError::invalid("episode_seconds", "must give at least one control step"));
        }
        if self.target_pool > MAX_TARGET_POOL {
            return Err(DriftError::invalid(
                "target_pool",
                format!("got {}, must be in [0, {MAX_TARGET_POOL}]", self.target_pool),
            ));
        }
        if self.target_pool > 0 && !matches!(self.scenario, Scenario::Random(_)) {
            return Err(DriftError::invalid("target_pool", "applies only to scenario='random' (0 otherwise)"));
        }
        let n = &self.start_noise;
        for (name, v) in
            [("start_noise.speed", n.speed), ("start_noise.sideslip", n.sideslip), ("start_noise.yaw_rate", n.yaw_rate)]
        {
            require_non_negative(name, v)?;
        }
        require_range("torque_gain", self.torque_gain, Low::Positive)?;
        require_range("torque_lag", self.torque_lag, Low::NonNegative)?;
        if let Some(d) = &self.disturbance {
            require_positive("disturbance.force", d.force)?;
            require_positive("disturbance.correlation_time", d.correlation_time)?;
        }
        for (name, sigma) in OBSERVATION_NOISE_KEYS.iter().zip(self.observation_noise) {
            require_non_negative(&format!("observation_noise.{name}"), sigma)?;
        }
        // Every plant an episode can draw must itself be a valid car (e.g. a larger D needs
        // l_F, l_R > h D). Each limit grows with the factors (a rear factor multiplies the
        // factor on both axles), so the ends of each range and all the upper ends together
        // cover every plant; the error names the keyword.
        let factors = self.plant_factors();
        for (name, range, apply) in factors {
            require_range(name, range, Low::Positive)?;
            let (lo, hi) = PLANT_FACTOR_RANGE;
            if range.0 < lo || range.1 > hi {
                return Err(DriftError::invalid(
                    name,
                    format!(
                        "got ({}, {}), each factor must be in [{lo}, {hi}] (of the nominal car's value)",
                        range.0, range.1
                    ),
                ));
            }
            for factor in [range.0, range.1] {
                apply(&self.params, factor)
                    .validate()
                    .map_err(|e| DriftError::invalid(name, format!("factor {factor:?} gives an invalid plant: {e}")))?;
            }
        }
        let largest = factors.iter().fold(self.params.clone(), |p, (_, range, apply)| apply(&p, range.1));
        largest.validate().map_err(|e| {
            let names: Vec<_> = factors.iter().filter(|(_, r, _)| r.1 != 1.0).map(|(n, _, _)| *n).collect();
            DriftError::invalid(&names.join(", "), format!("the upper ends together give an invalid plant: {e}"))
        })?;
        if let Some(factors) = &self.start_factors {
            let names = ["start_factors.speed", "start_factors.sideslip", "start_factors.yaw_rate"];
            for (name, range) in names.iter().zip(factors.ranges()) {
                require_range(name, range, Low::NonNegative)?;
            }
        }
        self.reward.validate()?;
        require_positive("speed_floor", self.speed_floor)?;
        for (name, value) in
            ["success_band.speed", "success_band.sideslip", "success_band.yaw_rate"].iter().zip(self.success_band)
        {
            require_positive(name, value)?;
        }
        if let Some(servo) = &self.steering {
            servo.validate()?;
        }
        if let Scenario::Random(f) = &self.scenario {
            if let Some(bound) = f.max_front_slip {
                require_positive("random_family max_front_slip", bound)?;
            }
            if let Some(bound) = f.max_rear_spin {
                require_positive("random_family max_rear_spin", bound)?;
            }
        }
        if let Some(course) = self.course() {
            require_positive("corridor", course.corridor)?;
            require_non_negative("transition_ramp", course.transition_ramp)?;
            if let CourseSpec::Random(f) = &course.course {
                let ranges = [("radius", f.radius), ("speed", f.speed), ("duration", f.duration)];
                for (name, range) in ranges {
                    require_range(&format!("course family {name}"), range, Low::Positive)?;
                }
                require_range("course family sideslip", f.sideslip, Low::Any)?;
                if !(f.sideslip.0 > -FRAC_PI_2 && f.sideslip.1 < 0.0) {
                    return Err(DriftError::invalid(
                        "course family sideslip",
                        format!(
                            "got {:?} rad, must lie in (-pi/2, 0): the sideslip of the counter-clockwise drift (clockwise legs hold -beta)",
                            f.sideslip
                        ),
                    ));
                }
                if !(1 <= f.legs.0 && f.legs.0 <= f.legs.1 && f.legs.1 <= super::course::MAX_LEGS) {
                    return Err(DriftError::invalid(
                        "course family legs",
                        format!("got {:?}, must be 1 <= low <= high <= {}", f.legs, super::course::MAX_LEGS),
                    ));
                }
                if let Some(bound) = f.max_front_slip {
                    require_positive("course family max_front_slip", bound)?;
                }
                if let Some(bound) = f.max_rear_spin {
                    require_positive("course family max_rear_spin", bound)?;
                }
                if !(0.0..=1.0).contains(&f.reverse_probability) {
                    return Err(DriftError::invalid_argument(
                        "course family reverse_probability",
                        f.reverse_probability,
                        "must be in [0, 1]",
                    ));
                }
            }
        } else if self.reward.path > 0.0 {
            return Err(DriftError::invalid_argument(
                "reward_path",
                self.reward.path,
                "applies to courses only: must be 0",
            ));
        }
        if let Scenario::Random(f) = &self.scenario {
            for (name, range) in [("radius range", f.radius), ("speed range", f.speed), ("sideslip range", f.sideslip)]
            {
                require_range(name, range, Low::Any)?;
            }
        }
        Ok(())
    }

    /// The per-episode factors on the plant, in the order episodes draw them: (keyword, range,
    /// the car with the factor applied).
    pub fn plant_factors(&self) -> [(&'static str, (f64, f64), PlantFactor); 8] {
        [
            ("friction_scale", self.friction_scale, |p, f| VehicleParams { tire_d: p.tire_d * f, ..p.clone() }),
            ("mass_scale", self.mass_scale, |p, f| VehicleParams { mass: p.mass * f, ..p.clone() }),
            ("yaw_inertia_scale", self.yaw_inertia_scale, |p, f| VehicleParams {
                yaw_inertia: p.yaw_inertia * f,
                ..p.clone()
            }),
            ("tire_b_scale", self.tire_b_scale, |p, f| VehicleParams { tire_b: p.tire_b * f, ..p.clone() }),
            ("tire_c_scale", self.tire_c_scale, |p, f| VehicleParams { tire_c: p.tire_c * f, ..p.clone() }),
            ("rear_friction_scale", self.rear_friction_scale, |p, f| VehicleParams {
                rear_tire_d_ratio: p.rear_tire_d_ratio * f,
                ..p.clone()
            }),
            ("rear_tire_b_scale", self.rear_tire_b_scale, |p, f| VehicleParams {
                rear_tire_b_ratio: p.rear_tire_b_ratio * f,
                ..p.clone()
            }),
            ("rear_tire_c_scale", self.rear_tire_c_scale, |p, f| VehicleParams {
                rear_tire_c_ratio: p.rear_tire_c_ratio * f,
                ..p.clone()
            }),
        ]
    }

    /// The largest |δ| a target may need, rad: the rack's lock when the steering is an input,
    /// else π/2 (which every model's steering is below).
    pub fn steering_lock(&self) -> f64 {
        self.steering.map_or(std::f64::consts::FRAC_PI_2, |s| s.max_angle)
    }

    /// Values per action: (T_F, T_R), or (δ_cmd, T_F, T_R) with the steering as an input.
    pub fn action_dim(&self) -> usize {
        if self.steering.is_some() {
            3
        } else {
            2
        }
    }

    /// The fixed scenario's target equilibrium, or `None` for the random family and courses.
    pub fn fixed_target(&self) -> Result<Option<Equilibrium>> {
        match &self.scenario {
            Scenario::Fixed(fixed) => fixed.equilibrium(&self.params, self.target_model).map(Some),
            Scenario::Random(_) | Scenario::Course(_) => Ok(None),
        }
    }

    /// The course scenario, if this is one.
    pub fn course(&self) -> Option<&CourseScenario> {
        match &self.scenario {
            Scenario::Course(course) => Some(course),
            _ => None,
        }
    }
}
