"""The training settings of the shipped PPO policies, and the same settings as rl-zoo3
hyperparameters (rl-zoo3 reads this module's ``hyperparams``)::

    python -m rl_zoo3.train --algo ppo --env DriftCornering-v0 --gym-packages drift_env \\
        --conf-file drift_env.presets --num-threads 1

``DriftCornering-v0`` gets the nominal policy's settings, ``DriftCorneringRandomised-v0`` the
domain-randomised one's. rl-zoo3 steps single envs through ``DummyVecEnv`` rather than the
batched core (``training.train`` uses ``drift_env.sb3.DriftVecEnv``), so it trains the same
policy more slowly; ``--num-threads 1`` because more PyTorch threads than one per process made
PPO slower on small machines.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from drift_env.errors import InvalidArgumentError
from drift_env.registration import DOMAIN_RANDOMISATION, ENV_ID, SIM_TO_REAL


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

    def __post_init__(self) -> None:
        # Checked here, not by stable-baselines3 some way into training (n_epochs=-1 trains
        # nothing and says nothing).
        for name, (kind, low, high, open_low) in PPO_SETTING_RANGES.items():
            value = getattr(self, name)
            allowed = (int, float) if kind is float else (int,)
            if isinstance(value, bool) or not isinstance(value, allowed) or not math.isfinite(value):
                raise InvalidArgumentError(f"PPO setting {name} must be a finite {kind.__name__}, got {value!r}")
            if value < low or (open_low and value == low) or (high is not None and value > high):
                bounds = f"{'(' if open_low else '['}{low}, {high if high is not None else 'inf'}{']' if high else ')'}"
                raise InvalidArgumentError(f"PPO setting {name} must be in {bounds}, got {value!r}")
        if not self.net_arch or not all(
            isinstance(w, int) and not isinstance(w, bool) and w > 0 for w in self.net_arch
        ):
            raise InvalidArgumentError(f"PPO setting net_arch must be positive layer widths, got {self.net_arch!r}")


PPO_SETTING_RANGES: dict[str, tuple[type, float, float | None, bool]] = {
    "n_steps": (int, 1, None, False),
    "batch_size": (int, 2, None, False),  # SB3 normalises advantages over the batch
    "n_epochs": (int, 1, None, False),
    "learning_rate": (float, 0.0, None, True),
    "gamma": (float, 0.0, 1.0, True),
    "gae_lambda": (float, 0.0, 1.0, False),
    "clip_range": (float, 0.0, None, True),
    "ent_coef": (float, 0.0, None, False),
    "max_grad_norm": (float, 0.0, None, True),
    "log_std_init": (float, -math.inf, None, False),
}
"""(type, lowest, highest or None, whether the lowest is excluded) of each number of PPOSettings."""


# Training starts: the random family's equilibria approached from paper-like offsets (the
# paper's (a) start is the factors (1.2, 2, 1.2), its (b) start (1.2, 0.5, 1.2)).
PAPER_LIKE_START_FACTORS = {"speed": (0.85, 1.2), "sideslip": (0.5, 2.0), "yaw_rate": (0.85, 1.2)}
TRAIN_START_NOISE = {"speed": 0.5, "sideslip": math.radians(5.0), "yaw_rate": 0.1}
NOMINAL_ENV_KWARGS: dict[str, Any] = {
    "scenario": "random",
    "start_factors": PAPER_LIKE_START_FACTORS,
    "start_noise": TRAIN_START_NOISE,
}
DOMAIN_RANDOMISED_ENV_KWARGS: dict[str, Any] = {**NOMINAL_ENV_KWARGS, **DOMAIN_RANDOMISATION}
SIM_TO_REAL_ENV_KWARGS: dict[str, Any] = {**NOMINAL_ENV_KWARGS, **SIM_TO_REAL}
N_ENVS = 16
TOTAL_TIMESTEPS = 3_000_000
NORMALIZE_REWARD = True


def rl_zoo3_hyperparameters(env_kwargs: dict[str, Any], ppo: PPOSettings | None = None) -> dict[str, Any]:
    """One rl-zoo3 entry: PPO's keyword arguments plus rl-zoo3's own keys."""
    settings = asdict(ppo or PPOSettings())
    policy_kwargs = {"net_arch": list(settings.pop("net_arch")), "log_std_init": settings.pop("log_std_init")}
    return {
        "policy": "MlpPolicy",
        "n_envs": N_ENVS,
        "n_timesteps": TOTAL_TIMESTEPS,
        "normalize": {"norm_obs": True, "norm_reward": NORMALIZE_REWARD, "gamma": settings["gamma"]},
        "env_kwargs": dict(env_kwargs),
        "policy_kwargs": policy_kwargs,
        **settings,
    }


hyperparams: dict[str, dict[str, Any]] = {
    ENV_ID: rl_zoo3_hyperparameters(NOMINAL_ENV_KWARGS),
    "DriftCorneringRandomised-v0": rl_zoo3_hyperparameters(DOMAIN_RANDOMISED_ENV_KWARGS),
}
"""rl-zoo3's hyperparameter table, by env id."""
