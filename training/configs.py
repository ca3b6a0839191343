"""Typed training configurations (no eval'd strings): each preset is a ``TrainConfig``."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from drift_env.envs.config import DriftConfig
from drift_env.envs.core import make_core
from drift_env.registration import DOMAIN_RANDOMISATION


@dataclass(frozen=True)
class PPOSettings:
    """stable-baselines3 PPO hyperparameters."""

    n_steps: int = 256
    batch_size: int = 1024
    n_epochs: int = 10
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    max_grad_norm: float = 0.5
    net_arch: tuple[int, ...] = (128, 128)
    log_std_init: float = -1.0


# Training starts: the random family's equilibria approached from paper-like offsets (the
# paper's (a) start is the factors (1.2, 2, 1.2), its (b) start (1.2, 0.5, 1.2)).
PAPER_LIKE_START_FACTORS = {"speed": (0.85, 1.2), "sideslip": (0.5, 2.0), "yaw_rate": (0.85, 1.2)}
TRAIN_START_NOISE = {"speed": 0.5, "sideslip": math.radians(5.0), "yaw_rate": 0.1}


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    name: str
    total_timesteps: int = 3_000_000
    seed: int = 0
    n_envs: int = 16
    env_kwargs: dict[str, Any] = field(
        default_factory=lambda: {
            "scenario": "random",
            "start_factors": PAPER_LIKE_START_FACTORS,
            "start_noise": TRAIN_START_NOISE,
        }
    )
    ppo: PPOSettings = PPOSettings()
    normalize_reward: bool = True
    eval_every_timesteps: int = 100_000
    eval_episodes: int = 32
    torch_threads: int = 1

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def with_overrides(self, **changes: Any) -> TrainConfig:
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def with_settings(self, settings: dict[str, Any]) -> TrainConfig:
        """This config with fields replaced from a mapping (a config file's contents):
        ``env_kwargs`` and ``ppo`` are merged key by key, other keys replace their field.
        Unknown keys and env keywords are errors that name them."""
        known = {f.name for f in fields(self)}
        unknown = set(settings) - known
        if unknown:
            raise ValueError(f"unknown training settings {sorted(unknown)}; known: {sorted(known)}")
        changes = dict(settings)
        if "env_kwargs" in changes:
            changes["env_kwargs"] = {**self.env_kwargs, **changes["env_kwargs"]}
            make_core(DriftConfig(**changes["env_kwargs"]), [0])  # refuses a bad env keyword now, naming it
        if "ppo" in changes:
            ppo_known = {f.name for f in fields(PPOSettings)}
            bad = set(changes["ppo"]) - ppo_known
            if bad:
                raise ValueError(f"unknown PPO settings {sorted(bad)}; known: {sorted(ppo_known)}")
            ppo = dict(changes["ppo"])
            if "net_arch" in ppo:
                ppo["net_arch"] = tuple(ppo["net_arch"])
            changes["ppo"] = replace(self.ppo, **ppo)
        return replace(self, **changes)


NOMINAL = TrainConfig(name="nominal")
DOMAIN_RANDOMISED = TrainConfig(name="domain_randomised", env_kwargs={**NOMINAL.env_kwargs, **DOMAIN_RANDOMISATION})
SMOKE = TrainConfig(
    name="smoke",
    total_timesteps=4096,
    n_envs=4,
    ppo=PPOSettings(n_steps=256, batch_size=256, n_epochs=1),
    eval_every_timesteps=2048,
    eval_episodes=2,
)

CONFIGS = {c.name: c for c in (NOMINAL, DOMAIN_RANDOMISED, SMOKE)}
