//! Drift courses (docs/model.md §10, courses): a path of circular arcs, each with the
//! equilibrium the car should hold on it, and the car's progress along the path.
//!
//! An arc is a leg of constant radius driven clockwise or counter-clockwise; consecutive arcs
//! share their end point and tangent (the path is continuous in position and heading), while
//! radius, direction, speed and sideslip may change from one leg to the next. A clockwise leg
//! holds the mirror image of the counter-clockwise equilibrium (β, r and δ change sign): the
//! single-track model is symmetric. The path starts at the origin heading along +X.
//!
//! A course may ramp from one leg into the next, so that its targets change smoothly rather
//! than in a step: along the ramp the signed curvature runs linearly with the distance from
//! the one leg's to the next's (a clothoid, in [`RAMP_ARCS`] arcs of constant curvature),
//! and each ramp arc holds the equilibrium of its curvature, speed and sideslip (see
//! [`ramp`]). Into a leg that reverses the direction, β*, r* and δ* pass through zero
//! instead of jumping from one sign to the other.

use std::f64::consts::{PI, TAU};

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::equilibrium::{drifting_equilibrium_of, Equilibrium};
use crate::error::{DriftError, Result};
use crate::model::Planar;
use crate::params::VehicleParams;

use super::task::{no_target_error, Target};

/// An episode on a course may last this many times the course's nominal duration (its arcs'
/// lengths over their target speeds): room for a car that lags its targets, not for one that
/// stalls.
pub const COURSE_TIME_ALLOWANCE: f64 = 1.5;

/// One leg of a course: an arc and the drift held on it.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Leg {
    /// Radius R, m (> 0).
    pub radius: f64,
    /// +1 counter-clockwise (turning left), −1 clockwise.
    pub direction: f64,
    /// Target speed V*, m/s.
    pub speed: f64,
    /// Target sideslip of the counter-clockwise drift, rad (negative; a clockwise leg holds −β).
    pub sideslip: f64,
    /// Angle the leg turns through, rad (> 0): its length is R · turn.
    pub turn: f64,
}

/// The random course family: `legs` legs, each with radius, speed, sideslip and duration (at
/// the target speed) uniform in their ranges, kept when the triple has a drifting equilibrium;
/// the first leg's direction is a coin flip, and each later leg reverses it with probability
/// `reverse_probability`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomCourseFamily {
    /// Range of the number of legs (inclusive).
    pub legs: (usize, usize),
    /// Radius range, m.
    pub radius: (f64, f64),
    /// Speed range, m/s.
    pub speed: (f64, f64),
    /// Sideslip range (counter-clockwise convention), rad.
    pub sideslip: (f64, f64),
    /// Range of a leg's duration at its target speed, s (its turn is duration · V / R).
    pub duration: (f64, f64),
    /// Chance that a leg drives the other way round from the one before.
    pub reverse_probability: f64,
    /// Bound on the front tire's combined slip at every piece's equilibrium
    /// ([`crate::Equilibrium::front_slip`]); `None` keeps every equilibrium.
    #[serde(default)]
    pub max_front_slip: Option<f64>,
    /// Bound on the rear wheels' spin at every piece's equilibrium
    /// ([`crate::Equilibrium::rear_spin`]); `None` keeps every equilibrium.
    #[serde(default)]
    pub max_rear_spin: Option<f64>,
}

/// A course scenario: what its episodes drive, and how far off the path the car may go.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CourseScenario {
    /// The course.
    pub course: CourseSpec,
    /// Half-width of the corridor about the path, m: farther off, the episode terminates.
    pub corridor: f64,
    /// Duration of the ramp from each leg into the next, s at the mean of the two legs'
    /// target speeds (0: the targets change in a step where the legs join).
    pub transition_ramp: f64,
}

/// What the episodes of a course scenario drive.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum CourseSpec {
    /// The same legs every episode.
    Legs(Vec<Leg>),
    /// New legs every episode.
    Random(RandomCourseFamily),
}

