"""``DriftCornering-v0``: hold a drift equilibrium of the Velenis-Frazzoli-Tsiotras car."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from drift_env import _core
from drift_env.envs.config import ACTIONS, DriftConfig, arguments_table, fixed_target, seed_value
from drift_env.envs.core import (
    EpisodeLimitSpec,
    RebuildsCore,
    StepBuffers,
    core_actions,
    make_core,
    observation_fields,
    observation_table,
    reward_table,
    seed_from,
    time_limit_of_make,
)
from drift_env.envs.rendering import BatchFrames, Window
from drift_env.errors import InvalidArgumentError


def observation_space(config: DriftConfig) -> spaces.Box:
    shape = (len(observation_fields(config)),)
    return spaces.Box(-_core.OBS_LIMIT, _core.OBS_LIMIT, shape=shape, dtype=np.float32)


def action_space(config: DriftConfig) -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(config.action_dim,), dtype=np.float32)


class DriftCorneringEnv(EpisodeLimitSpec, RebuildsCore, gym.Env):
    """Hold a steady drift of a single-track car by commanding its front and rear wheel torques.

    ## Description

    The car is the single-track model of Velenis, Frazzoli and Tsiotras, "On steady-state
    cornering equilibria for wheeled vehicles with drift" (IEEE CDC 2009): magic-formula tires
    with a friction circle, static longitudinal load transfer (or, with ``model="suspension"``,
    heave and pitch springs; with ``model="four_wheel"``, a tire at each corner and lateral
    load transfer too), front and rear wheel-speed dynamics. An episode picks a target
    steady state - a circle of radius R driven at speed V with sideslip beta - and one of its
    equilibria (of the plant's own equations: the four-wheel model's on that plant, unless
    ``target_model="base"``), fixes the front steering at that equilibrium's angle, and starts the car
    perturbed from it. The agent commands the front and rear wheel torques (some targets need
    front drive as well as rear drive). The targets picked by ``drifting_equilibrium`` (the
    paper's cases, explicit triples, the random family) are open-loop unstable, so doing nothing
    is not an option; an explicit ``(R, V, beta, branch)`` may pick any equilibrium, stable ones
    included. The physics runs in Rust (adaptive Dormand-Prince 5(4), relative error below 1e-5
    over 1 s); docs/model.md states every equation.

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: (T_F, T_R) / ``torque_limit``; positive drives, negative
    brakes. Values outside [-1, 1] are clipped (however large); NaN, inf, a shape other than
    (2,) or anything but real numbers raise ``InvalidArgumentError`` (a ``ValueError``).

    With ``action_mode="steering_and_torques"`` the action is ``Box(-1, 1, (3,), float32)``:
    (delta / ``max_steering``, T_F / ``torque_limit``, T_R / ``torque_limit``). The steering
    angle is then a state: a rack moves it toward the commanded angle at most at
    ``steering_rate_limit`` (docs/model.md section 13); it starts at the target's angle, which is
    the equilibrium's feed-forward, and ``info["steering"]`` reports it.

    ## Observation Space

    ``Box(-100, 100, (13,), float32)`` (14 with the steering as an action), roughly unit-scaled
    and clipped to +-100. Only the
    wheel-speed errors reach the bound while the car is upright: past +-1000 rad/s, which a
    wheel spun up or reversed by full torque gets to; every other entry stays inside until the
    car has spun out.

    <observation table>

    The target part (from ``target_speed`` on) identifies the equilibrium, so a policy - or the
    sliding-mode controller, see ``drift_env.baselines.SlidingModePolicy`` - can act on the
    observation alone. ``observation_structure`` maps each name to its index.

    ``info`` after a step: ``"state"`` (V, beta, r, omega_F, omega_R) and ``"target"`` (the same
    five at the equilibrium) as float64 arrays, ``"torques"`` (the applied T_F, T_R in N m),
    ``"steering"`` (the steering angle, rad), each
    reward term (``"reward_<name>"``), ``"pose"`` (X, Y, psi in m, m, rad), ``"is_success"``
    (True on the step that truncates an episode whose last second stayed within |dV| <= 0.25
    m/s, |dbeta| <= 2 deg, |dr| <= 0.1 rad/s: the evaluation's band, docs/model.md section 11) and
    ``"termination"`` (why the step terminated the episode: "spun_out", "stalled", "non_finite",
    or "none"). ``env.dt`` is the control step in seconds.

    ## Rewards

    Per step, in [0, 1]: the sum of the weighted terms

    <reward table>

    where G(s) = exp(-((dV/s_V)^2 + (dbeta/s_beta)^2 + (dr/s_r)^2) / 2) of the errors of V, beta
    and r. The narrow Gaussian rewards holding the drift tightly, the wide one gives a signal far
    from the target, the effort term prefers small actions. Weights must be >= 0 with a sum of
    at most 1. The terminating step earns 0 (but the step that completes a course its reward) and
    nothing follows it.

    ## Starting State

    Wheels rolling freely (zero longitudinal slip, as in the paper) at (V, beta, r) drawn
    uniformly within ``start_noise`` of a centre: for ``scenario="a"``/``"b"`` the paper's start
    (V = 1.2 V*, r = 1.2 r*, beta = 2 beta* for (a), beta*/2 for (b)); otherwise the equilibrium
    itself. ``start_noise=0`` gives the paper's exact starts. ``reset(options={"target": ...,
    "start": (V, beta, r)})`` fixes one episode's target ("a", "b" or (R, V, beta[, branch]), as
    the ``scenario`` keyword takes them) and its exact start (no noise), wheels rolling freely. Pose and suspension start at zero.

    ## Episode End

    - Termination: the car spins out (|beta| >= 90 deg), stalls (V < ``speed_floor``, 1 m/s by
      default) or its state becomes non-finite.
    - Truncation: after ``episode_seconds * control_hz`` steps (500 by default, reported as
      ``env.spec.max_episode_steps``). The env truncates by itself. ``max_episode_steps`` alone
      (``gymnasium.make(..., max_episode_steps=300)``, as MuJoCo's envs take it) sets the
      length instead; with an ``episode_seconds`` that disagrees it raises, naming both.

    ## Courses

    With ``course`` (``DriftCourse-v0`` sets it, with the steering as an action) an episode
    drives a path of circular legs instead of holding one target: each leg has a radius, a
    direction (counter-clockwise or clockwise, whose drift is the mirror image), a speed and a
    sideslip, and the target is the drifting equilibrium of the leg the car is on; legs meet in
    position and heading. The path starts at the origin heading along +X, and the car starts on
    it, its velocity along the path. The observation gains the lateral offset from the path (m,
    left positive), the heading error psi - (path tangent - beta*), and the signed curvature,
    V* and beta* 2, 5 and 10 m ahead; the reward gains ``reward_path`` exp(-(offset /
    ``reward_path_scale``)^2 / 2). Reaching the end terminates the episode with
    ``info["termination"] == "completed"`` and ``info["is_success"]``; farther than
    ``corridor`` from the path terminates it ("left_corridor"). ``info["path_errors"]`` holds
    (offset, heading error), ``info["path_point"]`` the nearest path point (X, Y) and the
    distance along the path. An episode on a course truncates after ``episode_seconds`` or 1.5
    times the course's nominal duration (its arcs' lengths over their target speeds), whichever
    is longer, so no course is cut before its end by a fixed time (``env.spec.max_episode_steps``
    is None there). docs/model.md section 10 lists the named courses and the random family.

    ## Arguments

    <arguments table>

    ``render_mode``: None, "rgb_array" (a 500 x 500 top-down frame) or "human" (a pygame
    window; the ``render`` extra, and a display: without one it warns once and shows nothing).

    The default scenario is "random", so a learned policy is goal-conditioned: one policy for
    every equilibrium, compared with the sliding-mode controller on each.

    ## Version History

    - v0: first release.
    """

    _not_copied = ("_window",)
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}  # noqa: RUF012 (Gymnasium declares it a plain attribute)

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        limit, user_kwargs = time_limit_of_make(kwargs)
        self.config = DriftConfig.limited(kwargs, limit, user_kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgumentError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        self.render_mode = render_mode
        # One frame per control step: the honest frame rate is the control rate.
        self.metadata = {**type(self).metadata, "render_fps": round(self.config.control_hz)}
        self.observation_space = observation_space(self.config)
        self.action_space = action_space(self.config)
        self._core = make_core(self.config, [0])
        self._buffers = StepBuffers(1, self._core.obs_dim)
        self._core_seeded = False
        self._frames = BatchFrames(1) if render_mode is not None else None
        self._window = Window.open(self.metadata["render_fps"]) if render_mode == "human" else None

    @property
    def episode_steps(self) -> int:
        return self.config.episode_steps

    @property
    def dt(self) -> float:
        """The control step, s."""
        return self.config.control_dt

    @property
    def observation_structure(self) -> dict[str, int]:
        """Index of each named observation entry (see the Observation Space table)."""
        return {f.name: f.index for f in observation_fields(self.config)}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        seed = seed_value("seed", seed)
        target, start = reset_options(options)
        super().reset(seed=seed)
        # The core's episode stream is seeded from np_random when a seed is given (or on the
        # first reset) and then continues, as a vector env's autoresets do.
        core_seed = seed_from(self.np_random) if (seed is not None or not self._core_seeded) else None
        self._core_seeded = True
        obs = self._buffers.reset(self._core, 0, core_seed, target, start)
        info = self._reset_info()
        if self._frames is not None:
            self._frames.reset(self._core, np.array([0]))
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action):
        a = core_actions(action, (self.config.action_dim,), ACTIONS[self.config.action_mode])
        obs, reward, terminated, truncated, info = self._buffers.step_one(self._core, a, "disabled")
        if self._frames is not None:  # a batch of one that never autoresets
            batch = {"torques": info["torques"][None], "pose": info["pose"][None]}
            self._frames.record(self._core, batch, np.zeros(1, dtype=bool), same_step=True)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _reset_info(self) -> dict[str, Any]:
        target = self._core.target(0)
        return {
            "state": self._core.state(0),
            "target": target.state,
            "steering": target.steering,
            "equilibrium_torques": np.array(target.torques),
            "radius": target.radius,
        }

    # Rendering -----------------------------------------------------------------------------

    def render(self):
        if self.render_mode is None or self._frames is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        if self.render_mode == "human":
            if self._window is not None:  # None without a display: nothing to show
                (frame,) = self._frames.frames(self._core)
                self._window.show(frame)
            return None
        (frame,) = self._frames.frames(self._core)
        return frame

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None


def reset_options(options: dict[str, Any] | None) -> tuple[dict[str, Any] | None, tuple[float, float, float] | None]:
    """The target (as the core reads it) and exact start (V, beta, r) of ``reset(options=...)``."""
    options = dict(options or {})
    unknown = set(options) - {"target", "start"}
    if unknown:
        raise InvalidArgumentError(
            f"reset options are 'target' and 'start' (and a vector env's 'reset_mask'), got {sorted(unknown)}"
        )
    target = fixed_target("options['target']", options["target"]) if "target" in options else None
    start = None
    if "start" in options:
        try:
            v, beta, r = (float(x) for x in options["start"])
        except (TypeError, ValueError):
            raise InvalidArgumentError(
                f"options['start'] must be (V, beta, r) in m/s, rad, rad/s, got {options['start']!r}"
            ) from None
        if not (math.isfinite(v) and math.isfinite(beta) and math.isfinite(r)):
            raise InvalidArgumentError(f"options['start'] must be finite, got {options['start']!r}")
        if v <= 0:
            raise InvalidArgumentError(f"options['start'] speed V must be > 0 m/s, got {v:g}")
        if abs(beta) >= math.pi / 2:
            raise InvalidArgumentError(f"options['start'] sideslip beta must be in (-pi/2, pi/2) rad, got {beta:g}")
        start = (v, beta, r)
    return target, start


if DriftCorneringEnv.__doc__ is not None:  # None under python -OO
    DriftCorneringEnv.__doc__ = (
        DriftCorneringEnv.__doc__.replace("<observation table>", observation_table().replace("\n", "\n    "))
        .replace("<reward table>", reward_table().replace("\n", "\n    "))
        .replace("<arguments table>", arguments_table().replace("\n", "\n    "))
    )
