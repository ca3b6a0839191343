"""``DriftCornering-v0``: hold a drift equilibrium of the Velenis-Frazzoli-Tsiotras car."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from drift_env import _core
from drift_env.envs.config import DriftConfig, make_core, seed_from
from drift_env.errors import InvalidArgumentError

OBS_DIM = _core.BatchEnv.obs_dim


def observation_space() -> spaces.Box:
    return spaces.Box(-_core.OBS_LIMIT, _core.OBS_LIMIT, shape=(OBS_DIM,), dtype=np.float32)


def action_space() -> spaces.Box:
    return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)


class DriftCorneringEnv(gym.Env):
    """Hold a steady drift of a rear-driven single-track car by commanding its wheel torques.

    ## Description

    The car is the single-track model of Velenis, Frazzoli and Tsiotras, "On steady-state
    cornering equilibria for wheeled vehicles with drift" (IEEE CDC 2009): magic-formula tires
    with a friction circle, static longitudinal load transfer (or, with ``model="suspension"``,
    heave and pitch springs), front and rear wheel-speed dynamics. An episode picks a target
    steady state - a circle of radius R driven at speed V with sideslip beta - and one of its
    equilibria, fixes the front steering at that equilibrium's angle, and starts the car
    perturbed from it. The agent commands the front and rear wheel torques; every equilibrium
    here is open-loop unstable, so doing nothing is not an option. The physics runs in Rust
    (adaptive Dormand-Prince 5(4), relative error below 1e-5 over 1 s).

    ## Action Space

    ``Box(-1, 1, (2,), float32)``: (T_F, T_R) / ``torque_limit``; positive drives, negative
    brakes. Values outside [-1, 1] are clipped; NaN, inf or a shape other than (2,) raise
    ``ValueError``.

    ## Observation Space

    ``Box(-100, 100, (13,), float32)``, roughly unit-scaled (values are clipped to +-100, which
    only a car far past spinning out reaches):

    | index | observation | unit / scale |
    |---|---|---|
    | 0 | V - V* | 1 m/s |
    | 1 | beta - beta* | 0.1 rad |
    | 2 | r - r* | 0.2 rad/s |
    | 3 | omega_F - omega_F* | 10 rad/s |
    | 4 | omega_R - omega_R* | 10 rad/s |
    | 5 | V* | 10 m/s |
    | 6 | beta* | 1 rad |
    | 7 | r* = V*/R | 1 rad/s |
    | 8 | omega_F* | 30 rad/s |
    | 9 | omega_R* | 30 rad/s |
    | 10 | steering delta (held) | 1 rad |
    | 11 | T_F* (equilibrium torque) | 5000 N m |
    | 12 | T_R* | 5000 N m |

    The target part (5-12) identifies the equilibrium, so a policy - or the sliding-mode
    controller, see ``drift_env.baselines.SlidingModePolicy`` - can act on the observation
    alone. ``info`` carries ``"state"`` (V, beta, r, omega_F, omega_R) and ``"target"`` (the same
    five at the equilibrium) as float64 arrays, ``"torques"`` (the applied T_F, T_R in N m) and
    each reward term (``"reward_narrow"``, ``"reward_wide"``, ``"reward_effort"``).

    ## Rewards

    Per step, in [0, 1]: ``reward_narrow * G(reward_narrow_scale) + reward_wide *
    G(reward_wide_scale) + reward_effort * (1 - |a|^2 / 2)``, where
    G(s) = exp(-((dV/s_V)^2 + (dbeta/s_beta)^2 + (dr/s_r)^2) / 2). The narrow Gaussian
    (default s = 0.5 m/s, 5 deg, 0.2 rad/s) rewards holding the drift tightly, the wide one (2 m/s, 20 deg, 0.5 rad/s) gives a signal far from the target,
    the effort term prefers small actions. Weights default to 0.45, 0.45, 0.1 and must be >= 0
    with a sum of at most 1. The terminating step earns 0 and nothing follows it.

    ## Starting State

    Wheels rolling freely (zero longitudinal slip, as in the paper) at (V, beta, r) drawn
    uniformly within ``start_noise`` of a centre: for ``scenario="a"``/``"b"`` the paper's start
    (V = 1.2 V*, r = 1.2 r*, beta = 2 beta* for (a), beta*/2 for (b)); otherwise the equilibrium
    itself. ``start_noise=0`` gives the paper's exact starts. Pose and suspension start at zero.

    ## Episode End

    - Termination: the car spins out (|beta| >= 90 deg), stalls (V < ``speed_floor``, 1 m/s by
      default) or its state becomes non-finite.
    - Truncation: after ``episode_seconds * control_hz`` steps (500 by default, the registered
      ``max_episode_steps``). The env truncates by itself; ``gymnasium.make`` adds a
      ``TimeLimit`` of the registered 500 steps, so with another ``control_hz`` or
      ``episode_seconds`` pass the matching ``max_episode_steps`` to ``gymnasium.make`` too
      (``gymnasium.make_vec`` checks it and says so).

    ## Arguments

    | argument | default | meaning |
    |---|---|---|
    | scenario | "random" | "a", "b" (the paper's cases), (R, V, beta) (its drifting equilibrium: T_R > 0, abs(delta) < 45 deg, open-loop unstable, LQR-designable, smallest abs(delta)), (R, V, beta, branch) (index into ``steady_states``), or "random": per episode, (R, V, beta) uniform in R 5-20 m, V 4-12 m/s, beta -55 to -5 deg (so the paper's (b) lies inside), kept when it has a drifting equilibrium |
    | random_family | None | override of the "random" ranges: dict with keys radius, speed, sideslip (m, m/s, rad) |
    | control_hz | 100 | control rate; torques are held between steps |
    | episode_seconds | 5 | episode length |
    | torque_limit | 5000 | N m at abs(action) = 1 |
    | model | "base" | "base" or "suspension" (heave and pitch; the targets stay those of the base model) |
    | params | "paper" | a ``VehicleParams`` or "paper" (g = 10, the paper's Table II) or "physical" (g = 9.81); the nominal car whose equilibria are the targets |
    | start_noise | dict(speed=0.5, sideslip=5 deg, yaw_rate=0.1) | half-widths (m/s, rad, rad/s) of the uniform start distribution; dict, 3-tuple, or 0 for none |
    | start_factors | None | dict with keys among speed, sideslip, yaw_rate, each a factor or (low, high) range: the start centre becomes (f_V V*, f_beta beta*, f_r r*), factors drawn per episode (the paper's starts are (1.2, 2, 1.2) and (1.2, 0.5, 1.2)); start sideslips are clamped to 80 deg |
    | friction_scale | None | factor on the plant's tire friction D, a number or a (low, high) range sampled per episode (domain randomisation); the targets keep the nominal D |
    | mass_scale | None | the same for the plant's mass |
    | reward_narrow, reward_wide, reward_effort | 0.45, 0.45, 0.1 | reward weights |
    | reward_narrow_scale, reward_wide_scale | (0.5, 5 deg, 0.2), (2, 20 deg, 0.5) | sigmas (m/s, rad, rad/s) of the two Gaussians |
    | speed_floor | 1.0 | stall speed, m/s |
    | render_mode | None | "rgb_array" (top-down frame) or "human" (a matplotlib window) |

    The default scenario is "random", so a learned policy is goal-conditioned: one policy for
    every equilibrium, compared with the sliding-mode controller on each.

    ## Version History

    - v0: first release.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 100}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        self.config = DriftConfig(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise InvalidArgumentError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        # One frame per control step: the honest frame rate is the control rate.
        self.metadata = {**type(self).metadata, "render_fps": int(round(self.config.control_hz))}
        self.observation_space = observation_space()
        self.action_space = action_space()
        self._core = make_core(self.config, [0])
        self._buffers = _StepBuffers(1)
        self._action = np.zeros((1, 2), dtype=np.float32)
        self._core_seeded = False
        self._renderer = None

    @property
    def episode_steps(self) -> int:
        return self.config.episode_steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # The core's episode stream is seeded from np_random when a seed is given (or on the
        # first reset) and then continues, as a vector env's autoresets do.
        core_seed = seed_from(self.np_random) if (seed is not None or not self._core_seeded) else None
        self._core_seeded = True
        obs = self._buffers.obs[0]
        self._core.reset(0, obs, seed=core_seed)
        self._buffers.torques[0] = 0.0
        info = self._reset_info()
        if self.render_mode is not None:
            self._ensure_renderer().start(self)
        if self.render_mode == "human":
            self.render()
        return obs.copy(), info

    def step(self, action):
        a = np.asarray(action, dtype=np.float32)
        if a.shape != (2,):
            raise InvalidArgumentError(f"action must have shape (2,) = (T_F, T_R) / torque_limit, got shape {a.shape}")
        self._action[0] = a
        b = self._buffers
        b.step(self._core, self._action, autoreset=False)
        info = {
            "state": b.state[0].copy(),
            "target": b.target[0].copy(),
            "torques": b.torques[0].copy(),
            "reward_narrow": float(b.reward_terms[0, 0]),
            "reward_wide": float(b.reward_terms[0, 1]),
            "reward_effort": float(b.reward_terms[0, 2]),
        }
        if self._renderer is not None:
            self._renderer.record(self)
        if self.render_mode == "human":
            self.render()
        return b.obs[0].copy(), float(b.reward[0]), bool(b.terminated[0]), bool(b.truncated[0]), info

    def _reset_info(self) -> dict[str, Any]:
        target, steering, torques, radius = self._core.target(0)
        return {
            "state": self._core.state(0),
            "target": np.array(target),
            "steering": steering,
            "equilibrium_torques": np.array(torques),
            "radius": radius,
        }

    # Rendering -----------------------------------------------------------------------------

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        frame = self._ensure_renderer().draw(self)
        return frame if self.render_mode == "rgb_array" else None

    def _ensure_renderer(self):
        if self._renderer is None:
            from drift_env.envs.rendering import Renderer

            self._renderer = Renderer(human=self.render_mode == "human")
            self._renderer.start(self)
        return self._renderer

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # Pickling: the Rust core is rebuilt from the settings and restored from its snapshot (every
    # episode state and the position in its random stream), so an unpickled env continues
    # exactly where the original was.
    def __getstate__(self):
        state = self.__dict__.copy()
        state["_core"] = self._core.snapshot()
        state["_renderer"] = None
        return state

    def __setstate__(self, state):
        snapshot = state.pop("_core")
        self.__dict__.update(state)
        self._core = make_core(self.config, [0])
        self._core.restore(snapshot)


class _StepBuffers:
    """Preallocated outputs of one batched core step (N envs)."""

    def __init__(self, n: int) -> None:
        self.obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        self.final_obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        self.reward = np.zeros(n, dtype=np.float64)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self.state = np.zeros((n, 5), dtype=np.float64)
        self.target = np.zeros((n, 5), dtype=np.float64)
        self.torques = np.zeros((n, 2), dtype=np.float64)
        self.reward_terms = np.zeros((n, 3), dtype=np.float64)

    def step(self, core, actions: np.ndarray, autoreset: bool) -> None:
        core.step(actions, self.obs, self.reward, self.terminated, self.truncated, self.final_obs, self.state,
                  self.target, self.torques, self.reward_terms, autoreset)
