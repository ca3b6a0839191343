"""The task at another car's scale: the env's defaults, which are sized for the paper's car,
carried to any car by dynamic similarity (docs/model.md section 16).

Lengths scale with the wheelbase, accelerations with the peak friction times gravity (D g),
so speeds scale with sqrt(L D g), yaw rates with sqrt(D g / L) and torques with the weight
times D times the wheel radius (m g D r). Angles and times are kept: the sideslips, the
steering, the control rate, the episode length and the one-second success window stay.

    import gymnasium, drift_env
    env = gymnasium.make("DriftCorneringTenthScale-v0")              # the 1/10-scale car
    env = gymnasium.make("DriftCornering-v0", **scaled_keywords(VehicleParams.tenth_scale()))  # the same
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from drift_env._core import VehicleParams
from drift_env.envs.config import (
    COURSES,
    DEFAULT_CORRIDOR,
    DEFAULT_COURSE_FAMILY,
    DEFAULT_RANDOM_FAMILY,
    DEFAULT_START_NOISE,
    DEFAULT_TRANSITION_RAMP,
    FAMILY_BOUNDS,
    DriftConfig,
    params_of,
)
from drift_env.errors import InvalidArgumentError
from drift_env.scenarios import PAPER_CASES, SUCCESS_BAND


@dataclass(frozen=True)
class Similarity:
    """Factors from the paper's car to ``car``: length, speed, yaw rate and torque (and time, one
    over the yaw rate's)."""

    length: float
    speed: float
    yaw_rate: float
    torque: float

    @classmethod
    def of(cls, car: VehicleParams) -> Similarity:
        paper = VehicleParams.paper()
        length = (car.l_front + car.l_rear) / (paper.l_front + paper.l_rear)
        acceleration = car.tire_d * car.gravity / (paper.tire_d * paper.gravity)
        speed = math.sqrt(length * acceleration)

        def torque_scale(p: VehicleParams) -> float:
            return p.mass * p.gravity * p.tire_d * p.wheel_radius_rear

        return cls(length, speed, speed / length, torque_scale(car) / torque_scale(paper))

    @property
    def time(self) -> float:
        """Durations (a transition ramp) at the car's scale: one over the yaw-rate factor."""
        return 1.0 / self.yaw_rate

    def state(self, values: tuple[float, ...]) -> tuple[float, float, float]:
        """(V, beta, r) quantities (a band, sigmas) at the car's scale."""
        v, beta, r = values
        return (v * self.speed, beta, r * self.yaw_rate)

    def family(self, family: dict[str, Any]) -> dict[str, Any]:
        """A random family (targets or courses) with its radius and speed ranges at the car's
        scale, everything else kept."""
        radius, speed = family["radius"], family["speed"]
        return {
            **family,
            "radius": tuple(r * self.length for r in radius),
            "speed": tuple(v * self.speed for v in speed),
        }


TENTH_SCALE_FRONT_SLIP = 0.3
"""The 1/10-scale car's bound on the front tire's combined slip at a target's equilibrium
(``max_front_slip`` of its families). Its flat tire (E = 1) gives 97.6 % of its peak force at
slip 0.3 and gains under 3 % beyond; the paper's family carried to this car puts many targets
beyond it, where the torque LQR holds few (docs/model.md section 16, docs/vehicles.md)."""


TENTH_SCALE_COURSES: dict[str, tuple[str, list[dict[str, float]]]] = {
    "figure8_57": (
        "XCAR's figure-eight at its size: two circles of R = 1 m at 1.8 m/s, counter-clockwise then "
        "clockwise, at -57 deg (+57 deg) sideslip, where this car's drifting equilibria on 1 m circles "
        "exist only from about 1.70 to 1.83 m/s",
        [
            {"radius": 1.0, "direction": direction, "speed": 1.8, "sideslip": math.radians(-57.0), "turn": 2 * math.pi}
            for direction in (1.0, -1.0)
        ],
    )
}
"""The 1/10-scale car's own named courses (``course=`` of ``DriftCourseTenthScale-v0``): name ->
(what it is, its legs), at the car's size already."""


def own_courses(params: Any) -> dict[str, tuple[str, list[dict[str, float]]]]:
    """The named courses of ``params``'s car beyond the paper car's: ``TENTH_SCALE_COURSES`` for
    the 1/10-scale car, none for any other."""
    return TENTH_SCALE_COURSES if _is_tenth_scale(params) else {}


def front_slip_bound(params: Any) -> float | None:
    """The car's ``max_front_slip`` for its scaled families: ``TENTH_SCALE_FRONT_SLIP`` for the
    1/10-scale car, None (no bound, the paper's family) for any other."""
    return TENTH_SCALE_FRONT_SLIP if _is_tenth_scale(params) else None


def _is_tenth_scale(params: Any) -> bool:
    return params_of(params) == VehicleParams.tenth_scale()


def _family_at_scale(k: Similarity, family: dict[str, Any], params: Any) -> dict[str, Any]:
    """A default family at the car's scale with the car's front-slip bound; the other bounds are
    left to the config's defaults (those of the targets' equations)."""
    scaled = {key: value for key, value in k.family(family).items() if key not in FAMILY_BOUNDS}
    bound = front_slip_bound(params)
    return scaled if bound is None else {**scaled, "max_front_slip": bound}


