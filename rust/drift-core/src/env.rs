//! The DriftCornering task, batched: N independent episodes stepped in one call, writing into
//! caller-owned buffers. The Python `DriftCorneringEnv` is a batch of one, the vector envs a
//! batch of N: one code path.
//!
//! An episode picks a target steady state, fixes the steering at its δ, starts the car
//! perturbed from it and lets the agent command (T_F, T_R) = action × torque_limit. All
//! randomness of an episode comes from that env's own ChaCha8 stream, seeded from Python's
//! `np_random`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::control::{LqrWeights, SlipLqr};
use crate::equilibrium::{steady_states, Equilibrium};
use crate::error::{DriftError, Result};
use crate::integrate::Integrator;
use crate::model::{BaseModel, SuspensionModel, BASE_STATES, SUSPENSION_STATES};
use crate::params::VehicleParams;
use crate::sim::{initial_state, planar_state, rolling_wheel_speeds, ModelKind};

/// Length of the observation vector.
pub const OBS_DIM: usize = 13;
/// Observation scales of the errors (V, β, r, ω_F, ω_R) − target: m/s, rad, rad/s, rad/s, rad/s.
pub const ERROR_SCALE: [f64; 5] = [1.0, 0.1, 0.2, 10.0, 10.0];
/// Observation scales of the target (V*, β*, r*, ω_F*, ω_R*, δ): m/s, rad, rad/s, rad/s, rad/s, rad.
pub const TARGET_SCALE: [f64; 6] = [10.0, 1.0, 1.0, 30.0, 30.0, 1.0];
/// Scale of the equilibrium torques in the observation, N m (fixed, so that the observation
/// does not depend on the env's torque_limit).
pub const TORQUE_SCALE: f64 = 5000.0;
/// Every observation is clipped to ±OBS_LIMIT (the observation space's bounds); only a car
/// far past spinning out gets there (β error 3.1 at 180°, wheel-speed errors 100 at 1000 rad/s).
pub const OBS_LIMIT: f32 = 100.0;
/// Most envs in one batch (2²⁰; about 1 GB with the Python buffers).
pub const MAX_ENVS: usize = 1 << 20;
/// Batches at least this large are stepped on all cores.
pub const PARALLEL_MIN_BATCH: usize = 256;

/// Which target steady states episodes use.
#[derive(Debug, Clone, PartialEq)]
pub enum Scenario {
    /// One equilibrium, started around `start` = (V, β, r) (wheels rolling freely).
    Fixed {
        /// The target.
        equilibrium: Box<Equilibrium>,
        /// Centre of the start distribution (V, β, r).
        start: [f64; 3],
    },
    /// A new equilibrium each episode, from [`RandomFamily`], started around itself.
    Random(RandomFamily),
}

/// The `"random"` family: (R, V, β) uniform in these ranges, kept when the triple has a
/// drifting equilibrium (T_R > 0, |δ| < 45°) that is open-loop unstable and LQR-designable;
/// the one with the smallest |δ| is the target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomFamily {
    /// Radius range, m.
    pub radius: (f64, f64),
    /// Speed range, m/s.
    pub speed: (f64, f64),
    /// Sideslip range, rad.
    pub sideslip: (f64, f64),
}

impl Default for RandomFamily {
    fn default() -> Self {
        Self { radius: (5.0, 20.0), speed: (4.0, 12.0), sideslip: (-55f64.to_radians(), -5f64.to_radians()) }
    }
}

/// Half-widths of the uniform start distribution around its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartNoise {
    /// Speed, m/s.
    pub speed: f64,
    /// Sideslip, rad.
    pub sideslip: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

