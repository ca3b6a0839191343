//! The batched task: targets, seeding, the output layout and the forces each model reports.

mod common;

use common::{env_config, random_family};
use drift_core::env::{
    info_fields, Autoreset, BatchEnv, EnvConfig, StepOutputs, INFO_WIDTH, OBSERVATION, OBS_DIM, REWARD_TERMS,
};
use drift_core::model::{Dynamics, SteeringServo, SuspensionModel, BASE_STATES};
use drift_core::sim::ModelKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One step of a batch of one without autoreset: (reward, info row).
fn step_one(env: &mut BatchEnv, action: [f32; 2]) -> (f64, [f64; INFO_WIDTH]) {
    let (reward, info, _) = step_observed(env, &action);
    (reward, info)
}

/// One step of a batch of one without autoreset, with any action width: (reward, info row,
/// observation).
fn step_observed(env: &mut BatchEnv, action: &[f32]) -> (f64, [f64; INFO_WIDTH], Vec<f32>) {
    step_batch(env, action, Autoreset::Disabled, 0)
}

/// One step of a whole batch with `actions` (N × action_dim): every output.
fn step_all(env: &mut BatchEnv, actions: &[f32], autoreset: Autoreset) -> StepOutputs {
    let mut out = StepOutputs::new(env.len(), env.obs_dim());
    env.step(actions, out.buffers(), autoreset).unwrap();
    out
}

/// One step of a whole batch with `actions` (N × action_dim): (reward, info row, observation)
/// of env `i`.
fn step_batch(
    env: &mut BatchEnv,
    actions: &[f32],
    autoreset: Autoreset,
    i: usize,
) -> (f64, [f64; INFO_WIDTH], Vec<f32>) {
    let obs_dim = env.obs_dim();
    let out = step_all(env, actions, autoreset);
    let row: [f64; INFO_WIDTH] = out.info[i * INFO_WIDTH..(i + 1) * INFO_WIDTH].try_into().unwrap();
    (out.reward[i], row, out.obs[i * obs_dim..(i + 1) * obs_dim].to_vec())
}

#[test]
fn random_family_targets_are_drifting_equilibria() {
    let mut env = BatchEnv::new(env_config(random_family()), &(0..32).collect::<Vec<_>>()).unwrap();
    env.reset_all().unwrap();
    for i in 0..env.len() {
        let t = env.target(i).unwrap();
        assert!(t.torques[1] > 0.0 && t.state[1] < 0.0);
        assert!((5.0..=20.0).contains(&t.radius));
    }
}

#[test]
fn same_seed_same_episode_and_batch_equals_singles() {
    let mut batch = BatchEnv::new(env_config(random_family()), &[7, 8, 9]).unwrap();
    batch.reset_all().unwrap();
    for (i, seed) in [7u64, 8, 9].iter().enumerate() {
        let mut single = BatchEnv::new(env_config(random_family()), &[*seed]).unwrap();
        single.reset_all().unwrap();
        assert_eq!(single.full_state(0).unwrap(), batch.full_state(i).unwrap());
        assert_eq!(single.target(0).unwrap(), batch.target(i).unwrap());
    }
}

#[test]
fn layout_tables_agree_with_the_buffers() {
    assert_eq!(OBSERVATION.len(), OBS_DIM);
    let fields = info_fields();
    assert_eq!(fields.iter().map(|(_, w)| w).sum::<usize>(), INFO_WIDTH);
    for term in REWARD_TERMS {
        assert!(fields.contains(&(format!("reward_{}", term.name), 1)), "{}", term.name);
    }
    let mut names: Vec<_> = OBSERVATION.iter().map(|f| f.name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), OBS_DIM, "observation names are unique");
}

/// The values of the info field `name` in a row.
fn field<'a>(info: &'a [f64], name: &str) -> &'a [f64] {
    let mut at = 0;
    for (key, width) in info_fields() {
        if key == name {
            return &info[at..at + width];
        }
        at += width;
    }
    panic!("no info field {name}")
}