/// A named course: (name, what it is, its legs).
pub type NamedCourse = (&'static str, &'static str, &'static [Leg]);

const fn leg(radius: f64, direction: f64, speed: f64, sideslip_deg: f64, turn: f64) -> Leg {
    Leg { radius, direction, speed, sideslip: sideslip_deg * PI / 180.0, turn }
}

/// The named courses (the Python keyword `course`).
pub const COURSES: [NamedCourse; 4] = [
    (
        "transition",
        "the paper's (a) -> (b) -> (a) on R = 7 m at 7 m/s: sideslip -10.4 deg, -51 deg, -10.4 deg, 5 rad each",
        &[leg(7.0, 1.0, 7.0, -10.4, 5.0), leg(7.0, 1.0, 7.0, -51.0, 5.0), leg(7.0, 1.0, 7.0, -10.4, 5.0)],
    ),
    (
        "radius_change",
        "R = 7 m at 7 m/s, then R = 12 m at 9 m/s, then back, all at -30 deg sideslip",
        &[leg(7.0, 1.0, 7.0, -30.0, 4.0), leg(12.0, 1.0, 9.0, -30.0, 3.0), leg(7.0, 1.0, 7.0, -30.0, 4.0)],
    ),
    (
        "figure8",
        "two circles of R = 7 m at 7 m/s, counter-clockwise then clockwise, at -35 deg (+35 deg) sideslip (tangent without a transition ramp)",
        &[leg(7.0, 1.0, 7.0, -35.0, TAU), leg(7.0, -1.0, 7.0, -35.0, TAU)],
    ),
    (
        "figure8_60",
        "the field's figure-eight: two circles of R = 7 m at 7.5 m/s, counter-clockwise then clockwise, at -60 deg (+60 deg) sideslip, where the car's drifting equilibria on 7 m circles exist only from about 7.3 to 7.8 m/s",
        &[leg(7.0, 1.0, 7.5, -60.0, TAU), leg(7.0, -1.0, 7.5, -60.0, TAU)],
    ),
];

/// The legs of the named course `name`.
pub fn named_course(name: &str) -> Option<&'static [Leg]> {
    COURSES.iter().find(|(n, _, _)| *n == name).map(|(_, _, legs)| *legs)
}

/// One arc of a course, its geometry solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// The leg it drives (for a ramp arc, its own radius, direction, speed and sideslip).
    pub leg: Leg,
    /// Index of the course's leg it belongs to (a ramp belongs to the leg it leads into).
    pub leg_index: usize,
    /// Whether it is an arc of a transition ramp.
    pub ramp: bool,
    /// Its equilibrium (mirrored for a clockwise leg).
    pub target: Target,
    /// Centre of the circle, m.
    pub centre: [f64; 2],
    /// Start point, m.
    pub start: [f64; 2],
    /// Heading of the path at the start, rad.
    pub heading: f64,
    /// Arc length, m.
    pub length: f64,
    /// Distance along the path from the course's start to the arc's start, m.
    pub offset: f64,
}

impl Arc {
    /// Signed curvature, 1/m (positive turning left).
    pub fn curvature(&self) -> f64 {
        self.leg.direction / self.leg.radius
    }

    /// Polar angle of the start point about the centre, rad.
    pub fn start_angle(&self) -> f64 {
        polar_angle(self.centre, self.start)
    }

    /// The point `along` m from the arc's start (along its circle, whatever `along` is),
    /// shifted `left` m to the left of the direction of travel.
    pub fn point(&self, along: f64, left: f64) -> [f64; 2] {
        let angle = self.start_angle() + self.leg.direction * along / self.leg.radius;
        let r = self.leg.radius - self.leg.direction * left;
        [self.centre[0] + r * angle.cos(), self.centre[1] + r * angle.sin()]
    }

    /// End point and heading.
    fn end(&self) -> ([f64; 2], f64) {
        let angle = polar_angle(self.centre, self.start) + self.leg.direction * self.leg.turn;
        let r = self.leg.radius;
        (
            [self.centre[0] + r * angle.cos(), self.centre[1] + r * angle.sin()],
            self.heading + self.leg.direction * self.leg.turn,
        )
    }
}

fn polar_angle(centre: [f64; 2], p: [f64; 2]) -> f64 {
    (p[1] - centre[1]).atan2(p[0] - centre[0])
}

/// `a` wrapped into [−π, π).
pub fn wrap(a: f64) -> f64 {
    (a + PI).rem_euclid(TAU) - PI
}

/// The mirror image of a counter-clockwise target: the same drift driven clockwise.
fn mirrored(t: Target) -> Target {
    let [v, beta, r, wf, wr] = t.state;
    Target { state: [v, -beta, -r, wf, wr], steering: -t.steering, ..t }
}