/// Reward weights and scales. Per step
/// reward = w_narrow G(σ_narrow) + w_wide G(σ_wide) + w_effort (1 − |a|²/2),
/// G(σ) = exp(−½ [(ΔV/σ_V)² + (Δβ/σ_β)² + (Δr/σ_r)²]), in [0, 1] since the weights are ≥ 0
/// and sum to at most 1. Zero on the terminating step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RewardWeights {
    /// Weight of the narrow Gaussian.
    pub narrow: f64,
    /// Weight of the wide Gaussian.
    pub wide: f64,
    /// Weight of the effort bonus.
    pub effort: f64,
    /// σ of the narrow Gaussian (m/s, rad, rad/s).
    pub narrow_scale: [f64; 3],
    /// σ of the wide Gaussian (m/s, rad, rad/s).
    pub wide_scale: [f64; 3],
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self {
            narrow: 0.45,
            wide: 0.45,
            effort: 0.1,
            narrow_scale: [0.5, 5f64.to_radians(), 0.2],
            wide_scale: [2.0, 20f64.to_radians(), 0.5],
        }
    }
}

/// Everything fixed across the episodes of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct EnvConfig {
    /// Nominal vehicle: targets are its equilibria.
    pub params: VehicleParams,
    /// Targets.
    pub scenario: Scenario,
    /// Equations of motion of the plant.
    pub model: ModelKind,
    /// Control step, s.
    pub control_dt: f64,
    /// Steps before truncation.
    pub episode_steps: usize,
    /// Torque at |action| = 1, N m.
    pub torque_limit: f64,
    /// Start distribution.
    pub start_noise: StartNoise,
    /// If set, the start distribution's centre is (f_V V*, f_β β*, f_r r*) with each factor
    /// uniform in its range, instead of the scenario's centre (the paper's starts are the
    /// factors (1.2, 2, 1.2) for (a) and (1.2, 0.5, 1.2) for (b)).
    pub start_factors: Option<[(f64, f64); 3]>,
    /// Per-episode factor on the plant's D (uniform in the range); (1, 1) for none.
    pub friction_scale: (f64, f64),
    /// Per-episode factor on the plant's mass (uniform in the range); (1, 1) for none.
    pub mass_scale: (f64, f64),
    /// Reward.
    pub reward: RewardWeights,
    /// Speed below which the car has stalled (terminates), m/s.
    pub speed_floor: f64,
}

impl EnvConfig {
    /// Checks every range; `Err` names the offending argument.
    pub fn validate(&self) -> Result<()> {
        self.params.validate()?;
        crate::error::require_positive("control_dt", self.control_dt)?;
        crate::error::require_positive("torque_limit", self.torque_limit)?;
        if self.episode_steps == 0 {
            return Err(DriftError::invalid("episode_seconds", "must give at least one control step"));
        }
        let n = &self.start_noise;
        for (name, v) in [("start_noise.speed", n.speed), ("start_noise.sideslip", n.sideslip), ("start_noise.yaw_rate", n.yaw_rate)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DriftError::invalid_argument(name, v, "must be finite and >= 0"));
            }
        }
        for (name, (lo, hi)) in [("friction_scale", self.friction_scale), ("mass_scale", self.mass_scale)] {
            if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                return Err(DriftError::invalid(name, format!("got ({lo}, {hi}), must be a range 0 < low <= high")));
            }
        }
        if let Some(factors) = &self.start_factors {
            for (name, (lo, hi)) in ["start_factors.speed", "start_factors.sideslip", "start_factors.yaw_rate"].iter().zip(factors) {
                if !(lo.is_finite() && hi.is_finite() && *lo >= 0.0 && lo <= hi) {
                    return Err(DriftError::invalid(name, format!("got ({lo}, {hi}), must be a range 0 <= low <= high")));
                }
            }
        }
        let w = &self.reward;
        for (name, v) in [("reward_narrow", w.narrow), ("reward_wide", w.wide), ("reward_effort", w.effort)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(DriftError::invalid_argument(name, v, "must be finite and >= 0"));
            }
        }
        if w.narrow + w.wide + w.effort > 1.0 + 1e-12 {
            return Err(DriftError::invalid("reward weights", format!("sum to {}, must sum to at most 1 so that rewards stay in [0, 1]", w.narrow + w.wide + w.effort)));
        }
        if w.narrow_scale.iter().chain(&w.wide_scale).any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(DriftError::invalid("reward scales", "must be finite and > 0"));
        }
        crate::error::require_positive("speed_floor", self.speed_floor)?;
        if let Scenario::Random(f) = &self.scenario {
            for (name, (lo, hi)) in [("radius range", f.radius), ("speed range", f.speed), ("sideslip range", f.sideslip)] {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(DriftError::invalid(name, format!("got ({lo}, {hi}), must satisfy low <= high")));
                }
            }
        }
        Ok(())
    }
}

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
    fn of(eq: &Equilibrium) -> Self {
        Self { state: eq.state(), steering: eq.steering, torques: eq.torques, radius: eq.radius }
    }
}

