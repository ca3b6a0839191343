//! Steady drifting states (docs/model.md §6): every equilibrium of a triple (R, V, β).
//!
//! Constant speed V on a circle of radius R (counter-clockwise, so drifting has β < 0), yaw
//! rate r = V/R. The balance of forces fixes the rear lateral force and both loads; the rear
//! longitudinal slip solves a scalar root problem (several roots are possible, all kept); the
//! front friction demand μ_F has up to two slips (below and beyond the peak), and for each the
//! steering angle solves the front kinematic condition, again with possibly several roots.

use std::sync::OnceLock;

use nalgebra::{Complex, SVector};
use num_dual::{jacobian, DualSVec64};

use crate::control::{LqrWeights, SlipLqr};
use crate::error::{require_positive, DriftError, Result};
use crate::model::{BaseModel, FourWheelModel, Planar, PlanarModel};
use crate::params::VehicleParams;
use crate::roots::{grid_point, sampled_roots};
use crate::tire::{MagicFormula, SLIP_SPEED_FLOOR};

/// A drivetrain that can hold an equilibrium (from the signs of its torques; brakes on all wheels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Drivetrain {
    /// Front-wheel drive: needs T_R ≤ 0 (rear braking only).
    Fwd,
    /// Rear-wheel drive: needs T_F ≤ 0.
    Rwd,
    /// All-wheel drive: any torques.
    Awd,
}

impl Drivetrain {
    /// The drivetrains that can apply `torques` (T_F, T_R): FWD if T_R ≤ 0, RWD if T_F ≤ 0, AWD.
    pub fn holding(torques: [f64; 2]) -> Vec<Self> {
        let mut out = Vec::new();
        if torques[1] <= 0.0 {
            out.push(Self::Fwd);
        }
        if torques[0] <= 0.0 {
            out.push(Self::Rwd);
        }
        out.push(Self::Awd);
        out
    }

    /// "FWD", "RWD" or "AWD".
    pub fn name(self) -> &'static str {
        match self {
            Self::Fwd => "FWD",
            Self::Rwd => "RWD",
            Self::Awd => "AWD",
        }
    }
}

/// One steady state: the triple and everything that holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct Equilibrium {
    /// Turn radius R, m.
    pub radius: f64,
    /// Speed V, m/s.
    pub speed: f64,
    /// Sideslip β, rad.
    pub sideslip: f64,
    /// Yaw rate r = V/R, rad/s.
    pub yaw_rate: f64,
    /// Front steering angle δ, rad.
    pub steering: f64,
    /// Front longitudinal slip s_Fx.
    pub slip_front: f64,
    /// Rear longitudinal slip s_Rx.
    pub slip_rear: f64,
    /// Front lateral slip s_Fy.
    pub lateral_slip_front: f64,
    /// Rear lateral slip s_Ry.
    pub lateral_slip_rear: f64,
    /// Front tire force (f_Fx, f_Fy) in the wheel frame, N.
    pub force_front: [f64; 2],
    /// Rear tire force (f_Rx, f_Ry) in the wheel frame, N.
    pub force_rear: [f64; 2],
    /// Front normal load f_Fz, N.
    pub load_front: f64,
    /// Rear normal load f_Rz, N.
    pub load_rear: f64,
    /// Front wheel speed ω_F, rad/s.
    pub omega_front: f64,
    /// Rear wheel speed ω_R, rad/s.
    pub omega_rear: f64,
    /// Front wheel torque T_F, N m.
    pub torque_front: f64,
    /// Rear wheel torque T_R, N m.
    pub torque_rear: f64,
    /// Eigenvalues of the torque-driven 5-state model at constant torques, 1/s.
    pub eigenvalues: [Complex<f64>; 5],
    /// Eigenvalues of the 3-state slip-input model at constant slips, 1/s.
    pub slip_model_eigenvalues: [Complex<f64>; 3],
    /// Drivetrains that can hold it.
    pub drivetrains: Vec<Drivetrain>,
    /// The equations it is a steady state of. On the four-wheel model the slips, forces and
    /// loads are the axles' (docs/model.md §15): slips at the axle centre, forces and loads
    /// the sums of the axle's two tires.
    pub model: Planar,
}