/// The info row of a step holds (state, target, torques, reward terms) in `info_fields` order
/// and the reward is the sum of its terms.
#[test]
fn info_row_follows_its_fields() {
    let mut env = BatchEnv::new(env_config(random_family()), &[3]).unwrap();
    env.reset_all().unwrap();
    let (reward, info) = step_one(&mut env, [0.5, -0.25]);
    let mut at = 0;
    for (name, width) in info_fields() {
        let values = &info[at..at + width];
        match name.as_str() {
            "state" => assert_eq!(values, drift_core::sim::planar_state(&env.full_state(0).unwrap())),
            "target" => assert_eq!(values, env.target(0).unwrap().state),
            "torques" => assert_eq!(values, [2500.0, -1250.0]),
            "steering" => assert_eq!(values, [env.target(0).unwrap().steering], "held at the target's"),
            "pose" => assert_eq!(values, &env.full_state(0).unwrap()[5..8]),
            "is_success" | "termination" => assert_eq!(values, [0.0], "{name} after one step"),
            "path_errors" | "path_point" => assert!(values.iter().all(|&v| v == 0.0), "{name} off a course"),
            "reward_path" => assert_eq!(values, [0.0], "no path term off a course"),
            _ => assert!(name.starts_with("reward_") && (0.0..=1.0).contains(&values[0]), "{name}"),
        }
        at += width;
    }
    assert_eq!(at, INFO_WIDTH);
    let terms: f64 = REWARD_TERMS.iter().map(|t| field(&info, &format!("reward_{}", t.name))[0]).sum();
    assert_eq!(reward, terms);
}

/// Rendering shows the forces the configured model simulates: under the suspension model the
/// loads come from the springs, not from static load transfer.
#[test]
fn body_forces_are_those_of_the_configured_model() {
    let mut config = env_config(random_family());
    config.model = ModelKind::Suspension;
    let mut env = BatchEnv::new(config, &[5]).unwrap();
    env.reset_all().unwrap();
    for _ in 0..20 {
        step_one(&mut env, [0.0, 0.4]);
    }
    let state = env.full_state(0).unwrap();
    let plant = SuspensionModel { base: env.plant(0).unwrap().clone() };
    assert_eq!(env.body_forces(0).unwrap(), plant.body_forces(&state));
    let planar: [f64; BASE_STATES] = std::array::from_fn(|k| state[k]);
    let static_transfer = plant.base.body_forces(&planar);
    let differs = (0..2).any(|a| (0..2).any(|c| (static_transfer[a][c] - plant.body_forces(&state)[a][c]).abs() > 1.0));
    assert!(differs, "after 0.2 s of drive torque the suspension's loads are not the static ones");
}

/// The env's default rack (drift_env.envs.config).
const SERVO: SteeringServo = SteeringServo {
    max_angle: 50.0 * std::f64::consts::PI / 180.0,
    rate_limit: 100.0 * std::f64::consts::PI / 180.0,
    time_constant: 0.05,
};

fn steered(mut config: drift_core::env::EnvConfig) -> drift_core::env::EnvConfig {
    config.steering = Some(SERVO);
    config
}

/// Commanding the target's own steering angle with the steering as an action is the torque
/// mode: the command differs from the angle only by the float32 rounding of the action, so the
/// rack barely moves and the two runs agree to 1e-6, on every plant.
#[test]
fn steering_held_at_the_target_matches_the_torque_mode() {
    for kind in [ModelKind::Base, ModelKind::Suspension, ModelKind::FourWheel] {
        let config = EnvConfig { model: kind, ..env_config(random_family()) };
        steering_held_matches_the_torque_mode(config);
    }
}

fn steering_held_matches_the_torque_mode(config: EnvConfig) {
    let seeds = [11, 12, 13];
    let mut held = BatchEnv::new(config.clone(), &seeds).unwrap();
    let mut steering = BatchEnv::new(steered(config), &seeds).unwrap();
    held.reset_all().unwrap();
    steering.reset_all().unwrap();
    let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-6 * y.abs().max(1.0));
    for i in 0..seeds.len() {
        for k in 0..200 {
            // The target's angle, also after an episode has ended and the env reset itself.
            let command = (held.target(i).unwrap().steering / SERVO.max_angle) as f32;
            let torques = [0.3 * (k as f32 * 0.1).sin(), 0.2];
            let (r1, info1, obs1) = step_observed_at(&mut held, i, &torques);
            let (r2, info2, obs2) = step_observed_at(&mut steering, i, &[command, torques[0], torques[1]]);
            assert!(close(&[r2], &[r1]) && close(&info2, &info1), "env {i}, step {k}: {info2:?} vs {info1:?}");
            assert_eq!(obs2.len(), OBS_DIM + 1);
            let widen = |o: &[f32]| o.iter().map(|&v| f64::from(v)).collect::<Vec<_>>();
            assert!(close(&widen(&obs2[..OBS_DIM]), &widen(&obs1)), "env {i}, step {k}");
            assert!(obs2[OBS_DIM].abs() < 1e-6, "steering error stays zero");
        }
    }
}

