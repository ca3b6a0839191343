"""Top-down frames of DriftCornering: car body and wheels, the target circle (on a course: the
path, its corridor and the preview points), the trail, tire-force arrows and a readout of V,
beta and the torques.

Frames are rasterised with Pillow (a few milliseconds each, so ``RecordVideo`` records in real
time); ``render_mode="human"`` shows them in a pygame window (the ``render`` extra).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from drift_env._core import BatchEnv, CourseView, VehicleParams

SIZE = 500  # px, square frames
VIEW_HALF_WIDTH = 10.0  # m, around the car
SCALE = SIZE / (2 * VIEW_HALF_WIDTH)  # px per m
FORCE_SCALE = 1.0 / 2500.0  # m of arrow per N
TRAIL_LENGTH = 2000  # samples kept
GRID = 5.0  # m between grid lines

BACKGROUND, GRID_COLOUR, TARGET, TRAIL, BODY, WHEEL, FORCE, TEXT, CORRIDOR, PREVIEW = (
    (250, 250, 250),
    (225, 225, 225),
    (140, 140, 140),
    (255, 127, 14),
    (31, 119, 180),
    (20, 20, 20),
    (214, 39, 40),
    (30, 30, 30),
    (200, 200, 200),
    (44, 160, 44),
)
PREVIEW_DISTANCES = (2.0, 5.0, 10.0)  # m ahead, as the course observation previews the path
PATH_STEP = 0.25  # m between the points of a drawn path


def _box(cx: float, cy: float, heading: float, length: float, width: float) -> NDArray[np.float64]:
    c, s = math.cos(heading), math.sin(heading)
    corners = np.array(
        [[length / 2, width / 2], [-length / 2, width / 2], [-length / 2, -width / 2], [length / 2, -width / 2]]
    )
    return corners @ np.array([[c, s], [-s, c]]) + [cx, cy]


@dataclass(frozen=True)
class Scene:
    """What one frame shows, in SI units and radians."""

    full_state: NDArray[np.float64]  # (V_x, V_y, r, omega_F, omega_R, X, Y, psi, ...)
    steering: float
    radius: float
    plant: VehicleParams
    body_forces: tuple[tuple[float, float], tuple[float, float]]
    torques: NDArray[np.float64]
    trail: NDArray[np.float64]  # (k, 2) positions
    course: CourseView | None = None

    @classmethod
    def of(cls, core: BatchEnv, index: int, torques: NDArray[np.float64], trail: NDArray[np.float64]) -> Scene:
        return cls(
            core.full_state(index),
            core.steering(index),
            core.target(index).radius,
            core.plant_params(index),
            core.body_forces(index),
            torques,
            trail,
            core.course(index),
        )


def draw(scene: Scene) -> NDArray[np.uint8]:
    """The frame, (SIZE, SIZE, 3) uint8, centred on the car."""
    vx, vy, _, _, _, px, py, heading = scene.full_state[:8]
    speed, beta = math.hypot(vx, vy), math.atan2(vy, vx)
    p = scene.plant

    def pixels(points: NDArray[np.float64]) -> list[tuple[float, float]]:
        pts = np.atleast_2d(points)
        return list(zip((pts[:, 0] - px) * SCALE + SIZE / 2, SIZE / 2 - (pts[:, 1] - py) * SCALE, strict=True))

    image = Image.new("RGB", (SIZE, SIZE), BACKGROUND)
    canvas = ImageDraw.Draw(image)
    for k in range(math.floor((px - VIEW_HALF_WIDTH) / GRID), math.ceil((px + VIEW_HALF_WIDTH) / GRID) + 1):
        x = (k * GRID - px) * SCALE + SIZE / 2
        canvas.line([(x, 0), (x, SIZE)], fill=GRID_COLOUR)
    for k in range(math.floor((py - VIEW_HALF_WIDTH) / GRID), math.ceil((py + VIEW_HALF_WIDTH) / GRID) + 1):
        y = SIZE / 2 - (k * GRID - py) * SCALE
        canvas.line([(0, y), (SIZE, y)], fill=GRID_COLOUR)
    if scene.course is None:
        # Target circle: radius R, tangent to the current velocity, centre to its left.
        course = heading + beta
        (cx, cy), r = (
            pixels(np.array([px - scene.radius * math.sin(course), py + scene.radius * math.cos(course)]))[0],
            scene.radius * SCALE,
        )
        canvas.ellipse([cx - r, cy - r, cx + r, cy + r], outline=TARGET, width=1)
    else:
        path = scene.course
        for side in (-1.0, 1.0):
            canvas.line(pixels(path.points(PATH_STEP, side * path.corridor)), fill=CORRIDOR, width=1)
        canvas.line(pixels(path.points(PATH_STEP)), fill=TARGET, width=2)
        for d in PREVIEW_DISTANCES:
            (x, y) = pixels(np.array(path.point_at(path.distance + d)))[0]
            canvas.ellipse([x - 4, y - 4, x + 4, y + 4], fill=PREVIEW)
    if len(scene.trail) > 1:
        canvas.line(pixels(scene.trail), fill=TRAIL, width=2)
    offset = 0.5 * (p.l_front - p.l_rear)
    body = _box(
        px + offset * math.cos(heading), py + offset * math.sin(heading), heading, p.l_front + p.l_rear + 1.4, 1.7
    )
    canvas.polygon(pixels(body), fill=BODY)
    front = (px + p.l_front * math.cos(heading), py + p.l_front * math.sin(heading))
    rear = (px - p.l_rear * math.cos(heading), py - p.l_rear * math.sin(heading))
    for (ax, ay), angle, radius in [
        (front, heading + scene.steering, p.wheel_radius_front),
        (rear, heading, p.wheel_radius_rear),
    ]:
        for side in (-0.75, 0.75):
            wheel = _box(ax - side * math.sin(heading), ay + side * math.cos(heading), angle, 2 * radius, 0.25)
            canvas.polygon(pixels(wheel), fill=WHEEL)
    c, s = math.cos(heading), math.sin(heading)
    for (ox, oy), (fx, fy) in zip((front, rear), scene.body_forces, strict=True):
        wx, wy = (fx * c - fy * s) * FORCE_SCALE, (fx * s + fy * c) * FORCE_SCALE
        tail, tip = pixels(np.array([[ox, oy], [ox + wx, oy + wy]]))
        canvas.line([tail, tip], fill=FORCE, width=3)
        length = math.hypot(tip[0] - tail[0], tip[1] - tail[1])
        if length > 1:
            ux, uy = (tip[0] - tail[0]) / length, (tip[1] - tail[1]) / length
            head = [
                tip,
                (tip[0] - 8 * ux + 4 * uy, tip[1] - 8 * uy - 4 * ux),
                (tip[0] - 8 * ux - 4 * uy, tip[1] - 8 * uy + 4 * ux),
            ]
            canvas.polygon(head, fill=FORCE)
    tf, tr = scene.torques
    readout = (
        f"V {speed:5.2f} m/s\nbeta {math.degrees(beta):6.1f} deg\nr {scene.full_state[2]:5.2f} rad/s\n"
        f"T_F {tf:6.0f} N m\nT_R {tr:6.0f} N m"
    )
    canvas.rectangle([4, 4, 130, 78], fill=(255, 255, 255), outline=(180, 180, 180))
    canvas.multiline_text((8, 7), readout, fill=TEXT, spacing=2)
    legend = (
        f"R = {scene.radius:.1f} m, target dashed grey, forces red"
        if scene.course is None
        else f"path grey, corridor +-{scene.course.corridor:g} m, preview green, forces red"
    )
    canvas.text((SIZE - 8, SIZE - 8), legend, fill=TEXT, anchor="rd")
    return np.asarray(image)


class Trails:
    """The recent positions of each env of a batch (for the frames' trail)."""

    def __init__(self, num_envs: int) -> None:
        self._points = np.zeros((TRAIL_LENGTH, num_envs, 2))
        self._count = np.zeros(num_envs, dtype=np.intp)
        self._at = 0

    def start(self, index: int, position: NDArray[np.float64]) -> None:
        self._count[index] = 0
        self.record(position[None], np.array([index]))

    def record(self, positions: NDArray[np.float64], indices: NDArray[np.intp] | None = None) -> None:
        """Appends one position per env (all envs, or those of ``indices``)."""
        idx = np.arange(len(self._count)) if indices is None else indices
        if indices is None:
            self._at = (self._at + 1) % TRAIL_LENGTH
        self._points[self._at, idx] = positions
        self._count[idx] = np.minimum(self._count[idx] + 1, TRAIL_LENGTH)

    def of(self, index: int) -> NDArray[np.float64]:
        """The trail of env ``index``, oldest first."""
        k = self._count[index]
        order = (self._at - np.arange(k)[::-1]) % TRAIL_LENGTH
        return self._points[order, index]


_warned_headless = False


class Window:
    """A pygame window that shows frames at a frame rate (``render_mode="human"``)."""

    @classmethod
    def open(cls, fps: float) -> Window | None:
        """The window, or None on a machine without a display: there "human" renders nothing
        (with one warning per process) so that headless tools (Gymnasium's ``check_env``, CI)
        can still make and step a human-mode env."""
        global _warned_headless
        if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
            return cls(fps)
        if not _warned_headless:
            _warned_headless = True
            warnings.warn(
                "render_mode='human' needs a display, and neither DISPLAY nor WAYLAND_DISPLAY is set: "
                "no window is shown; use render_mode='rgb_array' (e.g. with gymnasium.wrappers.RecordVideo) "
                "on a headless machine",
                RuntimeWarning,
                stacklevel=3,
            )
        return None

    def __init__(self, fps: float) -> None:
        try:
            import pygame
        except ImportError:
            raise ImportError(
                "render_mode='human' needs pygame: pip install 'drift-env[render]' (or pip install pygame)"
            ) from None
        self._pygame = pygame
        pygame.display.init()
        self._screen = pygame.display.set_mode((SIZE, SIZE))
        pygame.display.set_caption("DriftCornering")
        self._clock = pygame.time.Clock()
        self._fps = fps

    def show(self, frame: NDArray[np.uint8]) -> None:
        pygame = self._pygame
        pygame.event.pump()
        self._screen.blit(pygame.surfarray.make_surface(frame.swapaxes(0, 1)), (0, 0))
        pygame.display.flip()
        self._clock.tick(self._fps)

    def close(self) -> None:
        self._pygame.display.quit()


class BatchFrames:
    """Frames of every env of a vector env: trails and last torques kept per env."""

    def __init__(self, num_envs: int) -> None:
        self.trails = Trails(num_envs)
        self.torques = np.zeros((num_envs, 2))
        self._restart = np.zeros(num_envs, dtype=bool)

    def reset(self, core: BatchEnv, indices: NDArray[np.intp]) -> None:
        for i in indices:
            self.trails.start(int(i), core.full_state(int(i))[5:7])
            self.torques[i] = 0.0

    def record(self, core: BatchEnv, info: dict, ended: NDArray[np.bool_], same_step: bool) -> None:
        """After a step: ``ended`` envs were reset in this step (same-step autoreset) or will
        be in the next (next-step), where their trails restart."""
        self.torques = info["torques"].copy()
        self.trails.record(info["pose"][:, :2])
        restart = np.flatnonzero(ended if same_step else self._restart)
        self.reset(core, restart)
        self._restart = np.zeros_like(ended) if same_step else ended.copy()

    def frames(self, core: BatchEnv) -> tuple[NDArray[np.uint8], ...]:
        return tuple(draw(Scene.of(core, i, self.torques[i], self.trails.of(i))) for i in range(len(self.torques)))