impl Equilibrium {
    /// The state (V, β, r, ω_F, ω_R).
    pub fn state(&self) -> [f64; 5] {
        [self.speed, self.sideslip, self.yaw_rate, self.omega_front, self.omega_rear]
    }

    /// The torques (T_F, T_R) that hold it, N m.
    pub fn torques(&self) -> [f64; 2] {
        [self.torque_front, self.torque_rear]
    }

    /// The front tire's combined slip √(s_Fx² + s_Fy²) (the axle centre's on the four-wheel
    /// model).
    pub fn front_slip(&self) -> f64 {
        self.slip_front.hypot(self.lateral_slip_front)
    }

    /// The rear wheels' speed over their free-rolling speed, ω_R r_R / V_Rx = 1 / (1 + s_Rx)
    /// (the axle centre's on the four-wheel model): 1 rolling, 10 spinning ten times as fast.
    pub fn rear_spin(&self) -> f64 {
        1.0 / (1.0 + self.slip_rear)
    }

    /// Whether the equilibrium lies within a family's bounds: the front tire slips at most
    /// `max_front_slip` and the rear wheels spin at most `max_rear_spin` (no bound when `None`).
    pub fn within(&self, max_front_slip: Option<f64>, max_rear_spin: Option<f64>) -> bool {
        max_front_slip.is_none_or(|b| self.front_slip() <= b) && max_rear_spin.is_none_or(|b| self.rear_spin() <= b)
    }

    /// Whether the torque-driven model is open-loop stable here.
    pub fn is_stable(&self) -> bool {
        self.eigenvalues.iter().all(|e| e.re < 0.0)
    }
}

/// The drifting equilibrium of the triple (R, V, β): of its [`steady_states`] those with
/// T_R > 0, |δ| < 45°, open-loop unstable and LQR-designable (default weights), the one with
/// the smallest |δ|. The paper's cases (a) and (b) are such picks, and so are the targets of
/// the env's random family.
pub fn drifting_equilibrium(radius: f64, speed: f64, sideslip: f64, params: &VehicleParams) -> Result<Equilibrium> {
    drifting_equilibrium_of(Planar::Base, radius, speed, sideslip, params)
}

/// [`drifting_equilibrium`]'s rule applied to the steady states of `model`
/// ([`steady_states_of`]), its LQR designed on `model`'s own slip-input equations.
pub fn drifting_equilibrium_of(
    model: Planar,
    radius: f64,
    speed: f64,
    sideslip: f64,
    params: &VehicleParams,
) -> Result<Equilibrium> {
    let mut candidates: Vec<Equilibrium> = steady_states_of(model, radius, speed, sideslip, params)?
        .into_iter()
        .filter(|e| e.torque_rear > 0.0 && e.steering.abs() < 45f64.to_radians() && !e.is_stable())
        .filter(|e| SlipLqr::new(e, params, LqrWeights::default()).is_ok())
        .collect();
    candidates.sort_by(|a, b| a.steering.abs().total_cmp(&b.steering.abs()));
    candidates.into_iter().next().ok_or_else(|| DriftError::NoSteadyState {
        radius,
        speed,
        sideslip_deg: sideslip.to_degrees(),
        reason: "no drifting equilibrium (T_R > 0, |steering| < 45 deg, open-loop unstable, LQR-designable)".into(),
    })
}

/// Grid points of the scalar root scans (spacing 0.002 in ln(1 + s_Rx), 0.06° in δ).
const REAR_GRID: usize = 6000;
const STEERING_GRID: usize = 3000;
/// Scan range of ln(1 + s_Rx) = ln(V_Rx / (ω_R r_R)).
const REAR_LOG_RANGE: f64 = 6.0;

