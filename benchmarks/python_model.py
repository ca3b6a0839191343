"""A pure-NumPy/Python implementation of the same model (SPEC §2-5) and integrator.

Independent of the Rust code: the tests compare trajectories with it (1e-9 relative), and
``benchmarks/run.py`` times it as the pure-Python peer. Same conventions: state
(V_x, V_y, r, omega_F, omega_R, X, Y, psi), torques held per control step, RK4 substeps chosen
by the same stiffness rule as the Rust integrator.
"""

from __future__ import annotations

import math

SLIP_SPEED_FLOOR = 0.1
SMALL_SLIP = 1e-4
SLIP_PER_STEP = 0.05
SLIP_REFERENCE = 1.0
MAX_STEP = 5e-3
STIFFNESS_STEP = 0.28


class PythonModel:
    def __init__(self, p: dict[str, float], steering: float) -> None:
        self.p = p
        self.sin_d, self.cos_d = math.sin(steering), math.cos(steering)

    # Tire (SPEC §3, with the Rust code's smooth slip denominator).
    def denom(self, w: float) -> float:
        eps = SLIP_SPEED_FLOOR
        if abs(w) >= eps:
            return abs(w)
        w2 = w * w
        return w2 * (w2 * (-1.0 / (8.0 * eps**3)) + 3.0 / (4.0 * eps)) + 3.0 * eps / 8.0

    def mu_over_slip(self, s2: float) -> float:
        b, c, d = self.p["tire_b"], self.p["tire_c"], self.p["tire_d"]
        if s2 < SMALL_SLIP * SMALL_SLIP:
            return (c - s2 * b * b * (c / 3 + c**3 / 6)) * d * b
        s = math.sqrt(s2)
        return d * math.sin(c * math.atan(b * s)) / s

    def mu_slope(self, s: float) -> float:
        b, c, d = self.p["tire_b"], self.p["tire_c"], self.p["tire_d"]
        return d * c * b * math.cos(c * math.atan(b * s)) / (1 + (b * s) ** 2)

    def friction(self, vx: float, vy: float, w: float) -> tuple[float, float]:
        den = self.denom(w)
        sx, sy = (vx - w) / den, vy / den
        g = self.mu_over_slip(sx * sx + sy * sy)
        return -sx * g, -sy * g

    def axles(self, vx, vy, r):
        lat = vy + r * self.p["l_front"]
        return (vx * self.cos_d + lat * self.sin_d, lat * self.cos_d - vx * self.sin_d), (vx, vy - r * self.p["l_rear"])

    def rates(self, x, u):
        p = self.p
        vx, vy, r, wf, wr, _, _, psi = x
        (vfx, vfy), (vrx, vry) = self.axles(vx, vy, r)
        mfx, mfy = self.friction(vfx, vfy, wf * p["wheel_radius_front"])
        mrx, mry = self.friction(vrx, vry, wr * p["wheel_radius_rear"])
        weight = p["mass"] * p["gravity"]
        den = p["l_front"] + p["l_rear"] + p["cg_height"] * (mfx * self.cos_d - mfy * self.sin_d - mrx)
        fz_f = weight * (p["l_rear"] - p["cg_height"] * mrx) / den
        fz_r = weight - fz_f
        ffx, ffy, frx, fry = mfx * fz_f, mfy * fz_f, mrx * fz_r, mry * fz_r
        bfx = ffx * self.cos_d - ffy * self.sin_d
        bfy = ffx * self.sin_d + ffy * self.cos_d
        c, s = math.cos(psi), math.sin(psi)
        d = [
            (bfx + frx) / p["mass"] + vy * r,
            (bfy + fry) / p["mass"] - vx * r,
            (bfy * p["l_front"] - fry * p["l_rear"]) / p["yaw_inertia"],
            (u[0] - ffx * p["wheel_radius_front"]) / p["wheel_inertia_front"],
            (u[1] - frx * p["wheel_radius_rear"]) / p["wheel_inertia_rear"],
            vx * c - vy * s,
            vx * s + vy * c,
            r,
        ]
        return d, (fz_f, fz_r)

    def step_rate(self, x, d, loads) -> float:
        p = self.p
        (vf, vr) = self.axles(x[0], x[1], x[2])
        rate = 0.0
        for vel, omega, omega_dot, radius, inertia, load in [
            (vf, x[3], d[3], p["wheel_radius_front"], p["wheel_inertia_front"], loads[0]),
            (vr, x[4], d[4], p["wheel_radius_rear"], p["wheel_inertia_rear"], loads[1]),
        ]:
            w = omega * radius
            den = self.denom(w)
            sx, sy = (vel[0] - w) / den, vel[1] / den
            s = math.hypot(sx, sy)
            per_slip = max(self.mu_over_slip(s * s), abs(self.mu_slope(s)))
            slip_per_rim = (den + math.hypot(vel[0] - w, vel[1])) / (den * den)
            eigen = load * radius * radius / inertia * per_slip * slip_per_rim
            slip_rate = slip_per_rim * radius * abs(omega_dot) / max(s / SLIP_REFERENCE, 1.0)
            rate = max(rate, eigen, slip_rate / SLIP_PER_STEP)
        return rate

    def advance(self, x: list[float], u: tuple[float, float], dt: float) -> list[float]:
        remaining = dt
        while remaining > dt * 1e-12:
            k1, loads = self.rates(x, u)
            h_allowed = min(MAX_STEP, STIFFNESS_STEP / max(self.step_rate(x, k1, loads), 1e-300))
            count = max(math.ceil(remaining / h_allowed), 1)
            h = remaining / count
            k2, _ = self.rates([a + 0.5 * h * k for a, k in zip(x, k1)], u)
            k3, _ = self.rates([a + 0.5 * h * k for a, k in zip(x, k2)], u)
            k4, _ = self.rates([a + h * k for a, k in zip(x, k3)], u)
            x = [a + h / 6 * (q1 + 2 * (q2 + q3) + q4) for a, q1, q2, q3, q4 in zip(x, k1, k2, k3, k4)]
            remaining -= h
        return x


def rollout(params: dict[str, float], steering: float, initial, torques, dt: float) -> list[list[float]]:
    """Rows (V, beta, r, omega_F, omega_R, X, Y, psi) like ``drift_env.rollout``."""
    model = PythonModel(params, steering)
    v, beta, r, wf, wr = (float(a) for a in initial)
    x = [v * math.cos(beta), v * math.sin(beta), r, wf, wr, 0.0, 0.0, 0.0]

    def row(x):
        return [math.hypot(x[0], x[1]), math.atan2(x[1], x[0]), *x[2:]]

    rows = [row(x)]
    for u in torques:
        x = model.advance(x, (float(u[0]), float(u[1])), dt)
        rows.append(row(x))
    return rows
