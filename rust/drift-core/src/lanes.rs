//! The batch's integrator on SIMD lanes: [`LANES`] envs of the base model or of the four-wheel
//! model (either also with the steering angle as a state, as [`crate::model::Steered`] has it),
//! or of the suspension model, advanced together, one per lane of an `f64` vector, by the
//! adaptive scheme of [`crate::integrate`].
//!
//! Each lane keeps its own step size, accepts or rejects its own steps, and when its env's
//! control interval ends it takes the next env of the batch at once ("lane refill"), so the
//! lanes stay busy although the envs need different numbers of steps. The envs whose last
//! interval took the most evaluations go first, so that few lanes idle at the batch's end.
//! Every operation is the scalar path's, in the same order, lane by lane: the model's equations
//! (the tire and its polynomial atan and sin, [`SingleTrack`], [`FourWheel`], [`Suspension`],
//! the rack and the pose) and a step's stages (the wheels' self-derivatives and
//! `integrate::LawsonStep`) are the scalar path's own code, written over [`Scalar`] and run
//! here on the lane vector `V`; this module holds only what is about lanes. Where the scalar
//! path calls libm (exp_m1 and powf in the step control, sin and cos of the heading, the
//! steering angle and the pitch, the rack's tanh, atan in the tire's curvature term) each lane
//! calls it. The step control (the linear part, the error ratio, the step sizes) is the scalar
//! path's functions, called per lane. So a lane's trajectory, its evaluation count and its
//! errors are those of [`Integrator::advance`](crate::integrate::Integrator::advance) bit for
//! bit (tested), and no result depends on which path stepped an env.
//!
//! The vector width is what the compiler makes of `[f64; LANES]` arithmetic: AVX2 where the
//! CPU has it (detected at run time), SSE2 otherwise.

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::error::{DriftError, Result};
use crate::integrate::{
    error_ratio, grown_step, is_last_step, pose_at, pose_quadrature, retried_step, wheel_self_derivatives, Attempt,
    LawsonStep, PoseMethod, Rates, WheelLinearPart, NODES,
};
use crate::model::{
    rack_rate, BaseModel, FourWheel, FourWheelModel, LoadTransfer, SingleTrack, SteeringServo, Suspension, BASE_STATES,
    POSE, STEERED_BASE_STATES, SUSPENSION_STATES,
};
use crate::sim::ModelKind;
use crate::tire::MagicFormula;
use crate::Scalar;

/// Envs advanced together.
pub const LANES: usize = 4;

/// One value per lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct V([f64; LANES]);

/// Lane `l` of a vector of lane values.
#[inline(always)]
fn lane_of<const K: usize>(v: &[V; K], l: usize) -> [f64; K] {
    v.map(|value| value.0[l])
}

/// Sets lane `l` of a vector of lane values.
#[inline(always)]
fn set_lane<const K: usize>(v: &mut [V; K], l: usize, values: &[f64; K]) {
    for (value, &new) in v.iter_mut().zip(values) {
        value.0[l] = new;
    }
}

/// One flag per lane.
type Mask = [bool; LANES];

impl V {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(self.0.map(f))
    }

    /// `yes` where `mask` is set, else `no`.
    #[inline(always)]
    fn blend(mask: Mask, yes: Self, no: Self) -> Self {
        Self(std::array::from_fn(|l| if mask[l] { yes.0[l] } else { no.0[l] }))
    }
}

