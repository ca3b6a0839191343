//! The DriftCornering task, batched: N independent episodes stepped in one call, writing into
//! caller-owned buffers. The Python `DriftCorneringEnv` is a batch of one, the vector envs a
//! batch of N: one code path.
//!
//! - [`config`]: the settings fixed across a batch's episodes, read by field name;
//! - [`task`]: targets, starts, observation, reward and termination (what a researcher edits);
//! - [`course`]: courses: paths of arcs with their equilibria, and a car's progress along them;
//! - [`batch`]: slots, buffers, snapshot and restore, threads.

use std::sync::OnceLock;

pub mod batch;
pub mod config;
pub mod course;
pub mod task;

pub use batch::{Autoreset, BatchEnv, SlotSnapshot, StepBuffers, StepOutputs, MAX_ENVS, PARALLEL_MIN_BATCH};
pub use config::{EnvConfig, FixedTarget, RandomFamily, Scenario, StartFactors, StartNoise, MAX_TARGET_POOL};
pub use task::{
    info_fields, obs_dim, observation_fields, ResetOptions, RewardWeights, Target, Targets, Termination,
    COURSE_OBSERVATION, INFO_WIDTH, MAX_OBS_DIM, OBSERVATION, OBS_DIM, OBS_LIMIT, REWARD_TERMS, STEERING_OBSERVATION,
    TERMINATIONS,
};

/// The process whose batches first used rayon's thread pool. A process forked from it (as
/// `multiprocessing`'s fork start method, `AsyncVectorEnv` and `SubprocVecEnv` do) inherits
/// the pool's state but none of its threads, and would wait for them forever: there batches
/// step on the calling thread.
static THREAD_POOL_OWNER: OnceLock<u32> = OnceLock::new();

pub(crate) fn thread_pool_usable() -> bool {
    *THREAD_POOL_OWNER.get_or_init(std::process::id) == std::process::id()
}
