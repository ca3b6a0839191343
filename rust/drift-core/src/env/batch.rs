//! N episodes of the task in one batch: slots, caller-owned buffers, snapshot and restore,
//! threads. All randomness of an episode comes from that env's own ChaCha8 stream, seeded
//! from Python's `np_random`.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::error::{DriftError, Result};
use crate::integrate::{Integrator, PoseMethod};
use crate::lanes::{self, advance_base, LaneJob, LaneStates, LANES};
use crate::model::{
    BaseModel, Dynamics, SteeringServo, SuspensionModel, BASE_STATES, STEERED_BASE_STATES, SUSPENSION_STATES,
};
use crate::params::VehicleParams;
use crate::sim::{initial_state, planar_state, OnPlant};

use super::config::EnvConfig;
use super::course::{course_values, Course, Leg, PathErrors, Progress};
use super::task::{self, ResetOptions, StepInfo, Target, Targets, INFO_WIDTH};
use super::thread_pool_usable;

/// Most envs in one batch (2²⁰; about 1 GB with the Python buffers).
pub const MAX_ENVS: usize = 1 << 20;
/// Batches at least this large are stepped on all cores (smaller ones lose more to thread
/// hand-offs, and during training PyTorch's threads compete for the cores).
pub const PARALLEL_MIN_BATCH: usize = 256;

/// What a step does with envs whose episode has ended (Gymnasium's autoreset modes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Autoreset {
    /// An env that ends is reset in the same step: `obs` is the new episode's first
    /// observation, `final_obs` the ended one's last.
    SameStep,
    /// An env that ends stays ended; the next step resets it instead of stepping it (its
    /// action is ignored, its reward 0, its flags false, `obs` the new episode's first).
    NextStep,
    /// Stepping an ended env is an error: reset it first.
    Disabled,
}

impl Autoreset {
    /// Parses "same_step", "next_step" or "disabled".
    pub fn parse(name: &str) -> Result<Self> {
        match name {
            "same_step" => Ok(Self::SameStep),
            "next_step" => Ok(Self::NextStep),
            "disabled" => Ok(Self::Disabled),
            _ => Err(DriftError::invalid(
                "autoreset_mode",
                format!("got {name:?}, expected \"same_step\", \"next_step\" or \"disabled\""),
            )),
        }
    }
}

/// One episode's slot in a batch.
#[derive(Debug, Clone)]
struct Slot {
    rng: ChaCha8Rng,
    /// The plant; its `base` is the base model, so either model steps without a copy. Its
    /// steering is the current angle.
    plant: SuspensionModel,
    target: Target,
    state: [f64; SUSPENSION_STATES],
    /// Steering angle δ, rad: the target's, or a state when the steering is an input.
    steering: f64,
    /// On a course scenario: the episode's course and the car's progress along it.
    course: Option<(Course, Progress)>,
    /// Factor on the torques the wheels receive this episode.
    torque_gain: f64,
    /// Time constant of this episode's torque response, s (0: none).
    torque_lag: f64,
    /// The torques the wheels received over the last step (zero at the start), N m.
    applied: [f64; 2],
    /// The noise on the measured (V, β, r, ω_F, ω_R) of the current observation.
    measurement_noise: [f64; 5],
    steps: usize,
    /// Consecutive steps, up to the last, within the success band.
    in_band_steps: usize,
    done: bool,
    /// Whether the env has had an episode (been reset or restored) yet.
    started: bool,
    /// Model evaluations the integrator took over this env's steps since it was built or
    /// restored (a count for benchmarks; not part of a snapshot).
    evaluations: u64,
    /// Those of its last step: the SIMD lanes take the costliest envs first (a schedule, not
    /// a result, so not part of a snapshot).
    last_evaluations: usize,
}

impl Slot {
    /// Counts a step's model evaluations (the total, and the last step's for the lanes' order).
    fn count_evaluations(&mut self, evaluations: usize) {
        self.evaluations += evaluations as u64;
        self.last_evaluations = evaluations;
    }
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
    /// Steering angle, rad.
    pub steering: f64,
    /// On a course: the episode's legs and the car's progress.
    pub course: Option<(Vec<Leg>, Progress)>,
    /// Factor on the torques the wheels receive.
    pub torque_gain: f64,
    /// Time constant of the torque response, s.
    pub torque_lag: f64,
    /// The torques the wheels received over the last step, N m.
    pub applied: [f64; 2],
    /// The noise on the measured state of the current observation.
    pub measurement_noise: [f64; 5],
    /// The wheel disturbance of the next step (the plant's external forces), N.
    pub disturbance: [[f64; 2]; 2],
    /// Target.
    pub target: Target,
    /// Plant parameters of the episode.
    pub plant: VehicleParams,
    /// Steps taken in the episode.
    pub steps: usize,
    /// Consecutive steps, up to the last, within the success band.
    pub in_band_steps: usize,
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
    /// The step's [`StepInfo`], N × INFO_WIDTH (fields as [`task::info_fields`] lists them).
    pub info: &'a mut [f64],
}