/// Every equilibrium of the triple (R = `radius` m, V = `speed` m/s, β = `sideslip` rad),
/// ordered by steering angle, then rear slip.
///
/// Errors: [`DriftError::InvalidArgument`] for R or V not positive or |β| ≥ π/2,
/// [`DriftError::InvalidParameter`] for bad parameters, [`DriftError::NoSteadyState`] naming
/// the condition that failed.
pub fn steady_states(radius: f64, speed: f64, sideslip: f64, params: &VehicleParams) -> Result<Vec<Equilibrium>> {
    require_positive("radius", radius)?;
    require_positive("speed", speed)?;
    if !(sideslip.is_finite() && sideslip.abs() < std::f64::consts::FRAC_PI_2) {
        return Err(DriftError::invalid_argument("sideslip", sideslip, "must be in (-pi/2, pi/2) rad"));
    }
    params.validate()?;
    let fail =
        |reason: String| DriftError::NoSteadyState { radius, speed, sideslip_deg: sideslip.to_degrees(), reason };
    let p = params;
    let [front_tire, rear_tire] = p.tires();
    let yaw_rate = speed / radius;
    let (sin_b, cos_b) = sideslip.sin_cos();

    // Net body force of steady circular motion, rear lateral force, loads.
    let accel_force = p.mass * speed * speed / radius;
    let (force_x, force_y) = (-accel_force * sin_b, accel_force * cos_b);
    let rear_fy = force_y * p.l_front / p.wheelbase();
    let rear_fz = (p.mass * p.gravity * p.l_front + p.cg_height * force_x) / p.wheelbase();
    let front_fz = p.mass * p.gravity - rear_fz;
    if rear_fz <= 0.0 || front_fz <= 0.0 {
        return Err(fail(format!(
            "load transfer leaves a non-positive normal load (front {front_fz:.1} N, rear {rear_fz:.1} N)"
        )));
    }

    // Rear axle: s_Ry = (1 + s_Rx) tan α_R, μ_Ry(s_Rx) = f_Ry / f_Rz, scanned in ln(1 + s_Rx).
    let rear_vx = speed * cos_b;
    let tan_alpha = (sin_b - p.l_rear / radius) / cos_b;
    let mu_ry = rear_fy / rear_fz;
    let rear_roots: Vec<f64> = rear_slip_roots(&rear_tire, tan_alpha, mu_ry)
        .into_iter()
        // ω_R r_R must exceed the slip floor ε for the slips to be the theoretical ones.
        .filter(|t| rear_vx / t.exp() > SLIP_SPEED_FLOOR)
        .collect();
    if rear_roots.is_empty() {
        return Err(fail(format!(
            "no rear longitudinal slip gives the rear lateral friction mu_Ry = {mu_ry:.4} \
             (D = {}, rear slip angle {:.2} deg)",
            rear_tire.d,
            tan_alpha.atan().to_degrees()
        )));
    }

    let mut found = Vec::new();
    let mut front_failures = Vec::new();
    let mut steering_grid = None;
    for t in rear_roots {
        let slip_rear = rear_slips(t.exp(), tan_alpha);
        let mu_rear = rear_tire.friction_from_slips(slip_rear[0], slip_rear[1]);
        let force_rear = [mu_rear[0] * rear_fz, mu_rear[1] * rear_fz];

        // Front axle: body-frame force from the balance, its friction demand μ_F.
        let (front_bx, front_by) = (force_x - force_rear[0], force_y - force_rear[1]);
        let front_force = front_bx.hypot(front_by);
        let mu_front = front_force / front_fz;
        let front_slip_magnitudes = front_slip_roots(&front_tire, mu_front);
        if front_slip_magnitudes.is_empty() {
            front_failures.push(format!("front axle needs mu_F = {mu_front:.4} > D = {}", front_tire.d));
            continue;
        }
        for s_front in front_slip_magnitudes {
            let scale = -s_front / front_force.max(f64::MIN_POSITIVE);
            let front_at = |(sd, cd): (f64, f64)| {
                let f = [front_bx * cd + front_by * sd, -front_bx * sd + front_by * cd];
                (f, [f[0] * scale, f[1] * scale])
            };
            // From sin and cos of δ and of β − δ.
            let residual_at = |(sd, cd): (f64, f64), (sbd, cbd): (f64, f64)| {
                let (_, s) = front_at((sd, cd));
                let vfx = speed * cbd + yaw_rate * p.l_front * sd;
                let vfy = speed * sbd + yaw_rate * p.l_front * cd;
                s[1] * vfx - (1.0 + s[0]) * vfy
            };
            let grid = steering_grid.get_or_insert_with(|| SteeringGrid::new(sideslip));
            for delta in grid.roots(residual_at) {
                let (force_front, slip_front) = front_at(delta.sin_cos());
                let vfx = speed * (sideslip - delta).cos() + yaw_rate * p.l_front * delta.sin();
                let rim_front = vfx / (1.0 + slip_front[0]);
                if 1.0 + slip_front[0] <= 0.0 || vfx <= 0.0 || rim_front <= SLIP_SPEED_FLOOR {
                    continue;
                }
                let omega = [rim_front / p.wheel_radius_front, rear_vx / (1.0 + slip_rear[0]) / p.wheel_radius_rear];
                let torques = [force_front[0] * p.wheel_radius_front, force_rear[0] * p.wheel_radius_rear];
                let model = BaseModel::new(p.clone(), delta)?;
                let state = [speed, sideslip, yaw_rate, omega[0], omega[1]];
                found.push(Equilibrium {
                    radius,
                    speed,
                    sideslip,
                    yaw_rate,
                    steering: delta,
                    slip_front: slip_front[0],
                    slip_rear: slip_rear[0],
                    lateral_slip_front: slip_front[1],
                    lateral_slip_rear: slip_rear[1],
                    force_front,
                    force_rear,
                    load_front: front_fz,
                    load_rear: rear_fz,
                    omega_front: omega[0],
                    omega_rear: omega[1],
                    torque_front: torques[0],
                    torque_rear: torques[1],
                    eigenvalues: torque_model_eigenvalues(&PlanarModel::Base(model.clone()), state, torques),
                    slip_model_eigenvalues: slip_model_eigenvalues(
                        &PlanarModel::Base(model),
                        [speed, sideslip, yaw_rate],
                        [slip_front[0], slip_rear[0]],
                    ),
                    drivetrains: Drivetrain::holding(torques),
                    model: Planar::Base,
                });
            }
        }
    }
    if found.is_empty() {
        let reason = if front_failures.is_empty() {
            "no steering angle in (-90, 90) deg satisfies the front kinematic condition with \
             a forward-rolling front wheel"
                .to_owned()
        } else {
            front_failures.join("; ")
        };
        return Err(fail(reason));
    }
    found.sort_by(|a, b| a.steering.total_cmp(&b.steering).then(a.slip_rear.total_cmp(&b.slip_rear)));
    Ok(found)
}