/// Picks the drifting equilibrium of a triple: T_R > 0, |δ| < 45°, open-loop unstable and
/// LQR-designable; the smallest |δ| wins. The paper's (a) and (b) are such picks.
pub fn drifting_equilibrium(params: &VehicleParams, radius: f64, speed: f64, sideslip: f64) -> Result<Equilibrium> {
    let mut candidates: Vec<Equilibrium> = steady_states(params, radius, speed, sideslip)?
        .into_iter()
        .filter(|e| e.torques[1] > 0.0 && e.steering.abs() < 45f64.to_radians() && !e.is_stable())
        .filter(|e| SlipLqr::new(params, e, LqrWeights::default()).is_ok())
        .collect();
    candidates.sort_by(|a, b| a.steering.abs().total_cmp(&b.steering.abs()));
    candidates.into_iter().next().ok_or_else(|| DriftError::NoSteadyState {
        radius,
        speed,
        sideslip_deg: sideslip.to_degrees(),
        reason: "no drifting equilibrium (T_R > 0, |steering| < 45 deg, open-loop unstable, LQR-designable)".into(),
    })
}

const RANDOM_TRIES: usize = 10_000;
/// Starts are clamped to |β| ≤ 80°, short of the spin-out termination at 90°.
const MAX_START_SIDESLIP: f64 = 80.0 * std::f64::consts::PI / 180.0;

/// One episode's slot in a batch.
#[derive(Debug, Clone)]
struct Slot {
    rng: ChaCha8Rng,
    /// The plant; its `base` is the base model, so either model steps without a copy.
    plant: SuspensionModel,
    target: Target,
    state: [f64; SUSPENSION_STATES],
    steps: usize,
    done: bool,
}

/// Everything of one env that a pickle must carry: its episode and its random stream.
#[derive(Debug, Clone, PartialEq)]
pub struct SlotSnapshot {
    /// ChaCha8 seed.
    pub seed: [u8; 32],
    /// ChaCha8 stream.
    pub stream: u64,
    /// ChaCha8 word position.
    pub word_pos: u128,
    /// Integrator state.
    pub state: [f64; SUSPENSION_STATES],
    /// Target.
    pub target: Target,
    /// Plant parameters of the episode.
    pub plant: VehicleParams,
    /// Steps taken in the episode.
    pub steps: usize,
    /// Whether the episode has ended.
    pub done: bool,
}

/// Per-step outputs of a batch, caller-owned (row-major, one row per env).
pub struct StepBuffers<'a> {
    /// Observations after the step (after the reset, for envs that were reset), N × OBS_DIM.
    pub obs: &'a mut [f32],
    /// Rewards, N.
    pub reward: &'a mut [f64],
    /// Terminated flags, N.
    pub terminated: &'a mut [bool],
    /// Truncated flags, N.
    pub truncated: &'a mut [bool],
    /// Observations at the end of the step, before any reset, N × OBS_DIM.
    pub final_obs: &'a mut [f32],
    /// (V, β, r, ω_F, ω_R) at the end of the step, N × 5.
    pub state: &'a mut [f64],
    /// Target (V*, β*, r*, ω_F*, ω_R*) of the step, N × 5.
    pub target: &'a mut [f64],
    /// Applied torques (T_F, T_R), N × 2.
    pub torques: &'a mut [f64],
    /// Reward terms (narrow, wide, effort), weighted, N × 3.
    pub reward_terms: &'a mut [f64],
}