/// A course: the legs it was built from, and its arcs in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Course {
    /// The legs, as given.
    pub legs: Vec<Leg>,
    /// The arcs, end to end: the legs, and the ramps between them.
    pub arcs: Vec<Arc>,
    /// [`Course::nominal_duration`], summed once: an episode's step limit reads it every step.
    nominal_duration: f64,
}

/// Longest course (legs), so that a course's size is bounded.
pub const MAX_LEGS: usize = 64;

/// Arcs of constant curvature in a transition ramp (into a reversing leg, half of them on
/// either side of the curvature's zero).
pub const RAMP_ARCS: usize = 10;

impl Course {
    /// The course of `legs` for the car `params`, its equilibria those of the `model`
    /// equations; `lock` is the largest |δ*| a leg may need (the rack's lock when the steering
    /// is an action); `transition_ramp` (s) the duration of the ramp from each leg into the
    /// next (0: none).
    pub fn new(legs: &[Leg], params: &VehicleParams, model: Planar, lock: f64, transition_ramp: f64) -> Result<Self> {
        check_legs(legs)?;
        let mut pieces = Vec::with_capacity(legs.len());
        for (k, leg) in legs.iter().enumerate() {
            let ramp_in = if k > 0 { ramp(&legs[k - 1], leg, transition_ramp) } else { Vec::new() };
            for (is_ramp, piece) in ramp_in.into_iter().map(|l| (true, l)).chain([(false, *leg)]) {
                let what = || if is_ramp { format!("the ramp into leg {k}") } else { format!("leg {k}") };
                let eq =
                    drifting_equilibrium_of(model, piece.radius, piece.speed, piece.sideslip, params).map_err(|e| {
                        let (r, v, b) = (piece.radius, piece.speed, piece.sideslip);
                        DriftError::invalid("course", format!("{} (R, V, beta) = ({r}, {v}, {b}): {e}", what()))
                    })?;
                if eq.steering.abs() > lock {
                    return Err(DriftError::invalid(
                        "max_steering",
                        format!(
                            "course {} needs steering {:.4} rad, beyond the lock {lock:.4} rad",
                            what(),
                            eq.steering
                        ),
                    ));
                }
                pieces.push(Piece { leg: piece, leg_index: k, ramp: is_ramp, equilibrium: eq });
            }
        }
        Ok(Self::of_pieces(legs.to_vec(), pieces))
    }

    /// The course of `legs` from its pieces (each leg, after the ramp into it), their
    /// equilibria solved: the arcs laid end to end from the origin, heading along +X.
    fn of_pieces(legs: Vec<Leg>, pieces: Vec<Piece>) -> Self {
        let (mut start, mut heading, mut offset): ([f64; 2], f64, f64) = ([0.0, 0.0], 0.0, 0.0);
        let mut arcs = Vec::with_capacity(pieces.len());
        for Piece { leg, leg_index, ramp, equilibrium } in pieces {
            let ccw = Target::of(&equilibrium);
            let target = if leg.direction > 0.0 { ccw } else { mirrored(ccw) };
            let normal = [-heading.sin(), heading.cos()]; // to the left of the path
            let to_centre = leg.direction * leg.radius;
            let centre = [start[0] + to_centre * normal[0], start[1] + to_centre * normal[1]];
            let length = leg.radius * leg.turn;
            let arc = Arc { leg, leg_index, ramp, target, centre, start, heading, length, offset };
            (start, heading) = arc.end();
            offset += arc.length;
            arcs.push(arc);
        }
        let nominal_duration = arcs.iter().map(|a| a.length / a.leg.speed).sum();
        Self { legs, arcs, nominal_duration }
    }

