"""Registers ``DriftCornering-v0`` and its named variants with Gymnasium (done on
``import drift_env``).

| id | what |
|---|---|
| ``DriftCornering-v0`` | the defaults: a random target drift each episode |
| ``DriftCorneringPaperA-v0`` | the paper's case (a), from its start distribution |
| ``DriftCorneringPaperB-v0`` | the paper's case (b) |
| ``DriftCorneringRandomised-v0`` | the random family with the tire friction and mass drawn per episode (``DOMAIN_RANDOMISATION``, the shipped domain-randomised policy's training ranges) |
"""

from __future__ import annotations

from typing import Any

import gymnasium

ENV_ID = "DriftCornering-v0"
DEFAULT_EPISODE_STEPS = 500  # 5 s at 100 Hz, the defaults of the env
DOMAIN_RANDOMISATION: dict[str, Any] = {"friction_scale": (0.75, 1.05), "mass_scale": (0.9, 1.3)}
"""Per-episode factors on the plant's tire friction D and mass."""

VARIANTS: dict[str, dict[str, Any]] = {
    ENV_ID: {},
    "DriftCorneringPaperA-v0": {"scenario": "a"},
    "DriftCorneringPaperB-v0": {"scenario": "b"},
    "DriftCorneringRandomised-v0": DOMAIN_RANDOMISATION,
}


def register() -> None:
    for env_id, kwargs in VARIANTS.items():
        if env_id in gymnasium.registry:
            continue
        gymnasium.register(
            id=env_id,
            entry_point="drift_env.envs.drift_cornering:DriftCorneringEnv",
            vector_entry_point="drift_env.envs.vector:DriftCorneringVectorEnv",
            max_episode_steps=DEFAULT_EPISODE_STEPS,
            kwargs=dict(kwargs),
        )