/// N episodes of the DriftCornering task.
#[derive(Debug, Clone)]
pub struct BatchEnv {
    config: EnvConfig,
    integrator: Integrator,
    slots: Vec<Slot>,
    threads: bool,
}

impl BatchEnv {
    /// A batch of `n` envs, each seeded with `seeds[i]` (all reset once).
    pub fn new(config: EnvConfig, seeds: &[u64]) -> Result<Self> {
        config.validate()?;
        if seeds.is_empty() || seeds.len() > MAX_ENVS {
            return Err(DriftError::invalid("num_envs", format!("got {}, must be in [1, {MAX_ENVS}]", seeds.len())));
        }
        let placeholder = match &config.scenario {
            Scenario::Fixed { equilibrium, .. } => Target::of(equilibrium),
            Scenario::Random(_) => Target { state: [0.0; 5], steering: 0.0, torques: [0.0; 2], radius: 1.0 },
        };
        let plant = SuspensionModel { base: BaseModel::new(config.params.clone(), placeholder.steering)? };
        let slots = seeds
            .iter()
            .map(|&s| Slot { rng: ChaCha8Rng::seed_from_u64(s), plant: plant.clone(), target: placeholder, state: [0.0; SUSPENSION_STATES], steps: 0, done: true })
            .collect();
        let mut env = Self { config, integrator: Integrator::default(), slots, threads: true };
        for i in 0..seeds.len() {
            env.reset(i, None)?;
        }
        Ok(env)
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Always false (a batch has at least one env).
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Allow (default) or forbid stepping large batches on several threads.
    pub fn set_threads(&mut self, allowed: bool) {
        self.threads = allowed;
    }

    /// Starts a new episode in env `i`, reseeding its stream first if `seed` is given.
    pub fn reset(&mut self, i: usize, seed: Option<u64>) -> Result<()> {
        let config = &self.config;
        let slot = self.slots.get_mut(i).ok_or_else(|| DriftError::invalid("index", format!("{i} out of range")))?;
        if let Some(s) = seed {
            slot.rng = ChaCha8Rng::seed_from_u64(s);
        }
        reset_slot(config, slot)
    }

    /// Writes env `i`'s observation into `obs` (OBS_DIM values).
    pub fn observe(&self, i: usize, obs: &mut [f32]) {
        let slot = &self.slots[i];
        write_obs(&slot.target, &planar_state(&slot.state), obs);
    }

    /// Full integrator state of env `i`: (V_x, V_y, r, ω_F, ω_R, X, Y, ψ, z, ż, θ, θ̇).
    pub fn full_state(&self, i: usize) -> [f64; SUSPENSION_STATES] {
        self.slots[i].state
    }

    /// Target of env `i`.
    pub fn target(&self, i: usize) -> Target {
        self.slots[i].target
    }

    /// Plant model of env `i`'s current episode (friction and mass as sampled).
    pub fn plant(&self, i: usize) -> &BaseModel {
        &self.slots[i].plant.base
    }

    /// Bytes of Rust state per env (the slot; the caller's buffers come on top).
    pub fn bytes_per_env() -> usize {
        std::mem::size_of::<Slot>()
    }

    /// Steps the batch once per row of `actions` (each N × 2, row-major, all rows concatenated),
    /// autoresetting, into internal buffers: the raw kernel that the Python envs wrap, for
    /// benchmarks. Returns the seconds spent stepping.
    pub fn bench(&mut self, actions: &[f32]) -> Result<f64> {
        let n = self.slots.len();
        let (mut obs, mut final_obs) = (vec![0f32; n * OBS_DIM], vec![0f32; n * OBS_DIM]);
        let (mut reward, mut terminated, mut truncated) = (vec![0.0; n], vec![false; n], vec![false; n]);
        let (mut state, mut target, mut torques, mut terms) = (vec![0.0; n * 5], vec![0.0; n * 5], vec![0.0; n * 2], vec![0.0; n * 3]);
        let start = std::time::Instant::now();
        for step_actions in actions.chunks_exact(2 * n) {
            let buffers = StepBuffers {
                obs: &mut obs,
                reward: &mut reward,
                terminated: &mut terminated,
                truncated: &mut truncated,
                final_obs: &mut final_obs,
                state: &mut state,
                target: &mut target,
                torques: &mut torques,
                reward_terms: &mut terms,
            };
            self.step(step_actions, buffers, true)?;
        }
        Ok(start.elapsed().as_secs_f64())
    }

    /// Snapshots of every env (see [`SlotSnapshot`]).
    pub fn snapshot(&self) -> Vec<SlotSnapshot> {
        self.slots
            .iter()
            .map(|s| SlotSnapshot {
                seed: s.rng.get_seed(),
                stream: s.rng.get_stream(),
                word_pos: s.rng.get_word_pos(),
                state: s.state,
                target: s.target,
                plant: s.plant.base.params.clone(),
                steps: s.steps,
                done: s.done,
            })
            .collect()
    }

    /// Restores every env from `snapshots` (one per env).
    pub fn restore(&mut self, snapshots: &[SlotSnapshot]) -> Result<()> {
        if snapshots.len() != self.slots.len() {
            return Err(DriftError::invalid("snapshot", format!("holds {} envs, the batch has {}", snapshots.len(), self.slots.len())));
        }
        for (slot, snap) in self.slots.iter_mut().zip(snapshots) {
            let mut rng = ChaCha8Rng::from_seed(snap.seed);
            rng.set_stream(snap.stream);
            rng.set_word_pos(snap.word_pos);
            *slot = Slot {
                rng,
                plant: SuspensionModel { base: BaseModel::new(snap.plant.clone(), snap.target.steering)? },
                target: snap.target,
                state: snap.state,
                steps: snap.steps,
                done: snap.done,
            };
        }
        Ok(())
    }

    /// Steps every env with `actions` (N × 2, in [−1, 1]; clipped). With `autoreset`, envs
    /// that end are reset at once and `obs` holds the new episode's first observation
    /// (`final_obs` the last one of the ended episode); without it an ended env must be reset
    /// before its next step.
    pub fn step(&mut self, actions: &[f32], out: StepBuffers<'_>, autoreset: bool) -> Result<()> {
        let n = self.slots.len();
        if actions.len() != 2 * n {
            return Err(DriftError::invalid("actions", format!("must have shape ({n}, 2), got {} values", actions.len())));
        }
        if let Some(bad) = actions.iter().find(|a| !a.is_finite()) {
            return Err(DriftError::invalid_argument("actions", f64::from(*bad), "must be finite (NaN and inf are rejected)"));
        }
        if !autoreset {
            if let Some(i) = self.slots.iter().position(|s| s.done) {
                return Err(DriftError::invalid("step", format!("env {i} has ended: call reset() first")));
            }
        }
        let config = &self.config;
        let integrator = &self.integrator;
        let work = |(i, slot): (usize, &mut Slot), chunk: OutRow<'_>| step_slot(config, integrator, slot, [actions[2 * i], actions[2 * i + 1]], chunk, autoreset);
        let rows = OutRow::split(out);
        if self.threads && n >= PARALLEL_MIN_BATCH {
            self.slots.par_iter_mut().enumerate().zip(rows.into_par_iter()).try_for_each(|(s, r)| work(s, r))
        } else {
            self.slots.iter_mut().enumerate().zip(rows).try_for_each(|(s, r)| work(s, r))
        }
    }
}

/// One env's row of every output buffer.
struct OutRow<'a> {
    obs: &'a mut [f32],
    reward: &'a mut f64,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    final_obs: &'a mut [f32],
    state: &'a mut [f64],
    target: &'a mut [f64],
    torques: &'a mut [f64],
    reward_terms: &'a mut [f64],
}

