"""A pure-NumPy/Python implementation of the same model (docs/model.md §2-5) and integrator.

Independent of the Rust code: the tests compare trajectories with it (1e-9 relative), and
``benchmarks/run.py`` times it as the pure-Python peer. Same conventions: state
(V_x, V_y, r, omega_F, omega_R, X, Y, psi), torques held per control step, the same adaptive
Dormand-Prince 5(4) steps as the Rust integrator.
"""

from __future__ import annotations

import math

SLIP_SPEED_FLOOR = 0.1
SMALL_SLIP = 1e-4
TOLERANCE = 1e-9
FIRST_STEP = 1e-3
MIN_STEP = 1e-8

MAX_LINEAR_STEP = 2.0
WHEEL_SPEEDS = (3, 4)

# Dormand-Prince 5(4) in generalized-Lawson form (as the Rust integrator): nodes C, stage rows
# a_ij for j >= 2 (k1 = 0), fifth-order weights B and error weights E (fifth minus fourth) for
# k3..k7.
C = [1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0]
A = [
    [],
    [9 / 40],
    [-56 / 15, 32 / 9],
    [-25360 / 2187, 64448 / 6561, -212 / 729],
    [-355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656],
]
B = [500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
E = [-71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40]


class PythonModel:
    def __init__(self, p: dict[str, float], steering: float) -> None:
        self.p = p
        self.sin_d, self.cos_d = math.sin(steering), math.cos(steering)

    # Tire (docs/model.md §3, with the Rust code's smooth slip denominator).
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
        return d

    def wheel_self_derivatives(self, x, f, u):
        step = [1e-6 * max(abs(x[i]), 1.0) for i in WHEEL_SPEEDS]
        shifted = list(x)
        for w, i in enumerate(WHEEL_SPEEDS):
            shifted[i] += step[w]
        g = self.rates(shifted, u)
        return [(g[i] - f[i]) / step[w] for w, i in enumerate(WHEEL_SPEEDS)]

    def advance(self, x: list[float], u: tuple[float, float], dt: float) -> list[float]:
        n = len(x)
        f0 = self.rates(x, u)
        h = min(FIRST_STEP, dt)
        remaining = dt
        lam0 = None
        while True:
            last = h >= remaining * (1.0 - 1e-9)
            if last:
                h = remaining
            x0 = x
            if lam0 is None:
                lam0 = self.wheel_self_derivatives(x0, f0, u)
            lam = [v if v < 0.0 and -v * h <= MAX_LINEAR_STEP else 0.0 for v in lam0]

            def linear_at(c):
                exp, phi1 = [1.0, 1.0], [1.0, 1.0]
                for w in range(2):
                    z = c * h * lam[w]
                    if z != 0.0:
                        m = math.expm1(z)
                        exp[w], phi1[w] = m + 1.0, m / z
                return exp, phi1

            end = linear_at(1.0)  # at the step's end: stages 6 and 7 and the error estimate

            def stage(c, factors, y):
                exp, phi1 = factors
                at = [x0[i] + c * h * f0[i] + y[i] for i in range(n)]
                for w, i in enumerate(WHEEL_SPEEDS):
                    at[i] = x0[i] + c * h * phi1[w] * f0[i] + exp[w] * y[i]
                f = self.rates(at, u)
                k = [f[i] - f0[i] for i in range(n)]
                for w, i in enumerate(WHEEL_SPEEDS):
                    k[i] = (f[i] - f0[i] - lam[w] * (at[i] - x0[i])) / exp[w]
                return k, f, at

            ks = []
            for c, row in zip(C, A, strict=True):
                y = [h * sum(a * k[i] for a, k in zip(row, ks, strict=True)) for i in range(n)]
                ks.append(stage(c, end if c == 1.0 else linear_at(c), y)[0])
            y_next = [h * sum(b * k[i] for b, k in zip(B, ks[1:], strict=True)) for i in range(n)]
            k7, f_next, new = stage(1.0, end, y_next)
            if not all(math.isfinite(v) for v in new):
                return new
            err = 0.0
            for i in range(n):
                e = h * sum(w * k[i] for w, k in zip(E, [*ks[1:], k7], strict=True))
                if i in WHEEL_SPEEDS:
                    e *= end[0][WHEEL_SPEEDS.index(i)]
                err = max(err, abs(e) / max(abs(x0[i]), abs(new[i]), 1.0))
            err /= TOLERANCE
            if err <= 1.0 or h <= MIN_STEP:
                x, f0, lam0 = new, f_next, None
                remaining -= h
                if last:
                    return x
                h *= min(max(0.9 * err**-0.2 if err > 0 else 5.0, 0.2), 5.0)
            else:
                h = max(h * max(0.9 * err**-0.2, 0.2), MIN_STEP)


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
