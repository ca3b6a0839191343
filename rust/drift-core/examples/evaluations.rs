//! How many model evaluations the integrator takes per 10 ms control step, by regime, and
//! what one costs:
//!
//!     cargo run --release -p drift-core --example evaluations

use drift_core::sim::{initial_state, planar_state, rolling_wheel_speeds};
use drift_core::{
    drifting_equilibrium, paper, BaseModel, Integrator, LqrWeights, SlidingModeController, VehicleParams,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DT: f64 = 0.01;

fn main() -> drift_core::Result<()> {
    let params = VehicleParams::paper();
    let case = paper::case("a").expect("the paper's case (a)");
    let eq = drifting_equilibrium(case.radius, case.speed, case.sideslip(), &params)?;
    let model = BaseModel::new(params.clone(), eq.steering)?;
    let integrator = Integrator::default();
    let [fv, fb, fr] = case.start_factors;
    let (v, beta, r) = (fv * eq.speed, fb * eq.sideslip, fr * eq.yaw_rate);
    let [wf, wr] = rolling_wheel_speeds(&params, eq.steering, v, beta, r)?;
    let paper_start = [v, beta, r, wf, wr];

    // Uniform random torques in ±5 kN m (the benchmark's kind of action) from the paper's start
    // of (a), 200 episodes of up to 1 s (the benchmark itself runs the random family).
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut uniform = || rng.random_range(-1.0..1.0);
    let (mut evaluations, mut steps) = (0, 0);
    let clock = std::time::Instant::now();
    for _ in 0..200 {
        let mut x: [f64; 8] = initial_state(paper_start);
        for _ in 0..100 {
            let s = planar_state(&x);
            if s[0] < 1.0 || s[1].abs() >= std::f64::consts::FRAC_PI_2 {
                break;
            }
            evaluations += integrator.advance(&model, &mut x, [5000.0 * uniform(), 5000.0 * uniform()], DT)?;
            steps += 1;
        }
    }
    let seconds = clock.elapsed().as_secs_f64();
    println!(
        "uniform random torques from the paper's start of (a), 1 s: {:.1} evaluations per step ({steps} steps), {:.0} ns per evaluation, {:.0} steps/s",
        evaluations as f64 / steps as f64,
        seconds / evaluations as f64 * 1e9,
        steps as f64 / seconds
    );

    let ctrl = SlidingModeController::new(&eq, &params, LqrWeights::default(), 1000.0, 5000.0)?;
    let mut x: [f64; 8] = initial_state(paper_start);
    let mut evaluations = 0;
    for _ in 0..500 {
        let u = ctrl.torques(planar_state(&x))?;
        evaluations += integrator.advance(&model, &mut x, u, DT)?;
    }
    println!(
        "sliding-mode control of (a) from the paper's start, 5 s: {:.1} evaluations per step",
        evaluations as f64 / 500.0
    );

    let mut x: [f64; 8] = initial_state(eq.state());
    let mut evaluations = 0;
    for _ in 0..100 {
        evaluations += integrator.advance(&model, &mut x, eq.torques(), DT)?;
    }
    println!("at equilibrium (a), its torques held, 1 s: {:.1} evaluations per step", evaluations as f64 / 100.0);
    Ok(())
}