impl<'a> OutRow<'a> {
    fn split(b: StepBuffers<'a>) -> Vec<OutRow<'a>> {
        b.obs
            .chunks_exact_mut(OBS_DIM)
            .zip(b.reward.iter_mut())
            .zip(b.terminated.iter_mut())
            .zip(b.truncated.iter_mut())
            .zip(b.final_obs.chunks_exact_mut(OBS_DIM))
            .zip(b.state.chunks_exact_mut(5))
            .zip(b.target.chunks_exact_mut(5))
            .zip(b.torques.chunks_exact_mut(2))
            .zip(b.reward_terms.chunks_exact_mut(3))
            .map(|((((((((obs, reward), terminated), truncated), final_obs), state), target), torques), reward_terms)| OutRow {
                obs,
                reward,
                terminated,
                truncated,
                final_obs,
                state,
                target,
                torques,
                reward_terms,
            })
            .collect()
    }
}

fn sample(rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)) -> f64 {
    if hi > lo {
        rng.random_range(lo..hi)
    } else {
        lo
    }
}

fn symmetric(rng: &mut ChaCha8Rng, half_width: f64) -> f64 {
    if half_width > 0.0 {
        rng.random_range(-half_width..half_width)
    } else {
        0.0
    }
}

fn reset_slot(config: &EnvConfig, slot: &mut Slot) -> Result<()> {
    let p = &config.params;
    let (target, centre) = match &config.scenario {
        Scenario::Fixed { equilibrium, start } => (Target::of(equilibrium), *start),
        Scenario::Random(family) => {
            let mut found = None;
            for _ in 0..RANDOM_TRIES {
                let (r, v, b) = (sample(&mut slot.rng, family.radius), sample(&mut slot.rng, family.speed), sample(&mut slot.rng, family.sideslip));
                if let Ok(eq) = drifting_equilibrium(p, r, v, b) {
                    found = Some(Target::of(&eq));
                    break;
                }
            }
            let t = found.ok_or_else(|| DriftError::invalid("scenario", "the random family's ranges hold no drifting equilibrium"))?;
            (t, [t.state[0], t.state[1], t.state[2]])
        }
    };
    let centre = match &config.start_factors {
        Some(factors) => std::array::from_fn(|k| target.state[k] * sample(&mut slot.rng, factors[k])),
        None => centre,
    };
    let noise = &config.start_noise;
    let v = centre[0] + symmetric(&mut slot.rng, noise.speed);
    let beta = (centre[1] + symmetric(&mut slot.rng, noise.sideslip)).clamp(-MAX_START_SIDESLIP, MAX_START_SIDESLIP);
    let r = centre[2] + symmetric(&mut slot.rng, noise.yaw_rate);
    let friction = sample(&mut slot.rng, config.friction_scale);
    let mass = sample(&mut slot.rng, config.mass_scale);
    let plant_params = VehicleParams { tire_d: p.tire_d * friction, mass: p.mass * mass, ..p.clone() };
    slot.plant = SuspensionModel { base: BaseModel::new(plant_params, target.steering)? };
    let [wf, wr] = rolling_wheel_speeds(p, target.steering, v, beta, r)?;
    slot.state = initial_state([v, beta, r, wf, wr]);
    slot.target = target;
    slot.steps = 0;
    slot.done = false;
    Ok(())
}

