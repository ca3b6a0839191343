//! The fixed-order, stiffness-aware explicit integrator: the hot loop of the project.
//!
//! Classical RK4 whose substep follows the wheel-speed stiffness: each substep is
//! h = min(`max_step`, `stiffness_step` / ρ), where ρ is the model's fastest rate at the
//! substep's start ([`crate::BaseModel::step_rate`]): the wheel eigenvalue bound (≈ 560 s⁻¹ at
//! 7 m/s, growing as 1/V) or the rate at which a hard-driven wheel sweeps through its slip.
//! h ρ ≤ `stiffness_step` keeps RK4 well inside its stability region (|h λ| < 2.78) and
//! accurate on the fast wheel modes; `max_step` bounds the error of the slow chassis modes. The step count is recomputed each substep so that a control interval
//! always ends exactly on its boundary. Nothing is allocated.
//!
//! Accuracy (tested in `tests/accuracy.rs`): over 1 s at a 10 ms control step, from starts
//! with V in [2, 15] m/s, |β| ≤ 60°, wheels rolling, locked or spinning, under constant and
//! switching torques up to ±5 kN m, the relative state error
//! max_k |x_k − x_ref,k| / max(|x_ref,k|, 1) against RK4 at 10 µs stays below 1e-5 for as long
//! as an episode would run (until the car stalls below 1 m/s or spins past 90°). Measured worst
//! cases: 3.5e-6 (base) and 5.5e-6 (suspension model); `stiffness_step` 0.33 gives 9.9e-6, so
//! the default 0.28 keeps a margin. The worst regimes are wheels driven through lock and
//! reversal. Past the episode's end the bound does not hold: a car that has stalled
//! (V ≈ 0.15 m/s, wheels turning backwards) reaches 2.4e-5 whatever the step.

use crate::model::Dynamics;

/// Step-size rules of the integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Integrator {
    /// Longest substep, s.
    pub max_step: f64,
    /// Largest h λ allowed (dimensionless).
    pub stiffness_step: f64,
}

impl Default for Integrator {
    /// The defaults meet the accuracy bound of the module docs.
    fn default() -> Self {
        Self { max_step: 5e-3, stiffness_step: 0.28 }
    }
}

impl Integrator {
    /// A fixed-step RK4 with step `h` (s), ignoring stiffness: used as the reference.
    pub fn fixed(h: f64) -> Self {
        Self { max_step: h, stiffness_step: f64::INFINITY }
    }

    /// Advances `state` by `dt` seconds with constant `torques`; returns the substeps taken.
    pub fn advance<M: Dynamics<N>, const N: usize>(
        &self,
        model: &M,
        state: &mut [f64; N],
        torques: [f64; 2],
        dt: f64,
    ) -> usize {
        let mut remaining = dt;
        let mut substeps = 0;
        while remaining > dt * 1e-12 {
            let (k1, stiffness) = model.rates_and_stiffness(state, torques);
            let h_allowed = self.max_step.min(self.stiffness_step / stiffness.max(f64::MIN_POSITIVE));
            let count = (remaining / h_allowed).ceil().max(1.0);
            let h = remaining / count;
            rk4_step(model, state, torques, h, &k1);
            remaining -= h;
            substeps += 1;
        }
        substeps
    }
}

fn add_scaled<const N: usize>(x: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
    std::array::from_fn(|i| x[i] + h * k[i])
}

fn rk4_step<M: Dynamics<N>, const N: usize>(model: &M, x: &mut [f64; N], u: [f64; 2], h: f64, k1: &[f64; N]) {
    let k2 = model.rates(&add_scaled(x, k1, 0.5 * h), u);
    let k3 = model.rates(&add_scaled(x, &k2, 0.5 * h), u);
    let k4 = model.rates(&add_scaled(x, &k3, h), u);
    for i in 0..N {
        x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}
