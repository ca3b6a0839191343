"""The steering as an action (action_mode="steering_and_torques"): spaces, checkers, the
vector envs, pickling and the typed errors. The physics (rate limit, accuracy bound, equality
with the held steering) is tested in rust/drift-core/tests."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import assert_pickled_copy_continues_identically, assert_vector_env_equals_single_envs
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from drift_env.baselines import SlidingModePolicy
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv
from drift_env.envs.config import DEFAULT_MAX_STEERING, DEFAULT_STEERING_RATE_LIMIT
from drift_env.envs.core import OBS_DIM
from drift_env.errors import InvalidArgumentError
from drift_env.sb3 import DriftVecEnv, ResidualOnController

STEERING = {"action_mode": "steering_and_torques"}


@pytest.mark.parametrize("scenario", ["a", "b", "random"])
def test_checkers_pass_without_warnings(scenario):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("DriftCornering-v0", scenario=scenario, **STEERING)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)
    assert env.action_space.shape == (3,)
    assert env.observation_space.shape == (OBS_DIM + 1,)
    assert env.unwrapped.observation_structure["steering_error"] == OBS_DIM


def test_the_held_steering_keeps_its_spaces():
    env = DriftCorneringEnv()
    assert env.action_space.shape == (2,) and env.observation_space.shape == (OBS_DIM,)
    assert "steering_error" not in env.observation_structure


def held_steering_actions(obs: np.ndarray, torques: np.ndarray, max_steering: float = DEFAULT_MAX_STEERING):
    """(delta* / max_steering, T_F, T_R): the target's steering as the command."""
    steering = obs[..., [DriftCorneringEnv().observation_structure["steering"]]]
    return np.concatenate([steering / max_steering, torques], axis=-1).astype(np.float32)


def test_the_paper_controller_with_the_equilibrium_steering_holds_case_a():
    env = DriftCorneringEnv(scenario="a", start_noise=0, **STEERING)
    obs, info = env.reset(seed=0)
    smc = SlidingModePolicy()
    angles = []
    while True:
        torques, _ = smc.predict(obs[:OBS_DIM])
        obs, _, terminated, truncated, info = env.step(held_steering_actions(obs, torques))
        angles.append(info["steering"])
        if terminated or truncated:
            break
    assert info["is_success"] and info["termination"] == "none"
    target_steering = env.unwrapped._core.target(0).steering
    assert np.abs(np.array(angles) - target_steering).max() < 1e-6


def test_vector_env_i_equals_single_env_seeded_alike():
    actions = np.random.default_rng(2).uniform(-1, 1, size=(300, 3, 3)).astype(np.float32)
    assert_vector_env_equals_single_envs("DriftCornering-v0", STEERING, actions, seed=4)


def test_full_lock_turns_at_the_rate_limit():
    env = DriftCorneringEnv(scenario="b", **STEERING)
    env.reset(seed=0)
    angles = [env.unwrapped._core.steering(0)]
    for _ in range(20):
        angles.append(env.step(np.array([1.0, 0.0, 0.2], dtype=np.float32))[4]["steering"])
    rates = np.diff(angles) / env.dt
    assert rates.max() <= DEFAULT_STEERING_RATE_LIMIT * (1 + 1e-9)
    assert rates[-1] > 0.99 * DEFAULT_STEERING_RATE_LIMIT, "far from the command the rack runs at its limit"


@pytest.mark.parametrize("kind", ["single", "sb3"])
def test_pickles_mid_episode_and_continues_identically(kind):
    env = DriftCorneringEnv(**STEERING) if kind == "single" else DriftVecEnv(n_envs=2, seed=1, **STEERING)
    env.reset(seed=3) if kind == "single" else env.reset()
    shape = (3,) if kind == "single" else (2, 3)
    actions = np.random.default_rng(5).uniform(-1, 1, size=(60, *shape)).astype(np.float32)
    assert_pickled_copy_continues_identically(env, actions, warmup=20)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"max_steering": 0.5}, "max_steering"),
        ({"steering_rate_limit": 1.0}, "steering_rate_limit"),
        ({**STEERING, "max_steering": 0.0}, "max_steering"),
        ({**STEERING, "max_steering": math.pi / 2}, "max_steering"),
        ({**STEERING, "max_steering": "wide"}, "max_steering"),
        ({**STEERING, "steering_rate_limit": -1.0}, "steering_rate_limit"),
        ({**STEERING, "steering_time_constant": 0.0}, "steering_time_constant"),
        ({"action_mode": "steering"}, "action_mode"),
        ({**STEERING, "scenario": "b", "max_steering": math.radians(30.0)}, "max_steering"),
    ],
)
def test_bad_steering_settings_get_a_typed_error_naming_them(kwargs, name):
    with pytest.raises(InvalidArgumentError, match=name):
        env = DriftCorneringEnv(**kwargs)
        env.reset(seed=0)  # a fixed target beyond the lock is found when the episode starts


def test_actions_of_the_other_mode_are_refused_by_shape():
    env = DriftCorneringEnv(**STEERING)
    env.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match=r"\(3,\) = \(delta / max_steering"):
        env.step(np.zeros(2, dtype=np.float32))
    venv = DriftVecEnv(n_envs=2, **STEERING)
    venv.reset()
    with pytest.raises(InvalidArgumentError, match=r"\(2, 3\)"):
        venv.step(np.zeros((2, 2), dtype=np.float32))


def test_random_targets_stay_within_a_narrow_lock():
    venv = DriftCorneringVectorEnv(num_envs=64, max_steering=math.radians(10.0), **STEERING)
    venv.reset(seed=0)
    steering = np.array([venv._core.target(i).steering for i in range(64)])
    assert np.abs(steering).max() <= math.radians(10.0)


def test_residual_training_needs_the_torque_mode():
    with pytest.raises(InvalidArgumentError, match="action_mode='torques'"):
        ResidualOnController(DriftVecEnv(n_envs=2, **STEERING), 0.2)