/// The equations' lane instance: a branch computes both sides and blends them.
impl Scalar for V {
    type Mask = Mask;
    #[inline(always)]
    fn splat(value: f64) -> Self {
        Self([value; LANES])
    }
    #[inline(always)]
    fn below(self, bound: f64) -> Mask {
        self.0.map(|v| v < bound)
    }
    #[inline(always)]
    fn above(self, bound: f64) -> Mask {
        self.0.map(|v| v > bound)
    }
    #[inline(always)]
    fn at_least(self, bound: f64) -> Mask {
        self.0.map(|v| v >= bound)
    }
    #[inline(always)]
    fn is_zero(self) -> Mask {
        self.0.map(|v| v == 0.0)
    }
    #[inline(always)]
    fn select(mask: Mask, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self {
        Self::blend(mask, yes(), no())
    }
    #[inline(always)]
    fn branch(mask: Mask, yes: impl FnOnce() -> Self, no: impl FnOnce() -> Self) -> Self {
        // Each side is called at one place only, so that the compiler inlines it here (into the
        // AVX2 instance) rather than compiling it apart.
        let yes = mask.contains(&true).then(yes);
        let no = mask.contains(&false).then(no);
        match (yes, no) {
            (Some(yes), Some(no)) => Self::blend(mask, yes, no),
            (Some(only), None) | (None, Some(only)) => only,
            (None, None) => unreachable!("a mask has at least one lane"),
        }
    }
    #[inline(always)]
    fn abs(self) -> Self {
        self.map(f64::abs)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }
    #[inline(always)]
    fn atan(self) -> Self {
        self.map(f64::atan)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (mut sin, mut cos) = (Self::splat(0.0), Self::splat(0.0));
        for l in 0..LANES {
            (sin.0[l], cos.0[l]) = self.0[l].sin_cos();
        }
        (sin, cos)
    }
    #[inline(always)]
    fn cos(self) -> Self {
        self.map(f64::cos)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        self.map(f64::tanh)
    }
    #[inline(always)]
    fn max(self, bound: f64) -> Self {
        self.map(|v| v.max(bound))
    }
    #[inline(always)]
    fn sin_c_atan(self, c: Self) -> Self {
        crate::fastmath::sin_c_atan(self, c)
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, rhs: V) -> V {
                V(std::array::from_fn(|l| self.0[l] $op rhs.0[l]))
            }
        }
        impl $trait<f64> for V {
            type Output = V;
            #[inline(always)]
            fn $method(self, rhs: f64) -> V {
                V(std::array::from_fn(|l| self.0[l] $op rhs))
            }
        }
        impl $trait<V> for f64 {
            type Output = V;
            #[inline(always)]
            fn $method(self, rhs: V) -> V {
                V(std::array::from_fn(|l| self $op rhs.0[l]))
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for V {
    type Output = V;
    #[inline(always)]
    fn neg(self) -> V {
        self.map(|v| -v)
    }
}

/// Puts the car `one` in lane `l` of `lanes`.
fn set_track(lanes: &mut SingleTrack<V>, l: usize, one: &SingleTrack<f64>) {
    let scalars = |t: &SingleTrack<f64>| {
        [t.sin, t.cos, t.l_front, t.l_rear, t.mass, t.yaw_inertia, t.cg_height, t.wheelbase, t.weight]
    };
    let SingleTrack { sin, cos, l_front, l_rear, mass, yaw_inertia, cg_height, wheelbase, weight, .. } = lanes;
    let targets = [sin, cos, l_front, l_rear, mass, yaw_inertia, cg_height, wheelbase, weight];
    for (target, value) in targets.into_iter().zip(scalars(one)) {
        target.0[l] = value;
    }
    for k in 0..2 {
        lanes.radius[k].0[l] = one.radius[k];
        lanes.wheel_inertia[k].0[l] = one.wheel_inertia[k];
        let (tire, from) = (&mut lanes.tires[k], &one.tires[k]);
        (tire.b.0[l], tire.c.0[l], tire.d.0[l], tire.e.0[l]) = (from.b, from.c, from.d, from.e);
    }
    set_lane(&mut lanes.external, l, &one.external);
}

/// [`MagicFormula::mu_over_slip`] of `tire` at each of `slips_sq`, [`LANES`] at a time and
/// bit for bit: the steady-state solver's scans of thousands of slips.
pub(crate) fn mu_over_slip_all(tire: &MagicFormula, slips_sq: &[f64]) -> Vec<f64> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of a
            // `target_feature` function.
            #[allow(unsafe_code)]
            return unsafe { mu_over_slip_avx2(tire, slips_sq) };
        }
    }
    mu_over_slip_lanes(tire, slips_sq)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn mu_over_slip_avx2(tire: &MagicFormula, slips_sq: &[f64]) -> Vec<f64> {
    mu_over_slip_lanes(tire, slips_sq)
}

#[inline(always)]
fn mu_over_slip_lanes(tire: &MagicFormula, slips_sq: &[f64]) -> Vec<f64> {
    let lanes = tire.lift::<V>();
    let mut out = Vec::with_capacity(slips_sq.len());
    for chunk in slips_sq.chunks(LANES) {
        // A short last chunk repeats its last slip in the unused lanes.
        let slip_sq = V(std::array::from_fn(|l| chunk[l.min(chunk.len() - 1)]));
        out.extend_from_slice(&lanes.mu_over_slip(slip_sq).0[..chunk.len()]);
    }
    out
}

/// The base model's parameters per lane, as [`BaseModel`]'s rates read them.
#[derive(Debug, Clone, Copy, Default)]
struct LaneModel {
    /// The four-wheel model's constants, one car per lane; its `track` is the single track's.
    car: FourWheel<V>,
    /// With the steering as a state: the rack's rate limit ρ, time constant τ and the command.
    servo: [V; 3],
    /// The suspension model's constants.
    suspension: Suspension<V>,
    /// The rates are the four-wheel model's ([`crate::model::FourWheelModel`]), not the single
    /// track's.
    four_wheel: bool,
}

impl LaneModel {
    /// Every lane holding `model` (an idle lane computes on it, and its results are unused),
    /// as the single track's or, with `four_wheel`, as the four-wheel model's rates read it.
    fn new(model: &BaseModel, four_wheel: bool) -> Self {
        let mut lanes = Self { four_wheel, ..Self::default() };
        for l in 0..LANES {
            lanes.load(l, model, None);
        }
        lanes
    }

