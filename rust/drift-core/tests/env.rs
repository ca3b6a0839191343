//! The batched task: targets, seeding, the output layout and the forces each model reports.

mod common;

use common::{env_config, random_family};
use drift_core::env::{info_fields, Autoreset, BatchEnv, StepBuffers, INFO_WIDTH, OBSERVATION, OBS_DIM, REWARD_TERMS};
use drift_core::model::{Dynamics, SuspensionModel, BASE_STATES};
use drift_core::sim::ModelKind;

/// One step of a batch of one without autoreset: (reward, info row).
fn step_one(env: &mut BatchEnv, action: [f32; 2]) -> (f64, [f64; INFO_WIDTH]) {
    let (mut obs, mut final_obs) = ([0f32; OBS_DIM], [0f32; OBS_DIM]);
    let (mut reward, mut terminated, mut truncated, mut info) = ([0.0], [false], [false], [0.0; INFO_WIDTH]);
    let buffers = StepBuffers {
        obs: &mut obs,
        reward: &mut reward,
        terminated: &mut terminated,
        truncated: &mut truncated,
        final_obs: &mut final_obs,
        info: &mut info,
    };
    env.step(&action, buffers, Autoreset::Disabled).unwrap();
    (reward[0], info)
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
            "pose" => assert_eq!(values, &env.full_state(0).unwrap()[5..8]),
            "is_success" | "termination" => assert_eq!(values, [0.0], "{name} after one step"),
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
