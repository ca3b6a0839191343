//! The integrator: the hot loop of the project.
//!
//! Adaptive Dormand–Prince 5(4) with local extrapolation, in generalized-Lawson form for the
//! wheel speeds. Each step takes the wheels' self-derivatives λ_w = ∂ω̇_w/∂ω_w at its start
//! (one forward difference) as a linear part L that is integrated exactly: with f₀ the rates
//! there, x(t) = x₀ + t φ₁(tL) f₀ + e^{tL} y(t), φ₁(z) = (e^z − 1)/z, and the Dormand–Prince
//! stages advance y′ = e^{−tL} n(x), where n(x) = f(x) − f₀ − L (x − x₀) is what the
//! linearisation misses. A torque jump starts a wheel-speed transient of a few milliseconds
//! that is nearly linear while the tire is below its friction peak; in this form it costs no
//! small steps. Only damped modes with h |λ| ≤ 2 are used (a wheel near lock changes its
//! linearisation within a step; there L = 0 and the step is plain Dormand–Prince); the chassis
//! and pose components always have L = 0.
//!
//! Each step's embedded error estimate (mapped back to x) must be at most
//! `tolerance` · max(|x_k|, |x_k,new|, 1) in every component, the step is rescaled by
//! 0.9 (1/err)^(1/5) (between 0.2x and 5x) after every attempt, and the last step of a control
//! interval is cut to end exactly on its boundary. Every control interval starts afresh from
//! `first_step` (the torques jump there), so a step depends only on the state and torques: no
//! hidden integrator state to snapshot. Nothing is allocated. [`crate::lanes`] runs the same
//! scheme on SIMD lanes for the batch's base model, with the same results bit for bit.
//!
//! Accuracy (tested in `tests/accuracy.rs`): over 1 s at a 10 ms control step, from starts
//! with V in [2, 15] m/s, |β| ≤ 60°, wheels rolling, locked or spinning, under constant and
//! switching torques up to ±5 kN m, the relative state error
//! max_k |x_k − x_ref,k| / max(|x_ref,k|, 1) against RK4 at 10 µs stays below 1e-5 for as long
//! as an episode would run (until the car stalls below 1 m/s or spins past 90°). Measured
//! worst cases: 3.5e-7 (base), 2.5e-6 (suspension model) and 4.6e-7 (base with the steering
//! as an input, commands switching every step). A car that has stalled
//! (V ≈ 0.15 m/s, wheels turning backwards) reaches 2.4e-5, but there RK4 at 5 µs and at
//! 10 µs differ by as much: the reference is not converged.

use crate::error::{DriftError, Result};
use crate::model::{pose_derivatives, Dynamics, POSE, WHEEL_SPEEDS};
use crate::{each, Scalar};

/// How to advance the model over one control interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Integrator {
    /// Adaptive Dormand–Prince 5(4) (module docs).
    Adaptive {
        /// Local error allowed per step, relative to max(|x_k|, 1).
        tolerance: f64,
        /// First trial step of each control interval, s.
        first_step: f64,
        /// How the pose (X, Y, ψ) is integrated.
        pose: PoseMethod,
    },
    /// Classical RK4 with a fixed step: the reference.
    Rk4 {
        /// Step, s (shortened so that a whole number of steps fills each interval).
        step: f64,
    },
}

/// How the adaptive scheme integrates the pose (X, Y, ψ), which nothing else depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PoseMethod {
    /// In the Dormand–Prince stages with the rest of the state, inside the error control.
    Stages,
    /// Outside the stages and the error control: after each accepted step, by the two-point
    /// Hermite quadrature x₁ = x₀ + h/2 (ẋ₀ + ẋ₁) + h²/12 (ẍ₀ − ẍ₁) (fourth order) from
    /// the step's ends, ψ first, then X and Y at the new heading. One sine and cosine per step
    /// instead of one per stage, and the pose no longer sets the step size.
    Quadrature,
}

impl Default for Integrator {
    /// The defaults meet the accuracy bound of the module docs.
    fn default() -> Self {
        Self::Adaptive { tolerance: 1e-9, first_step: 1e-3, pose: PoseMethod::Stages }
    }
}

