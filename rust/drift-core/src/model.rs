//! Equations of motion (docs/model.md §2, §4, §5, §7): the torque-driven base model, its slip-input
//! reduction, and the suspension (heave/pitch) model.
//!
//! Internally the chassis velocity is integrated as (V_x, V_y) to avoid the 1/V of β̇
//! (docs/model.md §2, choice); [`BaseModel::rates_polar`] gives the (V, β) form.

use crate::error::{DriftError, Result};
use crate::params::VehicleParams;
use crate::tire::MagicFormula;
use crate::{Real, Scalar};

/// A fixed front steering angle δ with its sine and cosine, rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steering {
    /// δ, rad, in (−π/2, π/2).
    pub angle: f64,
    /// sin δ.
    pub sin: f64,
    /// cos δ.
    pub cos: f64,
}

impl Steering {
    /// Steering angle `angle` (rad), which must lie in (−π/2, π/2).
    pub fn new(angle: f64) -> Result<Self> {
        if !(angle.is_finite() && angle.abs() < std::f64::consts::FRAC_PI_2) {
            return Err(DriftError::invalid_argument("steering", angle, "must be in (-pi/2, pi/2) rad"));
        }
        let (sin, cos) = angle.sin_cos();
        Ok(Self { angle, sin, cos })
    }
}

/// Contact-point velocities of both axles, each in its own wheel frame (docs/model.md §2):
/// `[[V_Fx, V_Fy], [V_Rx, V_Ry]]`, from the body-frame velocity (V_x, V_y) and yaw rate r.
#[derive(Debug, Clone, Copy)]
pub struct AxleVelocities<T> {
    /// Front (V_Fx, V_Fy), m/s.
    pub front: [T; 2],
    /// Rear (V_Rx, V_Ry), m/s.
    pub rear: [T; 2],
}

/// The torque-driven single-track model at a fixed steering angle, with static longitudinal
/// load transfer. State (V_x, V_y, r, ω_F, ω_R), inputs (T_F, T_R).
#[derive(Debug, Clone, PartialEq)]
pub struct BaseModel {
    /// Vehicle parameters (validated).
    pub params: VehicleParams,
    /// Fixed steering angle.
    pub steering: Steering,
    /// The tires `[front, rear]`, from the parameters.
    pub tires: [MagicFormula; 2],
    /// External forces on the body at the front and rear axle, body frame (x, y), N: zero but
    /// for the env's wheel disturbances (docs/model.md §10).
    pub external: [[f64; 2]; 2],
}

impl BaseModel {
    /// The model of `params` (validated here) at steering angle `steering` (rad).
    pub fn new(params: VehicleParams, steering: f64) -> Result<Self> {
        params.validate()?;
        let tires = params.tires();
        Ok(Self { params, steering: Steering::new(steering)?, tires, external: [[0.0; 2]; 2] })
    }

    /// The constants its equations read, as `T` (a number, a dual number, SIMD lanes).
    #[inline(always)]
    pub fn single_track<T: Scalar>(&self) -> SingleTrack<T> {
        let p = &self.params;
        let [[ext_fx, ext_fy], [ext_rx, ext_ry]] = self.external;
        SingleTrack {
            sin: T::splat(self.steering.sin),
            cos: T::splat(self.steering.cos),
            l_front: T::splat(p.l_front),
            l_rear: T::splat(p.l_rear),
            mass: T::splat(p.mass),
            yaw_inertia: T::splat(p.yaw_inertia),
            cg_height: T::splat(p.cg_height),
            wheelbase: T::splat(p.wheelbase()),
            weight: T::splat(p.mass * p.gravity),
            radius: [T::splat(p.wheel_radius_front), T::splat(p.wheel_radius_rear)],
            wheel_inertia: [T::splat(p.wheel_inertia_front), T::splat(p.wheel_inertia_rear)],
            external: [ext_fx, ext_fy, ext_rx, ext_ry].map(T::splat),
            tires: [self.tires[0].lift(), self.tires[1].lift()],
        }
    }

    /// Axle contact velocities ([`SingleTrack::axle_velocities`]).
    pub fn axle_velocities<T: Real>(&self, vx: T, vy: T, r: T) -> AxleVelocities<T> {
        self.single_track().axle_velocities(vx, vy, r)
    }

    /// Normal loads with static longitudinal load transfer ([`SingleTrack::transfer_loads`]).
    pub fn transfer_loads<T: Real>(&self, mu_front: [T; 2], mu_rear: [T; 2]) -> [T; 2] {
        self.single_track().transfer_loads(mu_front, mu_rear)
    }

    /// Friction coefficients `[front, rear]`, each (μ_x, μ_y) in its wheel frame.
    pub fn friction<T: Real>(&self, vx: T, vy: T, r: T, omega: [T; 2]) -> [[T; 2]; 2] {
        self.single_track().friction(vx, vy, r, omega)
    }

    /// Tire forces in the body frame, N: `[front (x, y), rear (x, y)]`, from the wheel-frame
    /// friction coefficients `mu` and the normal loads.
    pub fn body_forces_with_loads(&self, mu: [[f64; 2]; 2], loads: [f64; 2]) -> [[f64; 2]; 2] {
        let Steering { sin, cos, .. } = self.steering;
        let (fx, fy) = (mu[0][0] * loads[0], mu[0][1] * loads[0]);
        [[fx * cos - fy * sin, fx * sin + fy * cos], [mu[1][0] * loads[1], mu[1][1] * loads[1]]]
    }

