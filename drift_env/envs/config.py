"""The keyword arguments of DriftCornering: their defaults, parsing and documentation.

:class:`DriftConfig` is the one home of the env's keywords. Every env flavour (the single env,
the Gymnasium vector env, the stable-baselines3 VecEnv) builds one and hands
:meth:`DriftConfig.core_settings` to the Rust core, which reads it by field name
(``drift_core::env::EnvConfig``). The env's docstring table of arguments is generated from the
fields' ``doc`` metadata.

Adding a keyword: a field here (with its ``doc``) and its entry in ``core_settings``, the
field of ``EnvConfig`` in ``rust/drift-core/src/env/config.rs`` and its use in
``rust/drift-core/src/env/task.rs``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from drift_env import _core
from drift_env._core import MAX_ENVS, MAX_TARGET_POOL, VehicleParams
from drift_env.errors import InvalidArgumentError
from drift_env.scenarios import PAPER_CASES, SUCCESS_BAND

ScenarioArg = str | tuple
Range = tuple[float, float]

START_NOISE_KEYS = ("speed", "sideslip", "yaw_rate")
DEFAULT_START_NOISE = {"speed": 0.5, "sideslip": math.radians(5.0), "yaw_rate": 0.1}
CONTROL_HZ_RANGE = (1.0, 10_000.0)
"""Allowed control rates, Hz: a step longer than 1 s is not a control step, one shorter than
0.1 ms is below the integrator's first trial step."""
MAX_EPISODE_STEPS = 10**9
ACTION_MODES = ("torques", "steering_and_torques")
# The rack when the steering is an action: 50 deg lock (drift cars are modified for more lock
# than a road car's ~35 deg; every drifting equilibrium of the random family needs under 45),
# lock to lock in one second (as the MARTY drift car's), small corrections with 50 ms.
DEFAULT_MAX_STEERING = math.radians(50.0)
DEFAULT_STEERING_RATE_LIMIT = 2 * DEFAULT_MAX_STEERING
DEFAULT_STEERING_TIME_CONSTANT = 0.05
ACTIONS = {
    "torques": "(T_F, T_R) / torque_limit",
    "steering_and_torques": "(delta / max_steering, T_F / torque_limit, T_R / torque_limit)",
}
"""What each action mode's action holds, entry by entry."""
COURSES: dict[str, tuple[str, list[_core.Leg]]] = {name: (meaning, legs) for name, meaning, legs in _core.COURSES}
"""The named courses (``drift_core::env::course::COURSES``): name -> (what it is, its legs)."""
LEG_KEYS = ("radius", "direction", "speed", "sideslip", "turn")
DEFAULT_COURSE_FAMILY: dict[str, Any] = {
    "legs": (3, 5),
    "radius": (5.0, 15.0),
    "speed": (5.0, 10.0),
    "sideslip": (math.radians(-60.0), math.radians(-10.0)),
    "duration": (2.0, 5.0),
    "reverse_probability": 0.3,
    "max_front_slip": None,
    "max_rear_spin": None,
}
DEFAULT_CORRIDOR = 3.0
DEFAULT_TRANSITION_RAMP = 2.0
DEFAULT_RANDOM_FAMILY = {
    "radius": (5.0, 20.0),
    "speed": (4.0, 12.0),
    "sideslip": (math.radians(-55.0), math.radians(-5.0)),
    "max_front_slip": None,
    "max_rear_spin": None,
}
"""The paper's random family. ``max_front_slip`` and ``max_rear_spin`` (None: no bound) keep only
the targets whose equilibrium has the front tire's combined slip at most the one and the rear
wheels' speed over their free-rolling speed (``Equilibrium.rear_spin``) at most the other
(docs/model.md section 10)."""
FAMILY_BOUNDS = ("max_front_slip", "max_rear_spin")
FOUR_WHEEL_REAR_SPIN = 10.0
"""``max_rear_spin`` of the families of the four-wheel model's own targets: beyond rear wheels
spinning ten times their free-rolling speed neither the sliding-mode controller nor the torque
LQR holds most of them (docs/vehicles.md), and the slip commands' floor (20 times) is near."""