/// Every steady state of `model`'s equations for the triple: [`steady_states`] on the single
/// track, [`four_wheel_steady_states`] on the four-wheel model.
pub fn steady_states_of(
    model: Planar,
    radius: f64,
    speed: f64,
    sideslip: f64,
    params: &VehicleParams,
) -> Result<Vec<Equilibrium>> {
    match model {
        Planar::Base => steady_states(radius, speed, sideslip, params),
        Planar::FourWheel => four_wheel_steady_states(radius, speed, sideslip, params),
    }
}

/// The steady states of the four-wheel model (docs/model.md §15) for the triple (R, V, β):
/// at r = V / R, the steering δ and wheel speeds (ω_F, ω_R) where its chassis rates vanish,
/// with the torques that hold the wheels. Each is found by continuation from one of the single
/// track's [`steady_states`]: the rates (1 − λ) f_single + λ f_four, solved by Newton's method
/// as λ runs from 0 to 1. A branch the continuation loses (a fold in λ) is left out; branches
/// that meet are kept once. Ordered by steering angle, then rear slip.
///
/// Errors: those of [`steady_states`], and [`DriftError::NoSteadyState`] when no single-track
/// steady state continues to the four-wheel model.
pub fn four_wheel_steady_states(
    radius: f64,
    speed: f64,
    sideslip: f64,
    params: &VehicleParams,
) -> Result<Vec<Equilibrium>> {
    let single = steady_states(radius, speed, sideslip, params)?;
    let mut found: Vec<Equilibrium> = Vec::new();
    for eq in &single {
        let Some(solution) = continue_to_four_wheel(eq, params) else { continue };
        let same = |e: &Equilibrium| {
            (e.steering - solution[0]).abs() < 1e-7
                && (e.omega_front - solution[1]).abs() < 1e-6 * solution[1].abs().max(1.0)
                && (e.omega_rear - solution[2]).abs() < 1e-6 * solution[2].abs().max(1.0)
        };
        if !found.iter().any(same) {
            found.push(four_wheel_equilibrium(eq, solution, params)?);
        }
    }
    if found.is_empty() {
        return Err(DriftError::NoSteadyState {
            radius,
            speed,
            sideslip_deg: sideslip.to_degrees(),
            reason: format!(
                "none of the single track's {} steady states continues to the four-wheel model",
                single.len()
            ),
        });
    }
    found.sort_by(|a, b| a.steering.total_cmp(&b.steering).then(a.slip_rear.total_cmp(&b.slip_rear)));
    Ok(found)
}

