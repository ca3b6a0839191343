"""The paper's scenarios (Velenis, Frazzoli and Tsiotras, CDC 2009, Sections V-VI).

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

from drift_env._core import Equilibrium, VehicleParams, drifting_equilibrium, rolling_wheel_speeds


@dataclass(frozen=True)
class PaperCase:
    """A Table II case: its triple, which of the triple's equilibria it is, and its start."""

    name: str
    radius: float
    speed: float
    sideslip_deg: float
    start_sideslip_factor: float

    def equilibrium(self, params: VehicleParams | None = None) -> Equilibrium:
        """The case's equilibrium for ``params`` (default: the paper preset)."""
        params = VehicleParams.paper() if params is None else params
        return drifting_equilibrium(self.radius, self.speed, math.radians(self.sideslip_deg), params)

    def start(self, eq: Equilibrium) -> NDArray[np.float64]:
        """The paper's initial state (V, beta, r, omega_F, omega_R) around ``eq``."""
        speed, sideslip, yaw_rate = 1.2 * eq.speed, self.start_sideslip_factor * eq.sideslip, 1.2 * eq.yaw_rate
        omega = rolling_wheel_speeds(eq.params, eq.steering, speed, sideslip, yaw_rate)
        return np.array([speed, sideslip, yaw_rate, *omega])


PAPER_CASES = {
    "a": PaperCase("a", 7.0, 7.0, -10.4, 2.0),
    "b": PaperCase("b", 7.0, 7.0, -51.0, 0.5),
}