/// Owned storage for one batch step's outputs (what [`StepBuffers`] borrows).
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutputs {
    /// N × OBS_DIM.
    pub obs: Vec<f32>,
    /// N.
    pub reward: Vec<f64>,
    /// N.
    pub terminated: Vec<bool>,
    /// N.
    pub truncated: Vec<bool>,
    /// N × OBS_DIM.
    pub final_obs: Vec<f32>,
    /// N × INFO_WIDTH.
    pub info: Vec<f64>,
}

impl StepOutputs {
    /// Zeroed outputs of `n` envs with `obs_dim` observations.
    pub fn new(n: usize, obs_dim: usize) -> Self {
        Self {
            obs: vec![0.0; n * obs_dim],
            reward: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            final_obs: vec![0.0; n * obs_dim],
            info: vec![0.0; n * INFO_WIDTH],
        }
    }

    /// Every output, borrowed for a step.
    pub fn buffers(&mut self) -> StepBuffers<'_> {
        StepBuffers {
            obs: &mut self.obs,
            reward: &mut self.reward,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            final_obs: &mut self.final_obs,
            info: &mut self.info,
        }
    }
}

/// N episodes of the DriftCornering task.
#[derive(Debug, Clone)]
pub struct BatchEnv {
    config: EnvConfig,
    /// Where resets take their targets from.
    targets: Targets,
    integrator: Integrator,
    slots: Vec<Slot>,
    threads: bool,
    /// Whether the base model may be integrated on SIMD lanes ([`crate::lanes`]).
    lanes: bool,
}

impl BatchEnv {
    /// A batch of `seeds.len()` envs, env i's stream seeded with `seeds[i]`. Construction does
    /// no physics (microseconds per env) but for the fixed scenario's target and, the first time
    /// in a process, the config's target pool: every env must be reset before its first step.
    pub fn new(config: EnvConfig, seeds: &[u64]) -> Result<Self> {
        config.validate()?;
        if seeds.is_empty() || seeds.len() > MAX_ENVS {
            return Err(DriftError::invalid("num_envs", format!("got {}, must be in [1, {MAX_ENVS}]", seeds.len())));
        }
        let targets = Targets::of(&config)?;
        let placeholder = targets.fixed().copied().unwrap_or(Target {
            state: [0.0; 5],
            steering: 0.0,
            torques: [0.0; 2],
            radius: 1.0,
        });
        let plant = SuspensionModel { base: BaseModel::new(config.params.clone(), placeholder.steering)? };
        let slots = seeds
            .iter()
            .map(|&s| Slot {
                rng: ChaCha8Rng::seed_from_u64(s),
                plant: plant.clone(),
                target: placeholder,
                state: [0.0; SUSPENSION_STATES],
                steering: placeholder.steering,
                course: None,
                torque_gain: 1.0,
                torque_lag: 0.0,
                applied: [0.0; 2],
                measurement_noise: [0.0; 5],
                steps: 0,
                in_band_steps: 0,
                done: true,
                started: false,
                evaluations: 0,
                last_evaluations: 0,
            })
            .collect();
        // Only a course observes the pose (its progress and path errors); elsewhere it is
        // integrated outside the error control (docs/model.md §12).
        let pose = if config.course().is_some() { PoseMethod::Stages } else { PoseMethod::Quadrature };
        Ok(Self { config, targets, integrator: Integrator::with_pose(pose), slots, threads: true, lanes: true })
    }