def _family_bound(name: str, value: Any) -> float | None:
    """A family's ``max_front_slip`` or ``max_rear_spin``: None, or a positive real."""
    if value is None:
        return None
    bound = float(value) if isinstance(value, numbers.Real) and not isinstance(value, bool) else math.nan
    if not (math.isfinite(bound) and bound > 0):
        raise InvalidArgumentError(f"{name} must be None or a positive real number, got {value!r}")
    return bound


def _keyword(default: Any, doc: str, shown: str | None = None) -> Any:
    """A dataclass field with its documentation (``shown``: the default as the table prints it)."""
    return field(default=default, metadata={"doc": doc, "shown": repr(default) if shown is None else shown})


def _real(name: str, value: Any) -> float:
    if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
        raise InvalidArgumentError(f"{name} must be a finite real number, got {value!r}")
    return float(value)


def _range(name: str, value: Any, default: Range) -> Range:
    """A (low, high) range; a single number means the fixed value (x, x); None the default."""
    if value is None:
        return default
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return (float(value), float(value))
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name} must be a number or a (low, high) pair, got {value!r}") from None
    return (lo, hi)


def _triple(name: str, value: Any) -> list[float]:
    try:
        a, b, c = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name} must be three numbers (m/s, rad, rad/s), got {value!r}") from None
    return [a, b, c]


def env_count(name: str, value: Any) -> int:
    """A number of envs: an int in [1, MAX_ENVS] (checked before anything is allocated)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 1 <= int(value) <= MAX_ENVS:
        raise InvalidArgumentError(f"{name} must be an int in [1, {MAX_ENVS}], got {value!r}")
    return int(value)


def _pool_size(value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= int(value) <= MAX_TARGET_POOL:
        raise InvalidArgumentError(f"target_pool must be an int in [0, {MAX_TARGET_POOL}], got {value!r}")
    return int(value)


def checked_bool(name: str, value: Any) -> bool:
    """A flag: True or False (or a NumPy bool), not a truthy string or number."""
    if not isinstance(value, bool | np.bool_):
        raise InvalidArgumentError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def seed_value(name: str, value: Any) -> int | None:
    """A seed: None or an int >= 0 (as Gymnasium takes it)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or int(value) < 0:
        raise InvalidArgumentError(f"{name} must be None or an int >= 0, got {value!r}")
    return int(value)


VEHICLE_PRESETS = {
    "paper": VehicleParams.paper,
    "physical": VehicleParams.physical,
    "tenth_scale": VehicleParams.tenth_scale,
}
"""The named cars ``params`` takes (docs/model.md section 1)."""


def params_of(value: Any) -> VehicleParams:
    """A ``VehicleParams`` from a preset name (``VEHICLE_PRESETS``) or itself."""
    if value is None:
        return VehicleParams.paper()
    if isinstance(value, VehicleParams):
        return value
    if isinstance(value, str) and value in VEHICLE_PRESETS:
        return VEHICLE_PRESETS[value]()
    raise InvalidArgumentError(
        f"params must be a VehicleParams or one of {', '.join(map(repr, VEHICLE_PRESETS))}, got {value!r}"
    )


def _start_noise(value: Any) -> dict[str, float]:
    if value is None:
        value = DEFAULT_START_NOISE
    if isinstance(value, numbers.Real) and value == 0:
        return dict.fromkeys(START_NOISE_KEYS, 0.0)
    if isinstance(value, dict):
        unknown = set(value) - set(START_NOISE_KEYS)
        if unknown:
            raise InvalidArgumentError(
                f"start_noise has unknown keys {sorted(unknown)}; allowed: speed, sideslip, yaw_rate"
            )
        merged = {**DEFAULT_START_NOISE, **value}
        return {k: float(merged[k]) for k in START_NOISE_KEYS}
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        values = []
    if len(values) != 3:
        raise InvalidArgumentError(
            f"start_noise must be 0, a dict with keys speed, sideslip, yaw_rate or a 3-tuple, got {value!r}"
        )
    return dict(zip(START_NOISE_KEYS, values, strict=True))


