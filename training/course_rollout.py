"""The course suites and their per-episode results (``EPISODE_FIELDS``), measured along
``training.rollout``'s loop: every policy sees the same starts and courses (the test ones from
``EVAL_SEED``, the validation ones from ``VALIDATION_SEED``); ``summary`` and
``table`` turn runs of them into rows with intervals (``python -m training.courses`` and
``python -m training.vehicles`` write them)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drift_env._core import Arc, CourseView
from drift_env.baselines import CourseController, EquilibriumTorquePolicy
from drift_env.envs import DriftCorneringVectorEnv
from drift_env.envs.config import COURSES, DriftConfig
from drift_env.envs.core import OBS_DIM, decode
from drift_env.general_path import GeneralPathController
from drift_env.registration import COURSE_DEFAULTS, TENTH_SCALE_COURSE
from drift_env.scaling import scaled_task
from training.rollout import EVAL_SEED, Rollout, Suite, suite_env
from training.stats import runs_estimate

COURSE_SUITES = (*COURSES, "random")
PLANTS = {"": {}, "_friction_0.9": {"friction_scale": 0.9}}


class FeedForward:
    """Each leg's equilibrium steering and torques, no feedback (the open-loop floor)."""

    def __init__(self, config: DriftConfig) -> None:
        self.torques = EquilibriumTorquePolicy(config.torque_limit)
        rack = config.steering_rack
        if rack is None:
            raise ValueError("the feed-forward floor steers: it needs action_mode='steering_and_torques'")
        self.max_steering = rack["max_angle"]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.atleast_2d(observation)[:, :OBS_DIM]
        steering = np.clip(decode(obs, ("steering",)) / self.max_steering, -1, 1).astype(np.float32)
        return np.concatenate([steering, self.torques.predict(obs)[0]], axis=1), None


POLICIES = {"course_controller": CourseController, "general_path": GeneralPathController, "feed_forward": FeedForward}


def suites() -> list[Suite]:
    def course(name: str | list[dict[str, float]], **keywords: Any) -> dict[str, Any]:
        return {**COURSE_DEFAULTS, "course": name, **keywords}

    step = {"transition_ramp": 0.0}  # what the ramps buy
    return [
        Suite("transition", "nominal", course("transition")),
        Suite("transition_step", "steps", course("transition", **step)),
        Suite("radius_change", "nominal", course("radius_change")),
        Suite("figure8", "nominal", course("figure8")),
        Suite("figure8_step", "steps", course("figure8", **step)),
        Suite("figure8_60", "nominal", course("figure8_60")),
        Suite("random", "nominal", course("random")),
        Suite("random_steps", "steps", course("random", **step)),
        Suite("random_same_direction", "nominal", course("random", course_family={"reverse_probability": 0.0})),
        Suite("fast_transition", "field_edge", course(FAST_TRANSITION)),
        *(Suite(f"{name}_friction_0.9", "robustness", course(name, friction_scale=0.9)) for name in COURSE_SUITES),
        Suite("random_suspension", "robustness", course("random", model="suspension")),
        Suite("figure8_suspension", "robustness", course("figure8", model="suspension")),
        Suite("random_four_wheel", "robustness", course("random", model="four_wheel")),
        Suite("figure8_four_wheel", "robustness", course("figure8", model="four_wheel")),
        Suite("random_tenth_scale", "tenth_scale", dict(TENTH_SCALE_COURSE)),
        Suite("figure8_tenth_scale", "tenth_scale", tenth_scale_course("figure8")),
        Suite("figure8_57_tenth_scale", "tenth_scale", tenth_scale_course("figure8_57")),
    ]


FAST_TRANSITION = [
    {"radius": 10.0, "direction": 1.0, "speed": 9.0, "sideslip": -math.radians(deg), "turn": math.pi}
    for deg in (15.0, 45.0, 15.0)
]
"""A fast transition at the field's edge: R 10 m at 9 m/s, sideslip 15 -> 45 -> 15 deg, half a turn each."""


def tenth_scale_course(name: str) -> dict[str, Any]:
    """``DriftCourseTenthScale-v0``'s keywords with the named course at the car's size."""
    keywords = {k: v for k, v in TENTH_SCALE_COURSE.items() if k not in ("course_family", "params")}
    return scaled_task("tenth_scale", on_course=True, **{**keywords, "course": name})


