//! Slip-input LQR (docs/model.md §8): linearise the 3-state model (V, β, r) with the longitudinal slips
//! as inputs, exactly (dual numbers), and solve the continuous algebraic Riccati equation
//! AᵀP + PA − PBR⁻¹BᵀP + Q = 0 for the gain K = R⁻¹BᵀP.
//!
//! The Riccati solver: the matrix sign function of the Hamiltonian (Newton iteration with
//! determinant scaling) gives the stabilising solution, then Newton–Kleinman steps polish it
//! to rounding level. No allocation matters here: it runs once per controller.

use nalgebra::{Complex, DMatrix, SMatrix};

use crate::equilibrium::{slip_model_jacobians, Equilibrium};
use crate::error::{DriftError, Result};
use crate::model::PlanarModel;
use crate::params::VehicleParams;

/// Diagonal LQR weights on the state errors (V, β, r) and on the slip inputs (s_Fx, s_Rx).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrWeights {
    /// Q = diag(q): weights of (V − V*, β − β*, r − r*) (default 1, 10, 10, docs/model.md §8).
    pub q: [f64; 3],
    /// R = diag(r): weights of (s_Fx − s_Fx*, s_Rx − s_Rx*) (default 10, 10, docs/model.md §8).
    pub r: [f64; 2],
}

impl Default for LqrWeights {
    fn default() -> Self {
        Self { q: [1.0, 10.0, 10.0], r: [10.0, 10.0] }
    }
}

impl LqrWeights {
    fn validate(&self) -> Result<()> {
        let fail = |name: &str, v: &[f64], rule: &str| DriftError::invalid(name, format!("got {v:?}, {rule}"));
        if self.q.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err(fail("q", &self.q, "weights must be finite and >= 0"));
        }
        if self.r.iter().any(|v| !v.is_finite() || *v <= 0.0) {
            return Err(fail("r", &self.r, "weights must be finite and > 0"));
        }
        Ok(())
    }
}

/// The LQR of one equilibrium: its linearisation, Riccati solution and gain.
#[derive(Debug, Clone, PartialEq)]
pub struct SlipLqr {
    /// State Jacobian A = ∂(V̇, β̇, ṙ)/∂(V, β, r) at the equilibrium.
    pub a: SMatrix<f64, 3, 3>,
    /// Input Jacobian B = ∂(V̇, β̇, ṙ)/∂(s_Fx, s_Rx).
    pub b: SMatrix<f64, 3, 2>,
    /// The stabilising solution P of the Riccati equation.
    pub p: SMatrix<f64, 3, 3>,
    /// Gain K = R⁻¹BᵀP: slips u = −K (V − V*, β − β*, r − r*).
    pub k: SMatrix<f64, 2, 3>,
    /// The weights used.
    pub weights: LqrWeights,
}

impl SlipLqr {
    /// Designs the LQR at `eq` on the model of `params` with `weights`: on the slip-input
    /// equations of the model `eq` is a steady state of (`eq.model`).
    pub fn new(eq: &Equilibrium, params: &VehicleParams, weights: LqrWeights) -> Result<Self> {
        weights.validate()?;
        let model = PlanarModel::new(eq.model, params.clone(), eq.steering)?;
        let (a, b) = slip_model_jacobians(&model, [eq.speed, eq.sideslip, eq.yaw_rate], [eq.slip_front, eq.slip_rear]);
        let q = SMatrix::<f64, 3, 3>::from_diagonal(&weights.q.into());
        let r = SMatrix::<f64, 2, 2>::from_diagonal(&weights.r.into());
        let p_dyn = care(&dyn_of(&a), &dyn_of(&b), &dyn_of(&q), &dyn_of(&r))?;
        let p = SMatrix::<f64, 3, 3>::from_fn(|i, j| p_dyn[(i, j)]);
        let r_inv = SMatrix::<f64, 2, 2>::from_diagonal(&weights.r.map(|v| 1.0 / v).into());
        let k = r_inv * b.transpose() * p;
        Ok(Self { a, b, p, k, weights })
    }

    /// Eigenvalues of the closed loop A − BK, by descending real part.
    pub fn closed_loop_eigenvalues(&self) -> [Complex<f64>; 3] {
        let mut e: [Complex<f64>; 3] = (self.a - self.b * self.k).complex_eigenvalues().into();
        e.sort_by(|x, y| y.re.total_cmp(&x.re));
        e
    }