    /// A random course of `family` (retrying a leg while it, or the ramp into it, has no
    /// drifting equilibrium within the lock, and drawing the course again when a leg after the
    /// first has none in 10,000 draws: deep sideslips leave legs no ramp leads on
    /// from). Each equilibrium is solved once: the pieces that hold become the course.
    pub fn random(
        family: &RandomCourseFamily,
        params: &VehicleParams,
        model: Planar,
        lock: f64,
        transition_ramp: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Self> {
        let draw = CourseDraw { family, params, model, lock, transition_ramp };
        let mut dead_end = None;
        for _ in 0..RANDOM_COURSE_TRIES {
            match draw.once(rng) {
                Ok(course) => return Ok(course),
                Err((0, error)) => return Err(error), // no first leg: the family holds none
                Err((_, error)) => dead_end = Some(error),
            }
        }
        Err(dead_end.expect("RANDOM_COURSE_TRIES > 0"))
    }
    /// Total length, m.
    pub fn length(&self) -> f64 {
        self.arcs.iter().map(|a| a.length).sum()
    }

    /// The time the course takes at its targets' speeds, s.
    pub fn nominal_duration(&self) -> f64 {
        self.nominal_duration
    }

    /// Control steps of `dt` s before an episode on this course truncates: `floor_steps` (the
    /// env's `episode_seconds`), or [`COURSE_TIME_ALLOWANCE`] times its nominal duration if
    /// that is longer, so that no course is cut before its end by a fixed time.
    pub fn step_limit(&self, dt: f64, floor_steps: usize) -> usize {
        floor_steps.max((COURSE_TIME_ALLOWANCE * self.nominal_duration() / dt).ceil() as usize)
    }

    /// The path point at distance `s` (m) from the start, shifted `left` m to its left (the
    /// end past the end).
    pub fn point_at(&self, s: f64, left: f64) -> [f64; 2] {
        let arc = self.arc_at(s);
        arc.point((s - arc.offset).min(arc.length), left)
    }

    /// The arc at distance `s` (m) from the start (the last one past the end).
    pub fn arc_at(&self, mut s: f64) -> &Arc {
        for arc in &self.arcs {
            if s < arc.length {
                return arc;
            }
            s -= arc.length;
        }
        self.arcs.last().expect("a course has at least one arc")
    }
}

const RANDOM_LEG_TRIES: usize = 10_000;
/// Draws of a whole random course before its dead end is reported.
const RANDOM_COURSE_TRIES: usize = 100;

/// Fails unless there are 1 to [`MAX_LEGS`] legs, each with a finite positive radius, speed
/// and turn and a direction of 1 or -1.
fn check_legs(legs: &[Leg]) -> Result<()> {
    if legs.is_empty() || legs.len() > MAX_LEGS {
        return Err(DriftError::invalid("course", format!("has {} legs, must have 1 to {MAX_LEGS}", legs.len())));
    }
    for (k, leg) in legs.iter().enumerate() {
        let fields = [("radius", leg.radius), ("speed", leg.speed), ("turn", leg.turn)];
        if let Some((name, v)) = fields.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Err(DriftError::invalid("course", format!("leg {k}: {name} must be finite and > 0, got {v}")));
        }
        if leg.direction != 1.0 && leg.direction != -1.0 {
            return Err(DriftError::invalid(
                "course",
                format!("leg {k}: direction must be 1 or -1, got {}", leg.direction),
            ));
        }
    }
    Ok(())
}

/// One arc's leg (a course's leg, or an arc of the ramp into it) with its equilibrium.
struct Piece {
    leg: Leg,
    leg_index: usize,
    ramp: bool,
    equilibrium: Equilibrium,
}

