#![allow(missing_docs)]
use drift_core::env::{BatchEnv, EnvConfig, RandomFamily, RewardWeights, Scenario, StartNoise};
use drift_core::sim::ModelKind;
use drift_core::VehicleParams;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
fn config() -> EnvConfig {
    EnvConfig {
        params: VehicleParams::paper(),
        scenario: Scenario::Random(RandomFamily::default()),
        model: ModelKind::Base,
        control_dt: 0.01,
        episode_steps: 500,
        torque_limit: 5000.0,
        start_noise: StartNoise { speed: 0.5, sideslip: 5f64.to_radians(), yaw_rate: 0.1 },
        start_factors: None,
        friction_scale: (1.0, 1.0),
        mass_scale: (1.0, 1.0),
        reward: RewardWeights::default(),
        speed_floor: 1.0,
    }
}
fn main() {
    for n in [1usize, 2, 4, 8, 16, 32, 64] {
        let mut res = vec![];
        for threads in [false, true] {
            let seeds: Vec<u64> = (0..n as u64).collect();
            let mut env = BatchEnv::new(config(), &seeds).unwrap();
            env.set_threads(threads);
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let actions: Vec<f32> = (0..2 * n * 100).map(|_| rng.random_range(-1.0..1.0)).collect();
            let steps = 40000 / n;
            let t = std::time::Instant::now();
            for k in 0..steps { let row = k % 100; env.bench(&actions[row * 2 * n..(row + 1) * 2 * n]).unwrap(); }
            res.push((steps * n) as f64 / t.elapsed().as_secs_f64());
        }
        println!("n {n}: one thread {:.0}, threads {:.0}, ratio {:.2}", res[0], res[1], res[1] / res[0]);
    }
}