def _field_default(name: str) -> Any:
    return DriftConfig.__dataclass_fields__[name].default


def scaled_keywords(params: Any) -> dict[str, Any]:
    """The single-drift keywords of ``DriftCornering-v0`` that carry a scale, at ``params``'s
    scale (a ``VehicleParams`` or a preset name), with ``params`` itself as given."""
    car = params_of(params)
    k = Similarity.of(car)
    noise = DEFAULT_START_NOISE
    speed, sideslip, yaw_rate = k.state((noise["speed"], noise["sideslip"], noise["yaw_rate"]))
    return {
        "params": params,
        "random_family": _family_at_scale(k, DEFAULT_RANDOM_FAMILY, params),
        "torque_limit": _field_default("torque_limit") * k.torque,
        "start_noise": {"speed": speed, "sideslip": sideslip, "yaw_rate": yaw_rate},
        "reward_narrow_scale": k.state(_field_default("reward_narrow_scale")),
        "reward_wide_scale": k.state(_field_default("reward_wide_scale")),
        "speed_floor": _field_default("speed_floor") * k.speed,
        "success_band": k.state(SUCCESS_BAND),
    }


SCALED_COURSE_SIDESLIP = (math.radians(-40.0), math.radians(-10.0))
"""The sideslip range of the random course family carried to a car of another size. The paper car's
family reaches 60 deg, where the general-path law drives it (docs/courses.md); the scheduled
law, which drives the 1/10-scale car, completed fewer of its validation random courses with
sideslip to 60 deg than to 40 deg, below the 90 % it holds there, so the carried family keeps
40 deg."""


def scaled_course_keywords(params: Any) -> dict[str, Any]:
    """``scaled_keywords`` plus the random course family, corridor, transition ramp (a time:
    its length scales as the car's) and path-reward scale of ``DriftCourse-v0`` at ``params``'s
    scale (the named courses are the paper car's)."""
    k = Similarity.of(params_of(params))
    keywords = scaled_keywords(params)
    del keywords["random_family"]
    full_size = math.isclose(k.length, 1.0)
    course_family = (
        DEFAULT_COURSE_FAMILY if full_size else {**DEFAULT_COURSE_FAMILY, "sideslip": SCALED_COURSE_SIDESLIP}
    )
    return {
        **keywords,
        "course_family": _family_at_scale(k, course_family, params),
        "corridor": DEFAULT_CORRIDOR * k.length,
        "transition_ramp": DEFAULT_TRANSITION_RAMP * k.time,
        "reward_path_scale": _field_default("reward_path_scale") * k.length,
    }


def scaled_case(name: str, params: Any) -> tuple[float, float, float]:
    """The paper's case ``name`` ("a" or "b") at ``params``'s scale: (R, V, beta) with R and V
    scaled and beta kept; pass it as ``scenario`` with ``start_factors`` the paper's."""
    case = PAPER_CASES[name]
    k = Similarity.of(params_of(params))
    return (case.radius * k.length, case.speed * k.speed, math.radians(case.sideslip_deg))


def scaled_course(name: str, params: Any) -> list[dict[str, float]]:
    """The named course ``name`` (``drift_env.envs.config.COURSES``) at ``params``'s scale: each
    leg's radius and speed scaled, its direction, sideslip and turn kept; pass it as ``course``."""
    if name not in COURSES:
        raise InvalidArgumentError(f"course must be one of {sorted(COURSES)} to be scaled, got {name!r}")
    k = Similarity.of(params_of(params))
    return [
        {**leg.as_dict(), "radius": leg.radius * k.length, "speed": leg.speed * k.speed} for leg in COURSES[name][1]
    ]


START_KEYS = ("speed", "sideslip", "yaw_rate")


def scaled_task(params: Any, on_course: bool = False, **keywords: Any) -> dict[str, Any]:
    """The keywords of the task at ``params``'s scale with ``keywords`` on top: ``scaled_keywords``
    (``on_course=False``) or ``scaled_course_keywords`` (``on_course=True``, random courses by default).
    A paper case ``scenario="a"`` or ``"b"`` becomes that case at the car's size
    (``scaled_case``, started with the paper's start factors unless ``start_factors`` is given),
    and a named ``course`` the named course at its size (``scaled_course``) or one of the car's
    own (``own_courses``: ``course="figure8_57"`` on the 1/10-scale car). A fixed scenario,
    or a course that is not random, takes the place of the scaled random family, which then does
    not apply. The registered 1/10-scale envs are built from this."""
    out = scaled_course_keywords(params) if on_course else scaled_keywords(params)
    if on_course:
        out["course"] = "random"
    scenario = keywords.get("scenario", "random")
    if scenario != "random":
        out.pop("random_family", None)
    if isinstance(scenario, str) and scenario in PAPER_CASES:
        keywords = {
            "start_factors": dict(zip(START_KEYS, PAPER_CASES[scenario].start_factors, strict=True)),
            **keywords,
            "scenario": scaled_case(scenario, params),
        }
    named = keywords.get("course")
    if named is not None and named != "random":
        out.pop("course_family", None)
    if isinstance(named, str) and named in COURSES:
        keywords = {**keywords, "course": scaled_course(named, params)}
    elif isinstance(named, str) and named in own_courses(params):
        keywords = {**keywords, "course": own_courses(params)[named][1]}
    return {**out, **keywords}