/// The arcs of the ramp from leg `from` into leg `to`, lasting `duration` s at the mean of
/// their target speeds (none if `duration` is 0 or the two hold the same drift). Along it the
/// signed curvature runs linearly with the distance from 1/R_from to 1/R_to (signs by
/// direction) and the speed linearly from V_from to V_to; each arc takes their values at its
/// middle. Its sideslip, in the counter-clockwise convention of [`Leg::sideslip`]:
/// - the same direction: linear with the distance from β_from to β_to;
/// - a reversal: the curvature crosses zero, and on each side of the crossing the arcs hold
///   that side's leg's sideslip scaled like the curvature (β* R constant), so that the
///   sideslip, the yaw rate and the steering all pass through zero there.
pub fn ramp(from: &Leg, to: &Leg, duration: f64) -> Vec<Leg> {
    let same =
        (from.radius, from.direction, from.speed, from.sideslip) == (to.radius, to.direction, to.speed, to.sideslip);
    if duration <= 0.0 || same {
        return Vec::new();
    }
    let length = duration * 0.5 * (from.speed + to.speed);
    let (k_from, k_to) = (from.direction / from.radius, to.direction / to.radius);
    let arc = |s: f64, span: f64, sideslip: f64| {
        let f = s / length;
        let curvature = k_from + f * (k_to - k_from);
        let radius = 1.0 / curvature.abs();
        let speed = from.speed + f * (to.speed - from.speed);
        Leg { radius, direction: curvature.signum(), speed, sideslip, turn: span / radius }
    };
    if from.direction == to.direction {
        let span = length / RAMP_ARCS as f64;
        return (0..RAMP_ARCS)
            .map(|i| {
                let f = (i as f64 + 0.5) / RAMP_ARCS as f64;
                arc(f * length, span, from.sideslip + f * (to.sideslip - from.sideslip))
            })
            .collect();
    }
    let zero = length * k_from / (k_from - k_to); // where the curvature crosses zero
    let half = RAMP_ARCS / 2;
    let mut out = Vec::with_capacity(RAMP_ARCS);
    for (side, start, span) in [(from, 0.0, zero), (to, zero, length - zero)] {
        for i in 0..half {
            let s = start + (i as f64 + 0.5) / half as f64 * span;
            let curvature = k_from + s / length * (k_to - k_from);
            out.push(arc(s, span / half as f64, side.sideslip * curvature.abs() * side.radius));
        }
    }
    out
}

/// Where a car is along its course.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Progress {
    /// Index of the current arc.
    pub arc: usize,
    /// Distance along the current arc, m.
    pub along: f64,
    /// Distance from the course's start, m.
    pub distance: f64,
    /// The car's polar angle about the current arc's centre at the last update, rad.
    pub angle: f64,
}

/// The car's errors from its course.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PathErrors {
    /// Lateral offset from the path, m, positive to the left of the direction of travel.
    pub lateral: f64,
    /// ψ − ψ*, with ψ* = (path tangent) − β* the heading that holds the target's sideslip
    /// while the velocity follows the path, wrapped to [−π, π).
    pub heading: f64,
}

impl Progress {
    /// At the start of `course`, the car at `position`.
    pub fn start(course: &Course, position: [f64; 2]) -> Self {
        Self { arc: 0, along: 0.0, distance: 0.0, angle: polar_angle(course.arcs[0].centre, position) }
    }

    /// Advances to the car's new `position`; returns whether it has passed the end.
    ///
    /// The distance along an arc grows by R times the change of the car's polar angle about
    /// its centre (a step moves the car far less than half a turn), so a full circle counts as
    /// one. Past an arc's end, the car's distance along the next arc is measured from that
    /// arc's start.
    pub fn update(&mut self, course: &Course, position: [f64; 2]) -> bool {
        let arc = &course.arcs[self.arc];
        let angle = polar_angle(arc.centre, position);
        self.along += arc.leg.direction * arc.leg.radius * wrap(angle - self.angle);
        self.angle = angle;
        while self.along >= course.arcs[self.arc].length {
            if self.arc + 1 == course.arcs.len() {
                self.distance = course.arcs[self.arc].offset + self.along;
                return true;
            }
            self.arc += 1;
            let next = &course.arcs[self.arc];
            self.angle = polar_angle(next.centre, position);
            self.along = next.leg.direction * next.leg.radius * wrap(self.angle - polar_angle(next.centre, next.start));
        }
        self.distance = course.arcs[self.arc].offset + self.along;
        false
    }

    /// The path point nearest the car at `position` (on the current arc's circle), m.
    pub fn point(&self, course: &Course, position: [f64; 2]) -> [f64; 2] {
        let arc = &course.arcs[self.arc];
        let angle = polar_angle(arc.centre, position);
        [arc.centre[0] + arc.leg.radius * angle.cos(), arc.centre[1] + arc.leg.radius * angle.sin()]
    }

    /// The car's errors at `position` with heading `psi`.
    pub fn errors(&self, course: &Course, position: [f64; 2], psi: f64) -> PathErrors {
        let arc = &course.arcs[self.arc];
        let (dx, dy) = (position[0] - arc.centre[0], position[1] - arc.centre[1]);
        let tangent = dy.atan2(dx) + arc.leg.direction * 0.5 * PI;
        PathErrors {
            lateral: arc.leg.direction * (arc.leg.radius - dx.hypot(dy)),
            heading: wrap(psi + arc.target.state[1] - tangent),
        }
    }
}