    /// Relative Riccati residual ‖AᵀP + PA − PBR⁻¹BᵀP + Q‖ / (sum of the terms' norms).
    pub fn riccati_residual(&self) -> f64 {
        let q = dyn_of(&SMatrix::<f64, 3, 3>::from_diagonal(&self.weights.q.into()));
        let r = dyn_of(&SMatrix::<f64, 2, 2>::from_diagonal(&self.weights.r.into()));
        riccati_residual(&dyn_of(&self.a), &dyn_of(&self.b), &q, &r, &dyn_of(&self.p))
    }
}

fn dyn_of<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[(i, j)])
}

/// Relative residual of the continuous algebraic Riccati equation at `p`.
pub fn riccati_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let Some(r_inv) = r.clone().try_inverse() else { return f64::INFINITY };
    let at_p = a.transpose() * p;
    let p_a = p * a;
    let quad = p * b * r_inv * b.transpose() * p;
    let res = &at_p + &p_a - &quad + q;
    res.norm() / (at_p.norm() + p_a.norm() + quad.norm() + q.norm())
}

/// The stabilising solution P of AᵀP + PA − PBR⁻¹BᵀP + Q = 0 (Q ⪰ 0, R ≻ 0).
pub fn care(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let fail = |reason: &str| DriftError::ControllerDesign { reason: reason.to_owned() };
    let r_inv = r.clone().try_inverse().ok_or_else(|| fail("R is singular"))?;
    let g = b * &r_inv * b.transpose();

    // Hamiltonian H = [[A, −G], [−Q, −Aᵀ]]; its sign function W splits the stable subspace.
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut w = h;
    let mut converged = false;
    for _ in 0..100 {
        let det = w.determinant().abs();
        let inv = w.clone().try_inverse().ok_or_else(|| {
            fail("the Hamiltonian has eigenvalues on the imaginary axis (not stabilisable or not detectable)")
        })?;
        let c = if det > 0.0 && det.is_finite() { det.powf(-1.0 / (2 * n) as f64) } else { 1.0 };
        let next = (&w * c + inv / c) * 0.5;
        let change = (&next - &w).norm() / next.norm();
        w = next;
        if change < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged || w.iter().any(|v| !v.is_finite()) {
        return Err(fail("the matrix sign iteration did not converge"));
    }
    // [W12; W22 + I] P = −[W11 + I; W21], solved in the least-squares sense.
    let eye = DMatrix::<f64>::identity(n, n);
    let mut m = DMatrix::<f64>::zeros(2 * n, n);
    m.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    m.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(w.view((0, 0), (n, n)) + &eye));
    rhs.view_mut((n, 0), (n, n)).copy_from(&w.view((n, 0), (n, n)));
    let normal = m.transpose() * &m;
    let mut p = -(normal.try_inverse().ok_or_else(|| fail("degenerate stable subspace"))? * m.transpose() * rhs);
    p = (&p + p.transpose()) * 0.5;

    // Newton–Kleinman polish: (A − GP)ᵀ P⁺ + P⁺ (A − GP) = −(Q + P G P).
    for _ in 0..4 {
        let closed = a - &g * &p;
        let rhs = -(q + &p * &g * &p);
        match lyapunov(&closed, &rhs) {
            Some(next) => p = (&next + next.transpose()) * 0.5,
            None => break,
        }
    }
    if p.iter().any(|v| !v.is_finite()) {
        return Err(fail("non-finite Riccati solution"));
    }
    let closed = a - &g * &p;
    if closed.complex_eigenvalues().iter().any(|e| e.re >= 0.0) {
        return Err(fail("no stabilising solution: A − BK keeps an eigenvalue with Re >= 0"));
    }
    Ok(p)
}

/// Solves Aᵀ X + X A = C by the Kronecker form (small n only).
fn lyapunov(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    // vec(AᵀX) = (I ⊗ Aᵀ) vec X, vec(XA) = (Aᵀ ⊗ I) vec X (column-major vec).
    let op = eye.kronecker(&at) + at.kronecker(&eye);
    let x = op.lu().solve(&DMatrix::from_column_slice(n * n, 1, c.as_slice()))?;
    Some(DMatrix::from_column_slice(n, n, x.as_slice()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scalar_riccati_has_the_closed_form() {
        // a p + p a − p² b²/r + q = 0 → p = r (a + sqrt(a² + b² q / r)) / b².
        let (a, b, q, r) = (0.7, 2.0, 3.0, 0.5);
        let p = care(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DMatrix::from_element(1, 1, q),
            &DMatrix::from_element(1, 1, r),
        )
        .unwrap();
        let want = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
        assert!((p[(0, 0)] - want).abs() < 1e-13 * want);
    }

    #[test]
    fn uncontrollable_unstable_mode_is_an_error() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let err = care(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).unwrap_err();
        assert!(matches!(err, DriftError::ControllerDesign { .. }), "{err}");
    }
}
