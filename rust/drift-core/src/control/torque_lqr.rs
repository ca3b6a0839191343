//! A torque LQR at the control rate (docs/vehicles.md, docs/model.md §16): the wheel torques
//! fed back from the full state (V, β, r, ω_F, ω_R), designed on the torque-driven model's exact
//! linearisation at an equilibrium, discretised for a torque held over each control step, with
//! the torque limit in the input weight.
//!
//! The paper's design (§8–9) sets the slips with a fast wheel-speed loop and so needs wheels
//! that can follow it within a control step. Where the wheels are heavy for the car (the
//! 1/10-scale car: I_w / (m r²) 0.31 per axle, the paper car's 0.014), this design keeps the
//! wheel dynamics in the model instead: x_{k+1} = A_d x_k + B_d u_k with
//! (A_d, B_d) = the zero-order-hold discretisation of (A, B) over the control step Δt, and
//! u_k = −K x_k minimising Σ xᵀQx + uᵀRu (the discrete algebraic Riccati equation).

use nalgebra::{Complex, SMatrix, SVector};
use num_dual::{jacobian, DualSVec64};

use crate::equilibrium::{torque_model_jacobian, Equilibrium};
use crate::error::{require_positive, DriftError, Result};
use crate::model::PlanarModel;
use crate::params::VehicleParams;

/// Diagonal weights of the torque LQR.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueLqrWeights {
    /// Q = diag(q): weights of the (V, β, r, ω_F, ω_R) errors (≥ 0).
    pub q: [f64; 5],
    /// R = diag(r): weights of the torque deviations (T_F, T_R) from the equilibrium's (> 0).
    pub r: [f64; 2],
}

/// Riccati iterations before the design is refused.
const RICCATI_ITERATIONS: usize = 200_000;

/// The torque LQR of one equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueLqr {
    /// Target state (V*, β*, r*, ω_F*, ω_R*).
    pub target: [f64; 5],
    /// Equilibrium torques (T_F*, T_R*), N m.
    pub equilibrium_torques: [f64; 2],
    /// Gain K: torques T = T* − K (x − x*), clipped to ±`torque_limit`.
    pub k: SMatrix<f64, 2, 5>,
    /// The discretised model (A_d, B_d) the gain was designed on.
    pub a: SMatrix<f64, 5, 5>,
    /// Input matrix B_d.
    pub b: SMatrix<f64, 5, 2>,
    /// Output clip, N m.
    pub torque_limit: f64,
}

