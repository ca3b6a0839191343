"""Checks shared by the env tests."""

from __future__ import annotations

import pickle
from typing import Any

import gymnasium as gym
import numpy as np

from drift_env.envs import DriftCorneringVectorEnv


def target_equilibria(env_kwargs: dict[str, Any], episodes: int, seed: int) -> list[tuple[Any, np.ndarray]]:
    """(its drifting equilibrium, the info's target row) of each of ``episodes`` resets of the
    vector env of ``env_kwargs`` from ``seed``."""
    from drift_env import drifting_equilibrium

    venv = DriftCorneringVectorEnv(num_envs=episodes, **env_kwargs)
    venv.reset(seed=seed)
    _, _, _, _, info = venv.step(np.zeros((episodes, venv.config.action_dim), np.float32))
    config = venv.config
    return [
        (drifting_equilibrium(row[0] / row[2], row[0], row[1], config.vehicle, model=config.targets_on), row)
        for row in info["target"]
    ]


def assert_vector_env_equals_single_envs(env_id: str, kwargs: dict[str, Any], actions: np.ndarray, seed: int) -> bool:
    """``gymnasium.make_vec(env_id)`` is the native vector env, and its env i steps bit for bit
    (observations and rewards) as ``gymnasium.make(env_id)`` reset with ``seed + i``, same-step
    autoresets included (next-step ones are compared with SyncVectorEnv in
    test_vector_wrappers.py); ``actions`` is (steps, num_envs, action_dim). Returns whether any
    episode ended."""
    steps, n, _ = actions.shape
    venv = gym.make_vec(env_id, num_envs=n, autoreset_mode="SameStep", **kwargs)
    assert isinstance(venv, DriftCorneringVectorEnv)
    obs, _ = venv.reset(seed=seed)
    vec, rewards, ended = [obs], [], False
    for a in actions:
        obs, reward, terminated, truncated, _ = venv.step(a)
        vec.append(obs), rewards.append(reward)
        ended |= bool(np.any(terminated | truncated))
    for i in range(n):
        env = gym.make(env_id, **kwargs).unwrapped
        obs, _ = env.reset(seed=seed + i)
        np.testing.assert_array_equal(obs, vec[0][i])
        for k in range(steps):
            obs, reward, terminated, truncated, _ = env.step(actions[k, i])
            if terminated or truncated:
                obs, _ = env.reset()
            np.testing.assert_array_equal(obs, vec[k + 1][i])
            assert reward == rewards[k][i]
    return ended


def assert_pickled_copy_continues_identically(env: Any, actions: np.ndarray, warmup: int) -> None:
    """After ``warmup`` of ``actions``, a pickled copy of ``env`` steps the rest exactly as
    ``env`` does."""
    for a in actions[:warmup]:
        env.step(a)
    clone = pickle.loads(pickle.dumps(env))
    for a in actions[warmup:]:
        np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])