    /// Rates of the planar state (V_x, V_y, r, ω_F, ω_R) under torques (T_F, T_R), N m.
    pub fn rates<T: Real>(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        self.single_track().rates(state, torques)
    }

    /// Rates in the paper's coordinates: state and result are (V, β, r, ω_F, ω_R).
    pub fn rates_polar<T: Real>(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        let [v, beta, r, wf, wr] = state;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let (vx, vy) = (v * cos_b, v * sin_b);
        let [vx_dot, vy_dot, r_dot, wf_dot, wr_dot] = self.rates([vx, vy, r, wf, wr], torques);
        [vx_dot * cos_b + vy_dot * sin_b, (vy_dot * cos_b - vx_dot * sin_b) / v, r_dot, wf_dot, wr_dot]
    }

    /// The slip-input model (docs/model.md §8): rates of (V, β, r) when the longitudinal slips
    /// (s_Fx, s_Rx) are the inputs; the lateral slips follow from kinematics,
    /// s_iy = (1 + s_ix) V_iy / V_ix.
    pub fn slip_model_rates<T: Real>(&self, state: [T; 3], slips: [T; 2]) -> [T; 3] {
        let [v, beta, r] = state;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let (vx, vy) = (v * cos_b, v * sin_b);
        let track = self.single_track::<T>();
        let axle = track.axle_velocities(vx, vy, r);
        let lateral = |s_x: T, vel: [T; 2]| (s_x + 1.0) * vel[1] / vel[0];
        let mu = [
            track.tires[0].friction_from_slips(slips[0], lateral(slips[0], axle.front)),
            track.tires[1].friction_from_slips(slips[1], lateral(slips[1], axle.rear)),
        ];
        let loads = track.transfer_loads(mu[0], mu[1]);
        let zero = T::from(0.0);
        let [vx_dot, vy_dot, r_dot, _, _] = track.rates_with_loads([vx, vy, r, zero, zero], mu, loads, [zero, zero]);
        [vx_dot * cos_b + vy_dot * sin_b, (vy_dot * cos_b - vx_dot * sin_b) / v, r_dot]
    }
}

/// The single-track model's equations over any [`Scalar`], with the constants they read: the
/// scalar path's ([`BaseModel::single_track`]) and one car per SIMD lane ([`crate::lanes`]) run
/// this one code.
#[derive(Debug, Clone, Copy, Default)]
pub struct SingleTrack<T> {
    /// sin δ of the steering angle δ.
    pub sin: T,
    /// cos δ.
    pub cos: T,
    /// l_F, m.
    pub l_front: T,
    /// l_R, m.
    pub l_rear: T,
    /// m, kg.
    pub mass: T,
    /// I_z, kg m².
    pub yaw_inertia: T,
    /// h, m.
    pub cg_height: T,
    /// L = l_F + l_R, m.
    pub wheelbase: T,
    /// m g, N.
    pub weight: T,
    /// Wheel radii [front, rear], m.
    pub radius: [T; 2],
    /// Wheel spin inertias [front, rear], kg m².
    pub wheel_inertia: [T; 2],
    /// External forces [front x, front y, rear x, rear y], body frame, N.
    pub external: [T; 4],
    /// The tires [front, rear].
    pub tires: [MagicFormula<T>; 2],
}

impl<T: Scalar> SingleTrack<T> {
    /// Axle contact velocities from body velocity (V_x, V_y) and yaw rate r.
    ///
    /// V_Fx = V_x cos δ + (V_y + r l_F) sin δ, V_Fy = (V_y + r l_F) cos δ − V_x sin δ,
    /// V_Rx = V_x, V_Ry = V_y − r l_R.
    #[inline(always)]
    pub fn axle_velocities(&self, vx: T, vy: T, r: T) -> AxleVelocities<T> {
        let (sin, cos) = (self.sin, self.cos);
        let lateral_front = vy + r * self.l_front;
        AxleVelocities {
            front: [vx * cos + lateral_front * sin, lateral_front * cos - vx * sin],
            rear: [vx, vy - r * self.l_rear],
        }
    }

    /// Friction coefficients `[front, rear]`, each (μ_x, μ_y) in its wheel frame.
    #[inline(always)]
    pub fn friction(&self, vx: T, vy: T, r: T, omega: [T; 2]) -> [[T; 2]; 2] {
        let v = self.axle_velocities(vx, vy, r);
        [
            self.tires[0].friction(v.front[0], v.front[1], omega[0] * self.radius[0]),
            self.tires[1].friction(v.rear[0], v.rear[1], omega[1] * self.radius[1]),
        ]
    }

    /// Normal loads (f_Fz, f_Rz) with static longitudinal load transfer (docs/model.md §4), from the
    /// friction coefficients of both axles in their wheel frames:
    ///
    /// f_Fz = m g (l_R − h μ_Rx) / (L + h (μ_Fx cos δ − μ_Fy sin δ − μ_Rx)), f_Rz = m g − f_Fz.
    ///
    /// Positive for every |μ| ≤ D once the parameters are validated.
    #[inline(always)]
    pub fn transfer_loads(&self, mu_front: [T; 2], mu_rear: [T; 2]) -> [T; 2] {
        let denom = (mu_front[0] * self.cos - mu_front[1] * self.sin - mu_rear[0]) * self.cg_height + self.wheelbase;
        let front = (-mu_rear[0] * self.cg_height + self.l_rear) * self.weight / denom;
        [front, -front + self.weight]
    }