    /// Puts `model` in lane `l`, with the rack and its command when the steering is a state.
    fn load(&mut self, l: usize, model: &BaseModel, servo: Option<(SteeringServo, f64)>) {
        if let Some((rack, command)) = servo {
            self.servo[0].0[l] = rack.rate_limit;
            self.servo[1].0[l] = rack.time_constant;
            self.servo[2].0[l] = command;
        }
        let p = &model.params;
        let (lanes, one) = (&mut self.suspension, Suspension::of(p));
        set_lane(&mut lanes.static_loads, l, &one.static_loads);
        set_lane(&mut lanes.springs, l, &one.springs);
        set_lane(&mut lanes.dampers, l, &one.dampers);
        (lanes.pitch_inertia.0[l], lanes.gravity.0[l]) = (one.pitch_inertia, one.gravity);
        if self.four_wheel {
            // A refill of the single track's lanes skips these divisions.
            for (lane_position, position) in self.car.positions.iter_mut().zip(FourWheelModel::positions(p)) {
                set_lane(lane_position, l, &position);
            }
            let LoadTransfer { statics, per_fx, per_fy } = FourWheelModel::load_transfer(p);
            let transfer = &mut self.car.transfer;
            set_lane(&mut transfer.statics, l, &statics);
            transfer.per_fx.0[l] = per_fx;
            set_lane(&mut transfer.per_fy, l, &per_fy);
        }
        set_track(&mut self.car.track, l, &model.single_track());
    }

    /// The rates lane by lane of [`BaseModel`] (N = 8: V_x, V_y, r, ω_F, ω_R, X, Y, ψ), of
    /// [`crate::model::Steered`] with the steering angle δ a ninth state (the base model at
    /// that angle, and the rack's δ̇), or of [`crate::model::SuspensionModel`] (N = 12, heave
    /// and pitch after the pose). The pose's rates are zero unless `with_pose`
    /// ([`crate::model::Dynamics::rates_without_pose`]).
    #[inline(always)]
    fn rates<const N: usize>(&self, s: &[V; N], torques: &[V; 2], with_pose: bool) -> [V; N] {
        let (steered, suspension) = (N == STEERED_BASE_STATES, N == SUSPENSION_STATES);
        let [vx, vy, r, wf, wr] = [s[0], s[1], s[2], s[3], s[4]];
        // The steering's sine and cosine: the model's, or libm's of the state δ per lane (as
        // BaseModel::at_steering takes them).
        let steered_car;
        let car = if steered {
            let mut car = self.car;
            for l in 0..LANES {
                (car.track.sin.0[l], car.track.cos.0[l]) = s[BASE_STATES].0[l].sin_cos();
            }
            steered_car = car;
            &steered_car
        } else {
            &self.car
        };
        let track = &car.track;
        let planar_state = [vx, vy, r, wf, wr];
        let (planar, heave_pitch) = if self.four_wheel {
            (car.planar_rates(planar_state, *torques), None)
        } else {
            let [mu_f, mu_r] = track.friction(vx, vy, r, [wf, wr]);
            let (loads, heave_pitch) = if suspension {
                let state = [s[8], s[9], s[10], s[11]];
                let loads = self.suspension.loads([track.l_front, track.l_rear], state);
                (loads, Some(self.suspension.heave_pitch_rates(track, state, [mu_f, mu_r], loads)))
            } else {
                (track.transfer_loads(mu_f, mu_r), None)
            };
            (track.rates_with_loads(planar_state, [mu_f, mu_r], loads, *torques), heave_pitch)
        };
        let pose = pose_rates(s, with_pose);
        std::array::from_fn(|k| match (k, heave_pitch) {
            _ if k < 5 => planar[k],
            _ if k < BASE_STATES => pose[k - 5],
            (_, Some(heave_pitch)) => heave_pitch[k - BASE_STATES],
            _ => rack_rate(self.servo, s[BASE_STATES]),
        })
    }
}

/// The pose's rates (Ẋ, Ẏ, ψ̇) lane by lane ([`crate::model::pose_rates`]), zero unless
/// `with_pose`.
#[inline(always)]
fn pose_rates<const N: usize>(s: &[V; N], with_pose: bool) -> [V; 3] {
    if with_pose {
        crate::model::pose_rates(s[0], s[1], s[2], s[POSE[2]])
    } else {
        [V::splat(0.0); 3]
    }
}

/// One env's control interval for [`advance_base`]: its model, its state (advanced in
/// place), the torques held over the interval and, with the steering as a state, the rack and
/// its command.
pub struct LaneJob<'a, const N: usize> {
    /// The env's base model.
    pub model: &'a BaseModel,
    /// (V_x, V_y, r, ω_F, ω_R, X, Y, ψ), then δ with the steering as a state (N = 9).
    pub state: &'a mut [f64; N],
    /// (T_F, T_R), N m.
    pub torques: [f64; 2],
    /// The rack and the commanded δ, rad, with the steering as a state.
    pub servo: Option<(SteeringServo, f64)>,
    /// The model evaluations this job is expected to take (its env's last interval's): the
    /// lanes take the costliest jobs first, so that few lanes idle at the end of a batch.
    pub expected_evaluations: usize,
}

