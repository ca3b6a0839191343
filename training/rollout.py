"""The suites and the one loop that runs a policy on them (``Rollout``): every policy sees the
same starts (the test starts from ``EVAL_SEED``, the validation starts from ``VALIDATION_SEED``).
This module holds the single-drift suites and their per-episode metrics (``EPISODE_COLUMNS``);
``training.course_rollout`` holds the course suites and theirs."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from drift_env.envs import DriftCorneringVectorEnv
from drift_env.envs.config import DEFAULT_RANDOM_FAMILY

EVAL_SEED = 1_000_000
"""The first seed of the test starts."""
VALIDATION_SEED = 2_000_000
"""The first seed of the validation starts (choosing among runs; never a test start)."""


@dataclass(frozen=True)
class Suite:
    """A named task: the env's keywords, and how many episodes it is evaluated on."""

    name: str
    group: str  # its table: "nominal", "robustness", "out_of_family"; courses also "steps", "tenth_scale"
    env_kwargs: dict[str, Any]
    episodes: int | None = None  # None: the --episodes setting


@dataclass(frozen=True)
class Step:
    """One step of every env of a ``Rollout``."""

    index: int
    observation: np.ndarray  # (N, obs) what the policy acted on
    reward: np.ndarray  # (N,)
    terminated: np.ndarray  # (N,)
    ended: np.ndarray  # (N,) terminated or truncated on this step
    alive: np.ndarray  # (N,) envs whose first episode this step belongs to
    info: dict[str, Any]


class Rollout:
    """``policy`` (deterministic) on every env of ``venv`` (``autoreset_mode="SameStep"``), reset
    with ``seed`` on construction; iterating steps them all until each env's first episode has
    ended. What a step shows of an env past its episode's end belongs to the next episode, and
    its ``alive`` is False."""

    def __init__(self, policy: Any, venv: DriftCorneringVectorEnv, seed: int) -> None:
        self.policy, self.venv = policy, venv
        self._obs, _ = venv.reset(seed=seed)

    def __iter__(self) -> Iterator[Step]:
        alive = np.ones(self.venv.num_envs, dtype=bool)
        for k in itertools.count():  # every episode ends: at its task's end or its step limit
            observation = self._obs
            actions, _ = self.policy.predict(observation, deterministic=True)
            self._obs, reward, terminated, truncated, info = self.venv.step(actions)
            ended = terminated | truncated
            yield Step(k, observation, reward, terminated, ended, alive.copy(), info)
            alive &= ~ended
            if not alive.any():
                return


def suite_env(env_kwargs: dict[str, Any], episodes: int) -> DriftCorneringVectorEnv:
    """The vector env a ``Rollout`` runs ``episodes`` first episodes of a suite on."""
    return DriftCorneringVectorEnv(num_envs=episodes, autoreset_mode="SameStep", **env_kwargs)


def suites() -> list[Suite]:
    out = [
        Suite("a_paper", "nominal", {"scenario": "a", "start_noise": 0}, episodes=1),
        Suite("b_paper", "nominal", {"scenario": "b", "start_noise": 0}, episodes=1),
        Suite("a", "nominal", {"scenario": "a"}),
        Suite("b", "nominal", {"scenario": "b"}),
        Suite("random", "nominal", {"scenario": "random"}),
    ]
    changes: dict[str, dict[str, Any]] = {
        "friction_0.9": {"friction_scale": 0.9},
        "friction_0.8": {"friction_scale": 0.8},
        "mass_1.2": {"mass_scale": 1.2},
        "suspension": {"model": "suspension"},
        "four_wheel": {"model": "four_wheel", "target_model": "base"},
    }
    for label, change in changes.items():
        for scenario in ("a", "b", "random"):
            out.append(Suite(f"{scenario}_{label}", "robustness", {"scenario": scenario, **change}))
    for label, family in beyond_the_family().items():
        out.append(Suite(f"random_{label}", "out_of_family", {"scenario": "random", "random_family": family}))
    return out


def beyond_the_family() -> dict[str, dict[str, tuple[float, float]]]:
    """Target families just outside the training family (the random scenario's default,
    ``DEFAULT_RANDOM_FAMILY``), one axis at a time: faster, wider and deeper in sideslip."""
    radius, speed, sideslip = (DEFAULT_RANDOM_FAMILY[k] for k in ("radius", "speed", "sideslip"))
    assert isinstance(radius, tuple) and isinstance(speed, tuple) and isinstance(sideslip, tuple)
    return {
        f"speed_{speed[1]:.0f}_{speed[1] + 2:.0f}": {"speed": (speed[1], speed[1] + 2.0)},
        f"radius_{radius[1]:.0f}_{1.5 * radius[1]:.0f}": {"radius": (radius[1], 1.5 * radius[1])},
        f"sideslip_{-math.degrees(sideslip[0]):.0f}_{10 - math.degrees(sideslip[0]):.0f}": {
            "sideslip": (sideslip[0] - math.radians(10.0), sideslip[0])
        },
    }


def exact_start_suites() -> list[str]:
    """The suites whose one start is exact (``start_noise=0``): the same at any seed, so they
    have no validation episodes (they would be their test episodes)."""
    return [s.name for s in suites() if s.env_kwargs.get("start_noise") == 0]


