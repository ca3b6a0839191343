"""DriftCornering: steady-state drifting of the Velenis-Frazzoli-Tsiotras single-track model.

The physics runs in Rust (``drift_env._core``); this package is its Python face. Radians and SI
units throughout.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from types import ModuleType
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drift_env import _core
from drift_env._core import Equilibrium, SlidingModeController, VehicleParams
from drift_env.errors import (
    ControllerDesignError,
    DriftError,
    InvalidArgumentError,
    InvalidParameterError,
    NoSteadyStateError,
    SimulationError,
)
from drift_env.registration import register as _register

_register()

__all__ = [
    "ControllerDesignError",
    "DriftError",
    "Equilibrium",
    "InvalidArgumentError",
    "InvalidParameterError",
    "NoSteadyStateError",
    "SimulationError",
    "SlidingModeController",
    "VehicleParams",
    "drifting_equilibrium",
    "rates",
    "rolling_wheel_speeds",
    "rollout",
    "steady_states",
]


# Submodules reachable as attributes of the package without importing them first, as the
# docstrings write them (``drift_env.baselines.SlidingModePolicy``).
_SUBMODULES = ("baselines", "envs", "errors", "registration", "scenarios", "sb3")


def __getattr__(name: str) -> ModuleType:
    if name in _SUBMODULES:
        return importlib.import_module(f"drift_env.{name}")
    raise AttributeError(f"module 'drift_env' has no attribute {name!r}")


F = TypeVar("F", bound=Callable[..., Any])


def _naming_arguments(function: F) -> F:
    """``function`` of the core, its argument TypeErrors naming the argument in the message.
    PyO3 names it only in a note (``while processing 'radius'``), which tracebacks print but
    ``str(error)`` does not."""

    @functools.wraps(function)
    def call(*args: Any, **kwargs: Any) -> Any:
        try:
            return function(*args, **kwargs)
        except TypeError as error:
            names = [n.split("'")[1] for n in getattr(error, "__notes__", []) if n.startswith("while processing '")]
            if not names:
                raise
            raise TypeError(f"{function.__name__}: argument {names[0]}: {error}") from None

    return cast(F, call)


steady_states = _naming_arguments(_core.steady_states)
drifting_equilibrium = _naming_arguments(_core.drifting_equilibrium)
rates = _naming_arguments(_core.rates)
rolling_wheel_speeds = _naming_arguments(_core.rolling_wheel_speeds)


def rollout(
    params: VehicleParams,
    steering: float,
    initial_state: ArrayLike,
    torques: ArrayLike,
    dt: float,
    model: str = "base",
) -> NDArray[np.float64]:
    """Integrate the model open loop from ``initial_state`` under piecewise-constant torques.

    Args:
        params: the vehicle.
        steering: front steering angle delta, rad, in (-pi/2, pi/2), held throughout.
        initial_state: (V, beta, r, omega_F, omega_R) in m/s, rad, rad/s, rad/s, rad/s.
            The pose (X, Y, psi) and the suspension states start at zero.
        torques: (n, 2) array of (T_F, T_R) in N m, each held for ``dt``.
        dt: control step, s, > 0.
        model: ``"base"`` (static load transfer), ``"suspension"`` (heave and pitch) or
            ``"four_wheel"`` (a tire at each corner, lateral load transfer; the base model's rows).

    Returns:
        (n + 1, k) float64 array, one row per control instant: (V, beta, r, omega_F, omega_R,
        X, Y, psi), then (z, z_dot, theta, theta_dot) for the suspension model.

    Raises:
        ValueError (InvalidArgumentError): bad shapes, non-finite values, dt <= 0, unknown model.
        SimulationError: the state became non-finite.
    """
    return _core_rollout(params, steering, initial_state, torques, dt, model)


_core_rollout = _naming_arguments(_core.rollout)