/// Newton iterations per continuation step, and the smallest step in λ before giving up.
const CONTINUATION_ITERATIONS: usize = 12;
const CONTINUATION_MIN_STEP: f64 = 1.0 / 1024.0;

/// (δ, ω_F, ω_R) of the four-wheel steady state that continues from the single track's `eq`.
fn continue_to_four_wheel(eq: &Equilibrium, params: &VehicleParams) -> Option<[f64; 3]> {
    let base = BaseModel::new(params.clone(), eq.steering).ok()?;
    let (sin_b, cos_b) = eq.sideslip.sin_cos();
    let (vx, vy, r) = (eq.speed * cos_b, eq.speed * sin_b, eq.yaw_rate);
    // Chassis rates in units of the friction-limited accelerations D g and D g / L.
    let accel = params.tire_d * params.gravity;
    let scale = [1.0 / accel, 1.0 / accel, params.wheelbase() / accel];
    let rim_floor = [SLIP_SPEED_FLOOR / params.wheel_radius_front, SLIP_SPEED_FLOOR / params.wheel_radius_rear];
    let residual = |u: [f64; 3], lambda: f64| -> Option<[f64; 3]> {
        if !(u[0].abs() < STEERING_LIMIT && u[1] > rim_floor[0] && u[2] > rim_floor[1]) {
            return None; // left the region where the slips are the theoretical ones
        }
        let at = base.at_steering(u[0]);
        let state = [vx, vy, r, u[1], u[2]];
        let single = at.rates(state, [0.0, 0.0]);
        let four = FourWheelModel { base: at }.planar_rates(state, [0.0, 0.0]);
        Some(std::array::from_fn(|k| ((1.0 - lambda) * single[k] + lambda * four[k]) * scale[k]))
    };
    let newton = |mut u: [f64; 3], lambda: f64| -> Option<[f64; 3]> {
        for _ in 0..CONTINUATION_ITERATIONS {
            let f = residual(u, lambda)?;
            if f.iter().all(|v| v.abs() < 1e-12) {
                return Some(u);
            }
            let mut jacobian = nalgebra::SMatrix::<f64, 3, 3>::zeros();
            for k in 0..3 {
                let h = 1e-7 * u[k].abs().max(1.0);
                let (mut up, mut down) = (u, u);
                up[k] += h;
                down[k] -= h;
                let (fu, fd) = (residual(up, lambda)?, residual(down, lambda)?);
                for row in 0..3 {
                    jacobian[(row, k)] = (fu[row] - fd[row]) / (2.0 * h);
                }
            }
            let step = jacobian.lu().solve(&SVector::from(f))?;
            u = std::array::from_fn(|k| u[k] - step[k]);
        }
        let f = residual(u, lambda)?;
        f.iter().all(|v| v.abs() < 1e-10).then_some(u)
    };
    let (mut u, mut lambda, mut step) = ([eq.steering, eq.omega_front, eq.omega_rear], 0.0_f64, 0.25_f64);
    while lambda < 1.0 {
        let next = (lambda + step).min(1.0);
        match newton(u, next) {
            Some(solved) => {
                (u, lambda) = (solved, next);
                step = (2.0 * step).min(0.5);
            }
            None if step > CONTINUATION_MIN_STEP => step *= 0.5,
            None => return None,
        }
    }
    Some(u)
}

