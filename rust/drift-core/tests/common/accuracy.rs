//! The accuracy bound's harness (`tests/accuracy.rs`, `examples/tolerance.rs`): over 1 s at a
//! 10 ms control step, from starts the scenarios reach (V down to 2 m/s, |β| up to 60°) under
//! torques up to ±5 kN m, including wheel lock and wheel spin, the relative state error
//! against RK4 at 10 µs, for as long as an episode would run: up to the first row where the
//! reference has stalled (V < 1 m/s, the env's speed floor) or spun out (|β| ≥ 90°), that row
//! included. The 1/10-scale car runs the same starts and torques carried to its size.

use drift_core::model::SteeringServo;
use drift_core::paper::PAPER_CASES;
use drift_core::sim::{rollout, steered_rollout, ModelKind};
use drift_core::{Integrator, VehicleParams};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Control step, s.
pub const CONTROL_DT: f64 = 0.01;
/// Control steps per run (1 s).
pub const STEPS: usize = 100;
/// The bound on the relative state error.
pub const BOUND: f64 = 1e-5;

/// Speed below which an episode has stalled (the env's default speed floor), m/s.
pub const SPEED_FLOOR: f64 = 1.0;

/// A car, and the factors that carry the paper car's starts, torques and speed floor to its
/// size (docs/model.md §16: speeds by √(L D g), yaw rates by √(D g / L), torques by m g D r).
pub struct Car {
    /// Its parameters.
    pub params: VehicleParams,
    speed: f64,
    yaw_rate: f64,
    torque: f64,
}

impl Car {
    /// The paper's car.
    pub fn paper() -> Self {
        Self { params: VehicleParams::paper(), speed: 1.0, yaw_rate: 1.0, torque: 1.0 }
    }

    /// The 1/10-scale car, with its similarity factors.
    pub fn tenth_scale() -> Self {
        let (car, paper) = (VehicleParams::tenth_scale(), VehicleParams::paper());
        let length = car.wheelbase() / paper.wheelbase();
        let speed = (length * car.tire_d * car.gravity / (paper.tire_d * paper.gravity)).sqrt();
        let torque_scale = |p: &VehicleParams| p.mass * p.gravity * p.tire_d * p.wheel_radius_rear;
        Self { speed, yaw_rate: speed / length, torque: torque_scale(&car) / torque_scale(&paper), params: car }
    }
}

/// Rows of `reference` an episode would run through: up to and including the first one that
/// stalls (below `speed_floor`) or spins out.
fn episode_rows(reference: &[f64], columns: usize, speed_floor: f64) -> usize {
    reference
        .chunks(columns)
        .position(|row| row[0] < speed_floor || row[1].abs() >= std::f64::consts::FRAC_PI_2)
        .map_or(reference.len() / columns, |k| k + 1)
}

/// max over rows and columns of |x − x_ref| / max(|x_ref|, 1), β differences wrapped, over
/// the rows an episode would run through.
fn relative_error(a: &[f64], b: &[f64], columns: usize, speed_floor: f64) -> f64 {
    let rows = episode_rows(b, columns, speed_floor);
    a[..rows * columns]
        .iter()
        .zip(&b[..rows * columns])
        .enumerate()
        .map(|(i, (x, r))| {
            let mut d = x - r;
            if i % columns == 1 {
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
            }
            d.abs() / r.abs().max(1.0)
        })
        .fold(0.0, f64::max)
}

/// Torque sequences: constant corners of the ±5 kN m box, zero, and deterministic
/// pseudo-random sequences (four seeds, full and partial range) that switch every control step;
/// times `scale`.
fn torque_programs(scale: f64) -> Vec<Vec<[f64; 2]>> {
    let mut programs: Vec<Vec<[f64; 2]>> = Vec::new();
    let (full, front, rear) = (5000.0 * scale, 1500.0 * scale, 2500.0 * scale);
    for tf in [-full, 0.0, full] {
        for tr in [-full, 0.0, full] {
            programs.push(vec![[tf, tr]; STEPS]);
        }
    }
    for seed in 0..4 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut uniform = || rng.random_range(-1.0..1.0);
        programs.push((0..STEPS).map(|_| [full * uniform(), full * uniform()]).collect());
        programs.push((0..STEPS).map(|_| [front * uniform(), rear * uniform()]).collect());
    }
    programs
}

