"""The keyword arguments of DriftCornering, checked and turned into the Rust core's settings.

One place for every env flavour: the single env, the Gymnasium vector env and the
stable-baselines3 VecEnv all build their core through :func:`make_core`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Union

import numpy as np

from drift_env._core import BatchEnv, VehicleParams, drifting_equilibrium, steady_states
from drift_env.errors import InvalidArgumentError
from drift_env.scenarios import PAPER_CASES

ScenarioArg = Union[str, tuple]

SPEED_FLOOR = 1.0
"""Speed (m/s) below which the car has stalled: the episode terminates."""

DEFAULT_START_NOISE = {"speed": 0.5, "sideslip": math.radians(5.0), "yaw_rate": 0.1}
"""Half-widths of the uniform start distribution: m/s, rad, rad/s."""

DEFAULT_RANDOM_FAMILY = {"radius": (5.0, 20.0), "speed": (4.0, 12.0), "sideslip": (math.radians(-55.0), math.radians(-5.0))}
"""Ranges of the ``"random"`` scenario's (R, V, beta): m, m/s, rad."""

NARROW_SCALE = (0.5, math.radians(5.0), 0.2)
"""Default sigma (m/s, rad, rad/s) of the narrow Gaussian (twice the evaluation's success band;
a Gaussian at the band itself trained worse: see the README)."""
WIDE_SCALE = (2.0, math.radians(20.0), 0.5)
"""Default sigma of the wide Gaussian: a signal far from the target."""


def _range(name: str, value: Any, default: tuple[float, float]) -> tuple[float, float]:
    """A (low, high) range; a single number means the fixed value (x, x); None the default."""
    if value is None:
        return default
    if isinstance(value, numbers.Real):
        return (float(value), float(value))
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name} must be a number or a (low, high) pair, got {value!r}") from None
    return (lo, hi)


def _triple(name: str, value: Any) -> tuple[float, float, float]:
    try:
        a, b, c = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name} must be three numbers (m/s, rad, rad/s), got {value!r}") from None
    return (a, b, c)


def _start_factors(value: Any) -> tuple | None:
    if value is None:
        return None
    if not isinstance(value, dict) or set(value) - {"speed", "sideslip", "yaw_rate"}:
        raise InvalidArgumentError(f"start_factors must be a dict with keys among speed, sideslip, yaw_rate, got {value!r}")
    return tuple(_range(f"start_factors[{k!r}]", value.get(k), (1.0, 1.0)) for k in ("speed", "sideslip", "yaw_rate"))


def _params(value: Any) -> VehicleParams:
    if value is None or value == "paper":
        return VehicleParams.paper()
    if value == "physical":
        return VehicleParams.physical()
    if isinstance(value, VehicleParams):
        return value
    raise InvalidArgumentError(f"params must be a VehicleParams or one of 'paper', 'physical', got {value!r}")


def _start_noise(value: Any) -> tuple[float, float, float]:
    if value is None:
        value = DEFAULT_START_NOISE
    if isinstance(value, numbers.Real) and value == 0:
        return (0.0, 0.0, 0.0)
    if isinstance(value, dict):
        unknown = set(value) - set(DEFAULT_START_NOISE)
        if unknown:
            raise InvalidArgumentError(f"start_noise has unknown keys {sorted(unknown)}; allowed: speed, sideslip, yaw_rate")
        merged = {**DEFAULT_START_NOISE, **value}
        return (float(merged["speed"]), float(merged["sideslip"]), float(merged["yaw_rate"]))
    try:
        speed, sideslip, yaw_rate = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(
            f"start_noise must be 0, a dict with keys speed, sideslip, yaw_rate or a 3-tuple, got {value!r}"
        ) from None
    return (speed, sideslip, yaw_rate)