/// Shortest step the adaptive scheme takes, s. A step this short that still misses the
/// tolerance is an error ([`DriftError::StepTooSmall`]): an interval either ends in at most
/// dt / MIN_STEP steps or fails, it never crawls on.
pub const MIN_STEP: f64 = 1e-8;

impl Integrator {
    /// The default adaptive scheme with the pose integrated by `pose`.
    pub fn with_pose(pose: PoseMethod) -> Self {
        match Self::default() {
            Self::Adaptive { tolerance, first_step, .. } => Self::Adaptive { tolerance, first_step, pose },
            fixed => fixed,
        }
    }

    /// A fixed-step RK4 with step `h` (s): used as the reference.
    pub fn fixed(h: f64) -> Self {
        Self::Rk4 { step: h }
    }

    /// Advances `state` by `dt` seconds with constant `torques`; returns the model
    /// evaluations it took, or [`DriftError::StepTooSmall`] if the adaptive scheme would need a
    /// step below [`MIN_STEP`].
    pub fn advance<M: Dynamics<N>, const N: usize>(
        &self,
        model: &M,
        state: &mut [f64; N],
        torques: [f64; 2],
        dt: f64,
    ) -> Result<usize> {
        match *self {
            Self::Rk4 { step } => {
                let count = (dt / step).ceil().max(1.0) as usize;
                let h = dt / count as f64;
                for _ in 0..count {
                    rk4_step(model, state, torques, h);
                }
                Ok(4 * count)
            }
            Self::Adaptive { tolerance, first_step, pose } => {
                dopri5(model, state, torques, dt, tolerance, first_step, pose)
            }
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

// Dormand–Prince 5(4) coefficients: nodes c_i, a_ij, fifth-order weights b_i. The terms in
// k₁ drop out: in Lawson form k₁ = 0.
pub(crate) const C2: f64 = 1.0 / 5.0;
pub(crate) const C3: f64 = 3.0 / 10.0;
pub(crate) const C4: f64 = 4.0 / 5.0;
pub(crate) const C5: f64 = 8.0 / 9.0;
pub(crate) const A32: f64 = 9.0 / 40.0;
pub(crate) const A42: f64 = -56.0 / 15.0;
pub(crate) const A43: f64 = 32.0 / 9.0;
pub(crate) const A52: f64 = -25360.0 / 2187.0;
pub(crate) const A53: f64 = 64448.0 / 6561.0;
pub(crate) const A54: f64 = -212.0 / 729.0;
pub(crate) const A62: f64 = -355.0 / 33.0;
pub(crate) const A63: f64 = 46732.0 / 5247.0;
pub(crate) const A64: f64 = 49.0 / 176.0;
pub(crate) const A65: f64 = -5103.0 / 18656.0;
pub(crate) const B3: f64 = 500.0 / 1113.0;
pub(crate) const B4: f64 = 125.0 / 192.0;
pub(crate) const B5: f64 = -2187.0 / 6784.0;
pub(crate) const B6: f64 = 11.0 / 84.0;
// Fifth- minus fourth-order weights: the local error estimate.
pub(crate) const E3: f64 = -71.0 / 16695.0;
pub(crate) const E4: f64 = 71.0 / 1920.0;
pub(crate) const E5: f64 = -17253.0 / 339200.0;
pub(crate) const E6: f64 = 22.0 / 525.0;
pub(crate) const E7: f64 = -1.0 / 40.0;

/// Largest h |λ| a wheel's linear part may have; a faster mode (a wheel near lock, where the
/// linearisation changes within the step) is left to the plain Dormand–Prince stages.
const MAX_LINEAR_STEP: f64 = 2.0;

/// The linear part of one step: each wheel's λ_w = ∂ω̇_w/∂ω_w (zero when not used) and, at a
/// stage fraction c, e^{c h λ} and φ₁(c h λ) = (e^{c h λ} − 1)/(c h λ).
#[derive(Debug, Clone, Copy)]
pub(crate) struct WheelLinearPart {
    pub(crate) lambda: [f64; 2],
    h: f64,
}

impl WheelLinearPart {
    #[inline]
    pub(crate) fn new(lambda: [f64; 2], h: f64) -> Self {
        // Only damped modes, and only as fast as the step can follow.
        let lambda = lambda.map(|l| if l < 0.0 && -l * h <= MAX_LINEAR_STEP { l } else { 0.0 });
        Self { lambda, h }
    }

    #[inline]
    pub(crate) fn at(&self, c: f64) -> ([f64; 2], [f64; 2]) {
        let mut exp = [1.0; 2];
        let mut phi1 = [1.0; 2];
        for w in 0..2 {
            let z = c * self.h * self.lambda[w];
            if z != 0.0 {
                let m = z.exp_m1();
                exp[w] = m + 1.0;
                phi1[w] = m / z;
            }
        }
        (exp, phi1)
    }
}

// The step control, shared with the SIMD lanes (crate::lanes), which take each lane's
// decisions with these same functions.

/// Whether a step of `h` reaches the end of the interval's `remaining` time (and is cut to it).
#[inline]
pub(crate) fn is_last_step(h: f64, remaining: f64) -> bool {
    h >= remaining * (1.0 - 1e-9)
}

/// The step's error relative to the tolerance (accepted when ≤ 1): the largest
/// |estimate_k| / max(|x0_k|, |next_k|, 1), the pose left out when it is integrated by quadrature.
#[inline]
pub(crate) fn error_ratio<const N: usize>(
    estimate: &[f64; N],
    x0: &[f64; N],
    next: &[f64; N],
    tolerance: f64,
    pose: PoseMethod,
) -> f64 {
    (0..N)
        .filter(|i| !(pose == PoseMethod::Quadrature && POSE.contains(i)))
        .map(|i| estimate[i].abs() / (x0[i].abs().max(next[i].abs()).max(1.0)))
        .fold(0.0, f64::max)
        / tolerance
}

/// The next step after a step of `h` accepted with error ratio `err`.
#[inline]
pub(crate) fn grown_step(h: f64, err: f64) -> f64 {
    h * (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
}

/// The retry after a step of `h` rejected with error ratio `err`, or the error when `h` is
/// already the shortest step ([`MIN_STEP`]); `lambda` is the step's wheel self-derivatives.
#[inline]
pub(crate) fn retried_step(h: f64, err: f64, lambda: [f64; 2]) -> Result<f64> {
    if h <= MIN_STEP {
        return Err(DriftError::StepTooSmall {
            min_step: MIN_STEP,
            reason: format!(
                "the model is too stiff outside the wheels, whose self-derivatives ({lambda:?} 1/s) the \
                 integrator takes exactly: check the plant's masses and inertias"
            ),
        });
    }
    Ok((h * (0.9 * err.powf(-0.2)).max(0.2)).max(MIN_STEP))
}

/// The model's rates as a step evaluates them, on any [`Scalar`]: a trait, not a closure, so
/// that the lanes' AVX2 build inlines it (a closure is compiled on its own, without the
/// caller's target features).
pub(crate) trait Rates<T, const N: usize> {
    fn at(&self, x: &[T; N]) -> [T; N];
}

/// A plant's rates under constant torques, the pose left out when the quadrature integrates it.
struct PlantRates<'a, M> {
    model: &'a M,
    torques: [f64; 2],
    quadrature: bool,
}

impl<M: Dynamics<N>, const N: usize> Rates<f64, N> for PlantRates<'_, M> {
    #[inline(always)]
    fn at(&self, x: &[f64; N]) -> [f64; N] {
        if self.quadrature {
            self.model.rates_without_pose(x, self.torques)
        } else {
            self.model.rates(x, self.torques)
        }
    }
}

/// The fractions of a step at which its stages need the linear part's factors: c₂ … c₅, then
/// the step's end (stages 6 and 7 and the error estimate).
pub(crate) const NODES: [f64; 5] = [C2, C3, C4, C5, 1.0];

/// One attempt at a step: the state at its end, the rates there, and the error estimate
/// mapped back to x.
pub(crate) struct Attempt<T, const N: usize> {
    pub(crate) next: [T; N],
    pub(crate) f_next: [T; N],
    pub(crate) estimate: [T; N],
}

/// What a step's stages share: the rates, the step's start (x₀, f₀), its length and its linear
/// part. Written over [`Scalar`], so the scalar path and the lanes run the same arithmetic.
pub(crate) struct LawsonStep<'a, T, R, const N: usize> {
    pub(crate) rates: &'a R,
    pub(crate) x0: &'a [T; N],
    pub(crate) f0: &'a [T; N],
    pub(crate) h: T,
    /// Each wheel's λ_w ([`WheelLinearPart`]; zero where not used).
    pub(crate) lambda: &'a [T; 2],
}

impl<T: Scalar, R: Rates<T, N>, const N: usize> LawsonStep<'_, T, R, N> {
    /// The stage at fraction c (with the linear part's factors there) from the Lawson
    /// variable y: its rate k = e^{−chL} n(X), f(X), X.
    #[inline(always)]
    fn stage(&self, c: f64, (exp, phi1): ([T; 2], [T; 2]), y: [T; N]) -> ([T; N], [T; N], [T; N]) {
        let (x0, f0) = (self.x0, self.f0);
        let ch = self.h * c;
        let mut at: [T; N] = each(|i| x0[i] + ch * f0[i] + y[i]);
        for (w, &i) in WHEEL_SPEEDS.iter().enumerate() {
            at[i] = x0[i] + ch * phi1[w] * f0[i] + exp[w] * y[i];
        }
        let f = self.rates.at(&at);
        let mut k: [T; N] = each(|i| f[i] - f0[i]);
        for (w, &i) in WHEEL_SPEEDS.iter().enumerate() {
            k[i] = (f[i] - f0[i] - self.lambda[w] * (at[i] - x0[i])) / exp[w];
        }
        (k, f, at)
    }