    /// Body-frame accelerations (V̇_x, V̇_y, ṙ) from the wheel-frame axle forces (docs/model.md §5)
    /// and the external forces at the axles.
    #[inline(always)]
    pub fn chassis_accelerations(&self, vx: T, vy: T, r: T, front: [T; 2], rear: [T; 2]) -> [T; 3] {
        let (sin, cos) = (self.sin, self.cos);
        let [ext_fx, ext_fy, ext_rx, ext_ry] = self.external;
        let body_fx = front[0] * cos - front[1] * sin + ext_fx;
        let body_fy = front[0] * sin + front[1] * cos + ext_fy;
        let (rear_x, rear_y) = (rear[0] + ext_rx, rear[1] + ext_ry);
        [
            (body_fx + rear_x).div_constant(self.mass) + vy * r,
            (body_fy + rear_y).div_constant(self.mass) - vx * r,
            (body_fy * self.l_front - rear_y * self.l_rear).div_constant(self.yaw_inertia),
        ]
    }

    /// Rates of (V_x, V_y, r, ω_F, ω_R) for the wheel-frame axle forces `front` and `rear` and
    /// the axles' drive forces (the forces' x for the single track; the four-wheel model's sums
    /// over its wheel pairs).
    #[inline(always)]
    pub fn rates_with_forces(
        &self,
        state: [T; 5],
        front: [T; 2],
        rear: [T; 2],
        drive: [T; 2],
        torques: [T; 2],
    ) -> [T; 5] {
        let [vx_dot, vy_dot, r_dot] = self.chassis_accelerations(state[0], state[1], state[2], front, rear);
        [
            vx_dot,
            vy_dot,
            r_dot,
            (torques[0] - drive[0] * self.radius[0]).div_constant(self.wheel_inertia[0]),
            (torques[1] - drive[1] * self.radius[1]).div_constant(self.wheel_inertia[1]),
        ]
    }

    /// Rates of (V_x, V_y, r, ω_F, ω_R) for friction coefficients `mu`, normal loads and torques.
    #[inline(always)]
    pub fn rates_with_loads(&self, state: [T; 5], mu: [[T; 2]; 2], loads: [T; 2], torques: [T; 2]) -> [T; 5] {
        let front = [mu[0][0] * loads[0], mu[0][1] * loads[0]];
        let rear = [mu[1][0] * loads[1], mu[1][1] * loads[1]];
        self.rates_with_forces(state, front, rear, [front[0], rear[0]], torques)
    }

    /// Rates of the planar state (V_x, V_y, r, ω_F, ω_R) under torques (T_F, T_R), N m.
    #[inline(always)]
    pub fn rates(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        let [vx, vy, r, wf, wr] = state;
        let mu = self.friction(vx, vy, r, [wf, wr]);
        let loads = self.transfer_loads(mu[0], mu[1]);
        self.rates_with_loads(state, mu, loads, torques)
    }
}

/// Planar pose rates (Ẋ, Ẏ, ψ̇) = (V_x cos ψ − V_y sin ψ, V_x sin ψ + V_y cos ψ, r).
#[inline(always)]
pub fn pose_rates<T: Scalar>(vx: T, vy: T, r: T, heading: T) -> [T; 3] {
    let (s, c) = heading.sin_cos();
    [vx * c - vy * s, vx * s + vy * c, r]
}

/// The pose's first and second derivatives, (Ẋ, Ẏ, ψ̇) and (Ẍ, Ÿ, ψ̈), from the body velocity
/// (V_x, V_y, r), its rates (V̇_x, V̇_y, ṙ) and the heading ψ: the quadrature of
/// [`crate::integrate::PoseMethod::Quadrature`] needs both at each step's ends.
pub fn pose_derivatives(velocity: [f64; 3], accel: [f64; 3], heading: f64) -> ([f64; 3], [f64; 3]) {
    let ([vx, vy, r], [ax, ay, r_dot]) = (velocity, accel);
    let (s, c) = heading.sin_cos();
    let (x_dot, y_dot) = (vx * c - vy * s, vx * s + vy * c);
    ([x_dot, y_dot, r], [ax * c - ay * s - r * y_dot, ax * s + ay * c + r * x_dot, r_dot])
}

/// Loads of the suspension model (docs/model.md §7) from heave z, pitch θ and their rates:
/// f_iz = f⁰_iz − K_i Δz_i − C_i Δż_i, with Δz_F = z + l_F sin θ, Δz_R = z − l_R sin θ.
/// A tire cannot pull the road: loads are floored at zero (a lifted wheel).
pub fn suspension_loads(p: &VehicleParams, z: f64, z_dot: f64, pitch: f64, pitch_rate: f64) -> [f64; 2] {
    Suspension::of(p).loads([p.l_front, p.l_rear], [z, z_dot, pitch, pitch_rate])
}

/// The suspension's equations (docs/model.md §7) over any [`Scalar`], with the constants they
/// read beside the single track's: the scalar path's and one car per SIMD lane run this code.
#[derive(Debug, Clone, Copy, Default)]
pub struct Suspension<T> {
    /// Static loads [front, rear], N.
    pub static_loads: [T; 2],
    /// Springs [front, rear], N/m.
    pub springs: [T; 2],
    /// Dampers [front, rear], N s/m.
    pub dampers: [T; 2],
    /// I_y, kg m².
    pub pitch_inertia: T,
    /// g, m/s².
    pub gravity: T,
}

impl Suspension<f64> {
    /// The constants of `p`.
    pub fn of(p: &VehicleParams) -> Self {
        let (static_front, static_rear) = p.static_loads();
        Self {
            static_loads: [static_front, static_rear],
            springs: [p.spring_front, p.spring_rear],
            dampers: [p.damper_front, p.damper_rear],
            pitch_inertia: p.pitch_inertia,
            gravity: p.gravity,
        }
    }
}