@dataclass(frozen=True)
class DriftConfig:
    """Checked settings of one DriftCornering env (see the env's docstring for each)."""

    scenario: ScenarioArg = "random"
    control_hz: float = 100.0
    episode_seconds: float = 5.0
    torque_limit: float = 5000.0
    model: str = "base"
    params: Any = "paper"
    start_noise: Any = None
    start_factors: Any = None
    friction_scale: Any = None
    mass_scale: Any = None
    random_family: Any = None
    reward_narrow: float = 0.45
    reward_wide: float = 0.45
    reward_effort: float = 0.1
    reward_narrow_scale: Any = NARROW_SCALE
    reward_wide_scale: Any = WIDE_SCALE
    speed_floor: float = SPEED_FLOOR
    # Derived in __post_init__.
    vehicle: VehicleParams = field(init=False, repr=False)
    core_kwargs: dict = field(init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("control_hz", "episode_seconds", "torque_limit", "reward_narrow", "reward_wide", "reward_effort", "speed_floor"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
                raise InvalidArgumentError(f"{name} must be a finite real number, got {value!r}")
        if self.control_hz <= 0:
            raise InvalidArgumentError(f"control_hz must be > 0, got {self.control_hz}")
        if self.episode_seconds <= 0:
            raise InvalidArgumentError(f"episode_seconds must be > 0, got {self.episode_seconds}")
        if self.model not in ("base", "suspension"):
            raise InvalidArgumentError(f"model must be 'base' or 'suspension', got {self.model!r}")
        vehicle = _params(self.params)
        object.__setattr__(self, "vehicle", vehicle)
        kwargs: dict[str, Any] = {
            "params": vehicle,
            "model": self.model,
            "control_dt": 1.0 / self.control_hz,
            "episode_steps": self.episode_steps,
            "torque_limit": float(self.torque_limit),
            "start_noise": _start_noise(self.start_noise),
            "friction_scale": _range("friction_scale", self.friction_scale, (1.0, 1.0)),
            "mass_scale": _range("mass_scale", self.mass_scale, (1.0, 1.0)),
            "reward_weights": (float(self.reward_narrow), float(self.reward_wide), float(self.reward_effort)),
            "narrow_scale": _triple("reward_narrow_scale", self.reward_narrow_scale),
            "wide_scale": _triple("reward_wide_scale", self.reward_wide_scale),
            "speed_floor": float(self.speed_floor),
            "start_factors": _start_factors(self.start_factors),
        }
        kwargs.update(self._scenario_kwargs(vehicle))
        object.__setattr__(self, "core_kwargs", kwargs)

    @property
    def episode_steps(self) -> int:
        return max(1, int(round(self.episode_seconds * self.control_hz)))

    def _scenario_kwargs(self, vehicle: VehicleParams) -> dict[str, Any]:
        scenario = self.scenario
        if isinstance(scenario, str):
            if scenario == "random":
                family = dict(DEFAULT_RANDOM_FAMILY)
                if self.random_family is not None:
                    unknown = set(self.random_family) - set(family)
                    if unknown:
                        raise InvalidArgumentError(f"random_family has unknown keys {sorted(unknown)}; allowed: radius, speed, sideslip")
                    family.update({k: _range(f"random_family[{k!r}]", v, family[k]) for k, v in self.random_family.items()})
                return {"random_family": (family["radius"], family["speed"], family["sideslip"])}
            if scenario in PAPER_CASES:
                case = PAPER_CASES[scenario]
                eq = case.equilibrium(vehicle)
                start = case.start(eq)
                return {"fixed_target": eq, "fixed_start": (float(start[0]), float(start[1]), float(start[2]))}
            raise InvalidArgumentError(f"scenario must be 'a', 'b', 'random' or (R, V, beta[, branch]), got {scenario!r}")
        try:
            values = [float(v) for v in scenario]
        except (TypeError, ValueError):
            raise InvalidArgumentError(f"scenario must be 'a', 'b', 'random' or (R, V, beta[, branch]), got {scenario!r}") from None
        if len(values) not in (3, 4):
            raise InvalidArgumentError(f"an explicit scenario is (R, V, beta) or (R, V, beta, branch), got {scenario!r}")
        radius, speed, sideslip = values[:3]
        if len(values) == 3:
            eq = drifting_equilibrium(radius, speed, sideslip, vehicle)
        else:
            equilibria = steady_states(radius, speed, sideslip, vehicle)
            branch = int(values[3])
            if branch != values[3] or not 0 <= branch < len(equilibria):
                raise InvalidArgumentError(f"branch must be an index in [0, {len(equilibria) - 1}] into steady_states(R, V, beta), got {values[3]}")
            eq = equilibria[branch]
        return {"fixed_target": eq, "fixed_start": (eq.speed, eq.sideslip, eq.yaw_rate)}


def seed_from(rng: np.random.Generator) -> int:
    """The core's episode-stream seed drawn from a Gymnasium ``np_random``."""
    return int(rng.integers(0, 2**63 - 1, dtype=np.int64))


def make_core(config: DriftConfig, seeds: list[int]) -> BatchEnv:
    """The Rust batch of ``len(seeds)`` envs for ``config``."""
    return BatchEnv(seeds=seeds, **config.core_kwargs)
