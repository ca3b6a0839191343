"""Typed training configurations (no eval'd strings): each preset is a ``TrainConfig``, built from
the shipped policies' settings in ``drift_env.presets``."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from drift_env import VehicleParams
from drift_env.baselines import PPO_VARIANTS, checked_residual_scale
from drift_env.envs.config import DriftConfig
from drift_env.envs.core import make_core
from drift_env.errors import InvalidArgumentError
from drift_env.presets import (
    DOMAIN_RANDOMISED_ENV_KWARGS,
    N_ENVS,
    NOMINAL_ENV_KWARGS,
    NORMALIZE_REWARD,
    PAPER_LIKE_START_FACTORS,
    SIM_TO_REAL_ENV_KWARGS,
    TOTAL_TIMESTEPS,
    PPOSettings,
)
from drift_env.registration import COURSE_DEFAULTS, TENTH_SCALE
from drift_env.scaling import Similarity

BEST_MODEL_RULES = ("return", "comparison")


@dataclass(frozen=True)
class TrainConfig:
    """One training run."""

    name: str
    total_timesteps: int = TOTAL_TIMESTEPS
    seed: int = 0
    n_envs: int = N_ENVS
    env_kwargs: dict[str, Any] = field(default_factory=lambda: dict(NOMINAL_ENV_KWARGS))
    ppo: PPOSettings = field(default_factory=PPOSettings)
    normalize_reward: bool = NORMALIZE_REWARD
    eval_every_timesteps: int = 100_000
    eval_episodes: int = 32
    # Validation starts per suite of (a), (b), random on which each evaluation also compares the
    # current model with the controller, per start (the run's time_to_result.csv); 0: not compared.
    comparison_episodes: int = 100
    # The evaluation whose model the run keeps (best_model.zip, policy.npz): "return", the highest
    # mean evaluation return (stable-baselines3's EvalCallback); "comparison", the best comparison
    # with the controller above (most suites beaten, then the success and RMS margins).
    best_model: str = "return"
    torch_threads: int = 1
    # 0: PPO acts alone. s > 0: PPO learns a correction of the sliding-mode controller, and the
    # env receives the controller's action plus s times PPO's (drift_env.baselines.residual_action).
    residual_scale: float = 0.0

    def __post_init__(self) -> None:
        for name in ("total_timesteps", "n_envs", "eval_every_timesteps", "eval_episodes", "torch_threads"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise InvalidArgumentError(f"{name} must be a positive int, got {value!r}")
        for name in ("seed", "comparison_episodes"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise InvalidArgumentError(f"{name} must be a non-negative int, got {value!r}")
        if self.residual_scale != 0.0:
            checked_residual_scale(self.residual_scale)
        if self.best_model not in BEST_MODEL_RULES:
            raise InvalidArgumentError(f"best_model must be one of {BEST_MODEL_RULES}, got {self.best_model!r}")
        if self.best_model == "comparison" and not self.compares_with_controller:
            raise InvalidArgumentError(
                "best_model='comparison' needs the comparison with the controller: comparison_episodes > 0, on the "
                "paper car's single drifts (no env keyword course or params)"
            )

    @property
    def compares_with_controller(self) -> bool:
        """Whether each evaluation compares the model with the controller (``comparison_episodes``):
        on the paper car's single drifts, whose nominal suites the comparison drives."""
        return bool(self.comparison_episodes) and not {"course", "params"} & set(self.env_kwargs)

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


# The narrow reward of the precision configs (see NARROW_REWARD), on V, beta, r.
NARROW_REWARD_SCALE = (0.1, math.radians(1.0), 0.04)

NOMINAL = TrainConfig(name="nominal")
DOMAIN_RANDOMISED = TrainConfig(name="domain_randomised", env_kwargs=dict(DOMAIN_RANDOMISED_ENV_KWARGS))
# Every randomisation axis (drift_env.registration.SIM_TO_REAL), for transfer to other plants.
SIM_TO_REAL = TrainConfig(name="sim_to_real", env_kwargs=dict(SIM_TO_REAL_ENV_KWARGS))
# The nominal config (PPO from scratch) on the 1/10-scale car (DriftCorneringTenthScale-v0: the
# task scaled to it), the same dimensionless start factors: 0 % success at 300k steps.
TENTH_SCALE_NOMINAL = TrainConfig(
    name="tenth_scale_nominal", env_kwargs={**TENTH_SCALE, "start_factors": PAPER_LIKE_START_FACTORS}
)
# The shipped 1/10-scale policy (load_ppo("tenth_scale")): PPO correcting the car's torque
# controller (the torque LQR, drift_env.baselines.torque_controller) by at most 0.1 of the torque
# limit, with small_residual_narrow_reward's narrow reward at the car's scale, for 1M steps.
# Tried on validation starts, seed 0: reach 0.2 with the default reward stayed at 50-63 % over
# 600k steps before the family bounded the front slip, and after it succeeded on 91.5 % against
# the controller's 98.5 %; this config 98.5 %.
TENTH_SCALE_POLICY = replace(
    TENTH_SCALE_NOMINAL,
    name="tenth_scale",
    residual_scale=0.1,
    total_timesteps=1_000_000,
    env_kwargs={
        **TENTH_SCALE_NOMINAL.env_kwargs,
        "reward_narrow_scale": Similarity.of(VehicleParams.tenth_scale()).state(NARROW_REWARD_SCALE),
    },
)
SMOKE = TrainConfig(
    name="smoke",
    total_timesteps=4096,
    n_envs=4,
    ppo=PPOSettings(n_steps=256, batch_size=256, n_epochs=1),
    eval_every_timesteps=2048,
    eval_episodes=2,
    comparison_episodes=4,
)