fn write_obs(target: &Target, planar: &[f64; 5], obs: &mut [f32]) {
    for k in 0..5 {
        obs[k] = ((planar[k] - target.state[k]) / ERROR_SCALE[k]) as f32;
    }
    for k in 0..5 {
        obs[5 + k] = (target.state[k] / TARGET_SCALE[k]) as f32;
    }
    obs[10] = (target.steering / TARGET_SCALE[5]) as f32;
    obs[11] = (target.torques[0] / TORQUE_SCALE) as f32;
    obs[12] = (target.torques[1] / TORQUE_SCALE) as f32;
    for o in obs.iter_mut() {
        *o = o.clamp(-OBS_LIMIT, OBS_LIMIT);
    }
}

fn advance(kind: ModelKind, integrator: &Integrator, plant: &SuspensionModel, state: &mut [f64; SUSPENSION_STATES], u: [f64; 2], dt: f64) {
    match kind {
        ModelKind::Base => {
            let mut x: [f64; BASE_STATES] = std::array::from_fn(|k| state[k]);
            integrator.advance(&plant.base, &mut x, u, dt);
            state[..BASE_STATES].copy_from_slice(&x);
        }
        ModelKind::Suspension => {
            integrator.advance(plant, state, u, dt);
        }
    }
}

fn gaussian(err: [f64; 3], scale: [f64; 3]) -> f64 {
    let q: f64 = (0..3).map(|k| (err[k] / scale[k]).powi(2)).sum();
    (-0.5 * q).exp()
}