impl<T: Scalar> Suspension<T> {
    /// Normal loads (f_Fz, f_Rz) of the springs and dampers at heave and pitch
    /// (z, ż, θ, θ̇), for axles at (l_F, l_R) from the centre of mass; an axle the suspension
    /// would lift carries no load.
    #[inline(always)]
    pub fn loads(&self, [l_front, l_rear]: [T; 2], [z, z_dot, pitch, pitch_rate]: [T; 4]) -> [T; 2] {
        let (s, c) = pitch.sin_cos();
        let [static_front, static_rear] = self.static_loads;
        let front =
            static_front - self.springs[0] * (z + l_front * s) - self.dampers[0] * (z_dot + l_front * c * pitch_rate);
        let rear =
            static_rear - self.springs[1] * (z - l_rear * s) - self.dampers[1] * (z_dot - l_rear * c * pitch_rate);
        [front.max(0.0), rear.max(0.0)]
    }

    /// Rates of (z, ż, θ, θ̇) for the wheel-frame friction coefficients `mu` and the loads.
    #[inline(always)]
    pub fn heave_pitch_rates(
        &self,
        track: &SingleTrack<T>,
        heave_pitch: [T; 4],
        mu: [[T; 2]; 2],
        loads: [T; 2],
    ) -> [T; 4] {
        let [z, z_dot, pitch, pitch_rate] = heave_pitch;
        let body_fx = (mu[0][0] * track.cos - mu[0][1] * track.sin) * loads[0] + mu[1][0] * loads[1];
        let z_ddot = (loads[0] + loads[1]).div_constant(track.mass) - self.gravity;
        let pitch_ddot = ((loads[0] * track.l_front - loads[1] * track.l_rear) * pitch.cos()
            + (track.cg_height + z) * body_fx)
            / self.pitch_inertia;
        [z_dot, z_ddot, pitch_rate, pitch_ddot]
    }
}

/// A model the integrator can advance: `N` states, two torque inputs.
pub trait Dynamics<const N: usize> {
    /// Time derivative of `state` under `torques` (N m).
    fn rates(&self, state: &[f64; N], torques: [f64; 2]) -> [f64; N];

    /// Tire forces at `state` in the body frame, N: `[front (x, y), rear (x, y)]`, with the
    /// normal loads of this model.
    fn body_forces(&self, state: &[f64; N]) -> [[f64; 2]; 2];

    /// [`Self::rates`] where the pose's rates (at [`POSE`]) may be left out: the integrator's
    /// stages when it integrates the pose by quadrature ([`crate::integrate::PoseMethod`])
    /// ignore them, and a model can skip their sine and cosine.
    fn rates_without_pose(&self, state: &[f64; N], torques: [f64; 2]) -> [f64; N] {
        self.rates(state, torques)
    }

    /// Whether the steering angle is the last of the `N` states (the steering as an input:
    /// [`Steered`]); otherwise the plant holds its own angle.
    const STEERED: bool = false;

    /// Sets the steering command the rack follows ([`Steered`]); a plant that holds its angle
    /// ignores it.
    fn command_steering(&mut self, _command: f64) {}
}

/// Where the pose (X, Y, ψ) sits in every model's state. Nothing else depends on it: the
/// chassis and wheels evolve the same wherever the car is.
pub const POSE: [usize; 3] = [5, 6, 7];

/// Base-model state layout: (V_x, V_y, r, ω_F, ω_R, X, Y, ψ).
pub const BASE_STATES: usize = 8;
/// Where the wheel speeds (ω_F, ω_R) sit in both models' states: the integrator treats their
/// fast modes specially.
pub const WHEEL_SPEEDS: [usize; 2] = [3, 4];
/// Suspension-model state layout: base states then (z, ż, θ, θ̇).
pub const SUSPENSION_STATES: usize = 12;

impl Dynamics<BASE_STATES> for BaseModel {
    fn rates(&self, s: &[f64; BASE_STATES], torques: [f64; 2]) -> [f64; BASE_STATES] {
        let mut rates = self.rates_without_pose(s, torques);
        rates[5..].copy_from_slice(&pose_rates(s[0], s[1], s[2], s[7]));
        rates
    }

    fn rates_without_pose(&self, s: &[f64; BASE_STATES], torques: [f64; 2]) -> [f64; BASE_STATES] {
        let d = self.rates([s[0], s[1], s[2], s[3], s[4]], torques);
        [d[0], d[1], d[2], d[3], d[4], 0.0, 0.0, 0.0]
    }

    fn body_forces(&self, s: &[f64; BASE_STATES]) -> [[f64; 2]; 2] {
        let mu = self.friction(s[0], s[1], s[2], [s[3], s[4]]);
        self.body_forces_with_loads(mu, self.transfer_loads(mu[0], mu[1]))
    }
}

/// The base model with heave and pitch (docs/model.md §7): the normal loads come from a spring and a
/// damper per axle instead of static load transfer.
///
/// m z̈ = f_Fz + f_Rz − m g, I_y θ̈ = (f_Fz l_F − f_Rz l_R) cos θ + (h + z) Σ f_x^body.
#[derive(Debug, Clone, PartialEq)]
pub struct SuspensionModel {
    /// The planar model it extends (tires, kinematics, chassis).
    pub base: BaseModel,
}