# Levers for the final-second precision (docs/sweep.md measures each over seeds; a lever that
# did not help stays here, so its result can be rerun).
# PPO corrects the sliding-mode controller, up to +-20 % of the torque limit.
RESIDUAL = TrainConfig(name="residual", residual_scale=0.2)
# The narrow Gaussian five times tighter (0.1 m/s, 1 deg, 0.04 rad/s: inside the success band),
# so that a steady offset inside the band still costs reward.
NARROW_REWARD = TrainConfig(
    name="narrow_reward",
    env_kwargs={**NOMINAL_ENV_KWARGS, "reward_narrow_scale": NARROW_REWARD_SCALE},
)
# Both: the correction of the controller, rewarded for staying inside the band.
RESIDUAL_NARROW_REWARD = replace(NARROW_REWARD, name="residual_narrow_reward", residual_scale=0.2)
# Two levers on residual_narrow_reward's misses of the random family: half the correction's
# reach (its trials pin the rear correction at the bound), and twice the training.
# small_residual_narrow_reward trains in about a minute on 2 cores (docs/training.md): 600k steps,
# 256 envs x 16 steps per update, a (64, 64) network, learning rate 1e-3, gamma 0.98, and one
# evaluation, of the final model (the run is shorter than eval_every_timesteps). Chosen on
# validation starts over training seeds 0-4; the sweep's records of this config predate it
# (3M steps, 16 x 256, (128, 128), 3e-4, gamma 0.99, the best of 30 evaluations: their config.json).
SMALL_RESIDUAL_NARROW_REWARD = replace(
    RESIDUAL_NARROW_REWARD,
    name="small_residual_narrow_reward",
    residual_scale=0.1,
    total_timesteps=600_000,
    n_envs=256,
    eval_every_timesteps=1_000_000,
    ppo=PPOSettings(n_steps=16, net_arch=(64, 64), learning_rate=1e-3, gamma=0.98),
)
RESIDUAL_NARROW_REWARD_6M = replace(RESIDUAL_NARROW_REWARD, name="residual_narrow_reward_6m", total_timesteps=6_000_000)
SMOKE_RESIDUAL = replace(SMOKE, name="smoke_residual", residual_scale=0.2)
SMOKE_TENTH_SCALE = replace(SMOKE, name="smoke_tenth_scale", env_kwargs=dict(TENTH_SCALE_NOMINAL.env_kwargs))
# One policy for the course family (DriftCourse-v0's keywords: random courses, steering as an action).
COURSE = TrainConfig(name="course", env_kwargs=dict(COURSE_DEFAULTS))
SMOKE_COURSE = replace(SMOKE, name="smoke_course", env_kwargs=dict(COURSE_DEFAULTS))
# PPO corrects the course controller (steering and torques) by at most 0.1 per action, the
# reach that served the single-drift task best (small_residual_narrow_reward).
RESIDUAL_COURSE = replace(COURSE, name="residual_course", residual_scale=0.1)

CONFIGS = {
    c.name: c
    for c in (
        NOMINAL,
        DOMAIN_RANDOMISED,
        SIM_TO_REAL,
        RESIDUAL,
        NARROW_REWARD,
        RESIDUAL_NARROW_REWARD,
        SMALL_RESIDUAL_NARROW_REWARD,
        RESIDUAL_NARROW_REWARD_6M,
        COURSE,
        RESIDUAL_COURSE,
        TENTH_SCALE_NOMINAL,
        TENTH_SCALE_POLICY,
        SMOKE,
        SMOKE_RESIDUAL,
        SMOKE_COURSE,
        SMOKE_TENTH_SCALE,
    )
}

SHIPPED_CONFIGS = PPO_VARIANTS  # the configs behind drift_env/policies/ppo_<config> that the sweep ships
SWEEP_CONFIGS = (
    "nominal",
    "domain_randomised",
    "residual",
    "narrow_reward",
    "residual_narrow_reward",
    "small_residual_narrow_reward",
    "residual_narrow_reward_6m",
)
"""The sweep's default configs, in the order its pages list them."""