    /// Starts a new episode in every env, each from its own stream.
    pub fn reset_all(&mut self) -> Result<()> {
        (0..self.slots.len()).try_for_each(|i| self.reset(i, None))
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

    /// The integrator every env is advanced with (unless set: the default with the pose by
    /// quadrature, or in the stages on a course).
    pub fn set_integrator(&mut self, integrator: Integrator) {
        self.integrator = integrator;
    }

    /// Allow (default) or forbid the SIMD-lane integrator ([`crate::lanes`]); either way the
    /// trajectories are the same, bit for bit.
    pub fn set_lanes(&mut self, allowed: bool) {
        self.lanes = allowed;
    }

    fn slot(&self, i: usize) -> Result<&Slot> {
        self.slots
            .get(i)
            .ok_or_else(|| DriftError::invalid("index", format!("{i} out of range for {} envs", self.slots.len())))
    }

    /// Starts a new episode in env `i`, reseeding its stream first if `seed` is given.
    pub fn reset(&mut self, i: usize, seed: Option<u64>) -> Result<()> {
        self.reset_with(i, seed, &ResetOptions::default())
    }

    /// [`Self::reset`] with a target or start fixed for this episode.
    pub fn reset_with(&mut self, i: usize, seed: Option<u64>, options: &ResetOptions) -> Result<()> {
        self.slot(i)?;
        if let Some(start) = options.start {
            if let Some(bad) = start.iter().find(|v| !v.is_finite()) {
                return Err(DriftError::invalid_argument("start", *bad, "must be finite"));
            }
        }
        let slot = &mut self.slots[i];
        if let Some(s) = seed {
            slot.rng = ChaCha8Rng::seed_from_u64(s);
        }
        reset_slot_with(&self.config, &self.targets, options, slot)
    }

    /// Writes env `i`'s observation into `obs` ([`task::obs_dim`] values).
    pub fn observe(&self, i: usize, obs: &mut [f32]) -> Result<()> {
        let slot = self.slot(i)?;
        observe_slot(&self.config, slot, obs);
        Ok(())
    }

    /// Values per observation.
    pub fn obs_dim(&self) -> usize {
        task::obs_dim(&self.config)
    }

    /// Env `i`'s course and the car's progress along it, if it drives one.
    pub fn course(&self, i: usize) -> Result<Option<&(Course, Progress)>> {
        Ok(self.slot(i)?.course.as_ref())
    }

    /// Steering angle of env `i`, rad.
    pub fn steering(&self, i: usize) -> Result<f64> {
        Ok(self.slot(i)?.steering)
    }

    /// Full integrator state of env `i`: (V_x, V_y, r, ω_F, ω_R, X, Y, ψ, z, ż, θ, θ̇).
    pub fn full_state(&self, i: usize) -> Result<[f64; SUSPENSION_STATES]> {
        Ok(self.slot(i)?.state)
    }

    /// Target of env `i`.
    pub fn target(&self, i: usize) -> Result<Target> {
        Ok(self.slot(i)?.target)
    }

    /// Plant model of env `i`'s current episode (friction and mass as sampled).
    pub fn plant(&self, i: usize) -> Result<&BaseModel> {
        Ok(&self.slot(i)?.plant.base)
    }

    /// Tire forces of env `i` in the body frame, N: [front (x, y), rear (x, y)], as the
    /// configured model computes them (its own normal loads).
    pub fn body_forces(&self, i: usize) -> Result<[[f64; 2]; 2]> {
        let slot = self.slot(i)?;
        Ok(self.config.model.on_plant(&slot.plant, None, BodyForces(&slot.state)))
    }

    /// Bytes of Rust state per env (the slot; the caller's buffers come on top).
    pub fn bytes_per_env() -> usize {
        std::mem::size_of::<Slot>()
    }

    /// Steps the batch once per row of `actions` (each N × action_dim, row-major, all rows concatenated),
    /// autoresetting, into internal buffers: the raw kernel that the Python envs wrap, for
    /// benchmarks. Returns the seconds spent stepping.
    pub fn bench(&mut self, actions: &[f32]) -> Result<f64> {
        let n = self.slots.len();
        let mut outputs = StepOutputs::new(n, self.obs_dim());
        let start = std::time::Instant::now();
        for step_actions in actions.chunks_exact(self.config.action_dim() * n) {
            self.step(step_actions, outputs.buffers(), Autoreset::SameStep)?;
        }
        Ok(start.elapsed().as_secs_f64())
    }

    /// Model evaluations the integrator took over every step of every env since the batch was
    /// built or restored (docs/model.md §12): the integrator's cost as a count.
    pub fn evaluations(&self) -> u64 {
        self.slots.iter().map(|s| s.evaluations).sum()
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
                steering: s.steering,
                course: s.course.as_ref().map(|(c, p)| (c.legs.clone(), *p)),
                torque_gain: s.torque_gain,
                torque_lag: s.torque_lag,
                applied: s.applied,
                measurement_noise: s.measurement_noise,
                disturbance: s.plant.base.external,
                target: s.target,
                plant: s.plant.base.params.clone(),
                steps: s.steps,
                in_band_steps: s.in_band_steps,
                done: s.done,
            })
            .collect()
    }

    /// Restores every env from `snapshots` (one per env); refuses non-finite states and targets
    /// and invalid plants, leaving the batch unchanged.
    pub fn restore(&mut self, snapshots: &[SlotSnapshot]) -> Result<()> {
        if snapshots.len() != self.slots.len() {
            return Err(DriftError::invalid(
                "snapshot",
                format!("holds {} envs, the batch has {}", snapshots.len(), self.slots.len()),
            ));
        }
        for (i, snap) in snapshots.iter().enumerate() {
            let t = &snap.target;
            let finite = (snap.state.iter().chain(&t.state).chain(&t.torques))
                .chain([&t.steering, &t.radius, &snap.steering])
                .chain(snap.applied.iter().chain(&snap.measurement_noise).chain(snap.disturbance.as_flattened()));
            if let Some(bad) = finite.copied().find(|v| !v.is_finite()) {
                return Err(DriftError::invalid("snapshot", format!("env {i} holds a non-finite value ({bad})")));
            }
            if !(snap.torque_lag.is_finite() && snap.torque_lag >= 0.0) {
                return Err(DriftError::invalid("snapshot", format!("env {i} holds torque lag {}", snap.torque_lag)));
            }
            if !(snap.torque_gain.is_finite() && snap.torque_gain > 0.0) {
                return Err(DriftError::invalid("snapshot", format!("env {i} holds torque gain {}", snap.torque_gain)));
            }
        }
        let restored = snapshots
            .iter()
            .map(|snap| {
                let course = match &snap.course {
                    None => None,
                    Some((legs, progress)) => {
                        let ramp = self.config.course().map_or(0.0, |c| c.transition_ramp);
                        let course = Course::new(
                            legs,
                            &self.config.params,
                            self.config.target_model,
                            self.config.steering_lock(),
                            ramp,
                        )?;
                        if progress.arc >= course.arcs.len() {
                            return Err(DriftError::invalid("snapshot", "a course's progress lies beyond its arcs"));
                        }
                        Some((course, *progress))
                    }
                };
                let mut rng = ChaCha8Rng::from_seed(snap.seed);
                rng.set_stream(snap.stream);
                rng.set_word_pos(snap.word_pos);
                Ok(Slot {
                    rng,
                    plant: SuspensionModel {
                        base: BaseModel {
                            external: snap.disturbance,
                            ..BaseModel::new(snap.plant.clone(), snap.steering)?
                        },
                    },
                    target: snap.target,
                    state: snap.state,
                    steering: snap.steering,
                    course,
                    torque_gain: snap.torque_gain,
                    torque_lag: snap.torque_lag,
                    applied: snap.applied,
                    measurement_noise: snap.measurement_noise,
                    steps: snap.steps,
                    in_band_steps: snap.in_band_steps,
                    done: snap.done,
                    started: true,
                    evaluations: 0,
                    last_evaluations: 0,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        self.slots = restored;
        Ok(())
    }

    /// Steps every env with `actions` (N × action_dim, in [−1, 1]; clipped); `autoreset` says
    /// what happens to envs whose episode ends (see [`Autoreset`]).
    pub fn step(&mut self, actions: &[f32], out: StepBuffers<'_>, autoreset: Autoreset) -> Result<()> {
        let n = self.slots.len();
        let dim = self.config.action_dim();
        if actions.len() != dim * n {
            return Err(DriftError::invalid(
                "actions",
                format!("must have shape ({n}, {dim}), got {} values", actions.len()),
            ));
        }
        if let Some(bad) = actions.iter().find(|a| !a.is_finite()) {
            return Err(DriftError::invalid_argument(
                "actions",
                f64::from(*bad),
                "must be finite (NaN and inf are rejected)",
            ));
        }
        if let Some(i) = self.slots.iter().position(|s| !s.started) {
            return Err(DriftError::invalid("step", format!("env {i} has not been reset yet: call reset() first")));
        }
        if autoreset == Autoreset::Disabled {
            if let Some(i) = self.slots.iter().position(|s| s.done) {
                return Err(DriftError::invalid("step", format!("env {i} has ended: call reset() first")));
            }
        }
        let kernel = Kernel {
            config: &self.config,
            targets: &self.targets,
            integrator: &self.config.model.integrator(self.config.steering.is_some(), &self.integrator),
            lanes: self.lanes,
            actions,
            autoreset,
        };
        let mut rows = OutRow::split(out, self.obs_dim());
        if self.threads && n >= PARALLEL_MIN_BATCH && thread_pool_usable() {
            let chunk = n.div_ceil(4 * rayon::current_num_threads()).max(LANES);
            self.slots
                .par_chunks_mut(chunk)
                .zip(rows.par_chunks_mut(chunk))
                .enumerate()
                .try_for_each(|(c, (slots, rows))| kernel.step(c * chunk, slots, rows))
        } else {
            kernel.step(0, &mut self.slots, &mut rows)
        }
    }
}

/// What stepping a run of a batch's envs needs.
struct Kernel<'a> {
    config: &'a EnvConfig,
    targets: &'a Targets,
    integrator: &'a Integrator,
    /// Whether the base model's intervals may be integrated on SIMD lanes.
    lanes: bool,
    /// The whole batch's actions.
    actions: &'a [f32],
    autoreset: Autoreset,
}

impl Kernel<'_> {
    /// Steps `slots`, the batch's envs from index `first`, into `rows`.
    fn step(&self, first: usize, slots: &mut [Slot], rows: &mut [OutRow<'_>]) -> Result<()> {
        let (config, targets, autoreset) = (self.config, self.targets, self.autoreset);
        let dim = config.action_dim();
        let action = |i: usize| &self.actions[dim * (first + i)..dim * (first + i + 1)];
        let lanes = match (*self.integrator, lanes::lane_form(config.model, config.steering.is_some())) {
            (Integrator::Adaptive { tolerance, first_step, pose }, Some((four_wheel, states)))
                if self.lanes && slots.len() >= LANES =>
            {
                Some((lanes::Settings { dt: config.control_dt, tolerance, first_step, pose, four_wheel }, states))
            }
            _ => None,
        };
        let Some((settings, states)) = lanes else {
            return slots.iter_mut().zip(rows).enumerate().try_for_each(|(i, (slot, row))| {
                step_slot(config, targets, self.integrator, slot, action(i), row, autoreset)
                    .map_err(|e| e.in_env(first + i))
            });
        };
        // Every env's step starts, then the lanes advance all of them, then each ends: in the
        // envs' order, so the first error stops the run where the scalar path would.
        let pending = slots
            .iter_mut()
            .zip(rows.iter_mut())
            .enumerate()
            .map(|(i, (slot, row))| {
                begin_step(config, targets, slot, action(i), row, autoreset).map_err(|e| e.in_env(first + i))
            })
            .collect::<Result<Vec<_>>>()?;
        let results = match states {
            LaneStates::Base => advance_on_lanes::<BASE_STATES>(slots, &pending, settings),
            LaneStates::SteeredBase => advance_on_lanes::<STEERED_BASE_STATES>(slots, &pending, settings),
            LaneStates::Suspension => advance_on_lanes::<SUSPENSION_STATES>(slots, &pending, settings),
        };
        let mut results = results.into_iter();
        for (i, ((slot, row), pending)) in slots.iter_mut().zip(rows).zip(&pending).enumerate() {
            let Some(pending) = pending else { continue };
            let in_env = |e: DriftError| e.in_env(first + i);
            results.next().expect("one result per job").map_err(in_env)?;
            end_step(config, targets, slot, pending, row, autoreset).map_err(in_env)?;
        }
        Ok(())
    }
}

/// [`advance`] on SIMD lanes for every slot with a pending step: the base model (N = 8), with
/// the steering as a state (9), or the suspension model (12). Each slot's state (and steering)
/// is written back and its evaluations counted, in the slots' order up to the first error, as
/// the scalar path would leave them; returns the pending steps' results up to that error.
fn advance_on_lanes<const N: usize>(
    slots: &mut [Slot],
    pending: &[Option<PendingStep>],
    settings: lanes::Settings,
) -> Vec<Result<()>> {
    let steered = N == STEERED_BASE_STATES;
    let mut states: Vec<[f64; N]> = slots
        .iter()
        .map(|s| std::array::from_fn(|k| if steered && k == BASE_STATES { s.steering } else { s.state[k] }))
        .collect();
    let mut jobs: Vec<LaneJob<'_, N>> = slots
        .iter()
        .zip(&mut states)
        .zip(pending)
        .filter_map(|((slot, state), p)| {
            p.as_ref().map(|p| LaneJob {
                model: &slot.plant.base,
                state,
                torques: p.torques,
                servo: p.command,
                expected_evaluations: slot.last_evaluations,
            })
        })
        .collect();
    let mut results = advance_base(&mut jobs, settings).into_iter();
    drop(jobs);
    let mut out = Vec::new();
    for ((slot, state), _) in slots.iter_mut().zip(&states).zip(pending).filter(|(_, p)| p.is_some()) {
        let evaluations = match results.next().expect("one result per job") {
            Ok(evaluations) => evaluations,
            Err(e) => {
                out.push(Err(e));
                break;
            }
        };
        if steered {
            slot.state[..BASE_STATES].copy_from_slice(&state[..BASE_STATES]);
            slot.steering = state[BASE_STATES];
        } else {
            slot.state[..N].copy_from_slice(state);
        }
        slot.count_evaluations(evaluations);
        out.push(Ok(()));
    }
    out
}

/// One env's row of every output buffer.
struct OutRow<'a> {
    obs: &'a mut [f32],
    reward: &'a mut f64,
    terminated: &'a mut bool,
    truncated: &'a mut bool,
    final_obs: &'a mut [f32],
    info: &'a mut [f64],
}

impl<'a> OutRow<'a> {
    fn split(b: StepBuffers<'a>, obs_dim: usize) -> Vec<OutRow<'a>> {
        b.obs
            .chunks_exact_mut(obs_dim)
            .zip(b.reward.iter_mut())
            .zip(b.terminated.iter_mut())
            .zip(b.truncated.iter_mut())
            .zip(b.final_obs.chunks_exact_mut(obs_dim))
            .zip(b.info.chunks_exact_mut(INFO_WIDTH))
            .map(|(((((obs, reward), terminated), truncated), final_obs), info)| OutRow {
                obs,
                reward,
                terminated,
                truncated,
                final_obs,
                info,
            })
            .collect()
    }
}

fn reset_slot(config: &EnvConfig, targets: &Targets, slot: &mut Slot) -> Result<()> {
    reset_slot_with(config, targets, &ResetOptions::default(), slot)
}

fn reset_slot_with(config: &EnvConfig, targets: &Targets, options: &ResetOptions, slot: &mut Slot) -> Result<()> {
    let episode = task::new_episode(config, targets, options, &mut slot.rng)?;
    slot.plant = SuspensionModel { base: BaseModel::new(episode.plant, episode.target.steering)? };
    slot.state = initial_state(episode.start);
    slot.steering = episode.target.steering;
    slot.target = episode.target;
    slot.torque_gain = episode.torque_gain;
    slot.torque_lag = episode.torque_lag;
    slot.applied = [0.0; 2];
    if let Some(d) = config.disturbance {
        for f in slot.plant.base.external.as_flattened_mut() {
            *f = d.force * task::standard_normal(&mut slot.rng); // the stationary distribution
        }
    }
    slot.course = episode.course.map(|course| {
        // The car starts on the path's start, its velocity along the path's tangent (+X).
        slot.state[7] = -episode.start[1];
        let progress = Progress::start(&course, [0.0, 0.0]);
        (course, progress)
    });
    slot.steps = 0;
    slot.in_band_steps = 0;
    slot.done = false;
    slot.started = true;
    draw_measurement_noise(config, slot);
    Ok(())
}

/// A new draw of the noise on the measured state (none, and no random numbers, without noise).
fn draw_measurement_noise(config: &EnvConfig, slot: &mut Slot) {
    for (noise, sigma) in slot.measurement_noise.iter_mut().zip(config.observation_noise) {
        *noise = if sigma > 0.0 { sigma * task::standard_normal(&mut slot.rng) } else { 0.0 };
    }
}

/// The car's errors from its course, if it is on one.
fn path_errors(slot: &Slot) -> Option<PathErrors> {
    let (course, progress) = slot.course.as_ref()?;
    Some(progress.errors(course, [slot.state[5], slot.state[6]], slot.state[7]))
}

/// Writes the observation of a slot: with the course's entries on a course, and the steering
/// error when the steering is an input.
fn observe_slot(config: &EnvConfig, slot: &Slot, out: &mut [f32]) {
    let steering = config.steering.map(|_| slot.steering);
    let course = slot.course.as_ref().zip(path_errors(slot)).map(|((c, p), e)| course_values(c, p, &e));
    let mut measured = planar_state(&slot.state);
    for (value, noise) in measured.iter_mut().zip(slot.measurement_noise) {
        *value += noise;
    }
    task::write_observation(config, &slot.target, &measured, course.as_ref(), steering, out);
}

/// Moves a slot's car along its course (if it is on one) after a step: its progress, and
/// the target of the arc it is now on. Returns the path errors and whether it has passed the
/// course's end.
fn follow_course(config: &EnvConfig, slot: &mut Slot) -> Option<(PathErrors, bool)> {
    let (course, progress) = slot.course.as_mut()?;
    let position = [slot.state[5], slot.state[6]];
    let completed = progress.update(course, position);
    let target = course.arcs[progress.arc].target;
    if target != slot.target {
        slot.target = target;
        if config.steering.is_none() {
            slot.plant.base = slot.plant.base.at_steering(target.steering); // held at each arc's angle
            slot.steering = target.steering;
        }
    }
    Some((progress.errors(course, position, slot.state[7]), completed))
}

/// Advances a slot's state by `dt` under torques `u`, and its steering toward `command` when
/// the steering is an input; returns the model evaluations it took.
fn advance(
    config: &EnvConfig,
    integrator: &Integrator,
    slot: &mut Slot,
    u: [f64; 2],
    command: Option<(SteeringServo, f64)>,
) -> Result<usize> {
    let job = Advance { integrator, u, dt: config.control_dt, state: &mut slot.state, steering: &mut slot.steering };
    let evaluations = config.model.on_plant(&slot.plant, command, job)?;
    slot.count_evaluations(evaluations);
    Ok(evaluations)
}

/// [`advance`]'s work on the slot's plant: the slot's states (and steering, as the last state
/// when it is an input) advanced by `dt` under torques `u`.
struct Advance<'a> {
    integrator: &'a Integrator,
    u: [f64; 2],
    dt: f64,
    state: &'a mut [f64; SUSPENSION_STATES],
    steering: &'a mut f64,
}

impl OnPlant for Advance<'_> {
    type Output = Result<usize>;

    fn run<const N: usize, M: Dynamics<N>>(self, model: M) -> Result<usize> {
        let plant_states = N - usize::from(M::STEERED);
        let mut x: [f64; N] = std::array::from_fn(|k| if k < plant_states { self.state[k] } else { *self.steering });
        let evaluations = self.integrator.advance(&model, &mut x, self.u, self.dt)?;
        self.state[..plant_states].copy_from_slice(&x[..plant_states]);
        if M::STEERED {
            *self.steering = x[plant_states];
        }
        Ok(evaluations)
    }
}