/// The four-wheel steady state at `u` = (δ, ω_F, ω_R) for the triple of `single`.
fn four_wheel_equilibrium(single: &Equilibrium, u: [f64; 3], params: &VehicleParams) -> Result<Equilibrium> {
    let [steering, omega_front, omega_rear] = u;
    let model = FourWheelModel { base: BaseModel::new(params.clone(), steering)? };
    let (speed, sideslip, yaw_rate) = (single.speed, single.sideslip, single.yaw_rate);
    let (sin_b, cos_b) = sideslip.sin_cos();
    let (vx, vy) = (speed * cos_b, speed * sin_b);
    let (body, drive) = model.forces(vx, vy, yaw_rate, [omega_front, omega_rear]);
    let loads = model.wheel_loads(&crate::sim::initial_state([speed, sideslip, yaw_rate, omega_front, omega_rear]));
    let p = params;
    let torques = [(drive[0] + drive[1]) * p.wheel_radius_front, (drive[2] + drive[3]) * p.wheel_radius_rear];
    let axle = model.base.axle_velocities(vx, vy, yaw_rate);
    let rims = [omega_front * p.wheel_radius_front, omega_rear * p.wheel_radius_rear];
    let (sin_d, cos_d) = steering.sin_cos();
    let (front_x, front_y) = (body[0][0] + body[1][0], body[0][1] + body[1][1]);
    let state = [speed, sideslip, yaw_rate, omega_front, omega_rear];
    let slips = [axle.front[0] / rims[0] - 1.0, axle.rear[0] / rims[1] - 1.0];
    let planar = PlanarModel::FourWheel(model);
    Ok(Equilibrium {
        steering,
        slip_front: slips[0],
        slip_rear: slips[1],
        lateral_slip_front: axle.front[1] / rims[0],
        lateral_slip_rear: axle.rear[1] / rims[1],
        force_front: [front_x * cos_d + front_y * sin_d, front_y * cos_d - front_x * sin_d],
        force_rear: [body[2][0] + body[3][0], body[2][1] + body[3][1]],
        load_front: loads[0] + loads[1],
        load_rear: loads[2] + loads[3],
        omega_front,
        omega_rear,
        torque_front: torques[0],
        torque_rear: torques[1],
        eigenvalues: torque_model_eigenvalues(&planar, state, torques),
        slip_model_eigenvalues: slip_model_eigenvalues(&planar, [speed, sideslip, yaw_rate], slips),
        drivetrains: Drivetrain::holding(torques),
        model: Planar::FourWheel,
        ..single.clone()
    })
}

/// The steering scan's range: (−90°, 90°) with the ends, where the front wheel's velocity is
/// lateral, left out.
const STEERING_LIMIT: f64 = std::f64::consts::FRAC_PI_2 * (1.0 - 1e-9);

/// The rear slips (s_Rx, s_Ry) at `ratio` = e^t = 1 + s_Rx: s_Ry = (1 + s_Rx) tan α_R.
fn rear_slips(ratio: f64, tan_alpha: f64) -> [f64; 2] {
    [ratio - 1.0, ratio * tan_alpha]
}

/// e^t at the points t of the rear scan's grid, the same for every triple.
fn rear_grid_ratios() -> &'static [f64] {
    static RATIOS: OnceLock<Box<[f64]>> = OnceLock::new();
    RATIOS.get_or_init(|| {
        (0..=REAR_GRID).map(|i| grid_point(-REAR_LOG_RANGE, REAR_LOG_RANGE, REAR_GRID, i).exp()).collect()
    })
}