/// What one batch step's jobs share: the adaptive scheme's settings
/// ([`crate::integrate::Integrator::Adaptive`]) and the model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Control interval, s.
    pub dt: f64,
    /// Local error allowed per step.
    pub tolerance: f64,
    /// First trial step of each interval, s.
    pub first_step: f64,
    /// How the pose is integrated.
    pub pose: PoseMethod,
    /// The envs are the four-wheel models ([`crate::model::FourWheelModel`]) of their jobs'
    /// base models.
    pub four_wheel: bool,
}

/// The states the lanes integrate for one plant: [`BASE_STATES`], [`STEERED_BASE_STATES`] or
/// [`SUSPENSION_STATES`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LaneStates {
    /// The planar states.
    Base,
    /// The planar states and the steering angle.
    SteeredBase,
    /// The planar states and the suspension's.
    Suspension,
}

/// The lanes' form of `model` with the steering as a state (`steered`) or held: whether its
/// rates are the four-wheel model's, and its states; None where the lanes have no equations
/// for it (the steered suspension model, docs/model.md §13), which then runs on the scalar
/// path. A new model is refused here at compile time until its lanes are decided.
pub fn lane_form(model: ModelKind, steered: bool) -> Option<(bool, LaneStates)> {
    match (model, steered) {
        (ModelKind::Base, false) => Some((false, LaneStates::Base)),
        (ModelKind::Base, true) => Some((false, LaneStates::SteeredBase)),
        (ModelKind::FourWheel, false) => Some((true, LaneStates::Base)),
        (ModelKind::FourWheel, true) => Some((true, LaneStates::SteeredBase)),
        (ModelKind::Suspension, false) => Some((false, LaneStates::Suspension)),
        (ModelKind::Suspension, true) => None,
    }
}

/// Advances every job by one interval with the adaptive scheme, [`LANES`] at a time; returns
/// each job's model evaluations, or its error, exactly as the scalar path would.
pub fn advance_base<const N: usize>(jobs: &mut [LaneJob<'_, N>], settings: Settings) -> Vec<Result<usize>> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above), the only requirement of a
            // `target_feature` function.
            #[allow(unsafe_code)]
            return unsafe { advance_base_avx2(jobs, settings) };
        }
    }
    advance_base_lanes(jobs, settings)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn advance_base_avx2<const N: usize>(jobs: &mut [LaneJob<'_, N>], settings: Settings) -> Vec<Result<usize>> {
    advance_base_lanes(jobs, settings)
}

/// Each lane's linear part ([`WheelLinearPart`]) at a stage fraction c: e^{c h λ} and
/// φ₁(c h λ) per wheel, lane by lane.
#[inline(always)]
fn linear_part(linear: &[WheelLinearPart; LANES], c: f64) -> ([V; 2], [V; 2]) {
    let mut exp = [V::splat(1.0); 2];
    let mut phi1 = [V::splat(1.0); 2];
    for (l, part) in linear.iter().enumerate() {
        let (e, p) = part.at(c);
        for w in 0..2 {
            (exp[w].0[l], phi1[w].0[l]) = (e[w], p[w]);
        }
    }
    (exp, phi1)
}

/// The lanes' model under their torques, as a step's stages evaluate it.
struct LaneRates<'a> {
    model: &'a LaneModel,
    u: &'a [V; 2],
    with_pose: bool,
}