/// The tire forces of a plant at a slot's state, body frame ([`Dynamics::body_forces`]).
struct BodyForces<'a>(&'a [f64; SUSPENSION_STATES]);

impl OnPlant for BodyForces<'_> {
    type Output = [[f64; 2]; 2];

    fn run<const N: usize, M: Dynamics<N>>(self, model: M) -> [[f64; 2]; 2] {
        model.body_forces(&std::array::from_fn(|k| self.0[k]))
    }
}

/// A step's work between its start and its end: the actions as the task reads them, the
/// torques the wheels receive, the steering command, and the state before the step.
struct PendingStep {
    /// The torque actions, clipped to [−1, 1].
    actions: [f64; 2],
    torques: [f64; 2],
    command: Option<(SteeringServo, f64)>,
    before: [f64; SUSPENSION_STATES],
    steering_before: f64,
}

/// Steps one env: [`begin_step`], [`advance`], [`end_step`].
fn step_slot(
    config: &EnvConfig,
    targets: &Targets,
    integrator: &Integrator,
    slot: &mut Slot,
    action: &[f32],
    out: &mut OutRow<'_>,
    autoreset: Autoreset,
) -> Result<()> {
    if let Some(pending) = begin_step(config, targets, slot, action, out, autoreset)? {
        advance(config, integrator, slot, pending.torques, pending.command)?;
        end_step(config, targets, slot, &pending, out, autoreset)?;
    }
    Ok(())
}