@dataclass
class Episodes:
    """Recorded first episodes of a batch: per step and env."""

    states: np.ndarray  # (T, N, 5)
    targets: np.ndarray  # (T, N, 5)
    torques: np.ndarray  # (T, N, 2)
    rewards: np.ndarray  # (T, N)
    length: np.ndarray  # (N,) steps taken
    terminated: np.ndarray  # (N,)
    success: np.ndarray  # (N,) the env's info["is_success"] at the end of the episode
    band: np.ndarray  # (3,) the env's success band (V, beta, r)
    control_hz: float  # the env's control rate


def run_batch(policy, env_kwargs: dict[str, Any], episodes: int, seed: int) -> Episodes:
    venv = suite_env(env_kwargs, episodes)
    steps = venv.config.episode_steps
    states, targets = np.zeros((steps, episodes, 5)), np.zeros((steps, episodes, 5))
    torques, rewards = np.zeros((steps, episodes, 2)), np.zeros((steps, episodes))
    length = np.zeros(episodes, dtype=int)
    terminated = np.zeros(episodes, dtype=bool)
    success = np.zeros(episodes, dtype=bool)
    for step in Rollout(policy, venv, seed):
        k, alive, info = step.index, step.alive, step.info
        states[k], targets[k], torques[k] = info["state"], info["target"], info["torques"]
        rewards[k] = np.where(alive, step.reward, 0.0)
        length += alive
        terminated |= alive & step.terminated
        success |= alive & info["is_success"]
    band = np.array(venv.config.success_band, dtype=float)
    return Episodes(states, targets, torques, rewards, length, terminated, success, band, venv.config.control_hz)


def survived(ep: Episodes) -> np.ndarray:
    """(N,) episodes that ran to the time limit."""
    return ~ep.terminated & (ep.length == ep.states.shape[0])


def final_second_rms(ep: Episodes) -> np.ndarray:
    """(N, 3) RMS of V, beta, r minus the target over the last second; NaN where the episode
    ended early."""
    window = round(ep.control_hz)
    err = ep.states[-window:, :, :3] - ep.targets[-window:, :, :3]
    rms = np.sqrt(np.mean(err**2, axis=0))
    rms[~survived(ep)] = np.nan
    return rms


EPISODE_COLUMNS = ("success", "survived", "return", "rms_dV", "rms_dbeta_deg", "rms_dr")


def episode_metrics(ep: Episodes) -> dict[str, np.ndarray]:
    """Per episode (what the sweep's intervals are drawn from): the columns of EPISODE_COLUMNS."""
    rms = final_second_rms(ep)
    return {
        "success": ep.success,
        "survived": survived(ep),
        "return": ep.rewards.sum(axis=0),
        "rms_dV": rms[:, 0],
        "rms_dbeta_deg": np.degrees(rms[:, 1]),
        "rms_dr": rms[:, 2],
    }


def metrics(ep: Episodes) -> dict[str, float]:
    steps = ep.states.shape[0]
    err = ep.states[:, :, :3] - ep.targets[:, :, :3]
    alive_at_end = survived(ep)
    in_band = np.all(np.abs(err) <= ep.band, axis=2)  # (T, N)
    success = ep.success  # the env's own definition: survived, and the last second in the band
    rms = final_second_rms(ep)[alive_at_end].mean(axis=0) if alive_at_end.any() else np.full(3, np.nan)
    settle = []
    for i in np.flatnonzero(success):
        outside = np.flatnonzero(~in_band[:, i])
        settle.append(0.0 if len(outside) == 0 else (outside[-1] + 1) / ep.control_hz)
    alive_mask = np.arange(steps)[:, None] < ep.length[None, :]
    return {
        "episodes": len(ep.length),
        "success_rate": float(success.mean()),
        "survival_rate": float(alive_at_end.mean()),
        "mean_return": float(ep.rewards.sum(axis=0).mean()),
        "rms_dV": float(rms[0]),
        "rms_dbeta_deg": float(math.degrees(rms[1])) if np.isfinite(rms[1]) else float("nan"),
        "rms_dr": float(rms[2]),
        "settling_time": float(np.mean(settle)) if settle else float("nan"),
        "mean_abs_torque": float(np.abs(ep.torques[alive_mask]).mean()),
    }


NOMINAL_SUITES = ("a", "b", "random")
"""The suites on which a learned policy is compared with the controller it should beat."""
COMPARED_METRICS = ("success", "rms_dV", "rms_dbeta_deg")


def compare_with_controller(
    run_eps: dict[str, np.ndarray], base: dict[str, np.ndarray], nominal: bool
) -> tuple[dict[str, float], dict[str, float], bool]:
    """A policy's and the controller's means on one suite (``episode_metrics`` of each from the
    same starts; RMS over the starts both survived) and whether the policy beats the controller
    there: it succeeds at least as often and, on a ``nominal`` suite, its final-second RMS of dV
    and dbeta over those starts is no larger."""
    both = run_eps["survived"] & base["survived"]
    means = {"success": float(run_eps["success"].mean())}
    base_means = {"success": float(base["success"].mean())}
    for key in COMPARED_METRICS[1:]:
        means[key], base_means[key] = (
            (float(run_eps[key][both].mean()), float(base[key][both].mean())) if both.any() else (math.nan, math.nan)
        )
    beats = means["success"] >= base_means["success"]
    if nominal:
        beats &= all(means[key] <= base_means[key] for key in COMPARED_METRICS[1:])
    return means, base_means, bool(beats)