/// Starts: speeds 2–15 m/s, sideslips ±60°, yaw rates of 5–20 m circles, wheels rolling,
/// locked or spinning; speeds and yaw rates carried to `car`'s size.
fn starts(car: &Car) -> Vec<(f64, [f64; 5])> {
    let mut starts = Vec::new();
    let paper_starts = PAPER_CASES.map(|c| (c.speed, c.sideslip_deg, c.radius, c.table_ii.steering_deg));
    for (speed, beta_deg, radius, delta_deg) in paper_starts.into_iter().chain([
        (2.0, -60.0, 5.0, -30.0),
        (2.0, 0.0, 5.0, 10.0),
        (3.0, 45.0, 5.0, 20.0),
        (12.0, -30.0, 20.0, -15.0),
        (15.0, -5.0, 20.0, 2.0),
    ]) {
        let beta: f64 = f64::to_radians(beta_deg);
        let (speed, yaw_rate) = (speed * car.speed, speed / radius * car.yaw_rate);
        let rim = speed * beta.cos();
        for wheel_factor in [1.0, 0.0, 2.0] {
            let omega = rim * wheel_factor / car.params.wheel_radius_rear;
            starts.push((f64::to_radians(delta_deg), [speed, beta, yaw_rate, omega, omega]));
        }
    }
    starts
}

/// The worst relative error, and where, of each of `candidates` against the RK4 reference over
/// every start and every program `programs(start's steering)`, each run by `run` into rows of
/// `columns` values; the reference is integrated once for all candidates.
fn worst_over<P: std::fmt::Debug>(
    car: &Car,
    starts: &[(f64, [f64; 5])],
    programs: impl Fn(f64) -> Vec<Vec<P>>,
    columns: usize,
    run: impl Fn(f64, [f64; 5], &[P], &Integrator) -> Vec<f64>,
    candidates: &[Integrator],
) -> Vec<(f64, String)> {
    let reference = Integrator::fixed(1e-5);
    let mut worst = vec![(0.0, String::new()); candidates.len()];
    for &(steering, start) in starts {
        for program in programs(steering) {
            let want = run(steering, start, &program, &reference);
            for (candidate, worst) in candidates.iter().zip(&mut worst) {
                let got = run(steering, start, &program, candidate);
                let err = relative_error(&got, &want, columns, SPEED_FLOOR * car.speed);
                if err > worst.0 {
                    *worst = (err, format!("start {start:?}, steering {steering:.3}, program {:?}", &program[..2]));
                }
            }
        }
    }
    worst
}

/// [`worst_over`] for model `kind` of `car` under the torque programs.
pub fn worst_errors(kind: ModelKind, car: &Car, candidates: &[Integrator]) -> Vec<(f64, String)> {
    worst_errors_from(kind, car, &starts(car), candidates)
}

/// [`worst_errors`] from the given starts, (steering, (V, β, r, ω_F, ω_R)).
pub fn worst_errors_from(
    kind: ModelKind,
    car: &Car,
    starts: &[(f64, [f64; 5])],
    candidates: &[Integrator],
) -> Vec<(f64, String)> {
    worst_over(
        car,
        starts,
        |_| torque_programs(car.torque),
        kind.columns(),
        |steering, start, torques, i| rollout(&car.params, steering, start, torques, CONTROL_DT, kind, i).unwrap(),
        candidates,
    )
}

/// The env's default rack (drift_env.envs.config): 50 deg lock, lock to lock in one second.
pub const SERVO: SteeringServo = SteeringServo {
    max_angle: 50.0 * std::f64::consts::PI / 180.0,
    rate_limit: 100.0 * std::f64::consts::PI / 180.0,
    time_constant: 0.05,
};

/// The torque programs with a steering command beside each step's torques: held at the
/// start's angle, at either lock, and switching at random within the lock every step.
fn steered_programs(steering: f64) -> Vec<Vec<[f64; 3]>> {
    let mut programs = Vec::new();
    for (k, torques) in torque_programs(1.0).into_iter().enumerate() {
        let mut rng = ChaCha8Rng::seed_from_u64(100 + k as u64);
        let commands: Vec<f64> = match k % 4 {
            0 => vec![steering; STEPS],
            1 => vec![SERVO.max_angle; STEPS],
            2 => vec![-SERVO.max_angle; STEPS],
            _ => (0..STEPS).map(|_| rng.random_range(-SERVO.max_angle..SERVO.max_angle)).collect(),
        };
        programs.push(commands.iter().zip(&torques).map(|(&d, t)| [d, t[0], t[1]]).collect());
    }
    programs
}

/// [`worst_over`] for model `kind` of the paper's car with the steering as an input.
pub fn worst_steered_errors(kind: ModelKind, candidates: &[Integrator]) -> Vec<(f64, String)> {
    let car = Car::paper();
    worst_over(
        &car,
        &starts(&car),
        steered_programs,
        kind.columns() + 1,
        |steering, start, controls, i| {
            steered_rollout(&car.params, SERVO, steering, start, controls, CONTROL_DT, kind, i).unwrap()
        },
        candidates,
    )
}
