"""Registers ``DriftCornering-v0`` and its named variants with Gymnasium (done on
``import drift_env``).

| id | what |
|---|---|
| ``DriftCornering-v0`` | the defaults: a random target drift each episode |
| ``DriftCorneringPaperA-v0`` | the paper's case (a), from its start distribution |
| ``DriftCorneringPaperB-v0`` | the paper's case (b) |
| ``DriftCorneringRandomised-v0`` | the random family with the tire friction and mass drawn per episode (``DOMAIN_RANDOMISATION``, the shipped domain-randomised policy's training ranges) |
| ``DriftCorneringSimToReal-v0`` | the random family with every randomisation axis on (``SIM_TO_REAL``): the plant's D, m, I_z, B and C, the torque gain and lag, observation noise and wheel disturbances |
| ``DriftCourse-v0`` | drift along a course with the steering as an action (``COURSE_DEFAULTS``): a random course each episode; ``course="transition"``, ``"radius_change"`` or ``"figure8"`` for the named ones |
| ``DriftCorneringTenthScale-v0`` | ``DriftCornering-v0`` on the 1/10-scale car (``params="tenth_scale"``), its targets, torques, bands and noise carried to that scale (``drift_env.scaling.scaled_task``); ``scenario="a"`` or ``"b"`` is the paper's case at that size |
| ``DriftCourseTenthScale-v0`` | ``DriftCourse-v0``'s random courses on the 1/10-scale car, likewise scaled, without direction reversals (``TENTH_SCALE_COURSE``); a named ``course`` is that course at the car's size |
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium

from drift_env.envs.drift_cornering import DriftCorneringEnv
from drift_env.envs.vector import DriftCorneringVectorEnv
from drift_env.scaling import scaled_course_keywords, scaled_keywords, scaled_task

ENV_ID = "DriftCornering-v0"
DOMAIN_RANDOMISATION: dict[str, Any] = {"friction_scale": (0.75, 1.05), "mass_scale": (0.9, 1.3)}
"""Per-episode factors on the plant's tire friction D and mass."""
SIM_TO_REAL: dict[str, Any] = {
    "friction_scale": (0.85, 1.05),
    "mass_scale": (0.9, 1.2),
    "yaw_inertia_scale": (0.9, 1.1),
    "tire_b_scale": (0.9, 1.1),
    "tire_c_scale": (0.95, 1.05),
    "rear_friction_scale": (0.95, 1.05),
    "torque_gain": (0.9, 1.1),
    "torque_lag": (0.0, 0.03),
    "observation_noise": {
        "speed": 0.05,
        "sideslip": math.radians(0.5),
        "yaw_rate": 0.01,
        "omega_front": 0.5,
        "omega_rear": 0.5,
    },
    "disturbance": {"force": 100.0, "correlation_time": 0.5},
}
"""Every randomisation axis at once, each a modest spread (our choice, docs/model.md section 10):
per-episode factors on the plant (the rear tire's D apart from the front's), a torque gain
error and lag up to 30 ms, sensor noise well inside the success band, and wheel disturbances
of 100 N (under 1 % of the car's weight)."""

COURSE_ID = "DriftCourse-v0"
COURSE_EPISODE_STEPS = 3000  # 30 s at 100 Hz, the shortest limit: a longer course gets 1.5x its nominal time
COURSE_DEFAULTS: dict[str, Any] = {
    "course": "random",
    "action_mode": "steering_and_torques",
    "episode_seconds": COURSE_EPISODE_STEPS / 100,
    "reward_narrow": 0.3,
    "reward_wide": 0.3,
    "reward_path": 0.3,
}
"""The keywords of ``DriftCourse-v0`` that differ from ``DriftCornering-v0``'s."""

