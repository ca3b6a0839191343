"""The paper's scenarios (Velenis, Frazzoli and Tsiotras, CDC 2009, Sections V-VI), as the
Rust core defines them (``drift_core::paper``; docs/model.md section 11).

Case (a): R = 7 m, V = 7 m/s, beta = -10.4 deg, the equilibrium with small steering and T_R > 0.
Case (b): R = 7 m, V = 7 m/s, beta = -51 deg, the counter-steer equilibrium with T_R > 0.
Both are what :func:`drift_env.drifting_equilibrium` picks from their triples.
Starts: V = 1.2 V*, r = 1.2 r*, beta = 2 beta* for (a) and beta*/2 for (b), wheels rolling
freely (zero longitudinal slip).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from drift_env import _core
from drift_env._core import Equilibrium, VehicleParams, drifting_equilibrium, rolling_wheel_speeds


@dataclass(frozen=True)
class PaperCase:
    """A Table II case: its triple, its start factors and the values the paper prints."""

    name: str
    radius: float
    speed: float
    sideslip_deg: float
    start_factors: tuple[float, float, float]
    table_ii: tuple[float, float, float]
    """(delta in degrees, T_F in N m, T_R in N m) as printed."""

    @property
    def triple(self) -> tuple[float, float, float]:
        """(R, V, beta) in m, m/s, rad."""
        return (self.radius, self.speed, math.radians(self.sideslip_deg))

    def equilibrium(self, params: VehicleParams | None = None) -> Equilibrium:
        """The case's equilibrium for ``params`` (default: the paper preset)."""
        params = VehicleParams.paper() if params is None else params
        return drifting_equilibrium(*self.triple, params)

    def start_centre(self) -> tuple[float, float, float]:
        """The paper's start (V, beta, r): the factors times (V*, beta*, r* = V*/R)."""
        radius, speed, sideslip = self.triple
        f_speed, f_sideslip, f_yaw_rate = self.start_factors
        return (f_speed * speed, f_sideslip * sideslip, f_yaw_rate * (speed / radius))

    def start(self, eq: Equilibrium) -> NDArray[np.float64]:
        """The paper's initial state (V, beta, r, omega_F, omega_R) around ``eq``."""
        speed, sideslip, yaw_rate = self.start_centre()
        omega = rolling_wheel_speeds(eq.params, eq.steering, speed, sideslip, yaw_rate)
        return np.array([speed, sideslip, yaw_rate, *omega])


PAPER_CASES = {
    name: PaperCase(name, *triple, (factors[0], factors[1], factors[2]), table)
    for name, triple, factors, table in _core.PAPER_CASES
}

SUCCESS_BAND = tuple(_core.SUCCESS_BAND)
"""A step is in the band when |dV| <= 0.25 m/s, |dbeta| <= 2 deg and |dr| <= 0.1 rad/s."""