/// Env `i` of a batch stepped with `action` (the others with zero torques and their own angle).
fn step_observed_at(env: &mut BatchEnv, i: usize, action: &[f32]) -> (f64, [f64; INFO_WIDTH], Vec<f32>) {
    let (n, dim) = (env.len(), action.len());
    let mut actions = vec![0f32; n * dim];
    for j in 0..n {
        if dim == 3 {
            actions[j * dim] = (env.target(j).unwrap().steering / SERVO.max_angle) as f32;
        }
    }
    actions[i * dim..(i + 1) * dim].copy_from_slice(action);
    step_batch(env, &actions, Autoreset::SameStep, i)
}

/// A full-lock command moves the wheels no faster than the rate limit, reaches the lock, and
/// the observation's steering error and the info's angle report it.
#[test]
fn the_rack_obeys_its_rate_limit() {
    let mut env = BatchEnv::new(steered(env_config(random_family())), &[4]).unwrap();
    env.reset_all().unwrap();
    let dt = env.config().control_dt;
    let target = env.target(0).unwrap().steering;
    let mut angle = target;
    for _ in 0..300 {
        let (_, info, obs) = step_observed(&mut env, &[1.0, 0.0, 0.1]);
        let now = field(&info, "steering")[0];
        assert!(now - angle <= SERVO.rate_limit * dt * (1.0 + 1e-9) && now >= angle, "{angle} -> {now}");
        assert!((f64::from(obs[OBS_DIM]) - (now - target) / 0.1).abs() < 1e-5);
        angle = now;
    }
    assert!((angle - SERVO.max_angle).abs() < 1e-6, "at full lock after 3 s: {angle}");
}

#[test]
fn steering_actions_keep_targets_within_the_lock() {
    let mut config = env_config(random_family());
    config.steering = Some(SteeringServo { max_angle: 0.1, ..SERVO });
    let mut env = BatchEnv::new(config, &(0..16).collect::<Vec<_>>()).unwrap();
    env.reset_all().unwrap();
    for i in 0..16 {
        assert!(env.target(i).unwrap().steering.abs() <= 0.1, "the random family keeps targets within the lock");
    }
}

/// One step's outputs as bits: observations (then final observations), rewards, flags
/// (terminated then truncated), info.
type StepBits = (Vec<u32>, Vec<u64>, Vec<bool>, Vec<u64>);

/// Every output buffer of `steps` autoresetting steps of `env` under uniform random actions.
fn random_run(env: &mut BatchEnv, steps: usize) -> Vec<StepBits> {
    let width = env.len() * env.config().action_dim();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    (0..steps)
        .map(|_| {
            let actions: Vec<f32> = (0..width).map(|_| rng.random_range(-1.0..1.0)).collect();
            let out = step_all(env, &actions, Autoreset::SameStep);
            let flags = out.terminated.into_iter().chain(out.truncated).collect();
            let obs = out.obs.iter().chain(&out.final_obs).map(|v| v.to_bits()).collect();
            (
                obs,
                out.reward.iter().map(|v| v.to_bits()).collect(),
                flags,
                out.info.iter().map(|v| v.to_bits()).collect(),
            )
        })
        .collect()
}

#[test]
fn the_simd_lanes_step_the_batch_exactly_as_the_scalar_integrator() {
    // Every plant different (friction, mass, torque response, wheel disturbances), noisy
    // observations, short episodes: terminations, truncations and resets mid-run.
    let config = drift_core::env::EnvConfig {
        friction_scale: (0.8, 1.1),
        mass_scale: (0.9, 1.1),
        torque_lag: (0.0, 0.03),
        observation_noise: [0.1, 0.01, 0.01, 0.5, 0.5],
        disturbance: Some(drift_core::env::config::Disturbance { force: 200.0, correlation_time: 0.2 }),
        episode_steps: 60,
        ..env_config(random_family())
    };
    let seeds: Vec<u64> = (0..300).collect();
    // Torque actions, the steering as an action too (the rack's state on the lanes), the
    // suspension model, and the four-wheel model with either action.
    let suspension = drift_core::env::EnvConfig { model: ModelKind::Suspension, ..config.clone() };
    let four_wheel = drift_core::env::EnvConfig { model: ModelKind::FourWheel, ..config.clone() };
    for config in [config.clone(), steered(config), suspension, four_wheel.clone(), steered(four_wheel)] {
        let mut runs = [true, false].map(|lanes| {
            let mut env = BatchEnv::new(config.clone(), &seeds).unwrap();
            env.reset_all().unwrap();
            // The lanes on all cores (chunks of the batch), the scalar path on one thread.
            env.set_lanes(lanes);
            env.set_threads(lanes);
            let outputs = random_run(&mut env, 150);
            (outputs, env.snapshot(), env.evaluations())
        });
        let (scalar, lanes) = (runs[1].clone(), std::mem::take(&mut runs[0].0));
        assert!(scalar.0.iter().any(|(_, _, flags, _)| flags.iter().any(|&f| f)), "some episode ended");
        assert!(lanes == scalar.0, "outputs differ ({:?}, steering {:?})", config.model, config.steering);
        assert_eq!(runs[0].1, scalar.1);
        assert_eq!(runs[0].2, scalar.2);
    }
}

