"""Print every steady state of the paper's cases (a) and (b) (paper preset, g = 10 m/s^2).

python -m training.steady_states
"""

from __future__ import annotations

import math

import numpy as np

from drift_env import VehicleParams, steady_states
from drift_env.scenarios import PAPER_CASES


def main() -> None:
    params = VehicleParams.paper()
    header = f"{'case':>4} {'delta deg':>9} {'T_F N m':>9} {'T_R N m':>9} {'s_Fx':>8} {'s_Rx':>8} {'omega_F':>8} {'omega_R':>8}  drivetrains  max Re(eig) 1/s"
    for case, spec in PAPER_CASES.items():
        radius, speed, beta_deg = spec.radius, spec.speed, spec.sideslip_deg
        delta, tf, tr = spec.table_ii
        print(
            f"\ncase ({case}): R = {radius} m, V = {speed} m/s, beta = {beta_deg} deg;"
            f" paper Table II: delta = {delta} deg, T_F = {tf} N m, T_R = {tr} N m"
        )
        print(header)
        for eq in steady_states(*spec.triple, params):
            print(
                f"{case:>4} {math.degrees(eq.steering):9.3f} {eq.torque_front:9.1f} {eq.torque_rear:9.1f}"
                f" {eq.slip_front:8.4f} {eq.slip_rear:8.4f} {eq.omega_front:8.3f} {eq.omega_rear:8.3f}"
                f"  {'/'.join(eq.drivetrains):11s}  {np.max(eq.eigenvalues.real):8.3f}"
            )


if __name__ == "__main__":
    main()
