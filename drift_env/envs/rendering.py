"""Top-down frames of DriftCornering with matplotlib: car body and wheels, the target circle,
the trail, tire-force arrows and a readout of V, beta and the torques."""

from __future__ import annotations

import math

import numpy as np

VIEW_HALF_WIDTH = 10.0  # m, around the car
FORCE_SCALE = 1.0 / 2500.0  # m of arrow per N
TRAIL_LENGTH = 2000  # samples kept


def _box(cx: float, cy: float, heading: float, length: float, width: float) -> np.ndarray:
    c, s = math.cos(heading), math.sin(heading)
    corners = np.array(
        [[length / 2, width / 2], [-length / 2, width / 2], [-length / 2, -width / 2], [length / 2, -width / 2]]
    )
    return corners @ np.array([[c, s], [-s, c]]) + [cx, cy]


class Renderer:
    """Draws an env's current state; keeps the trail of the current episode."""

    def __init__(self, human: bool) -> None:
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self._plt = plt
        self.human = human
        self.fig, self.ax = plt.subplots(figsize=(5, 5), dpi=100)
        self.trail: list[tuple[float, float]] = []
        if human:
            plt.ion()
            plt.show(block=False)

    def start(self, env) -> None:
        self.trail = []
        self.record(env)

    def record(self, env) -> None:
        x = env._core.full_state(0)
        self.trail.append((float(x[5]), float(x[6])))
        del self.trail[:-TRAIL_LENGTH]

    def draw(self, env) -> np.ndarray:
        core = env._core
        x = core.full_state(0)
        _, steering, _, radius = core.target(0)
        p = core.plant_params(0)
        vx, vy, r, _wf, _wr, px, py, heading = x[:8]
        speed, beta = math.hypot(vx, vy), math.atan2(vy, vx)
        ax = self.ax
        ax.cla()
        # Target circle: radius R, tangent to the current velocity, centre to its left.
        course = heading + beta
        centre = (px - radius * math.sin(course), py + radius * math.cos(course))
        ax.add_patch(self._plt.Circle(centre, radius, fill=False, ls="--", color="0.5", lw=1.0))
        if len(self.trail) > 1:
            trail = np.array(self.trail)
            ax.plot(trail[:, 0], trail[:, 1], color="C1", lw=1.2)
        body = _box(
            px + 0.5 * (p.l_front - p.l_rear) * math.cos(heading),
            py + 0.5 * (p.l_front - p.l_rear) * math.sin(heading),
            heading,
            p.l_front + p.l_rear + 1.4,
            1.7,
        )
        ax.fill(body[:, 0], body[:, 1], color="C0", alpha=0.85)
        front = (px + p.l_front * math.cos(heading), py + p.l_front * math.sin(heading))
        rear = (px - p.l_rear * math.cos(heading), py - p.l_rear * math.sin(heading))
        for (cx, cy), angle in [(front, heading + steering), (rear, heading)]:
            for side in (-0.75, 0.75):
                wx, wy = cx - side * math.sin(heading), cy + side * math.cos(heading)
                wheel = _box(wx, wy, angle, 2 * p.wheel_radius_front, 0.25)
                ax.fill(wheel[:, 0], wheel[:, 1], color="k")
        (ffx, ffy), (frx, fry) = core.body_forces(0)
        c, s = math.cos(heading), math.sin(heading)
        for (ox, oy), (fx, fy) in [(front, (ffx, ffy)), (rear, (frx, fry))]:
            wx, wy = (fx * c - fy * s) * FORCE_SCALE, (fx * s + fy * c) * FORCE_SCALE
            ax.arrow(ox, oy, wx, wy, width=0.08, color="C3", length_includes_head=True)
        ax.set_xlim(px - VIEW_HALF_WIDTH, px + VIEW_HALF_WIDTH)
        ax.set_ylim(py - VIEW_HALF_WIDTH, py + VIEW_HALF_WIDTH)
        ax.set_aspect("equal")
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        torques = env.applied_torques
        ax.text(
            0.02,
            0.98,
            f"V {speed:5.2f} m/s\nbeta {math.degrees(beta):6.1f} deg\nr {r:5.2f} rad/s\n"
            f"T_F {torques[0]:6.0f} N m\nT_R {torques[1]:6.0f} N m",
            transform=ax.transAxes,
            va="top",
            family="monospace",
            fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"},
        )
        ax.set_title(f"DriftCornering  R = {radius:.1f} m, target dashed, forces red", fontsize=9)
        self.fig.tight_layout()
        self.fig.canvas.draw()
        # The Agg canvas has buffer_rgba; FigureCanvasBase does not declare it.
        frame = np.asarray(self.fig.canvas.buffer_rgba())[:, :, :3].copy()  # type: ignore[attr-defined]
        if self.human:
            self._plt.pause(1.0 / env.metadata["render_fps"])
        return frame

    def close(self) -> None:
        self._plt.close(self.fig)