/// The start of an env's step: the torques and steering command from its action, or, for an
/// ended env under [`Autoreset::NextStep`], its reset (then there is nothing to advance).
fn begin_step(
    config: &EnvConfig,
    targets: &Targets,
    slot: &mut Slot,
    action: &[f32],
    out: &mut OutRow<'_>,
    autoreset: Autoreset,
) -> Result<Option<PendingStep>> {
    if slot.done && autoreset == Autoreset::NextStep {
        reset_slot(config, targets, slot)?;
        let planar = planar_state(&slot.state);
        *out.reward = 0.0;
        *out.terminated = false;
        *out.truncated = false;
        StepInfo {
            state: planar,
            target: slot.target.state,
            steering: slot.steering,
            pose: [slot.state[5], slot.state[6], slot.state[7]],
            ..StepInfo::default()
        }
        .write(out.info);
        observe_slot(config, slot, out.obs);
        out.final_obs.copy_from_slice(out.obs);
        return Ok(None);
    }
    let clipped = |k: usize| f64::from(action[k]).clamp(-1.0, 1.0);
    let (command, a) = match config.steering {
        None => (None, [clipped(0), clipped(1)]),
        Some(servo) => (Some((servo, clipped(0) * servo.max_angle)), [clipped(1), clipped(2)]),
    };
    let gain = config.torque_limit * slot.torque_gain;
    let commanded = [a[0] * gain, a[1] * gain];
    // A first-order response sampled at the control rate: each step's torque moves the fraction
    // 1 − exp(−Δt/τ) of the way from the last step's to the command.
    let u = if slot.torque_lag > 0.0 {
        let reach = -(-config.control_dt / slot.torque_lag).exp_m1();
        std::array::from_fn(|k| slot.applied[k] + reach * (commanded[k] - slot.applied[k]))
    } else {
        commanded
    };
    slot.applied = u;
    Ok(Some(PendingStep { actions: a, torques: u, command, before: slot.state, steering_before: slot.steering }))
}

