//! The integrator's settings against the accuracy bound (docs/model.md §12): for each
//! candidate tolerance, with the pose in the error control or by quadrature, the worst relative
//! state error against RK4 at 10 µs on the accuracy test's cases (every model, both cars), on
//! the random-torque workload (starts from the random family's resets, uniform random torques
//! in ±5 kN m switching every step), and the model evaluations per step of the benchmark's
//! workload.
//!
//!     cargo run --release -p drift-core --example tolerance

#[path = "../tests/common/mod.rs"]
mod common;
#[path = "../tests/common/accuracy.rs"]
mod harness;

use drift_core::env::BatchEnv;
use drift_core::integrate::PoseMethod;
use drift_core::sim::{planar_state, ModelKind};
use drift_core::Integrator;
use harness::{worst_errors, worst_errors_from, worst_steered_errors, Car, BOUND};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Starts of the random family: the first states of `count` resets.
fn random_family_starts(count: usize) -> Vec<(f64, [f64; 5])> {
    let seeds: Vec<u64> = (0..count as u64).collect();
    let mut env = BatchEnv::new(common::env_config(common::random_family()), &seeds).expect("valid config");
    env.reset_all().expect("the random family has targets");
    (0..count)
        .map(|i| {
            let x = env.full_state(i).expect("in range");
            (env.steering(i).expect("in range"), planar_state(&x))
        })
        .collect()
}

/// Model evaluations per env step of the benchmark's workload (N = 256, 100 steps of uniform
/// random actions, resets included) under `integrator`.
fn evaluations_per_step(integrator: Integrator) -> f64 {
    let n = 256;
    let seeds: Vec<u64> = (0..n as u64).collect();
    let mut env = BatchEnv::new(common::env_config(common::random_family()), &seeds).expect("valid config");
    env.reset_all().expect("the random family has targets");
    env.set_integrator(integrator);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let actions: Vec<f32> = (0..2 * n * 100).map(|_| rng.random_range(-1.0..1.0)).collect();
    env.bench(&actions).expect("finite actions");
    env.evaluations() as f64 / (100 * n) as f64
}

fn main() {
    let tolerances = [1e-9, 2e-9, 3e-9, 5e-9];
    let mut candidates = Vec::new();
    for pose in [PoseMethod::Stages, PoseMethod::Quadrature] {
        for tolerance in tolerances {
            candidates.push(Integrator::Adaptive { tolerance, first_step: 1e-3, pose });
        }
    }
    let (paper, tenth) = (Car::paper(), Car::tenth_scale());
    let random = random_family_starts(64);
    let columns: Vec<(&str, Vec<(f64, String)>)> = vec![
        ("base", worst_errors(ModelKind::Base, &paper, &candidates)),
        ("suspension", worst_errors(ModelKind::Suspension, &paper, &candidates)),
        ("four-wheel", worst_errors(ModelKind::FourWheel, &paper, &candidates)),
        ("steered base", worst_steered_errors(ModelKind::Base, &candidates)),
        ("steered four-wheel", worst_steered_errors(ModelKind::FourWheel, &candidates)),
        ("1/10 base", worst_errors(ModelKind::Base, &tenth, &candidates)),
        ("1/10 suspension", worst_errors(ModelKind::Suspension, &tenth, &candidates)),
        ("1/10 four-wheel", worst_errors(ModelKind::FourWheel, &tenth, &candidates)),
        ("random family", worst_errors_from(ModelKind::Base, &paper, &random, &candidates)),
    ];
    print!("{:>10} {:>10}", "pose", "tolerance");
    for (name, _) in &columns {
        print!(" {name:>18}");
    }
    println!(" {:>18}", "evaluations/step");
    for (k, candidate) in candidates.iter().enumerate() {
        let Integrator::Adaptive { tolerance, pose, .. } = *candidate else { unreachable!() };
        print!("{:>10} {tolerance:>10.0e}", format!("{pose:?}"));
        let mut worst: f64 = 0.0;
        for (_, errors) in &columns {
            print!(" {:>18.2e}", errors[k].0);
            worst = worst.max(errors[k].0);
        }
        println!(
            " {:>18.1}   (worst {worst:.2e}, bound / worst {:.2})",
            evaluations_per_step(*candidate),
            BOUND / worst
        );
    }
}