impl<const N: usize> Rates<V, N> for LaneRates<'_> {
    #[inline(always)]
    fn at(&self, x: &[V; N]) -> [V; N] {
        self.model.rates(x, self.u, self.with_pose)
    }
}

/// Where a lane is in its env's interval.
#[derive(Debug, Clone, Copy)]
struct Lane {
    /// The job it advances.
    job: usize,
    /// Its rates at the current state are not known yet (it has just taken this job).
    fresh: bool,
    h: f64,
    remaining: f64,
    /// The wheels' self-derivatives at the current state, once known.
    lambda: Option<[f64; 2]>,
    /// The pose's derivatives at the current state (quadrature only).
    pose_start: ([f64; 3], [f64; 3]),
    evaluations: usize,
}

#[inline(always)]
fn advance_base_lanes<const N: usize>(jobs: &mut [LaneJob<'_, N>], settings: Settings) -> Vec<Result<usize>> {
    let Settings { dt, tolerance, first_step, pose, four_wheel } = settings;
    let quadrature = pose == PoseMethod::Quadrature;
    let mut results: Vec<Result<usize>> = (0..jobs.len()).map(|_| Ok(0)).collect();
    let Some(first) = jobs.first() else { return results };
    let mut model = LaneModel::new(first.model, four_wheel);
    let refuse = |reason: &str| jobs.iter().map(|_| Err(DriftError::invalid("lanes", reason))).collect();
    if ![BASE_STATES, STEERED_BASE_STATES, SUSPENSION_STATES].contains(&N) {
        return refuse("the lanes integrate 8 (base), 9 (steered base) or 12 (suspension) states");
    }
    if N == SUSPENSION_STATES && four_wheel {
        return refuse("the four-wheel model has no suspension states");
    }
    if N == STEERED_BASE_STATES && jobs.iter().any(|job| job.servo.is_none()) {
        return refuse("a steered lane job needs its rack");
    }
    let mut x = [V::splat(0.0); N];
    let mut f0 = [V::splat(0.0); N];
    let mut u = [V::splat(0.0); 2];
    let mut lambda = [V::splat(0.0); 2];
    let mut lanes: [Option<Lane>; LANES] = [None; LANES];
    // Longest expected job first (ties in the batch's order). The order changes no result: the
    // lanes share no arithmetic.
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by_key(|&j| std::cmp::Reverse(jobs[j].expected_evaluations));
    let mut queue = order.into_iter();
    loop {
        // Refill: an idle lane takes the next job.
        for (l, lane) in lanes.iter_mut().enumerate() {
            if lane.is_some() {
                continue;
            }
            if let Some(next_job) = queue.next() {
                let job = &jobs[next_job];
                model.load(l, job.model, job.servo);
                set_lane(&mut x, l, job.state);
                set_lane(&mut u, l, &job.torques);
                *lane = Some(Lane {
                    job: next_job,
                    fresh: true,
                    h: first_step.min(dt),
                    remaining: dt,
                    lambda: None,
                    pose_start: ([0.0; 3], [0.0; 3]),
                    evaluations: 0,
                });
            }
        }
        if lanes.iter().all(Option::is_none) {
            return results;
        }
        let rates = LaneRates { model: &model, u: &u, with_pose: !quadrature };
        if lanes.iter().flatten().any(|lane| lane.fresh) {
            let f = rates.at(&x);
            for (l, lane) in lanes.iter_mut().enumerate() {
                if let Some(lane) = lane.as_mut().filter(|lane| lane.fresh) {
                    set_lane(&mut f0, l, &lane_of(&f, l));
                    if quadrature {
                        lane.pose_start = pose_at(&lane_of(&x, l), &lane_of(&f, l));
                    }
                    lane.fresh = false;
                    lane.evaluations += 1;
                }
            }
        }
        let mut last = [false; LANES];
        let mut h = V::splat(0.0);
        for (l, lane) in lanes.iter_mut().enumerate() {
            if let Some(lane) = lane {
                last[l] = is_last_step(lane.h, lane.remaining);
                if last[l] {
                    lane.h = lane.remaining;
                }
                h.0[l] = lane.h;
            }
        }
        let x0 = x;
        if lanes.iter().flatten().any(|lane| lane.lambda.is_none()) {
            let derivatives = wheel_self_derivatives(&rates, &x0, &f0);
            for (l, lane) in lanes.iter_mut().enumerate() {
                if let Some(lane) = lane.as_mut().filter(|lane| lane.lambda.is_none()) {
                    lane.lambda = Some([derivatives[0].0[l], derivatives[1].0[l]]);
                    lane.evaluations += 1;
                }
            }
        }
        let linear: [WheelLinearPart; LANES] = std::array::from_fn(|l| {
            WheelLinearPart::new(lanes[l].and_then(|lane| lane.lambda).unwrap_or([0.0; 2]), h.0[l])
        });
        for (l, part) in linear.iter().enumerate() {
            for (value, &used) in lambda.iter_mut().zip(&part.lambda) {
                value.0[l] = used;
            }
        }
        let step = LawsonStep { rates: &rates, x0: &x0, f0: &f0, h, lambda: &lambda };
        // A loop, not a map: a closure would be compiled without the AVX2 features.
        let mut factors = [([V::splat(1.0); 2], [V::splat(1.0); 2]); 5];
        for (at_node, &c) in factors.iter_mut().zip(&NODES) {
            *at_node = linear_part(&linear, c);
        }
        let Attempt { next, f_next, estimate } = step.attempt(factors);
        // Each lane's decision, as integrate's dopri5 takes it.
        for (l, slot) in lanes.iter_mut().enumerate() {
            let Some(lane) = slot.as_mut() else { continue };
            lane.evaluations += 6;
            let accept = |x: &mut [V; N], f0: &mut [V; N], next: &[f64; N]| {
                set_lane(x, l, next);
                set_lane(f0, l, &lane_of(&f_next, l));
            };
            let mut next_l = lane_of(&next, l);
            let mut finished = None;
            if next_l.iter().any(|v| !v.is_finite()) {
                accept(&mut x, &mut f0, &next_l);
                finished = Some(Ok(lane.evaluations));
            } else {
                let err = error_ratio(&lane_of(&estimate, l), &lane_of(&x0, l), &next_l, tolerance, pose);
                if err <= 1.0 {
                    if quadrature {
                        let f_end = lane_of(&f_next, l);
                        lane.pose_start =
                            pose_quadrature(&lane_of(&x0, l), lane.pose_start, &mut next_l, &f_end, lane.h);
                    }
                    accept(&mut x, &mut f0, &next_l);
                    lane.lambda = None;
                    lane.remaining -= lane.h;
                    if last[l] {
                        finished = Some(Ok(lane.evaluations));
                    } else {
                        lane.h = grown_step(lane.h, err);
                    }
                } else {
                    match retried_step(lane.h, err, lane.lambda.unwrap_or([0.0; 2])) {
                        Ok(h) => lane.h = h,
                        Err(e) => finished = Some(Err(e)),
                    }
                }
            }
            if let Some(result) = finished {
                *jobs[lane.job].state = lane_of(&x, l);
                results[lane.job] = result;
                *slot = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::Integrator;
    use crate::model::{Steered, SuspensionModel};
    use crate::params::VehicleParams;
    use crate::sim::initial_state;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `count` envs with their own plants (friction, mass, steering, external forces) and
    /// starts across the regimes: wheels rolling, locked, spinning and reversed.
    fn envs(count: usize, params: &VehicleParams, seed: u64) -> Vec<(BaseModel, [f64; BASE_STATES])> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        (0..count)
            .map(|_| {
                let mut p = params.clone();
                p.tire_d *= rng.random_range(0.7..1.2);
                p.rear_tire_d_ratio *= rng.random_range(0.8..1.2);
                p.mass *= rng.random_range(0.8..1.2);
                let weight = p.mass * p.gravity;
                let mut model = BaseModel::new(p, rng.random_range(-0.5..0.5)).expect("valid plant");
                for f in model.external.as_flattened_mut() {
                    *f = 0.02 * weight * rng.random_range(-1.0..1.0);
                }
                let v: f64 = rng.random_range(2.0..15.0);
                let beta = rng.random_range(-1.0..1.0);
                let rolling = v / params.wheel_radius_rear;
                let wheel = |rng: &mut ChaCha8Rng| rolling * [1.0, 0.0, 2.5, -0.3][rng.random_range(0..4)];
                let (wf, wr) = (wheel(&mut rng), wheel(&mut rng));
                let mut x: [f64; BASE_STATES] = initial_state([v, beta, rng.random_range(-2.0..2.0), wf, wr]);
                x[5..].copy_from_slice(&[
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-50.0..50.0),
                    rng.random_range(-7.0..7.0),
                ]);
                (model, x)
            })
            .collect()
    }

    #[test]
    fn mu_over_slip_on_lanes_is_the_scalar_one_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for params in [VehicleParams::paper(), VehicleParams::tenth_scale()] {
            for tire in params.tires() {
                // Log-uniform slips from 1e-7 to 1e3 cover the small-slip series and atan's
                // three branches; 1001 is not a multiple of the lanes.
                let slips_sq: Vec<f64> = (0..1001).map(|_| 10f64.powf(rng.random_range(-14.0..6.0))).collect();
                let want: Vec<f64> = slips_sq.iter().map(|&s| tire.mu_over_slip(s)).collect();
                let got = mu_over_slip_all(&tire, &slips_sq);
                assert!(got.iter().zip(&want).all(|(g, w)| g.to_bits() == w.to_bits()), "tire {tire:?}");
            }
        }
    }

    /// The env's default rack (drift_env.envs.config): 50° lock, lock to lock in one second.
    const SERVO: SteeringServo = SteeringServo {
        max_angle: 50.0 * std::f64::consts::PI / 180.0,
        rate_limit: 100.0 * std::f64::consts::PI / 180.0,
        time_constant: 0.05,
    };

    /// 40 control steps of 10 ms under random torques (and with the steering as a state,
    /// random steering commands) switching every step, on the base model (N = 8), with the
    /// steering as a state (9) or on the suspension model (12, from random heave and pitch),
    /// or on the four-wheel model (8 or 9): every env's state, evaluation count and error from
    /// the lanes equal the scalar integrator's, bit for bit.
    fn lanes_equal_the_scalar_path<const N: usize>(params: VehicleParams, pose: PoseMethod, four_wheel: bool) {
        let steered = N == STEERED_BASE_STATES;
        let Integrator::Adaptive { tolerance, first_step, .. } = Integrator::default() else { unreachable!() };
        let integrator = Integrator::Adaptive { tolerance, first_step, pose };
        // The paper car's ±5 kN m relative to its weight times wheel radius.
        let torque_limit = 1.2 * params.mass * params.gravity * params.wheel_radius_rear;
        let dt = 0.01;
        // 13 envs: the lanes refill unevenly and the last group is partial.
        let mut heave_pitch = ChaCha8Rng::seed_from_u64(11);
        let mut envs: Vec<(BaseModel, [f64; N])> = envs(13, &params, 5)
            .into_iter()
            .map(|(model, x)| {
                let angle = model.steering.angle;
                // z, ż, θ, θ̇ of the suspension model.
                let suspension = [0.02, 0.2, 0.02, 0.5].map(|a: f64| a * heave_pitch.random_range(-1.0..1.0));
                let state = std::array::from_fn(|k| match k {
                    _ if k < BASE_STATES => x[k],
                    _ if steered => angle,
                    _ => suspension[k - BASE_STATES],
                });
                (model, state)
            })
            .collect();
        let mut scalar: Vec<[f64; N]> = envs.iter().map(|(_, x)| *x).collect();
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut compared = 0;
        let mut last_evaluations = vec![0; envs.len()];
        for _ in 0..40 {
            let torques: Vec<[f64; 2]> =
                (0..envs.len()).map(|_| std::array::from_fn(|_| torque_limit * rng.random_range(-1.0..1.0))).collect();
            let commands: Vec<Option<(SteeringServo, f64)>> = (0..envs.len())
                .map(|_| steered.then(|| (SERVO, rng.random_range(-SERVO.max_angle..SERVO.max_angle))))
                .collect();
            let expected: Vec<Result<usize>> = envs
                .iter()
                .zip(&mut scalar)
                .zip(torques.iter().zip(&commands))
                .map(|(((model, _), x), (&u, command))| {
                    let x = x as &mut [f64];
                    let steered_x = x.first_chunk_mut::<STEERED_BASE_STATES>();
                    match (command, N) {
                        (Some((servo, command)), _) if four_wheel => {
                            let plant = FourWheelModel { base: model.clone() };
                            let plant = Steered { plant, servo: *servo, command: *command };
                            integrator.advance(&plant, steered_x.unwrap(), u, dt)
                        }
                        (Some((servo, command)), _) => {
                            let plant = Steered { plant: model.clone(), servo: *servo, command: *command };
                            integrator.advance(&plant, steered_x.unwrap(), u, dt)
                        }
                        (None, _) if four_wheel => {
                            let plant = FourWheelModel { base: model.clone() };
                            integrator.advance(&plant, x.first_chunk_mut::<BASE_STATES>().unwrap(), u, dt)
                        }
                        (None, SUSPENSION_STATES) => {
                            let plant = SuspensionModel { base: model.clone() };
                            integrator.advance(&plant, x.first_chunk_mut::<SUSPENSION_STATES>().unwrap(), u, dt)
                        }
                        (None, _) => integrator.advance(model, x.first_chunk_mut::<BASE_STATES>().unwrap(), u, dt),
                    }
                })
                .collect();
            // Each job expected to cost what its env's last interval took, as the batch has it:
            // the lanes take the jobs in another order than the envs'.
            let mut jobs: Vec<LaneJob<'_, N>> = envs
                .iter_mut()
                .zip(torques.iter().zip(&commands))
                .zip(&last_evaluations)
                .map(|(((model, state), (&torques, &servo)), &expected_evaluations)| LaneJob {
                    model,
                    state,
                    torques,
                    servo,
                    expected_evaluations,
                })
                .collect();
            let got = advance_base(&mut jobs, Settings { dt, tolerance, first_step, pose, four_wheel });
            last_evaluations = expected.iter().map(|r| *r.as_ref().unwrap_or(&0)).collect();
            for (i, (want, got)) in expected.iter().zip(&got).enumerate() {
                match (want, got) {
                    (Ok(a), Ok(b)) => assert_eq!(a, b, "env {i}: evaluations"),
                    (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                    _ => panic!("env {i}: scalar {want:?}, lanes {got:?}"),
                }
                let bits = |x: &[f64; N]| x.map(f64::to_bits);
                assert_eq!(bits(&envs[i].1), bits(&scalar[i]), "env {i}: state");
                compared += 1;
            }
        }
        assert_eq!(compared, 13 * 40);
    }

    /// [`lanes_equal_the_scalar_path`] on every model the lanes integrate, with either pose method.
    fn lanes_equal_the_scalar_path_on_every_model(params: VehicleParams) {
        for pose in [PoseMethod::Stages, PoseMethod::Quadrature] {
            for four_wheel in [false, true] {
                lanes_equal_the_scalar_path::<BASE_STATES>(params.clone(), pose, four_wheel);
                lanes_equal_the_scalar_path::<STEERED_BASE_STATES>(params.clone(), pose, four_wheel);
            }
            lanes_equal_the_scalar_path::<SUSPENSION_STATES>(params.clone(), pose, false);
        }
    }

    #[test]
    fn lanes_equal_the_scalar_path_on_the_paper_car() {
        lanes_equal_the_scalar_path_on_every_model(VehicleParams::paper());
    }

    #[test]
    fn lanes_equal_the_scalar_path_on_the_tenth_scale_car() {
        // Its tire has E = 1: the curvature term's branch.
        lanes_equal_the_scalar_path_on_every_model(VehicleParams::tenth_scale());
    }

    #[test]
    fn other_state_counts_are_refused() {
        let model = BaseModel::new(VehicleParams::paper(), 0.1).unwrap();
        let mut state = [1.0; 10];
        let settings =
            Settings { dt: 0.01, tolerance: 1e-9, first_step: 1e-3, pose: PoseMethod::Stages, four_wheel: false };
        let job = LaneJob { model: &model, state: &mut state, torques: [0.0; 2], servo: None, expected_evaluations: 0 };
        let results = advance_base(&mut [job], settings);
        assert!(results[0].as_ref().unwrap_err().to_string().contains("12 (suspension)"));
    }

    #[test]
    fn no_jobs_is_no_work() {
        let settings =
            Settings { dt: 0.01, tolerance: 1e-9, first_step: 1e-3, pose: PoseMethod::Stages, four_wheel: false };
        assert!(advance_base::<BASE_STATES>(&mut [], settings).is_empty());
    }
}