OBSERVATION_NOISE_KEYS = tuple(_core.OBSERVATION_NOISE_KEYS)


def _observation_noise(value: Any) -> list[float]:
    """The sigmas of the measured (V, beta, r, omega_F, omega_R), in the core's order."""
    if value is None:
        return [0.0] * len(OBSERVATION_NOISE_KEYS)
    if not isinstance(value, dict) or set(value) - set(OBSERVATION_NOISE_KEYS):
        raise InvalidArgumentError(
            f"observation_noise must be a dict with keys among {', '.join(OBSERVATION_NOISE_KEYS)}, got {value!r}"
        )
    return [_real(f"observation_noise[{k!r}]", value.get(k, 0.0)) for k in OBSERVATION_NOISE_KEYS]


def _disturbance(value: Any) -> dict[str, float] | None:
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) != {"force", "correlation_time"}:
        raise InvalidArgumentError(
            f"disturbance must be None or a dict with the keys force (N) and correlation_time (s), got {value!r}"
        )
    return {k: _real(f"disturbance[{k!r}]", v) for k, v in value.items()}


def _start_factors(value: Any) -> dict[str, Range] | None:
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) - set(START_NOISE_KEYS):
        raise InvalidArgumentError(
            f"start_factors must be a dict with keys among speed, sideslip, yaw_rate, got {value!r}"
        )
    return {k: _range(f"start_factors[{k!r}]", value.get(k), (1.0, 1.0)) for k in START_NOISE_KEYS}


