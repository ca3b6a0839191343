"""The native vector env in Gymnasium's NEXT_STEP mode: the same as SyncVectorEnv over single
envs, and it composes with Gymnasium's vector wrappers (the CleanRL PPO stack)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import drift_env  # noqa: F401  (registers the env)
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv
from drift_env.errors import InvalidArgumentError


def test_next_step_mode_equals_sync_vector_env_of_single_envs_bit_for_bit():
    n, steps, seed = 3, 400, 5
    actions = np.random.default_rng(2).uniform(-1, 1, size=(steps, n, 2)).astype(np.float32)
    native = gym.make_vec("DriftCornering-v0", num_envs=n, scenario="a", autoreset_mode="NextStep")
    assert native.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    sync = SyncVectorEnv([lambda: DriftCorneringEnv(scenario="a")] * n, autoreset_mode=AutoresetMode.NEXT_STEP)
    obs_native, _ = native.reset(seed=seed)
    obs_sync, _ = sync.reset(seed=seed)
    np.testing.assert_array_equal(obs_native, obs_sync)
    ended = 0
    for a in actions:
        got, want = native.step(a), sync.step(a)
        for g, w in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(g, w)
        ended += int((got[2] | got[3]).sum())
    assert ended >= 3, "random actions should end episodes (the next-step reset covered)"


def test_gymnasium_vector_wrappers_step_on_the_default_make_vec():
    envs = gym.wrappers.vector.NormalizeObservation(gym.make_vec("DriftCornering-v0", num_envs=4))
    envs.reset(seed=0)
    for _ in range(5):
        obs, *_ = envs.step(np.zeros((4, 2)))
    assert obs.shape == (4, 13) and np.all(np.isfinite(obs))


def test_cleanrl_wrapper_stack_runs_on_the_native_env():
    envs = gym.make_vec("DriftCornering-v0", num_envs=4, autoreset_mode=AutoresetMode.NEXT_STEP)
    envs = gym.wrappers.vector.RecordEpisodeStatistics(envs)
    envs = gym.wrappers.vector.ClipAction(envs)
    envs = gym.wrappers.vector.NormalizeObservation(envs)
    envs = gym.wrappers.vector.TransformObservation(envs, lambda obs: np.clip(obs, -10, 10))
    envs = gym.wrappers.vector.NormalizeReward(envs, gamma=0.99)
    envs = gym.wrappers.vector.TransformReward(envs, lambda r: np.clip(r, -10, 10))
    obs, _ = envs.reset(seed=0)
    rng = np.random.default_rng(0)
    episodes = 0
    for _ in range(600):
        obs, reward, _, _, info = envs.step(rng.uniform(-2, 2, size=(4, 2)))
        assert obs.shape == (4, 13) and np.all(np.abs(obs) <= 10) and np.all(np.isfinite(reward))
        if "episode" in info:
            episodes += int(info["_episode"].sum())
    assert episodes >= 4


def test_disabled_mode_resets_by_mask():
    venv = DriftCorneringVectorEnv(num_envs=2, scenario="a", autoreset_mode="Disabled")
    venv.reset(seed=0)
    done = np.zeros(2, dtype=bool)
    while not done.any():
        _, _, terminated, truncated, _ = venv.step(np.array([[1.0, 1.0], [0.0, 0.0]], dtype=np.float32))
        done = terminated | truncated
    with pytest.raises(InvalidArgumentError, match="reset"):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.reset(options={"reset_mask": done})
    venv.step(np.zeros((2, 2), dtype=np.float32))
    with pytest.raises(InvalidArgumentError, match="autoreset_mode"):
        DriftCorneringVectorEnv(num_envs=2, autoreset_mode="sometimes")