/// Two-sample Kolmogorov–Smirnov statistic: the largest gap between the samples' empirical CDFs.
fn ks_statistic(mut a: Vec<f64>, mut b: Vec<f64>) -> f64 {
    a.sort_by(f64::total_cmp);
    b.sort_by(f64::total_cmp);
    let (mut i, mut j, mut gap) = (0, 0, 0.0f64);
    while i < a.len() && j < b.len() {
        let x = a[i].min(b[j]);
        while i < a.len() && a[i] <= x {
            i += 1;
        }
        while j < b.len() && b[j] <= x {
            j += 1;
        }
        gap = gap.max((i as f64 / a.len() as f64 - j as f64 / b.len() as f64).abs());
    }
    gap
}

/// Targets (R, V, β) of `n` resets of a batch of `config`.
fn reset_targets(config: &drift_core::env::EnvConfig, n: usize, first_seed: u64) -> Vec<[f64; 3]> {
    let seeds: Vec<u64> = (first_seed..first_seed + n as u64).collect();
    let mut env = BatchEnv::new(config.clone(), &seeds).unwrap();
    env.reset_all().unwrap();
    (0..n)
        .map(|i| {
            let t = env.target(i).unwrap();
            [t.radius, t.state[0], t.state[1]]
        })
        .collect()
}

#[test]
fn the_target_pool_is_a_sample_of_the_random_family() {
    let pooled = drift_core::env::EnvConfig { target_pool: 1024, ..env_config(random_family()) };
    // Resets of envs seeded differently draw from the pool: their targets are the pool's.
    let from_pool = reset_targets(&pooled, 600, 0);
    let again = reset_targets(&pooled, 600, 1000);
    let pool: std::collections::HashSet<[u64; 3]> =
        from_pool.iter().chain(&again).map(|t| t.map(f64::to_bits)).collect();
    assert!(pool.len() <= 1024 && pool.len() > 500, "{} distinct targets", pool.len());
    // The same seeds draw the same targets; the pool does not depend on the envs' seeds.
    assert_eq!(reset_targets(&pooled, 600, 0), from_pool);
    // Its distribution is the family's: each coordinate passes a two-sample KS test at the
    // 0.1 % level against targets solved at each reset.
    let solved = reset_targets(&env_config(random_family()), 1200, 0);
    let pooled_all: Vec<[f64; 3]> = from_pool.into_iter().chain(again).collect();
    let critical = 1.95 * ((1200.0 + 1200.0) / (1200.0 * 1200.0f64)).sqrt();
    for (k, name) in ["radius", "speed", "sideslip"].iter().enumerate() {
        let gap = ks_statistic(pooled_all.iter().map(|t| t[k]).collect(), solved.iter().map(|t| t[k]).collect());
        assert!(gap < critical, "{name}: KS statistic {gap:.3} >= {critical:.3}");
    }
}

#[test]
fn the_target_pool_applies_to_the_random_family_only_and_is_bounded() {
    let target = drift_core::env::FixedTarget {
        radius: 10.0,
        speed: 8.0,
        sideslip: -0.3,
        branch: None,
        start: [8.0, -0.3, 0.8],
    };
    let fixed = drift_core::env::EnvConfig { target_pool: 8, ..env_config(drift_core::env::Scenario::Fixed(target)) };
    let err = BatchEnv::new(fixed, &[0]).unwrap_err().to_string();
    assert!(err.contains("target_pool"), "{err}");
    let huge =
        drift_core::env::EnvConfig { target_pool: drift_core::env::MAX_TARGET_POOL + 1, ..env_config(random_family()) };
    let err = BatchEnv::new(huge, &[0]).unwrap_err().to_string();
    assert!(err.contains("target_pool") && err.contains("65536"), "{err}");
}