FIELD_EDGE_SUITES = ("figure8_step", "fast_transition")
"""Beside the random courses to 60 deg, the field's edge: the figure-eight joined directly and
the fast transition."""


def recorded_suites() -> list[Suite]:
    """The suites a trained run is recorded on: the ramped courses, nominal and off-design, and
    the field's edge (the other step suites show what the course design buys, for the
    baselines)."""
    return [s for s in suites() if s.name.removesuffix("_friction_0.9") in COURSE_SUITES or s.name in FIELD_EDGE_SUITES]


def validation_suites() -> list[Suite]:
    """The suite for choosing among trained runs (from VALIDATION_SEED on): random courses."""
    return [s for s in suites() if s.name == "random"]


class Settling:
    """Settling after each transition (from one leg into the next, its ramp included): the
    time from the transition's start until the car stays in the success band for the rest of
    the leg. A transition settles if the leg's last step is in the band and its episode did
    not terminate early. Counted per episode."""

    def __init__(self, n: int, dt: float) -> None:
        self.dt = dt
        self.joint = np.full(n, -1)  # step of the last transition (-1: none yet)
        self.last_out = np.full(n, -1)  # last step out of the band since it
        self.transitions = np.zeros(n, dtype=int)
        self.settled = np.zeros(n, dtype=int)
        self.time = np.zeros(n)  # summed over the settled transitions

    def close(self, indices: NDArray[np.intp], last_step: int, settled: NDArray[np.bool_]) -> None:
        for i in indices:
            if self.joint[i] >= 0:
                self.transitions[i] += 1
                if settled[i] and self.last_out[i] < last_step:
                    self.settled[i] += 1
                    self.time[i] += (self.last_out[i] + 1 - self.joint[i]) * self.dt
            self.joint[i] = -1

    def record(self, step: int, changed, inside, alive, ended, completed) -> None:
        """After step ``step``: ``changed`` envs entered a new leg on it, ``ended`` ones ended."""
        self.close(np.flatnonzero(alive & changed), step - 1, np.ones_like(changed))
        self.joint[alive & changed] = step
        self.last_out[alive & changed] = step - 1
        self.last_out[alive & ~inside] = step
        self.close(np.flatnonzero(alive & ended), step, completed)


class LegOf:
    """The leg each env's car is on, from its distance along its course."""

    def __init__(self, courses: list[list[Arc]]) -> None:
        width = max(len(arcs) for arcs in courses)
        self.ends = np.full((len(courses), width), np.inf)
        self.legs = np.zeros((len(courses), width), dtype=int)
        for i, arcs in enumerate(courses):
            self.ends[i, : len(arcs)] = np.cumsum([arc.length for arc in arcs])
            self.legs[i] = arcs[-1].leg_index
            self.legs[i, : len(arcs)] = [arc.leg_index for arc in arcs]

    def __call__(self, distance: NDArray[np.float64]) -> NDArray[np.intp]:
        arc = np.minimum((self.ends <= distance[:, None]).sum(axis=1), self.ends.shape[1] - 1)
        return self.legs[np.arange(len(distance)), arc]


EPISODE_FIELDS = (
    "return",
    "completed",
    "covered",
    "in_band",
    "transitions",
    "settled",
    "settle_time",
    "rms_lateral_m",
    "max_lateral_m",
    "rms_dbeta_deg",
    "rms_dr",
)


def course_of(venv: DriftCorneringVectorEnv, index: int) -> CourseView:
    """Env ``index``'s course as the core gives it."""
    course = venv._core.course(index)
    if course is None:
        raise ValueError(f"env {index} drives no course")
    return course


