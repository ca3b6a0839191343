"""Registers ``DriftCornering-v0`` with Gymnasium (done on ``import drift_env``)."""

from __future__ import annotations

import gymnasium

ENV_ID = "DriftCornering-v0"
DEFAULT_EPISODE_STEPS = 500  # 5 s at 100 Hz, the defaults of the env


def register() -> None:
    if ENV_ID in gymnasium.registry:
        return
    gymnasium.register(
        id=ENV_ID,
        entry_point="drift_env.envs.drift_cornering:DriftCorneringEnv",
        vector_entry_point="drift_env.envs.vector:DriftCorneringVectorEnv",
        max_episode_steps=DEFAULT_EPISODE_STEPS,
    )