@dataclass(frozen=True)
class DriftConfig:
    """Checked settings of one DriftCornering env (see the env's docstring for each)."""

    scenario: ScenarioArg = _keyword(
        "random",
        '"a", "b" (the paper\'s cases), (R, V, beta) (its drifting equilibrium: T_R > 0, abs(delta) < 45 deg, '
        "open-loop unstable, LQR-designable, smallest abs(delta)), (R, V, beta, branch) (index into "
        '``steady_states``; may be any equilibrium, stable ones included), or "random": per episode, (R, V, beta) '
        "uniform in R 5-20 m, V 4-12 m/s, beta -55 to -5 deg (so the paper's (b) lies inside), kept when it has a "
        "drifting equilibrium",
    )
    random_family: Any = _keyword(
        None,
        'override of the "random" family: dict with keys among radius, speed, sideslip (m, m/s, rad), each a (low, '
        "high) range, max_front_slip (None, or the bound on the front tire's combined slip at the target's "
        "equilibrium) and max_rear_spin (None, or the bound on the rear wheels' speed over their free-rolling speed "
        "there; 10 by default on the four-wheel model's own targets, else None)",
    )
    target_pool: int = _keyword(
        0,
        "with scenario='random', how many of the family's targets are solved once per process (each as costly as a "
        "reset that solves its own) for each reset to draw one from, uniformly: a reset then costs microseconds "
        "(docs/speed.md), and every run of the config draws from the same targets (docs/model.md section 10); 0 "
        "solves each reset's own",
    )
    control_hz: float = _keyword(100.0, "control rate, Hz; torques are held between steps", "100")
    episode_seconds: float = _keyword(5.0, "episode length, s", "5")
    torque_limit: float = _keyword(5000.0, "N m at abs(action) = 1", "5000")
    model: str = _keyword(
        "base",
        '"base", "suspension" (heave and pitch) or "four_wheel" (a tire at each corner, lateral and longitudinal load '
        "transfer): the plant",
    )
    target_model: Any = _keyword(
        None,
        'the equations whose drifting equilibria are the targets (and the fixed steering): "base" (the single track) '
        'or "four_wheel"; None: the plant\'s own ("four_wheel" for model="four_wheel", else "base": the suspension '
        "plant's targets are the single track's). \"base\" on the four-wheel plant poses the single track's targets "
        "to it, a model-mismatch test",
    )
    params: Any = _keyword(
        "paper",
        'a ``VehicleParams`` or "paper" (g = 10, the paper\'s Table II), "physical" (g = 9.81) or "tenth_scale" (a '
        "1/10-scale drift car; DriftCorneringTenthScale-v0 scales the task to it); the nominal car whose equilibria "
        "are the targets",
    )
    start_noise: Any = _keyword(
        None,
        "half-widths (m/s, rad, rad/s) of the uniform start distribution; dict, 3-tuple, or 0 for none",
        "dict(speed=0.5, sideslip=5 deg, yaw_rate=0.1)",
    )
    start_factors: Any = _keyword(
        None,
        "dict with keys among speed, sideslip, yaw_rate, each a factor or (low, high) range: the start centre becomes "
        "(f_V V*, f_beta beta*, f_r r*), factors drawn per episode (the paper's starts are (1.2, 2, 1.2) and "
        "(1.2, 0.5, 1.2)); start sideslips are clamped to 80 deg",
    )
    friction_scale: Any = _keyword(
        None,
        "factor on the plant's tire friction D, a number or a (low, high) range sampled per episode (domain "
        "randomisation); the targets keep the nominal D",
    )
    mass_scale: Any = _keyword(None, "the same for the plant's mass")
    yaw_inertia_scale: Any = _keyword(None, "the same for the plant's yaw inertia")
    tire_b_scale: Any = _keyword(None, "the same for the plant's tire stiffness factor B (both axles)")
    tire_c_scale: Any = _keyword(None, "the same for the plant's tire shape factor C (both axles)")
    rear_friction_scale: Any = _keyword(
        None, "the same for the plant's rear tire D alone, on top of friction_scale (front and rear tires differ)"
    )
    rear_tire_b_scale: Any = _keyword(None, "the same for the rear tire's B alone, on top of tire_b_scale")
    rear_tire_c_scale: Any = _keyword(None, "the same for the rear tire's C alone, on top of tire_c_scale")
    torque_gain: Any = _keyword(
        None,
        "factor on the torques the wheels receive, a number or a (low, high) range sampled per episode (a torque "
        "gain error); info['torques'] reports the received torques",
    )
    torque_lag: Any = _keyword(
        None,
        "time constant tau of the wheels' first-order torque response, s, a number or a (low, high) range sampled per "
        "episode (actuator lag): each step's torque moves the fraction 1 - exp(-dt / tau) of the way from the last "
        "step's (zero at the start) to the command; None or 0 for none",
    )
    disturbance: Any = _keyword(
        None,
        "dict(force=sigma N, correlation_time=tau s): random forces on the body at each axle, each body-frame "
        "component an AR(1) process at the control rate with stationary sigma and correlation time tau (docs/model.md "
        "section 10); None for none",
    )
    observation_noise: Any = _keyword(
        None,
        "dict with keys among speed, sideslip, yaw_rate, omega_front, omega_rear: the sigma (m/s, rad, rad/s) of "
        "Gaussian noise on that measured quantity, drawn anew every step, before the observation is computed from "
        "it (info['state'] stays the true state; the path errors of a course are not perturbed); None for none",
    )
    reward_narrow: float = _keyword(0.45, "weight of the narrow Gaussian")
    reward_wide: float = _keyword(0.45, "weight of the wide Gaussian")
    reward_effort: float = _keyword(0.1, "weight of the effort term")
    reward_narrow_scale: Any = _keyword(
        (0.5, math.radians(5.0), 0.2),
        "sigmas (m/s, rad, rad/s) of the narrow Gaussian (twice the evaluation's success band: a Gaussian at the band "
        "itself trained worse)",
        "(0.5, 5 deg, 0.2)",
    )
    reward_wide_scale: Any = _keyword((2.0, math.radians(20.0), 0.5), "sigmas of the wide Gaussian", "(2, 20 deg, 0.5)")
    speed_floor: float = _keyword(1.0, "stall speed, m/s: below it the episode terminates", "1.0")
    success_band: Any = _keyword(
        SUCCESS_BAND,
        "half-widths (m/s, rad, rad/s) of the success band about the target (V, beta, r): info['is_success'] when "
        "every step of the last second is inside",
        "(0.25, 2 deg, 0.1)",
    )
    course: Any = _keyword(
        None,
        'None (hold one target), a named course ("transition", "radius_change", "figure8"), "random" (new legs '
        "each episode from ``course_family``) or a list of legs, each a dict with keys radius (m), direction (+1 "
        "counter-clockwise, -1 clockwise), speed (m/s), sideslip (rad, of the counter-clockwise drift) and turn (rad); "
        "replaces ``scenario`` (see Courses)",
    )
    course_family: Any = _keyword(
        None,
        'override of the random course family (course="random"): dict with keys among legs (an int range), radius, '
        "speed, sideslip (ranges, m, m/s, rad), duration (range, s per leg at its speed), reverse_probability and "
        "max_front_slip and max_rear_spin (as in random_family, for every leg and ramp)",
        "legs 3-5, R 5-15 m, V 5-10 m/s, beta -60 to -10 deg, 2-5 s per leg, reverse 0.3",
    )
    corridor: Any = _keyword(
        None, "half-width of the corridor about a course's path, m: farther off, the episode terminates", "3.0"
    )
    transition_ramp: Any = _keyword(
        None,
        "duration of the ramp from each course leg into the next, s (at the legs' mean target speed): the curvature "
        "runs linearly from the one leg's to the next's, each point at its own equilibrium, and through zero where "
        "the direction reverses; 0 joins the legs directly",
        "2.0",
    )
    reward_path: float = _keyword(0.0, "weight of the path term (courses only)", "0")
    reward_path_scale: float = _keyword(0.5, "sigma of the path term, m", "0.5")
    action_mode: str = _keyword(
        "torques",
        '"torques": the action is (T_F, T_R) and the steering is held at the target\'s angle; '
        '"steering_and_torques": the action is (delta, T_F, T_R) and the steering angle is a state that a rate-limited '
        "rack moves toward the command (docs/model.md section 13)",
    )
    max_steering: Any = _keyword(
        None,
        'steering command at abs(action[0]) = 1, rad, in (0, pi/2); "steering_and_torques" only (random targets '
        "beyond it are redrawn)",
        "50 deg",
    )
    steering_rate_limit: Any = _keyword(
        None, 'fastest steering rate, rad/s; "steering_and_torques" only', "100 deg/s (lock to lock in 1 s)"
    )
    steering_time_constant: Any = _keyword(
        None, 'time constant of small steering corrections, s; "steering_and_torques" only', "0.05"
    )

    def __post_init__(self) -> None:
        for name in (
            "control_hz",
            "episode_seconds",
            "torque_limit",
            "reward_narrow",
            "reward_wide",
            "reward_effort",
            "reward_path",
            "reward_path_scale",
            "speed_floor",
        ):
            _real(name, getattr(self, name))
        lo, hi = CONTROL_HZ_RANGE
        if not lo <= self.control_hz <= hi:
            raise InvalidArgumentError(f"control_hz must be in [{lo:g}, {hi:g}] Hz, got {self.control_hz}")
        if not 0 < self.episode_seconds * self.control_hz <= MAX_EPISODE_STEPS:
            raise InvalidArgumentError(
                f"episode_seconds must be > 0 and give at most {MAX_EPISODE_STEPS} control steps "
                f"(episode_seconds * control_hz), got {self.episode_seconds}"
            )
        if self.model not in _core.MODELS:
            raise InvalidArgumentError(f"model must be one of {_core.MODELS}, got {self.model!r}")
        if self.target_model is not None and self.target_model not in _core.TARGET_MODELS:
            raise InvalidArgumentError(
                f"target_model must be None or one of {_core.TARGET_MODELS}, got {self.target_model!r}"
            )
        if self.action_mode not in ACTION_MODES:
            raise InvalidArgumentError(f"action_mode must be one of {ACTION_MODES}, got {self.action_mode!r}")
        for name in ("max_steering", "steering_rate_limit", "steering_time_constant"):
            if getattr(self, name) is None:
                continue
            if self.action_mode == "torques":
                raise InvalidArgumentError(
                    f"{name} applies only to action_mode='steering_and_torques' (the steering is held in "
                    "action_mode='torques')"
                )
            _real(name, getattr(self, name))
        self.core_settings()  # parses every keyword, so that a bad one fails here

    @property
    def vehicle(self) -> VehicleParams:
        """The nominal car."""
        return params_of(self.params)

    @property
    def targets_on(self) -> str:
        """The equations the targets are steady states of (``target_model``, resolved)."""
        if self.target_model is not None:
            return str(self.target_model)
        return "four_wheel" if self.model == "four_wheel" else "base"

    @property
    def action_dim(self) -> int:
        """Values per action (``ACTIONS[action_mode]``)."""
        return 3 if self.action_mode == "steering_and_torques" else 2

    @property
    def control_dt(self) -> float:
        """Control step, s."""
        return 1.0 / self.control_hz

    @property
    def episode_steps(self) -> int:
        """Control steps before truncation."""
        return max(1, round(self.episode_seconds * self.control_hz))

    @classmethod
    def limited(cls, kwargs: dict[str, Any], max_episode_steps: Any, user_kwargs: dict[str, Any]) -> DriftConfig:
        """The config of ``kwargs`` whose episodes end where a ``TimeLimit`` of
        ``max_episode_steps`` does (None: no limit). A limit alone sets the length, as MuJoCo's
        envs take it; against an ``episode_seconds`` the user gave (in ``user_kwargs``) that
        disagrees it raises, naming both."""
        config = cls(**kwargs)
        if max_episode_steps is None or max_episode_steps == config.episode_steps:
            return config
        if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, numbers.Integral):
            raise InvalidArgumentError(
                f"max_episode_steps must be an int or None, got {type(max_episode_steps).__name__}"
            )
        steps = int(max_episode_steps)
        if not 0 < steps <= MAX_EPISODE_STEPS:
            raise InvalidArgumentError(f"max_episode_steps must be in [1, {MAX_EPISODE_STEPS}], got {steps}")
        if "episode_seconds" in user_kwargs:
            raise InvalidArgumentError(
                f"max_episode_steps = {steps} disagrees with episode_seconds = {config.episode_seconds:g} "
                f"at control_hz = {config.control_hz:g} ({config.episode_steps} steps); pass one of them, or "
                f"episode_seconds={steps / config.control_hz:g} with it"
            )
        return cls(**{**kwargs, "episode_seconds": steps / config.control_hz})

    def core_settings(self) -> dict[str, Any]:
        """The mapping the Rust core reads by field name (``drift_core::env::EnvConfig``)."""
        return {
            "params": self.vehicle.to_dict(),
            "scenario": self._scenario(),
            "model": self.model,
            "target_model": self.targets_on,
            "control_dt": self.control_dt,
            "episode_steps": self.episode_steps,
            "torque_limit": float(self.torque_limit),
            "start_noise": _start_noise(self.start_noise),
            "start_factors": _start_factors(self.start_factors),
            "friction_scale": _range("friction_scale", self.friction_scale, (1.0, 1.0)),
            "mass_scale": _range("mass_scale", self.mass_scale, (1.0, 1.0)),
            **{
                name: _range(name, getattr(self, name), (1.0, 1.0))
                for name in (
                    "yaw_inertia_scale",
                    "tire_b_scale",
                    "tire_c_scale",
                    "rear_friction_scale",
                    "rear_tire_b_scale",
                    "rear_tire_c_scale",
                    "torque_gain",
                )
            },
            "torque_lag": _range("torque_lag", self.torque_lag, (0.0, 0.0)),
            "observation_noise": _observation_noise(self.observation_noise),
            "disturbance": _disturbance(self.disturbance),
            "reward": {
                "narrow": float(self.reward_narrow),
                "wide": float(self.reward_wide),
                "effort": float(self.reward_effort),
                "path": float(self.reward_path),
                "path_scale": float(self.reward_path_scale),
                "narrow_scale": _triple("reward_narrow_scale", self.reward_narrow_scale),
                "wide_scale": _triple("reward_wide_scale", self.reward_wide_scale),
            },
            "speed_floor": float(self.speed_floor),
            "success_band": _triple("success_band", self.success_band),
            "steering": self.steering_rack,
            "target_pool": _pool_size(self.target_pool),
        }

    @property
    def steering_rack(self) -> dict[str, float] | None:
        """The rack (``drift_core::model::SteeringServo``: max_angle, rate_limit, time_constant),
        or None when the steering is held."""
        if self.action_mode == "torques":
            return None
        chosen = (
            (self.max_steering, DEFAULT_MAX_STEERING),
            (self.steering_rate_limit, DEFAULT_STEERING_RATE_LIMIT),
            (self.steering_time_constant, DEFAULT_STEERING_TIME_CONSTANT),
        )
        max_angle, rate_limit, time_constant = (float(default if v is None else v) for v, default in chosen)
        return {"max_angle": max_angle, "rate_limit": rate_limit, "time_constant": time_constant}

    @property
    def is_course(self) -> bool:
        """Whether the episodes drive a course."""
        return self.course is not None

    def _scenario(self) -> dict[str, Any]:
        if self.course is not None:
            if self.scenario != "random" or self.random_family is not None:
                raise InvalidArgumentError("course replaces scenario and random_family: pass one or the other")
            corridor = DEFAULT_CORRIDOR if self.corridor is None else _real("corridor", self.corridor)
            ramp = (
                DEFAULT_TRANSITION_RAMP
                if self.transition_ramp is None
                else _real("transition_ramp", self.transition_ramp)
            )
            return {"course": {"course": self._course(), "corridor": corridor, "transition_ramp": ramp}}
        for name in ("course_family", "corridor", "transition_ramp"):
            if getattr(self, name) is not None:
                raise InvalidArgumentError(f"{name} applies only to a course (the keyword course)")
        if self.random_family is not None and self.scenario != "random":
            raise InvalidArgumentError(
                f"random_family applies only to scenario='random', got scenario={self.scenario!r} (with a fixed "
                "scenario pass random_family=None, e.g. to an env registered with a random_family)"
            )
        if isinstance(self.scenario, str) and self.scenario == "random":
            return {"random": self._random_family()}
        return {"fixed": fixed_target("scenario", self.scenario)}

    def _course(self) -> dict[str, Any]:
        """The course as the core reads it (``drift_core::env::course::CourseSpec``)."""
        if self.course_family is not None and self.course != "random":
            raise InvalidArgumentError(f"course_family applies only to course='random', got course={self.course!r}")
        if isinstance(self.course, str):
            if self.course == "random":
                return {"random": self._course_family()}
            if self.course not in COURSES:
                raise InvalidArgumentError(
                    f"course must be None, 'random', one of {sorted(COURSES)} or a list of legs, got {self.course!r}"
                )
            return {"legs": [leg.as_dict() for leg in COURSES[self.course][1]]}
        if not isinstance(self.course, (list, tuple)) or not all(isinstance(leg, dict) for leg in self.course):
            raise InvalidArgumentError(f"course legs must be a list of dicts with keys {LEG_KEYS}, got {self.course!r}")
        legs = []
        for k, leg in enumerate(self.course):
            if set(leg) != set(LEG_KEYS):
                raise InvalidArgumentError(f"course leg {k} must have exactly the keys {LEG_KEYS}, got {sorted(leg)}")
            legs.append({key: _real(f"course leg {k} {key}", leg[key]) for key in LEG_KEYS})
        return {"legs": legs}

    def _course_family(self) -> dict[str, Any]:
        family = {**DEFAULT_COURSE_FAMILY, **self._own_bounds()}
        if self.course_family is not None:
            if not isinstance(self.course_family, dict) or set(self.course_family) - set(family):
                raise InvalidArgumentError(
                    f"course_family must be a dict with keys among {sorted(family)}, got {self.course_family!r}"
                )
            for key, value in self.course_family.items():
                if key == "reverse_probability":
                    family[key] = _real("course_family['reverse_probability']", value)
                elif key in FAMILY_BOUNDS:
                    family[key] = _family_bound(f"course_family[{key!r}]", value)
                elif key == "legs":
                    family[key] = _legs_range(value)
                else:
                    family[key] = _range(f"course_family[{key!r}]", value, family[key])
        return family

    def _own_bounds(self) -> dict[str, Any]:
        """The bounds a family has by default on the targets' equations."""
        return {"max_rear_spin": FOUR_WHEEL_REAR_SPIN} if self.targets_on == "four_wheel" else {}

    def _random_family(self) -> dict[str, Any]:
        family: dict[str, Any] = {**DEFAULT_RANDOM_FAMILY, **self._own_bounds()}
        allowed = ", ".join(family)
        if self.random_family is not None:
            if not isinstance(self.random_family, dict):
                raise InvalidArgumentError(
                    f"random_family must be a dict with keys among {allowed}, got {self.random_family!r}"
                )
            unknown = set(self.random_family) - set(family)
            if unknown:
                raise InvalidArgumentError(f"random_family has unknown keys {sorted(unknown)}; allowed: {allowed}")
            for k, v in self.random_family.items():
                if k in FAMILY_BOUNDS:
                    family[k] = _family_bound(f"random_family[{k!r}]", v)
                else:
                    family[k] = _range(f"random_family[{k!r}]", v, family[k])
        return family