fn step_slot(config: &EnvConfig, integrator: &Integrator, slot: &mut Slot, action: [f32; 2], out: OutRow<'_>, autoreset: bool) -> Result<()> {
    let a = action.map(|v| f64::from(v).clamp(-1.0, 1.0));
    let u = [a[0] * config.torque_limit, a[1] * config.torque_limit];
    let before = slot.state;
    advance(config.model, integrator, &slot.plant, &mut slot.state, u, config.control_dt);
    slot.steps += 1;
    let finite = slot.state.iter().all(|v| v.is_finite());
    if !finite {
        slot.state = before;
    }
    let planar = planar_state(&slot.state);
    let target = slot.target;
    let terminated = !finite || planar[1].abs() >= std::f64::consts::FRAC_PI_2 || planar[0] < config.speed_floor;
    let truncated = !terminated && slot.steps >= config.episode_steps;
    let w = &config.reward;
    let err = [planar[0] - target.state[0], planar[1] - target.state[1], planar[2] - target.state[2]];
    let terms = if terminated {
        [0.0; 3]
    } else {
        [
            w.narrow * gaussian(err, w.narrow_scale),
            w.wide * gaussian(err, w.wide_scale),
            w.effort * (1.0 - 0.5 * (a[0] * a[0] + a[1] * a[1])),
        ]
    };
    *out.reward = terms.iter().sum();
    out.reward_terms.copy_from_slice(&terms);
    *out.terminated = terminated;
    *out.truncated = truncated;
    out.state.copy_from_slice(&planar);
    out.target.copy_from_slice(&target.state);
    out.torques.copy_from_slice(&u);
    write_obs(&target, &planar, out.final_obs);
    slot.done = terminated || truncated;
    if slot.done && autoreset {
        reset_slot(config, slot)?;
        write_obs(&slot.target, &planar_state(&slot.state), out.obs);
    } else {
        out.obs.copy_from_slice(out.final_obs);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config(scenario: Scenario) -> EnvConfig {
        EnvConfig {
            params: VehicleParams::paper(),
            scenario,
            model: ModelKind::Base,
            control_dt: 0.01,
            episode_steps: 500,
            torque_limit: 5000.0,
            start_noise: StartNoise { speed: 0.5, sideslip: 0.1, yaw_rate: 0.1 },
            start_factors: None,
            friction_scale: (1.0, 1.0),
            mass_scale: (1.0, 1.0),
            reward: RewardWeights::default(),
            speed_floor: 1.0,
        }
    }

    #[test]
    fn random_family_targets_are_drifting_equilibria() {
        let env = BatchEnv::new(config(Scenario::Random(RandomFamily::default())), &(0..32).collect::<Vec<_>>()).unwrap();
        for i in 0..env.len() {
            let t = env.target(i);
            assert!(t.torques[1] > 0.0 && t.state[1] < 0.0);
            assert!((5.0..=20.0).contains(&t.radius));
        }
    }

    #[test]
    fn same_seed_same_episode_and_batch_equals_singles() {
        let cfg = config(Scenario::Random(RandomFamily::default()));
        let batch = BatchEnv::new(cfg.clone(), &[7, 8, 9]).unwrap();
        for (i, seed) in [7u64, 8, 9].iter().enumerate() {
            let single = BatchEnv::new(cfg.clone(), &[*seed]).unwrap();
            assert_eq!(single.full_state(0), batch.full_state(i));
            assert_eq!(single.target(0), batch.target(i));
        }
    }
}