impl Dynamics<SUSPENSION_STATES> for SuspensionModel {
    fn rates(&self, s: &[f64; SUSPENSION_STATES], torques: [f64; 2]) -> [f64; SUSPENSION_STATES] {
        let (track, suspension) = (self.base.single_track(), Suspension::of(&self.base.params));
        let mu = track.friction(s[0], s[1], s[2], [s[3], s[4]]);
        let heave_pitch = [s[8], s[9], s[10], s[11]];
        let loads = suspension.loads([track.l_front, track.l_rear], heave_pitch);
        let d = track.rates_with_loads([s[0], s[1], s[2], s[3], s[4]], mu, loads, torques);
        let pose = pose_rates(s[0], s[1], s[2], s[7]);
        let [z_dot, z_ddot, pitch_rate, pitch_ddot] = suspension.heave_pitch_rates(&track, heave_pitch, mu, loads);
        [d[0], d[1], d[2], d[3], d[4], pose[0], pose[1], pose[2], z_dot, z_ddot, pitch_rate, pitch_ddot]
    }

    fn body_forces(&self, s: &[f64; SUSPENSION_STATES]) -> [[f64; 2]; 2] {
        let mu = self.base.friction(s[0], s[1], s[2], [s[3], s[4]]);
        self.base.body_forces_with_loads(mu, suspension_loads(&self.base.params, s[8], s[9], s[10], s[11]))
    }
}

/// The steering rack when the steering angle is an input (docs/model.md §13): a servo toward
/// the commanded angle with a rate limit, δ̇ = ρ tanh((δ_cmd − δ) / (τ ρ)). Small errors decay
/// with time constant τ; large ones move the wheels at (nearly) ρ. tanh keeps δ̇ smooth, so the
/// adaptive integrator needs no step at a rate-limit corner.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteeringServo {
    /// Largest commanded |δ|, rad (the action ±1), in (0, π/2).
    pub max_angle: f64,
    /// Rate limit ρ, rad/s.
    pub rate_limit: f64,
    /// Time constant τ of small corrections, s.
    pub time_constant: f64,
}

impl SteeringServo {
    /// Checks the settings; `Err` names the Python keyword.
    pub fn validate(&self) -> Result<()> {
        if !(self.max_angle > 0.0 && self.max_angle < std::f64::consts::FRAC_PI_2) {
            return Err(DriftError::invalid_argument("max_steering", self.max_angle, "must be in (0, pi/2) rad"));
        }
        crate::error::require_positive("steering_rate_limit", self.rate_limit)?;
        crate::error::require_positive("steering_time_constant", self.time_constant)
    }

    /// δ̇ at angle `angle` under command `command`, rad/s.
    pub fn rate(&self, command: f64, angle: f64) -> f64 {
        rack_rate([self.rate_limit, self.time_constant, command], angle)
    }
}

/// δ̇ = ρ tanh((δ_cmd − δ) / (τ ρ)) of a rack with rate limit ρ, time constant τ and command
/// δ_cmd (`rack` = [ρ, τ, δ_cmd]) at angle δ, over any [`Scalar`].
#[inline(always)]
pub fn rack_rate<T: Scalar>([rate_limit, time_constant, command]: [T; 3], angle: T) -> T {
    rate_limit * ((command - angle) / (time_constant * rate_limit)).tanh()
}

/// A plant whose steering angle is a state, driven by a [`SteeringServo`] toward `command`
/// (held over a control step like the torques). Its state is the plant's, then δ.
#[derive(Debug, Clone, PartialEq)]
pub struct Steered<M> {
    /// The plant; its own steering is ignored (each evaluation uses the state's δ).
    pub plant: M,
    /// The rack.
    pub servo: SteeringServo,
    /// Commanded δ, rad.
    pub command: f64,
}

/// Base-model states with the steering angle last: (V_x, V_y, r, ω_F, ω_R, X, Y, ψ, δ).
pub const STEERED_BASE_STATES: usize = BASE_STATES + 1;
/// Suspension-model states with the steering angle last.
pub const STEERED_SUSPENSION_STATES: usize = SUSPENSION_STATES + 1;

impl BaseModel {
    /// This model at steering angle `angle` (rad; |angle| < π/2, which the servo keeps).
    pub fn at_steering(&self, angle: f64) -> Self {
        let (sin, cos) = angle.sin_cos();
        Self { steering: Steering { angle, sin, cos }, ..self.clone() }
    }
}

/// The four-wheel (double-track) model (docs/model.md §15): the base model's chassis, tires and
/// state, with a tire at each corner, wheels (x_i, y_i) = (±l, ±w/2) from the centre of mass,
/// and normal loads with longitudinal and lateral load transfer. Both wheels of an axle turn
/// together (a locked differential), so the state is the base model's: the axle's torque
/// drives one wheel speed and each wheel slips at its own contact velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct FourWheelModel {
    /// The planar model it extends (parameters, tire, steering, external forces).
    pub base: BaseModel,
}

/// The four wheels' order in [`FourWheelModel`]: front left, front right, rear left, rear right.
pub const WHEELS: [&str; 4] = ["front_left", "front_right", "rear_left", "rear_right"];

/// The four-wheel model's load constants, which depend on the parameters alone
/// ([`FourWheelModel::loads`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoadTransfer<T = f64> {
    /// The static load of each wheel of the [front, rear] axle, N.
    pub statics: [T; 2],
    /// The load each rear wheel gains, and each front wheel loses, per N of m a_x: h / 2L.
    pub per_fx: T,
    /// The load each right wheel of the [front, rear] axle gains, and each left wheel loses,
    /// per N of m a_y: χ_F h / w_F and (1 − χ_F) h / w_R.
    pub per_fy: [T; 2],
}