/// Distances ahead along the path at which the observation previews the course, m.
pub const PREVIEW_DISTANCES: [f64; 3] = [2.0, 5.0, 10.0];

/// What a car on its course observes beyond the target: the path errors, then (curvature,
/// V*, β*) at each preview distance, in [`super::task::COURSE_OBSERVATION`]'s order.
pub fn course_values(
    course: &Course,
    progress: &Progress,
    errors: &PathErrors,
) -> [f64; 2 + 3 * PREVIEW_DISTANCES.len()] {
    let mut out = [0.0; 2 + 3 * PREVIEW_DISTANCES.len()];
    out[0] = errors.lateral;
    out[1] = errors.heading;
    for (k, d) in PREVIEW_DISTANCES.iter().enumerate() {
        let arc = course.arc_at(progress.distance + d);
        out[2 + 3 * k..5 + 3 * k].copy_from_slice(&[arc.curvature(), arc.target.state[0], arc.target.state[1]]);
    }
    out
}

/// The inputs of [`Course::random`]'s draws.
#[derive(Clone, Copy)]
struct CourseDraw<'a> {
    family: &'a RandomCourseFamily,
    params: &'a VehicleParams,
    model: Planar,
    lock: f64,
    transition_ramp: f64,
}

impl CourseDraw<'_> {
    /// One draw of [`Course::random`], or the index of the leg it found none for and why.
    fn once(&self, rng: &mut ChaCha8Rng) -> std::result::Result<Course, (usize, DriftError)> {
        let CourseDraw { family, params, model, lock, transition_ramp } = *self;
        let (lo, hi) = family.legs;
        let count = if hi > lo { rng.random_range(lo..=hi) } else { lo };
        let draw = |rng: &mut ChaCha8Rng, (lo, hi): (f64, f64)| if hi > lo { rng.random_range(lo..hi) } else { lo };
        let mut legs: Vec<Leg> = Vec::with_capacity(count);
        let mut pieces = Vec::new();
        let mut direction = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        for k in 0..count {
            if k > 0 && rng.random_bool(family.reverse_probability) {
                direction = -direction;
            }
            let duration = draw(rng, family.duration);
            // The least steering a draw would have needed, over the draws whose every piece has
            // an equilibrium but some piece needs more than the lock.
            let mut least_steering = f64::INFINITY;
            let found = (0..RANDOM_LEG_TRIES).find_map(|_| {
                let (radius, speed, sideslip) =
                    (draw(rng, family.radius), draw(rng, family.speed), draw(rng, family.sideslip));
                let leg = Leg { radius, direction, speed, sideslip, turn: duration * speed / radius };
                let ramp_in = legs.last().map_or(vec![], |previous| ramp(previous, &leg, transition_ramp));
                let solved: Option<Vec<Piece>> = (ramp_in.into_iter().map(|l| (true, l)).chain([(false, leg)]))
                    .map(|(is_ramp, piece)| {
                        drifting_equilibrium_of(model, piece.radius, piece.speed, piece.sideslip, params)
                            .ok()
                            .filter(|eq| eq.within(family.max_front_slip, family.max_rear_spin))
                            .map(|equilibrium| Piece { leg: piece, leg_index: k, ramp: is_ramp, equilibrium })
                    })
                    .collect();
                let needed = solved.as_ref()?.iter().map(|p| p.equilibrium.steering.abs()).fold(0.0, f64::max);
                if needed > lock {
                    least_steering = least_steering.min(needed);
                    return None;
                }
                solved.map(|solved| (leg, solved))
            });
            let (leg, solved) =
                found.ok_or_else(|| (k, no_target_error("course", "course_family", least_steering, lock)))?;
            legs.push(leg);
            pieces.extend(solved);
        }
        check_legs(&legs).map_err(|error| (0, error))?;
        Ok(Course::of_pieces(legs, pieces))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure8() -> Course {
        Course::new(named_course("figure8").unwrap(), &VehicleParams::paper(), Planar::Base, PI / 2.0, 0.0).unwrap()
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
    }

    #[test]
    fn a_figure_eight_is_two_tangent_circles_through_the_origin() {
        let course = figure8();
        let [first, second] = [course.arcs[0], course.arcs[1]];
        assert!(close(first.centre, [0.0, 7.0]) && close(second.centre, [0.0, -7.0]));
        assert!(close(second.start, [0.0, 0.0]) && (wrap(second.heading)).abs() < 1e-12);
        assert!((course.length() - 4.0 * PI * 7.0).abs() < 1e-9);
        // The clockwise leg holds the mirror image of the counter-clockwise drift.
        let (a, b) = (first.target, second.target);
        assert_eq!([b.state[0], -b.state[1], -b.state[2], b.state[3], b.state[4]], a.state);
        assert_eq!((b.steering, b.torques), (-a.steering, a.torques));
        assert!(a.state[1] < 0.0 && a.state[2] > 0.0 && second.curvature() < 0.0);
    }

    /// A car placed on the path all along it has no path error, its distance is the path's,
    /// and it completes the course exactly at its end.
    #[test]
    fn progress_follows_a_car_on_the_path() {
        let course = figure8();
        let mut progress = Progress::start(&course, [0.0, 0.0]);
        let steps = 2000;
        let step = course.length() / steps as f64;
        for k in 1..=steps {
            let s = (k as f64 - 0.5) * step; // just short of each point's end
            let arc_index = if s < course.arcs[0].length { 0 } else { 1 };
            let arc = &course.arcs[arc_index];
            let along = s - if arc_index == 0 { 0.0 } else { course.arcs[0].length };
            let angle = polar_angle(arc.centre, arc.start) + arc.leg.direction * along / arc.leg.radius;
            let position = [arc.centre[0] + 7.0 * angle.cos(), arc.centre[1] + 7.0 * angle.sin()];
            let tangent = angle + arc.leg.direction * 0.5 * PI;
            assert!(!progress.update(&course, position), "not done at {s}");
            assert_eq!(progress.arc, arc_index);
            assert!((progress.distance - s).abs() < 1e-9, "{} vs {s}", progress.distance);
            let errors = progress.errors(&course, position, tangent - arc.target.state[1]);
            assert!(errors.lateral.abs() < 1e-9 && errors.heading.abs() < 1e-9, "{errors:?}");
        }
        let end = [0.0, 1e-6]; // past the end of the second loop
        assert!(progress.update(&course, end));
    }

    #[test]
    fn the_lateral_error_is_positive_to_the_left() {
        let course = figure8();
        let progress = Progress::start(&course, [0.0, 0.0]);
        // Counter-clockwise first leg, centre (0, 7): y = 0.5 lies inside, to the left.
        assert!((progress.errors(&course, [0.0, 0.5], 0.0).lateral - 0.5).abs() < 1e-12);
        let second = Progress { arc: 1, ..progress };
        // Clockwise second leg, centre (0, -7): y = 0.5 lies outside, to the left.
        assert!((second.errors(&course, [0.0, 0.5], 0.0).lateral - 0.5).abs() < 1e-12);
    }

    /// A reversal ramp: its arcs join the two loops, the curvature falls linearly with the
    /// distance through zero, and β* and r* pass through zero monotonically instead of jumping.
    #[test]
    fn a_transition_ramp_runs_the_curvature_and_the_target_through_zero() {
        let course =
            Course::new(named_course("figure8").unwrap(), &VehicleParams::paper(), Planar::Base, PI / 2.0, 2.0)
                .unwrap();
        assert_eq!(course.arcs.len(), 2 + RAMP_ARCS);
        let ramp = &course.arcs[1..=RAMP_ARCS];
        assert!(ramp.iter().all(|a| a.ramp && a.leg_index == 1) && !course.arcs[0].ramp && !course.arcs[11].ramp);
        let ramp_length: f64 = ramp.iter().map(|a| a.length).sum();
        assert!((ramp_length - 2.0 * 7.0).abs() < 1e-9, "{ramp_length}");
        // Curvature at each arc's middle on the line from +1/7 at the ramp's start to −1/7 at its end.
        for arc in ramp {
            let s = arc.offset - ramp[0].offset + 0.5 * arc.length;
            let expected = (1.0 - 2.0 * s / ramp_length) / 7.0;
            assert!((arc.curvature() - expected).abs() < 1e-12, "{} vs {expected}", arc.curvature());
        }
        let betas: Vec<f64> = course.arcs.iter().map(|a| a.target.state[1]).collect();
        let rates: Vec<f64> = course.arcs.iter().map(|a| a.target.state[2]).collect();
        assert!(betas.windows(2).all(|w| w[1] > w[0]) && rates.windows(2).all(|w| w[1] < w[0]));
        assert!(betas[5] < 0.0 && betas[6] > 0.0 && rates[5] > 0.0 && rates[6] < 0.0);
        // The ramp's S turns as far left as right: the second loop starts heading along +X.
        assert!(wrap(course.arcs[11].heading).abs() < 1e-12);
        // The legs are kept as given, so that a course rebuilt from them is the same course.
        let rebuilt = Course::new(&course.legs, &VehicleParams::paper(), Planar::Base, PI / 2.0, 2.0).unwrap();
        assert_eq!(rebuilt, course);
    }

    /// A ramp between legs of the same direction: curvature, speed and sideslip linear along it.
    #[test]
    fn a_ramp_between_legs_of_one_direction_interpolates_their_drifts() {
        let legs = named_course("radius_change").unwrap();
        let course = Course::new(legs, &VehicleParams::paper(), Planar::Base, PI / 2.0, 1.0).unwrap();
        let ramp = &course.arcs[1..=RAMP_ARCS];
        let length: f64 = ramp.iter().map(|a| a.length).sum();
        assert!((length - 8.0).abs() < 1e-9, "1 s at the mean of 7 and 9 m/s: {length}");
        for (i, arc) in ramp.iter().enumerate() {
            let f = (i as f64 + 0.5) / RAMP_ARCS as f64;
            assert!((arc.curvature() - ((1.0 - f) / 7.0 + f / 12.0)).abs() < 1e-12);
            assert!((arc.leg.speed - (7.0 + 2.0 * f)).abs() < 1e-12 && arc.leg.sideslip == legs[0].sideslip);
            assert!(arc.ramp && arc.leg_index == 1 && arc.leg.direction == 1.0);
        }
        assert!(course.arcs[RAMP_ARCS + 1].leg == legs[1] && course.arcs[RAMP_ARCS + 2].leg_index == 2);
        let step = Course::new(legs, &VehicleParams::paper(), Planar::Base, PI / 2.0, 0.0).unwrap();
        assert_eq!(step.arcs.len(), 3);
    }

    /// The default random course family (docs/model.md section 10) with `sideslip`, rad.
    fn family_with_sideslip(sideslip: (f64, f64)) -> RandomCourseFamily {
        RandomCourseFamily {
            legs: (3, 5),
            radius: (5.0, 15.0),
            speed: (5.0, 10.0),
            sideslip,
            duration: (2.0, 5.0),
            reverse_probability: 0.3,
            max_front_slip: None,
            max_rear_spin: None,
        }
    }

    #[test]
    fn a_random_course_at_deep_sideslips_is_drawn_again_past_a_dead_end() {
        // To 60 deg some legs leave no next leg a ramp leads to; the course is then drawn again.
        use rand::SeedableRng;
        let family = family_with_sideslip((-60f64.to_radians(), -10f64.to_radians()));
        let params = VehicleParams::paper();
        let lock = 50f64.to_radians();
        for seed in 0..200 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            assert!(Course::random(&family, &params, Planar::Base, lock, 2.0, &mut rng).is_ok(), "seed {seed}");
        }
    }

    #[test]
    fn random_courses_are_seeded_and_within_the_family() {
        use rand::SeedableRng;
        let family = family_with_sideslip((-0.7, -0.17));
        let params = VehicleParams::paper();
        let draw = |seed, ramp| {
            Course::random(&family, &params, Planar::Base, 0.8, ramp, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap()
        };
        assert_eq!(draw(1, 2.0), draw(1, 2.0));
        assert_ne!(draw(1, 2.0), draw(2, 2.0));
        for seed in 0..100 {
            let course = draw(seed, 2.0);
            assert!((3..=5).contains(&course.legs.len()));
            assert_eq!(course.arcs.len(), course.legs.len() + (course.legs.len() - 1) * RAMP_ARCS);
            for arc in &course.arcs {
                assert!(arc.target.steering.abs() <= 0.8);
                if arc.ramp {
                    continue;
                }
                let leg = arc.leg;
                let duration = leg.radius * leg.turn / leg.speed;
                assert!((2.0..=5.0).contains(&duration) && (5.0..15.0).contains(&leg.radius));
            }
        }
    }
}
