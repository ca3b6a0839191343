//! The integrator: the hot loop of the project.
//!
//! Adaptive Dormand–Prince 5(4) with local extrapolation: each step's embedded error
//! estimate must be at most `tolerance` · max(|x_k|, |x_k,new|, 1) in every component, the
//! step is rescaled by 0.9 (1/err)^(1/5) (between 0.2x and 5x) after every attempt, and the
//! last step of a control interval is cut to end exactly on its boundary. Every control
//! interval starts afresh from `first_step` (the torques jump there), so a step depends only
//! on the state and torques: no hidden integrator state to snapshot. Nothing is allocated.
//!
//! Why adaptive: the wheel speeds are stiff only while a tire is in its small-slip region
//! and the hard regimes (a wheel driven through lock or reversal) last a few milliseconds;
//! a fixed step rule has to be small everywhere for them, an error estimate pays for them
//! only where they happen.
//!
//! Accuracy (tested in `tests/accuracy.rs`): over 1 s at a 10 ms control step, from starts
//! with V in [2, 15] m/s, |β| ≤ 60°, wheels rolling, locked or spinning, under constant and
//! switching torques up to ±5 kN m, the relative state error
//! max_k |x_k − x_ref,k| / max(|x_ref,k|, 1) against RK4 at 10 µs stays below 1e-5 for as long
//! as an episode would run (until the car stalls below 1 m/s or spins past 90°). Measured
//! worst cases: 8.4e-8 (base) and 5.2e-7 (suspension model). A car that has stalled
//! (V ≈ 0.15 m/s, wheels turning backwards) reaches 2.4e-5, but there RK4 at 5 µs and at
//! 10 µs differ by as much: the reference is not converged.

use crate::model::Dynamics;

/// How to advance the model over one control interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4) (module docs).
    Adaptive {
        /// Local error allowed per step, relative to max(|x_k|, 1).
        tolerance: f64,
        /// First trial step of each control interval, s.
        first_step: f64,
    },
    /// Classical RK4 with a fixed step: the reference.
    Rk4 {
        /// Step, s (shortened so that a whole number of steps fills each interval).
        step: f64,
    },
}

impl Default for Integrator {
    /// The defaults meet the accuracy bound of the module docs.
    fn default() -> Self {
        Self::Adaptive { tolerance: 1e-9, first_step: 1e-3 }
    }
}

/// Shortest step the adaptive scheme takes, s: it accepts a step this short whatever its
/// error estimate, so that an interval always ends.
const MIN_STEP: f64 = 1e-8;

impl Integrator {
    /// A fixed-step RK4 with step `h` (s): used as the reference.
    pub fn fixed(h: f64) -> Self {
        Self::Rk4 { step: h }
    }

    /// Advances `state` by `dt` seconds with constant `torques`; returns the model
    /// evaluations it took.
    pub fn advance<M: Dynamics<N>, const N: usize>(
        &self,
        model: &M,
        state: &mut [f64; N],
        torques: [f64; 2],
        dt: f64,
    ) -> usize {
        match *self {
            Self::Rk4 { step } => {
                let count = (dt / step).ceil().max(1.0) as usize;
                let h = dt / count as f64;
                for _ in 0..count {
                    rk4_step(model, state, torques, h);
                }
                4 * count
            }
            Self::Adaptive { tolerance, first_step } => dopri5(model, state, torques, dt, tolerance, first_step),
        }
    }
}

fn add_scaled<const N: usize>(x: &[f64; N], k: &[f64; N], h: f64) -> [f64; N] {
    std::array::from_fn(|i| x[i] + h * k[i])
}

fn rk4_step<M: Dynamics<N>, const N: usize>(model: &M, x: &mut [f64; N], u: [f64; 2], h: f64) {
    let k1 = model.rates(x, u);
    let k2 = model.rates(&add_scaled(x, &k1, 0.5 * h), u);
    let k3 = model.rates(&add_scaled(x, &k2, 0.5 * h), u);
    let k4 = model.rates(&add_scaled(x, &k3, h), u);
    for i in 0..N {
        x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
}

// Dormand–Prince 5(4) coefficients (a_ij; the last row is also the fifth-order weights).
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Fifth- minus fourth-order weights: the local error estimate.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

fn dopri5<M: Dynamics<N>, const N: usize>(
    model: &M,
    x: &mut [f64; N],
    u: [f64; 2],
    dt: f64,
    tolerance: f64,
    first_step: f64,
) -> usize {
    let mut k1 = model.rates(x, u);
    let mut evaluations = 1;
    let mut h = first_step.min(dt);
    let mut remaining = dt;
    loop {
        let last = h >= remaining * (1.0 - 1e-9);
        if last {
            h = remaining;
        }
        let y = *x;
        let k2 = model.rates(&std::array::from_fn(|i| y[i] + h * (A21 * k1[i])), u);
        let k3 = model.rates(&std::array::from_fn(|i| y[i] + h * (A31 * k1[i] + A32 * k2[i])), u);
        let k4 = model.rates(&std::array::from_fn(|i| y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i])), u);
        let k5 = model.rates(
            &std::array::from_fn(|i| y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i])),
            u,
        );
        let k6 = model.rates(
            &std::array::from_fn(|i| y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i])),
            u,
        );
        let next: [f64; N] =
            std::array::from_fn(|i| y[i] + h * (B1 * k1[i] + B3 * k3[i] + B4 * k4[i] + B5 * k5[i] + B6 * k6[i]));
        if next.iter().any(|v| !v.is_finite()) {
            // Nothing to adapt to: hand the non-finite state to the caller, which reports it.
            *x = next;
            return evaluations + 5;
        }
        let k7 = model.rates(&next, u);
        evaluations += 6;
        let mut err: f64 = 0.0;
        for i in 0..N {
            let e = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
            err = err.max(e.abs() / (y[i].abs().max(next[i].abs()).max(1.0)));
        }
        err /= tolerance;
        if err <= 1.0 || h <= MIN_STEP {
            *x = next;
            k1 = k7;
            remaining -= h;
            if last {
                return evaluations;
            }
            h *= (0.9 * err.powf(-0.2)).clamp(0.2, 5.0);
        } else {
            h = (h * (0.9 * err.powf(-0.2)).max(0.2)).max(MIN_STEP);
        }
    }
}