def _legs_range(value: Any) -> tuple[int, int]:
    """A range of leg counts: an int or an (low, high) pair of ints."""
    pair = (value, value) if isinstance(value, numbers.Integral) else value
    ints = isinstance(pair, (tuple, list)) and len(pair) == 2
    if not (ints and all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in pair)):
        raise InvalidArgumentError(f"course_family['legs'] must be an int or a (low, high) pair of ints, got {value!r}")
    low, high = int(pair[0]), int(pair[1])
    if not 1 <= low <= high:
        raise InvalidArgumentError(f"course_family['legs'] must be 1 <= low <= high, got {value!r}")
    return (low, high)


def fixed_target(name: str, value: Any) -> dict[str, Any]:
    """A fixed target as the core reads it (``drift_core::env::FixedTarget``) from "a", "b" (the
    paper's cases, with the paper's start) or (R, V, beta[, branch]) (started around itself)."""
    options = "'a', 'b', 'random'" if name == "scenario" else "'a', 'b'"
    allowed = f"{name} must be {options} or (R, V, beta[, branch]), got {value!r}"
    if isinstance(value, str):
        if value not in PAPER_CASES:
            raise InvalidArgumentError(allowed)
        case = PAPER_CASES[value]
        radius, speed, sideslip = case.triple
        return {
            "radius": radius,
            "speed": speed,
            "sideslip": sideslip,
            "branch": None,
            "start": list(case.start_centre()),
        }
    try:
        values = [float(v) for v in value]
    except (TypeError, ValueError):
        raise InvalidArgumentError(allowed) from None
    if len(values) not in (3, 4):
        raise InvalidArgumentError(f"an explicit {name} is (R, V, beta) or (R, V, beta, branch), got {value!r}")
    radius, speed, sideslip = values[:3]
    branch = None
    if len(values) == 4:
        branch = int(values[3])
        if branch != values[3] or branch < 0:
            raise InvalidArgumentError(f"branch must be an index >= 0 into steady_states(R, V, beta), got {values[3]}")
    start = [speed, sideslip, speed / radius] if radius > 0 else [speed, sideslip, math.nan]
    return {"radius": radius, "speed": speed, "sideslip": sideslip, "branch": branch, "start": start}


def arguments_table() -> str:
    """The Markdown table of every keyword, its default and meaning (for the env's docstring)."""
    rows = [f"| {f.name} | {f.metadata['shown']} | {f.metadata['doc']} |" for f in fields(DriftConfig)]
    return "\n".join(["| argument | default | meaning |", "|---|---|---|", *rows])