    /// The step's six new stages (k₁ = n(x₀) = 0) with the linear part's `factors`
    /// (e^{chL}, φ₁(chL)) at each of [`NODES`].
    #[inline(always)]
    pub(crate) fn attempt(&self, factors: [([T; 2], [T; 2]); 5]) -> Attempt<T, N> {
        let [f2, f3, f4, f5, end] = factors;
        let h = self.h;
        let (k2, _, _) = self.stage(C2, f2, [T::splat(0.0); N]);
        let (k3, _, _) = self.stage(C3, f3, each(|i| h * (k2[i] * A32)));
        let (k4, _, _) = self.stage(C4, f4, each(|i| h * (k2[i] * A42 + k3[i] * A43)));
        let (k5, _, _) = self.stage(C5, f5, each(|i| h * (k2[i] * A52 + k3[i] * A53 + k4[i] * A54)));
        let (k6, _, _) = self.stage(1.0, end, each(|i| h * (k2[i] * A62 + k3[i] * A63 + k4[i] * A64 + k5[i] * A65)));
        let y_next: [T; N] = each(|i| h * (k3[i] * B3 + k4[i] * B4 + k5[i] * B5 + k6[i] * B6));
        let (k7, f_next, next) = self.stage(1.0, end, y_next);
        // The estimate is y's; x's is e^{hL} times it.
        let mut estimate: [T; N] = each(|i| h * (k3[i] * E3 + k4[i] * E4 + k5[i] * E5 + k6[i] * E6 + k7[i] * E7));
        for (w, &i) in WHEEL_SPEEDS.iter().enumerate() {
            estimate[i] = estimate[i] * end.0[w];
        }
        Attempt { next, f_next, estimate }
    }
}