impl TorqueLqr {
    /// Designs the gain at `eq` (on the equations it is a steady state of) with the nominal
    /// car `params`, weights `weights`, control step `dt` (s) and `torque_limit` (N m).
    pub fn new(
        eq: &Equilibrium,
        params: &VehicleParams,
        weights: TorqueLqrWeights,
        dt: f64,
        torque_limit: f64,
    ) -> Result<Self> {
        require_positive("dt", dt)?;
        require_positive("torque_limit", torque_limit)?;
        if weights.q.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(DriftError::invalid("q", format!("got {:?}, weights must be finite and >= 0", weights.q)));
        }
        if weights.r.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(DriftError::invalid("r", format!("got {:?}, weights must be finite and > 0", weights.r)));
        }
        let model = PlanarModel::new(eq.model, params.clone(), eq.steering)?;
        let (state, torques) = (eq.state(), eq.torques());
        let a = torque_model_jacobian(&model, state, torques);
        let (_, b) = jacobian(
            |u: SVector<DualSVec64<2>, 2>| SVector::from(model.rates_polar(state.map(DualSVec64::from), [u[0], u[1]])),
            &SVector::from(torques),
        );
        // Zero-order hold: exp([[A, B], [0, 0]] Δt) = [[A_d, B_d], [0, I]].
        let mut augmented = SMatrix::<f64, 7, 7>::zeros();
        augmented.fixed_view_mut::<5, 5>(0, 0).copy_from(&(a * dt));
        augmented.fixed_view_mut::<5, 2>(0, 5).copy_from(&(b * dt));
        let held = augmented.exp();
        let (ad, bd): (SMatrix<f64, 5, 5>, SMatrix<f64, 5, 2>) =
            (held.fixed_view::<5, 5>(0, 0).into(), held.fixed_view::<5, 2>(0, 5).into());
        let fail = |reason: String| DriftError::ControllerDesign { reason };
        if ad.iter().chain(bd.iter()).any(|v| !v.is_finite()) {
            return Err(fail("the discretised model is not finite".into()));
        }
        let q = SMatrix::<f64, 5, 5>::from_diagonal(&weights.q.into());
        let r = SMatrix::<f64, 2, 2>::from_diagonal(&weights.r.into());
        let gain = |p: &SMatrix<f64, 5, 5>| -> Option<SMatrix<f64, 2, 5>> {
            (r + bd.transpose() * p * bd).lu().solve(&(bd.transpose() * p * ad))
        };
        let mut p = q;
        let mut converged = false;
        for _ in 0..RICCATI_ITERATIONS {
            let k = gain(&p).ok_or_else(|| fail("R + B'PB is singular".into()))?;
            let next = q + ad.transpose() * p * (ad - bd * k);
            let next = (next + next.transpose()) * 0.5;
            let change = (next - p).norm() / next.norm().max(f64::MIN_POSITIVE);
            p = next;
            if !change.is_finite() {
                return Err(fail("the Riccati iteration diverged".into()));
            }
            if change < 1e-13 {
                converged = true;
                break;
            }
        }
        if !converged {
            return Err(fail("the discrete Riccati iteration did not converge (not stabilisable?)".into()));
        }
        let k = gain(&p).ok_or_else(|| fail("R + B'PB is singular".into()))?;
        let closed: [Complex<f64>; 5] = (ad - bd * k).complex_eigenvalues().into();
        if closed.iter().any(|e| e.norm() >= 1.0) {
            return Err(fail("A_d - B_d K keeps an eigenvalue on or outside the unit circle".into()));
        }
        Ok(Self { target: state, equilibrium_torques: torques, k, a: ad, b: bd, torque_limit })
    }

    /// Torques (T_F, T_R), N m, for the measured state (V, β, r, ω_F, ω_R).
    pub fn torques(&self, state: [f64; 5]) -> Result<[f64; 2]> {
        if let Some(bad) = state.iter().find(|v| !v.is_finite()) {
            return Err(DriftError::invalid_argument("state", *bad, "must be finite"));
        }
        let err = SVector::<f64, 5>::from(std::array::from_fn(|i| state[i] - self.target[i]));
        let u = self.k * err;
        Ok(std::array::from_fn(|i| (self.equilibrium_torques[i] - u[i]).clamp(-self.torque_limit, self.torque_limit)))
    }

    /// Moduli of the discrete closed loop's eigenvalues, by descending size (all below 1).
    pub fn closed_loop_radii(&self) -> [f64; 5] {
        let e: [Complex<f64>; 5] = (self.a - self.b * self.k).complex_eigenvalues().into();
        let mut radii = e.map(|z| z.norm());
        radii.sort_by(|x, y| y.total_cmp(x));
        radii
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drifting_equilibrium;
    use crate::integrate::Integrator;
    use crate::sim::{closed_loop, ModelKind};

    /// On the 1/10-scale car at 100 Hz, from the paper case (b)'s start scaled to it (where the
    /// paper's design fails), the torque LQR settles the drift.
    #[test]
    fn it_holds_the_small_cars_case_b_at_100_hz() {
        let params = VehicleParams::tenth_scale();
        let eq = drifting_equilibrium(0.9108, 1.4788, (-51.0f64).to_radians(), &params).unwrap();
        let weights = TorqueLqrWeights {
            q: [1.0 / 0.05f64.powi(2), 1.0 / 0.035f64.powi(2), 1.0 / 0.16f64.powi(2), 0.01, 0.01],
            r: [1.0; 2],
        };
        let ctrl = TorqueLqr::new(&eq, &params, weights, 0.01, 1.078).unwrap();
        assert!(ctrl.closed_loop_radii()[0] < 1.0);
        let start = [eq.speed * 1.1, eq.sideslip * 0.9, eq.yaw_rate * 1.1];
        let rolling = crate::sim::rolling_wheel_speeds(&params, eq.steering, start[0], start[1], start[2]).unwrap();
        let initial = [start[0], start[1], start[2], rolling[0], rolling[1]];
        let (rows, _) =
            closed_loop(&params, eq.steering, initial, ModelKind::Base, 0.01, 500, &Integrator::default(), |_, x| {
                ctrl.torques(x)
            })
            .unwrap();
        let last = &rows[rows.len() - 8..rows.len() - 3];
        assert!((last[0] - eq.speed).abs() < 0.01 && (last[1] - eq.sideslip).abs() < 0.01, "ended at {last:?}");
        assert!(ctrl.torques([f64::NAN, 0.0, 0.0, 0.0, 0.0]).is_err());
        let bad = TorqueLqrWeights { r: [0.0, 1.0], ..weights };
        assert!(TorqueLqr::new(&eq, &params, bad, 0.01, 1.078).is_err());
    }
}