impl FourWheelModel {
    /// Wheel positions (x, y) from the centre of mass, m, in [`WHEELS`] order.
    pub fn positions(p: &VehicleParams) -> [[f64; 2]; 4] {
        let (wf, wr) = (0.5 * p.track_front, 0.5 * p.track_rear);
        [[p.l_front, wf], [p.l_front, -wf], [-p.l_rear, wr], [-p.l_rear, -wr]]
    }

    /// The load constants of [`FourWheelModel::loads`].
    pub fn load_transfer(p: &VehicleParams) -> LoadTransfer {
        let (l, h, weight) = (p.wheelbase(), p.cg_height, p.mass * p.gravity);
        let chi = p.roll_stiffness_front;
        LoadTransfer {
            statics: [0.5 * weight * p.l_rear / l, 0.5 * weight * p.l_front / l],
            per_fx: 0.5 * h / l,
            per_fy: [chi * h / p.track_front, (1.0 - chi) * h / p.track_rear],
        }
    }

    /// The constants its equations read, as `T` (a number, a dual number, SIMD lanes).
    #[inline(always)]
    pub fn four_wheel<T: Scalar>(&self) -> FourWheel<T> {
        let p = &self.base.params;
        let LoadTransfer { statics, per_fx, per_fy } = Self::load_transfer(p);
        FourWheel {
            track: self.base.single_track(),
            positions: Self::positions(p).map(|xy| xy.map(T::splat)),
            transfer: LoadTransfer {
                statics: statics.map(T::splat),
                per_fx: T::splat(per_fx),
                per_fy: per_fy.map(T::splat),
            },
        }
    }

    /// Normal loads ([`FourWheel::loads`]) for the body-frame friction coefficients.
    pub fn loads<T: Real>(&self, body_mu: &[[T; 2]; 4]) -> [T; 4] {
        self.four_wheel().loads(body_mu)
    }

    /// Normal loads at `state`, N, in [`WHEELS`] order.
    pub fn wheel_loads(&self, s: &[f64; BASE_STATES]) -> [f64; 4] {
        let car = self.four_wheel();
        car.loads(&car.friction(s[0], s[1], s[2], [s[3], s[4]]).1)
    }

    /// Tire forces per wheel ([`FourWheel::forces`]).
    pub fn forces<T: Real>(&self, vx: T, vy: T, r: T, omega: [T; 2]) -> ([[T; 2]; 4], [T; 4]) {
        self.four_wheel().forces(vx, vy, r, omega)
    }

    /// Rates of the planar state ([`FourWheel::planar_rates`]).
    pub fn planar_rates<T: Real>(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        self.four_wheel().planar_rates(state, torques)
    }

    /// [`Self::planar_rates`] in the paper's coordinates: state and result are (V, β, r, ω_F, ω_R).
    pub fn rates_polar<T: Real>(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        let [v, beta, r, wf, wr] = state;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let [vx_dot, vy_dot, r_dot, wf_dot, wr_dot] = self.planar_rates([v * cos_b, v * sin_b, r, wf, wr], torques);
        [vx_dot * cos_b + vy_dot * sin_b, (vy_dot * cos_b - vx_dot * sin_b) / v, r_dot, wf_dot, wr_dot]
    }

    /// The slip-input model (docs/model.md §15): rates of (V, β, r) when the inputs are the
    /// axles' longitudinal slips at the axle centre, s_ix = V_ix / (ω_i r_i) − 1, with V_ix
    /// the single track's axle velocity: each axle's wheel speed ω_i = V_ix / (r_i (1 + s_ix)),
    /// and each of its tires slips at its own contact velocity.
    pub fn slip_model_rates<T: Real>(&self, state: [T; 3], slips: [T; 2]) -> [T; 3] {
        let [v, beta, r] = state;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let (vx, vy) = (v * cos_b, v * sin_b);
        let axle = self.base.axle_velocities(vx, vy, r);
        let p = &self.base.params;
        let omega = [
            axle.front[0] / ((slips[0] + 1.0) * p.wheel_radius_front),
            axle.rear[0] / ((slips[1] + 1.0) * p.wheel_radius_rear),
        ];
        let zero = T::from(0.0);
        let [vx_dot, vy_dot, r_dot, _, _] = self.planar_rates([vx, vy, r, omega[0], omega[1]], [zero, zero]);
        [vx_dot * cos_b + vy_dot * sin_b, (vy_dot * cos_b - vx_dot * sin_b) / v, r_dot]
    }
}

/// The four-wheel model's equations over any [`Scalar`], with the constants they read: the
/// scalar path's ([`FourWheelModel::four_wheel`]) and one car per SIMD lane run this one code.
#[derive(Debug, Clone, Copy, Default)]
pub struct FourWheel<T> {
    /// The single track's constants (chassis, tires, steering).
    pub track: SingleTrack<T>,
    /// The wheels' positions (x, y) from the centre of mass, in [`WHEELS`] order, m.
    pub positions: [[T; 2]; 4],
    /// The load constants.
    pub transfer: LoadTransfer<T>,
}