/// The end of an env's step, once its state has been advanced: disturbances, termination,
/// reward, info, observations and the autoreset.
fn end_step(
    config: &EnvConfig,
    targets: &Targets,
    slot: &mut Slot,
    pending: &PendingStep,
    out: &mut OutRow<'_>,
    autoreset: Autoreset,
) -> Result<()> {
    let PendingStep { actions: a, torques: u, command, before, steering_before } = *pending;
    if let Some(d) = config.disturbance {
        let phi = (-config.control_dt / d.correlation_time).exp();
        let kick = d.force * (1.0 - phi * phi).sqrt();
        for f in slot.plant.base.external.as_flattened_mut() {
            *f = phi * *f + kick * task::standard_normal(&mut slot.rng);
        }
    }
    slot.steps += 1;
    let finite = slot.state.iter().all(|v| v.is_finite()) && slot.steering.is_finite();
    if !finite {
        slot.state = before;
        slot.steering = steering_before;
    }
    if command.is_some() {
        slot.plant.base = slot.plant.base.at_steering(slot.steering);
    }
    let path = if finite { follow_course(config, slot) } else { None };
    let planar = planar_state(&slot.state);
    let target = slot.target;
    let termination = task::termination(config, &planar, finite, path.as_ref().map(|(e, done)| (e, *done)));
    let terminated = termination.is_some();
    let limit = slot
        .course
        .as_ref()
        .map_or(config.episode_steps, |(course, _)| course.step_limit(config.control_dt, config.episode_steps));
    let truncated = !terminated && slot.steps >= limit;
    slot.in_band_steps = if task::in_band(&planar, &target, &config.success_band) { slot.in_band_steps + 1 } else { 0 };
    let is_success = match &slot.course {
        Some(_) => termination == Some(task::Termination::Completed),
        None => truncated && slot.in_band_steps >= task::success_window(config),
    };
    let err = [planar[0] - target.state[0], planar[1] - target.state[1], planar[2] - target.state[2]];
    let errors = path.map(|(e, _)| e).unwrap_or_default();
    let reward_terms = if terminated && termination != Some(task::Termination::Completed) {
        [0.0; task::N_REWARD_TERMS]
    } else {
        task::reward_terms(&config.reward, err, errors.lateral, a)
    };
    let path_point = match &slot.course {
        Some((course, progress)) => {
            let [x, y] = progress.point(course, [slot.state[5], slot.state[6]]);
            [x, y, progress.distance]
        }
        None => [0.0; 3],
    };
    *out.reward = reward_terms.iter().sum();
    *out.terminated = terminated;
    *out.truncated = truncated;
    StepInfo {
        state: planar,
        target: target.state,
        torques: u,
        steering: slot.steering,
        reward_terms,
        pose: [slot.state[5], slot.state[6], slot.state[7]],
        path_errors: [errors.lateral, errors.heading],
        path_point,
        is_success: f64::from(u8::from(is_success)),
        termination: termination.map_or(0.0, |t| f64::from(t as u8)),
    }
    .write(out.info);
    draw_measurement_noise(config, slot);
    observe_slot(config, slot, out.final_obs);
    slot.done = terminated || truncated;
    if slot.done && autoreset == Autoreset::SameStep {
        reset_slot(config, targets, slot)?;
        observe_slot(config, slot, out.obs);
    } else {
        out.obs.copy_from_slice(out.final_obs);
    }
    Ok(())
}