/// The roots t = ln(1 + s_Rx) of the rear lateral friction μ_Ry(s_Rx, (1 + s_Rx) tan α_R) =
/// `mu_ry`. The scan evaluates the tire on SIMD lanes ([`crate::lanes::mu_over_slip_all`], the
/// scalar values bit for bit), so the roots are those of a scan with the scalar tire (tested).
fn rear_slip_roots(rear_tire: &MagicFormula, tan_alpha: f64, mu_ry: f64) -> Vec<f64> {
    let ratios = rear_grid_ratios();
    let slips_sq: Vec<f64> = ratios
        .iter()
        .map(|&ratio| {
            let [sx, sy] = rear_slips(ratio, tan_alpha);
            sx * sx + sy * sy
        })
        .collect();
    // friction_from_slips(s_x, s_y)[1] − μ_Ry from μ(s)/s, as the bisection computes it.
    let mut samples = crate::lanes::mu_over_slip_all(rear_tire, &slips_sq);
    for (g, &ratio) in samples.iter_mut().zip(ratios) {
        *g = -rear_slips(ratio, tan_alpha)[1] * *g - mu_ry;
    }
    let residual = |t: f64| {
        let [sx, sy] = rear_slips(t.exp(), tan_alpha);
        rear_tire.friction_from_slips(sx, sy)[1] - mu_ry
    };
    sampled_roots(&samples, residual, -REAR_LOG_RANGE, REAR_LOG_RANGE)
}

/// sin and cos of δ and of β − δ at the points δ of the steering scan's grid: computed once
/// per triple for all its front-slip candidates (libm's sin and cos dominate the scan).
struct SteeringGrid {
    sideslip: f64,
    delta: &'static [(f64, f64)],
    relative: Vec<(f64, f64)>,
}

impl SteeringGrid {
    fn new(sideslip: f64) -> Self {
        static DELTA: OnceLock<Box<[(f64, f64)]>> = OnceLock::new();
        let points = || (0..=STEERING_GRID).map(|i| grid_point(-STEERING_LIMIT, STEERING_LIMIT, STEERING_GRID, i));
        let delta = DELTA.get_or_init(|| points().map(f64::sin_cos).collect());
        Self { sideslip, delta, relative: points().map(|d| (sideslip - d).sin_cos()).collect() }
    }

    /// The roots δ of `residual_at`((sin δ, cos δ), (sin(β − δ), cos(β − δ))) on the scan's
    /// range: those of a scan of the residual itself (tested), with the scan's values from the
    /// tables.
    fn roots(&self, residual_at: impl Fn((f64, f64), (f64, f64)) -> f64) -> Vec<f64> {
        let samples: Vec<f64> = self.delta.iter().zip(&self.relative).map(|(&d, &rd)| residual_at(d, rd)).collect();
        let residual = |delta: f64| residual_at(delta.sin_cos(), (self.sideslip - delta).sin_cos());
        sampled_roots(&samples, residual, -STEERING_LIMIT, STEERING_LIMIT)
    }
}

/// Slip magnitudes s with μ(s) = `mu` (D sin(C atan(B s)) = μ): below and beyond the peak.
fn front_slip_roots(tire: &crate::tire::MagicFormula, mu: f64) -> Vec<f64> {
    let q = mu / tire.d;
    if !(0.0..=1.0).contains(&q) {
        return Vec::new();
    }
    let angle = q.asin();
    let mut roots = vec![(angle / tire.c).tan() / tire.b];
    let beyond = (std::f64::consts::PI - angle) / tire.c;
    if beyond < std::f64::consts::FRAC_PI_2 && q < 1.0 {
        roots.push(beyond.tan() / tire.b);
    }
    roots
}