impl<T: Scalar> FourWheel<T> {
    /// Per wheel: its friction coefficients (μ_x, μ_y) in its wheel frame, and the same in the
    /// body frame.
    #[inline(always)]
    pub fn friction(&self, vx: T, vy: T, r: T, omega: [T; 2]) -> ([[T; 2]; 4], [[T; 2]; 4]) {
        let track = &self.track;
        let (sin, cos) = (track.sin, track.cos);
        let zero = T::splat(0.0);
        let mut wheel = [[zero; 2]; 4];
        let mut body = [[zero; 2]; 4];
        for (i, [x, y]) in self.positions.into_iter().enumerate() {
            let (cx, cy) = (vx - r * y, vy + r * x); // contact velocity, body frame
            if i < 2 {
                let mu = track.tires[0].friction(cx * cos + cy * sin, cy * cos - cx * sin, omega[0] * track.radius[0]);
                wheel[i] = mu;
                body[i] = [mu[0] * cos - mu[1] * sin, mu[0] * sin + mu[1] * cos];
            } else {
                let mu = track.tires[1].friction(cx, cy, omega[1] * track.radius[1]);
                wheel[i] = mu;
                body[i] = mu;
            }
        }
        (wheel, body)
    }

    /// Normal loads, N, in [`WHEELS`] order: the static loads moved by the longitudinal
    /// transfer h m a_x / L between the axles and by the lateral transfer h m a_y / w_i within
    /// each (the front taking χ_F of the roll moment), with m a_x and m a_y the sums of the
    /// tire forces, which depend on the loads: a 2 × 2 linear system, solved exactly. A wheel
    /// the transfer would lift carries no load.
    #[inline(always)]
    pub fn loads(&self, body_mu: &[[T; 2]; 4]) -> [T; 4] {
        let LoadTransfer { statics: [front, rear], per_fx: tx, per_fy: [qf, qr] } = self.transfer;
        let statics = [front, front, rear, rear];
        let per_fx = [-tx, -tx, tx, tx]; // per N of m a_x
        let per_fy = [-qf, qf, -qr, qr]; // per N of m a_y: towards the right wheels (y < 0)
                                         // The four terms in order, as f64's `Sum` adds them (from −0, which leaves the first as it is).
        let sum = |f: &dyn Fn(usize) -> T| f(0) + f(1) + f(2) + f(3);
        let a = [
            [-sum(&|i| body_mu[i][0] * per_fx[i]) + 1.0, -sum(&|i| body_mu[i][0] * per_fy[i])],
            [-sum(&|i| body_mu[i][1] * per_fx[i]), -sum(&|i| body_mu[i][1] * per_fy[i]) + 1.0],
        ];
        let b = [sum(&|i| body_mu[i][0] * statics[i]), sum(&|i| body_mu[i][1] * statics[i])];
        let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
        let fx = (b[0] * a[1][1] - a[0][1] * b[1]) / det;
        let fy = (a[0][0] * b[1] - a[1][0] * b[0]) / det;
        std::array::from_fn(|i| {
            let load = fx * per_fx[i] + statics[i] + fy * per_fy[i];
            T::select(load.above(0.0), || load, || T::splat(0.0))
        })
    }

    /// Tire forces per wheel in the body frame, N, in [`WHEELS`] order, with the wheel-frame
    /// longitudinal forces that load the wheels, at body velocity (V_x, V_y), yaw rate r and
    /// wheel speeds ω.
    #[inline(always)]
    pub fn forces(&self, vx: T, vy: T, r: T, omega: [T; 2]) -> ([[T; 2]; 4], [T; 4]) {
        let (wheel_mu, body_mu) = self.friction(vx, vy, r, omega);
        let loads = self.loads(&body_mu);
        let body = std::array::from_fn(|i| [body_mu[i][0] * loads[i], body_mu[i][1] * loads[i]]);
        (body, std::array::from_fn(|i| wheel_mu[i][0] * loads[i]))
    }

    /// Rates of the planar state (V_x, V_y, r, ω_F, ω_R) under torques (T_F, T_R), N m.
    #[inline(always)]
    pub fn planar_rates(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        let track = &self.track;
        let [vx, vy, r, wf, wr] = state;
        let (body, drive) = self.forces(vx, vy, r, [wf, wr]);
        // The axles' forces on the chassis, through the single track's equations (which rotate a
        // wheel-frame front force by δ: hand them the front pair's sum back in the wheel frame),
        // plus the yaw moment of the left-right difference the single track cannot have.
        let (sin, cos) = (track.sin, track.cos);
        let (front_x, front_y) = (body[0][0] + body[1][0], body[0][1] + body[1][1]);
        let front = [front_x * cos + front_y * sin, front_y * cos - front_x * sin];
        let rear = [body[2][0] + body[3][0], body[2][1] + body[3][1]];
        let axle_drive = [drive[0] + drive[1], drive[2] + drive[3]];
        let mut rates = track.rates_with_forces(state, front, rear, axle_drive, torques);
        let moment = |i: usize| body[i][0] * -self.positions[i][1];
        let differential = moment(0) + moment(1) + moment(2) + moment(3); // as `Sum` adds them
        rates[2] = rates[2] + differential.div_constant(track.yaw_inertia);
        rates
    }
}

impl Dynamics<BASE_STATES> for FourWheelModel {
    fn rates(&self, s: &[f64; BASE_STATES], torques: [f64; 2]) -> [f64; BASE_STATES] {
        let d = self.planar_rates([s[0], s[1], s[2], s[3], s[4]], torques);
        let pose = pose_rates(s[0], s[1], s[2], s[7]);
        [d[0], d[1], d[2], d[3], d[4], pose[0], pose[1], pose[2]]
    }

    fn body_forces(&self, s: &[f64; BASE_STATES]) -> [[f64; 2]; 2] {
        let (body, _) = self.forces(s[0], s[1], s[2], [s[3], s[4]]);
        [[body[0][0] + body[1][0], body[0][1] + body[1][1]], [body[2][0] + body[3][0], body[2][1] + body[3][1]]]
    }
}