def run_suite(
    policy: Any, env_kwargs: dict[str, Any], episodes: int, seed: int = EVAL_SEED
) -> dict[str, NDArray[np.float64]]:
    """Per-episode results (``EPISODE_FIELDS``) of ``policy`` (a name in ``POLICIES`` or an
    object with ``predict``) on ``episodes`` episodes of the course env of ``env_kwargs`` (a
    suite's), seeded from ``seed``."""
    venv = suite_env(env_kwargs, episodes)
    if isinstance(policy, str):
        policy = POLICIES[policy](venv.config)
    rollout = Rollout(policy, venv, seed)
    courses = [course_of(venv, i) for i in range(episodes)]
    leg_of = LegOf([course.arcs for course in courses])
    length = np.array([course.length for course in courses])
    completed = np.zeros(episodes, dtype=bool)
    covered, returns = np.zeros(episodes), np.zeros(episodes)
    sums = {k: np.zeros(episodes) for k in ("lateral", "sideslip", "yaw_rate")}
    in_band = np.zeros(episodes)
    worst, steps = np.zeros(episodes), np.zeros(episodes)
    settling = Settling(episodes, venv.config.control_dt)
    band = np.array(venv.config.success_band, dtype=float)
    leg = np.zeros(episodes, dtype=int)
    for step in rollout:
        k, alive, info = step.index, step.alive, step.info
        err = info["state"] - info["target"]
        inside = np.all(np.abs(err[:, :3]) <= band, axis=1)
        now = leg_of(info["path_point"][:, 2])
        changed, leg = now != leg, now
        settling.record(k, changed, inside, alive, step.ended, info["is_success"])
        lateral = info["path_errors"][:, 0]
        for key, value in (("lateral", lateral), ("sideslip", np.degrees(err[:, 1])), ("yaw_rate", err[:, 2])):
            sums[key] += np.where(alive, value**2, 0.0)
        worst = np.where(alive, np.maximum(worst, np.abs(lateral)), worst)
        in_band += alive & inside
        returns += np.where(alive, step.reward, 0.0)
        covered = np.where(alive, info["path_point"][:, 2], covered)
        steps += alive
        completed |= alive & info["is_success"]
    rms = {k: np.sqrt(v / np.maximum(steps, 1)) for k, v in sums.items()}
    return {
        "return": returns,
        "completed": completed.astype(float),
        "covered": np.clip(covered / length, 0.0, 1.0),
        "in_band": in_band / np.maximum(steps, 1),
        "transitions": settling.transitions.astype(float),
        "settled": settling.settled.astype(float),
        "settle_time": settling.time,
        "rms_lateral_m": rms["lateral"],
        "max_lateral_m": worst,
        "rms_dbeta_deg": rms["sideslip"],
        "rms_dr": rms["yaw_rate"],
    }


# Shown with an interval: the mean of each over the episodes of a run.
INTERVAL_METRICS = ("completed", "covered", "in_band", "rms_lateral_m", "max_lateral_m", "rms_dbeta_deg", "rms_dr")
COLUMNS = (*INTERVAL_METRICS, "settled", "settle_s")


def summary(runs: list[dict[str, NDArray[np.float64]]]) -> dict[str, Any]:
    """The table's row of a policy from its runs' episodes: each interval metric as (estimate,
    low, high), over the episodes for one run and over the runs' means for several; settling
    pooled over every transition."""
    row: dict[str, Any] = {"runs": len(runs)}
    for index, metric in enumerate(INTERVAL_METRICS):
        row[metric] = runs_estimate([run[metric] for run in runs], seed=index)
    transitions, settled, time = (
        sum(float(run[k].sum()) for run in runs) for k in ("transitions", "settled", "settle_time")
    )
    row["settled"] = settled / transitions if transitions else float("nan")
    row["settle_s"] = time / settled if settled else float("nan")
    return row


def table(rows: list[dict[str, Any]]) -> str:
    head = (
        "| suite | policy | completed | covered | in band | RMS lateral (m) | max lateral (m) | RMS dbeta (deg) "
        "| RMS dr (rad/s) | settled | settling (s) |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    formats = {"completed": "%", "covered": "%", "in_band": "%", "rms_lateral_m": ".2f", "max_lateral_m": ".2f"}
    formats.update(rms_dbeta_deg=".1f", rms_dr=".3f")
    for r in rows:
        cells = [_interval(r[m], formats[m]) for m in INTERVAL_METRICS]
        cells += [_shown(r["settled"], ".0%"), _shown(r["settle_s"], ".2f")]
        lines.append(f"| {r['suite']} | {r['policy']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _interval(value: tuple[float, float, float], spec: str) -> str:
    estimate, low, high = value
    if spec == "%":
        return f"{estimate:.0%} [{100 * low:.0f}, {100 * high:.0f}]"
    return f"{estimate:{spec}} [{low:{spec}}, {high:{spec}}]"


def _shown(value: float, spec: str) -> str:
    return "–" if np.isnan(value) else format(value, spec)