/// Exact Jacobian (dual numbers) of the torque model in (V, β, r, ω_F, ω_R), and its eigenvalues.
pub fn torque_model_jacobian(model: &PlanarModel, state: [f64; 5], torques: [f64; 2]) -> nalgebra::SMatrix<f64, 5, 5> {
    let (_, jac) = jacobian(
        |x: SVector<DualSVec64<5>, 5>| {
            let u = torques.map(DualSVec64::<5>::from);
            SVector::from(model.rates_polar([x[0], x[1], x[2], x[3], x[4]], u))
        },
        &SVector::from(state),
    );
    jac
}

fn torque_model_eigenvalues(model: &PlanarModel, state: [f64; 5], torques: [f64; 2]) -> [Complex<f64>; 5] {
    sorted(torque_model_jacobian(model, state, torques).complex_eigenvalues().into())
}

/// Exact Jacobians (A, B) of the slip-input model at (V, β, r) and slips (s_Fx, s_Rx).
pub fn slip_model_jacobians(
    model: &PlanarModel,
    state: [f64; 3],
    slips: [f64; 2],
) -> (nalgebra::SMatrix<f64, 3, 3>, nalgebra::SMatrix<f64, 3, 2>) {
    let (_, a) = jacobian(
        |x: SVector<DualSVec64<3>, 3>| {
            SVector::from(model.slip_model_rates([x[0], x[1], x[2]], slips.map(DualSVec64::<3>::from)))
        },
        &SVector::from(state),
    );
    let (_, b) = jacobian(
        |u: SVector<DualSVec64<2>, 2>| {
            SVector::from(model.slip_model_rates(state.map(DualSVec64::<2>::from), [u[0], u[1]]))
        },
        &SVector::from(slips),
    );
    (a, b)
}

fn slip_model_eigenvalues(model: &PlanarModel, state: [f64; 3], slips: [f64; 2]) -> [Complex<f64>; 3] {
    sorted(slip_model_jacobians(model, state, slips).0.complex_eigenvalues().into())
}

/// Eigenvalues by descending real part, then imaginary part.
fn sorted<const N: usize>(mut e: [Complex<f64>; N]) -> [Complex<f64>; N] {
    e.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::roots::all_roots;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn rear_scan_on_lanes_finds_the_scalar_scans_roots_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut found = 0;
        for params in [VehicleParams::paper(), VehicleParams::tenth_scale()] {
            let tire = params.tires()[1];
            for _ in 0..200 {
                let (tan_alpha, mu_ry) = (rng.random_range(-3.0..0.5), rng.random_range(-0.2..1.2) * tire.d);
                let scalar = |t: f64| {
                    let ratio = t.exp();
                    tire.friction_from_slips(ratio - 1.0, ratio * tan_alpha)[1] - mu_ry
                };
                let want = all_roots(scalar, -REAR_LOG_RANGE, REAR_LOG_RANGE, REAR_GRID);
                assert_eq!(rear_slip_roots(&tire, tan_alpha, mu_ry), want, "tan α {tan_alpha}, μ_Ry {mu_ry}");
                found += want.len();
            }
        }
        assert!(found > 100, "only {found} roots: the cases test too little");
    }

    #[test]
    fn steering_scan_from_tables_finds_the_direct_scans_roots_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let mut found = 0;
        for _ in 0..50 {
            let sideslip = rng.random_range(-1.5..1.5);
            let [a, b, c, d, e]: [f64; 5] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
            // Any residual of the four values tests the tables; this one has several roots.
            let residual_at =
                |(sd, cd): (f64, f64), (sbd, cbd): (f64, f64)| a * sd + b * cd * cbd + c * sbd + d * sd * sbd + e * 0.1;
            let direct = |delta: f64| residual_at(delta.sin_cos(), (sideslip - delta).sin_cos());
            let want = all_roots(direct, -STEERING_LIMIT, STEERING_LIMIT, STEERING_GRID);
            assert_eq!(SteeringGrid::new(sideslip).roots(residual_at), want, "β {sideslip}");
            found += want.len();
        }
        assert!(found > 50, "only {found} roots: the cases test too little");
    }
}