/// `Dynamics` of `Steered<M>` with `N` plant states and `N + 1` states in all.
macro_rules! steered_dynamics {
    ($plant:ty, $n:expr, $at:expr) => {
        impl Dynamics<{ $n + 1 }> for Steered<$plant> {
            fn rates(&self, s: &[f64; $n + 1], torques: [f64; 2]) -> [f64; $n + 1] {
                let plant: $plant = $at(&self.plant, s[$n]);
                let head = Dynamics::<$n>::rates(&plant, &std::array::from_fn(|k| s[k]), torques);
                std::array::from_fn(|k| if k < $n { head[k] } else { self.servo.rate(self.command, s[$n]) })
            }

            fn body_forces(&self, s: &[f64; $n + 1]) -> [[f64; 2]; 2] {
                let plant: $plant = $at(&self.plant, s[$n]);
                Dynamics::<$n>::body_forces(&plant, &std::array::from_fn(|k| s[k]))
            }

            const STEERED: bool = true;

            fn command_steering(&mut self, command: f64) {
                self.command = command;
            }
        }
    };
}

steered_dynamics!(BaseModel, BASE_STATES, |m: &BaseModel, angle| m.at_steering(angle));
steered_dynamics!(SuspensionModel, SUSPENSION_STATES, |m: &SuspensionModel, angle| SuspensionModel {
    base: m.base.at_steering(angle)
});
steered_dynamics!(FourWheelModel, BASE_STATES, |m: &FourWheelModel, angle| FourWheelModel {
    base: m.base.at_steering(angle)
});

/// The planar equations a steady state solves and a controller is designed on: the single
/// track ([`BaseModel`], whose steady states the suspension plant's targets take too) or the
/// four-wheel model ([`FourWheelModel`]). The Python keyword `target_model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Planar {
    /// The single track, static longitudinal load transfer (docs/model.md §4–6).
    Base,
    /// A tire at each corner, lateral and longitudinal load transfer (docs/model.md §15).
    FourWheel,
}

impl Planar {
    /// The names the Python side uses, in order.
    pub const NAMES: [(&'static str, Planar); 2] = [("base", Planar::Base), ("four_wheel", Planar::FourWheel)];

    /// Parses a name of [`Planar::NAMES`]; `argument` names the keyword in the error.
    pub fn parse(argument: &str, name: &str) -> Result<Self> {
        Self::NAMES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|&(_, kind)| kind)
            .ok_or_else(|| DriftError::invalid(argument, format!("got {name:?}, expected \"base\" or \"four_wheel\"")))
    }

    /// Its name in [`Planar::NAMES`].
    pub fn name(self) -> &'static str {
        match self {
            Self::Base => "base",
            Self::FourWheel => "four_wheel",
        }
    }
}

/// One of the [`Planar`] models at a fixed steering angle: what the steady-state solver,
/// the LQR and the sliding-mode controller evaluate.
#[derive(Debug, Clone, PartialEq)]
pub enum PlanarModel {
    /// The single track.
    Base(BaseModel),
    /// The four-wheel model.
    FourWheel(FourWheelModel),
}

impl PlanarModel {
    /// The `kind` model of `params` (validated here) at steering angle `steering` (rad).
    pub fn new(kind: Planar, params: VehicleParams, steering: f64) -> Result<Self> {
        let base = BaseModel::new(params, steering)?;
        Ok(match kind {
            Planar::Base => Self::Base(base),
            Planar::FourWheel => Self::FourWheel(FourWheelModel { base }),
        })
    }

    /// Which equations it is.
    pub fn kind(&self) -> Planar {
        match self {
            Self::Base(_) => Planar::Base,
            Self::FourWheel(_) => Planar::FourWheel,
        }
    }

    /// The single track it extends (parameters, steering, axle kinematics).
    pub fn base(&self) -> &BaseModel {
        match self {
            Self::Base(m) => m,
            Self::FourWheel(m) => &m.base,
        }
    }

    /// Rates of (V, β, r, ω_F, ω_R) under torques (T_F, T_R), N m.
    pub fn rates_polar<T: Real>(&self, state: [T; 5], torques: [T; 2]) -> [T; 5] {
        match self {
            Self::Base(m) => m.rates_polar(state, torques),
            Self::FourWheel(m) => m.rates_polar(state, torques),
        }
    }

    /// Rates of (V, β, r) with the axles' longitudinal slips (s_Fx, s_Rx) as inputs.
    pub fn slip_model_rates<T: Real>(&self, state: [T; 3], slips: [T; 2]) -> [T; 3] {
        match self {
            Self::Base(m) => m.slip_model_rates(state, slips),
            Self::FourWheel(m) => m.slip_model_rates(state, slips),
        }
    }

    /// Each axle's longitudinal tire force in its wheel frame (the sum of its tires'), N, at
    /// (V, β, r, ω_F, ω_R): the force its wheel torque works against.
    pub fn drive_forces(&self, state: [f64; 5]) -> [f64; 2] {
        let [v, beta, r, wf, wr] = state;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let (vx, vy) = (v * cos_b, v * sin_b);
        match self {
            Self::Base(m) => {
                let mu = m.friction(vx, vy, r, [wf, wr]);
                let loads = m.transfer_loads(mu[0], mu[1]);
                [mu[0][0] * loads[0], mu[1][0] * loads[1]]
            }
            Self::FourWheel(m) => {
                let (_, drive) = m.forces(vx, vy, r, [wf, wr]);
                [drive[0] + drive[1], drive[2] + drive[3]]
            }
        }
    }
}