/// One interval of the Dormand–Prince 5(4) pair in generalized-Lawson form (module docs):
/// x(t) = x₀ + t φ₁(tL) f₀ + e^{tL} y(t), with y′ = e^{−tL} n(x), n(x) = f(x) − f₀ − L (x − x₀),
/// L the wheels' self-derivatives. The stages ([`LawsonStep`]) are those of y.
fn dopri5<M: Dynamics<N>, const N: usize>(
    model: &M,
    x: &mut [f64; N],
    u: [f64; 2],
    dt: f64,
    tolerance: f64,
    first_step: f64,
    pose: PoseMethod,
) -> Result<usize> {
    let quadrature = pose == PoseMethod::Quadrature;
    let rates = PlantRates { model, torques: u, quadrature };
    let mut f0 = rates.at(x);
    // The pose's derivatives at the step's start (used by the quadrature only).
    let mut pose_start = if quadrature { pose_at(x, &f0) } else { ([0.0; 3], [0.0; 3]) };
    let mut evaluations = 1;
    let mut h = first_step.min(dt);
    let mut remaining = dt;
    let mut lambda: Option<[f64; 2]> = None;
    loop {
        let last = is_last_step(h, remaining);
        if last {
            h = remaining;
        }
        let x0 = *x;
        let lambda_0 = *lambda.get_or_insert_with(|| {
            evaluations += 1;
            wheel_self_derivatives(&rates, &x0, &f0)
        });
        let linear = WheelLinearPart::new(lambda_0, h);
        let step = LawsonStep { rates: &rates, x0: &x0, f0: &f0, h, lambda: &linear.lambda };
        let Attempt { mut next, f_next, estimate } = step.attempt(NODES.map(|c| linear.at(c)));
        evaluations += 6;
        if next.iter().any(|v| !v.is_finite()) {
            // Nothing to adapt to: hand the non-finite state to the caller, which reports it.
            *x = next;
            return Ok(evaluations);
        }
        let err = error_ratio(&estimate, &x0, &next, tolerance, pose);
        if err <= 1.0 {
            if quadrature {
                pose_start = pose_quadrature(&x0, pose_start, &mut next, &f_next, h);
            }
            *x = next;
            f0 = f_next;
            lambda = None;
            remaining -= h;
            if last {
                return Ok(evaluations);
            }
            h = grown_step(h, err);
        } else {
            h = retried_step(h, err, lambda_0)?;
        }
    }
}