TENTH_SCALE: dict[str, Any] = scaled_keywords("tenth_scale")
"""The keywords of ``DriftCorneringTenthScale-v0``."""
_tenth_scale_course = scaled_course_keywords("tenth_scale")
TENTH_SCALE_COURSE_FAMILY: dict[str, Any] = {**_tenth_scale_course["course_family"], "reverse_probability": 0.0}
TENTH_SCALE_COURSE: dict[str, Any] = {
    **COURSE_DEFAULTS,
    **_tenth_scale_course,
    "course_family": TENTH_SCALE_COURSE_FAMILY,
}
"""The keywords of ``DriftCourseTenthScale-v0``: random courses without direction reversals. A
reversal's ramp passes near-straight arcs of small sideslip, where this car has no drifting
equilibrium after some legs (with reversals, seed 81's first draw is such a dead end and the
course is drawn again: tests/test_vehicles.py); its pages and its policy were validated without
reversals."""

VARIANTS: dict[str, dict[str, Any]] = {
    ENV_ID: {},
    "DriftCorneringPaperA-v0": {"scenario": "a"},
    "DriftCorneringPaperB-v0": {"scenario": "b"},
    "DriftCorneringRandomised-v0": DOMAIN_RANDOMISATION,
    "DriftCorneringSimToReal-v0": SIM_TO_REAL,
    COURSE_ID: COURSE_DEFAULTS,
}

SCALED_VARIANTS: dict[str, dict[str, Any]] = {
    "DriftCorneringTenthScale-v0": {"params": "tenth_scale"},
    "DriftCourseTenthScale-v0": {"params": "tenth_scale", "course": "random"},
}
"""The ids whose task is carried to their car's scale (``drift_env.scaling.scaled_task``) from
what ``gymnasium.make`` passes, so that ``scenario="a"`` or ``course="figure8"`` means that case
or course at the car's size: their registered keywords, which the user's replace."""


def _scaled(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The env keywords of a scaled variant from the keywords ``gymnasium.make`` passes (its
    registered ones with the user's on top)."""
    kwargs = dict(kwargs)
    params = kwargs.pop("params")
    is_course = kwargs.get("course") is not None
    if is_course:
        extra = {k: v for k, v in COURSE_DEFAULTS.items() if k != "course"}
        if kwargs["course"] == "random" and params == "tenth_scale":
            extra["course_family"] = TENTH_SCALE_COURSE_FAMILY
        kwargs = {**extra, **kwargs}
    return scaled_task(params, on_course=is_course, **kwargs)


def scaled_env(render_mode: str | None = None, **kwargs: Any) -> DriftCorneringEnv:
    """A scaled variant's single env (``SCALED_VARIANTS``)."""
    return DriftCorneringEnv(render_mode=render_mode, **_scaled(kwargs))


def scaled_vector_env(num_envs: int = 1, **kwargs: Any) -> DriftCorneringVectorEnv:
    """A scaled variant's vector env; the vector env's own options (``threads``,
    ``autoreset_mode``, ``max_episode_steps``, ``render_mode``) pass through."""
    options = {
        k: kwargs.pop(k) for k in ("max_episode_steps", "threads", "autoreset_mode", "render_mode") if k in kwargs
    }
    return DriftCorneringVectorEnv(num_envs, **options, **_scaled(kwargs))


def register() -> None:
    # No registered max_episode_steps: the env truncates itself at its own length (so that
    # episode_seconds alone sets it) and reports it as spec.max_episode_steps.
    plain = ("drift_env.envs.drift_cornering:DriftCorneringEnv", "drift_env.envs.vector:DriftCorneringVectorEnv")
    scaled = ("drift_env.registration:scaled_env", "drift_env.registration:scaled_vector_env")
    variants = [(env_id, kwargs, plain) for env_id, kwargs in VARIANTS.items()]
    variants += [(env_id, kwargs, scaled) for env_id, kwargs in SCALED_VARIANTS.items()]
    for env_id, kwargs, (entry_point, vector_entry_point) in variants:
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id, entry_point=entry_point, vector_entry_point=vector_entry_point, kwargs=dict(kwargs)
        )
