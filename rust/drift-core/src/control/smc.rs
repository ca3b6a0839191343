//! The sliding-mode wheel-torque controller (docs/model.md §9).
//!
//! Target wheel speeds come from the LQR slips: φ_i(V, β, r) = V_ix / (r_i (1 + s_ix)) with
//! s_ix = s_ix* + u_i, u = −K (V − V*, β − β*, r − r*). With z_i = ω_i − φ_i:
//!
//! T_i = f_ix r_i + I_wi (∂φ_i/∂V V̇ + ∂φ_i/∂β β̇ + ∂φ_i/∂r ṙ) − I_wi λ_i sat(z_i),
//!
//! clipped to ±`torque_limit`. f_ix and (V̇, β̇, ṙ) come from the controller's own nominal model
//! (the equations its equilibrium is a steady state of: single track or four-wheel) evaluated at
//! the measured state; ∇φ is exact (dual numbers). It is evaluated once per
//! control step and held, the same way a learned policy acts.

use nalgebra::SVector;
use num_dual::{jacobian, DualSVec64};

use crate::control::lqr::{LqrWeights, SlipLqr};
use crate::equilibrium::Equilibrium;
use crate::error::{DriftError, Result};
use crate::model::PlanarModel;
use crate::params::VehicleParams;
use crate::{Real, Scalar};

/// Commanded slips are kept in [−0.95, 20] so that 1 + s_ix stays positive and φ finite far
/// from the target (a guard the paper does not need near the equilibrium).
const SLIP_COMMAND_RANGE: (f64, f64) = (-0.95, 20.0);

/// Below this speed (m/s) the feed-forward term, which has β̇ ∝ 1/V, is dropped.
const FEEDFORWARD_MIN_SPEED: f64 = 0.1;

/// The paper's controller for one equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct SlidingModeController {
    /// The controller's nominal model (its parameters, the equilibrium's steering, the
    /// equations the equilibrium is a steady state of).
    pub model: PlanarModel,
    /// The LQR whose slips it tracks.
    pub lqr: SlipLqr,
    /// Target (V*, β*, r*).
    pub target: [f64; 3],
    /// Equilibrium longitudinal slips (s_Fx*, s_Rx*).
    pub target_slips: [f64; 2],
    /// Sliding gains λ_i, 1/s.
    pub lambda: [f64; 2],
    /// Output clip, N m (> 0).
    pub torque_limit: f64,
}

impl SlidingModeController {
    /// The controller of `eq` with nominal `params`, LQR `weights`, sliding gain `lambda`
    /// (1/s, the same for both wheels) and `torque_limit` (N m): the order of the Python
    /// constructor `SlidingModeController(equilibrium, params, q, r, lam, torque_limit)`.
    pub fn new(
        eq: &Equilibrium,
        params: &VehicleParams,
        weights: LqrWeights,
        lambda: f64,
        torque_limit: f64,
    ) -> Result<Self> {
        crate::error::require_positive("lam", lambda)?;
        crate::error::require_positive("torque_limit", torque_limit)?;
        let lqr = SlipLqr::new(eq, params, weights)?;
        Ok(Self {
            model: PlanarModel::new(eq.model, params.clone(), eq.steering)?,
            lqr,
            target: [eq.speed, eq.sideslip, eq.yaw_rate],
            target_slips: [eq.slip_front, eq.slip_rear],
            lambda: [lambda, lambda],
            torque_limit,
        })
    }

    /// LQR slip commands (s_Fx, s_Rx) at (V, β, r), within `SLIP_COMMAND_RANGE`.
    pub fn slip_commands<T: Real>(&self, vbr: [T; 3]) -> [T; 2] {
        let err = [vbr[0] - self.target[0], vbr[1] - self.target[1], vbr[2] - self.target[2]];
        let k = &self.lqr.k;
        std::array::from_fn(|i| {
            let u = -(err[0] * k[(i, 0)] + err[1] * k[(i, 1)] + err[2] * k[(i, 2)]);
            let s = u + self.target_slips[i];
            let (lo, hi) = SLIP_COMMAND_RANGE;
            if s.re() < lo {
                T::from(lo)
            } else if s.re() > hi {
                T::from(hi)
            } else {
                s
            }
        })
    }

    /// Target wheel speeds φ(V, β, r) = V_ix / (r_i (1 + s_ix)), rad/s.
    pub fn target_wheel_speeds<T: Real>(&self, vbr: [T; 3]) -> [T; 2] {
        let [v, beta, r] = vbr;
        let (sin_b, cos_b) = Scalar::sin_cos(beta);
        let axle = self.model.base().axle_velocities(v * cos_b, v * sin_b, r);
        let slips = self.slip_commands(vbr);
        let p = &self.model.base().params;
        [
            axle.front[0] / ((slips[0] + 1.0) * p.wheel_radius_front),
            axle.rear[0] / ((slips[1] + 1.0) * p.wheel_radius_rear),
        ]
    }

    /// Torques (T_F, T_R), N m, for the measured state (V, β, r, ω_F, ω_R).
    pub fn torques(&self, state: [f64; 5]) -> Result<[f64; 2]> {
        if let Some(bad) = state.iter().find(|v| !v.is_finite()) {
            return Err(DriftError::invalid_argument("state", *bad, "must be finite"));
        }
        let [v, beta, r, wf, wr] = state;
        let model = &self.model;
        let p = &model.base().params;
        let force_x = model.drive_forces(state);

        let (phi, grad) = jacobian(
            |x: SVector<DualSVec64<3>, 3>| SVector::from(self.target_wheel_speeds([x[0], x[1], x[2]])),
            &SVector::from([v, beta, r]),
        );
        let feedforward = if v.abs() > FEEDFORWARD_MIN_SPEED {
            let rates = model.rates_polar(state, [0.0, 0.0]);
            let chassis = SVector::<f64, 3>::from([rates[0], rates[1], rates[2]]);
            [(grad.row(0) * chassis)[0], (grad.row(1) * chassis)[0]]
        } else {
            [0.0, 0.0]
        };
        let radius = [p.wheel_radius_front, p.wheel_radius_rear];
        let inertia = [p.wheel_inertia_front, p.wheel_inertia_rear];
        let omega = [wf, wr];
        Ok(std::array::from_fn(|i| {
            let sliding = (omega[i] - phi[i]).clamp(-1.0, 1.0);
            let t = force_x[i] * radius[i] + inertia[i] * (feedforward[i] - self.lambda[i] * sliding);
            t.clamp(-self.torque_limit, self.torque_limit)
        }))
    }
}