/// The pose's first and second derivatives at state `x` with rates `f`.
pub(crate) fn pose_at<const N: usize>(x: &[f64; N], f: &[f64; N]) -> ([f64; 3], [f64; 3]) {
    pose_derivatives([x[0], x[1], x[2]], [f[0], f[1], f[2]], x[POSE[2]])
}

/// [`PoseMethod::Quadrature`]: the pose at the end `x1` (rates `f1`) of a step of `h` from `x0`,
/// whose pose derivatives were `start`; writes it into `x1` and returns the derivatives there.
pub(crate) fn pose_quadrature<const N: usize>(
    x0: &[f64; N],
    start: ([f64; 3], [f64; 3]),
    x1: &mut [f64; N],
    f1: &[f64; N],
    h: f64,
) -> ([f64; 3], [f64; 3]) {
    let hermite = |k: usize, d0: ([f64; 3], [f64; 3]), d1: ([f64; 3], [f64; 3])| {
        x0[POSE[k]] + 0.5 * h * (d0.0[k] + d1.0[k]) + h * h / 12.0 * (d0.1[k] - d1.1[k])
    };
    // ψ̇ = r and ψ̈ = ṙ are known at the end before the heading is.
    let heading_rates = ([0.0, 0.0, x1[2]], [0.0, 0.0, f1[2]]);
    x1[POSE[2]] = hermite(2, start, heading_rates);
    let end = pose_at(x1, f1);
    for k in 0..2 {
        x1[POSE[k]] = hermite(k, start, end);
    }
    end
}

/// ∂ω̇_w/∂ω_w for both wheels from one forward difference of `rates` (both wheels perturbed at
/// once; the cross terms through the load transfer are small, and L need not be exact).
#[inline(always)]
pub(crate) fn wheel_self_derivatives<T: Scalar, const N: usize>(
    rates: &impl Rates<T, N>,
    x: &[T; N],
    f: &[T; N],
) -> [T; 2] {
    let step = WHEEL_SPEEDS.map(|i| x[i].abs().max(1.0) * 1e-6);
    let mut shifted = *x;
    for (w, &i) in WHEEL_SPEEDS.iter().enumerate() {
        shifted[i] = shifted[i] + step[w];
    }
    let g = rates.at(&shifted);
    each(|w| (g[WHEEL_SPEEDS[w]] - f[WHEEL_SPEEDS[w]]) / step[w])
}
