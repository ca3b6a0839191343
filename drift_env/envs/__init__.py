"""The DriftCornering environments."""

from drift_env.envs.drift_cornering import DriftCorneringEnv
from drift_env.envs.vector import DriftCorneringVectorEnv

__all__ = ["DriftCorneringEnv", "DriftCorneringVectorEnv"]
