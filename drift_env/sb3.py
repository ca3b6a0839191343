"""``DriftVecEnv``: a stable-baselines3 ``VecEnv`` over the batched Rust core.

    from stable_baselines3 import PPO
    from drift_env.sb3 import DriftVecEnv

    model = PPO("MlpPolicy", DriftVecEnv(n_envs=16)).learn(100_000)

Episodes auto-reset in the same step, as SB3 expects: ``infos[i]["terminal_observation"]``
holds the last observation of an ended episode and ``infos[i]["TimeLimit.truncated"]`` tells
a time limit from a termination; ``infos[i]["is_success"]`` (the evaluation's success band
held over the last second) and ``infos[i]["termination"]`` come with every ended episode.
Wrap it in ``VecMonitor`` for episode statistics.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn, VecEnvWrapper
except ImportError as missing:
    raise ImportError(
        "drift_env.sb3 needs stable-baselines3 (and PyTorch): pip install 'drift-env[train]'"
    ) from missing

from drift_env.envs.config import ACTIONS, DriftConfig, checked_bool, env_count, seed_value
from drift_env.envs.core import RebuildsCore, StepBuffers, checked_actions, core_actions, make_core
from drift_env.envs.drift_cornering import action_space, observation_space
from drift_env.envs.rendering import BatchFrames
from drift_env.envs.vector import EnvSeeds
from drift_env.errors import InvalidArgumentError


class DriftVecEnv(RebuildsCore, VecEnv):
    """``n_envs`` DriftCornering envs for stable-baselines3; ``env_kwargs`` are those of
    :class:`drift_env.envs.DriftCorneringEnv` (same defaults). ``seed`` seeds env i with
    ``seed + i`` at the first reset, so env i matches ``DriftCorneringEnv().reset(seed=seed + i)``.

    Per-env methods for ``env_method``: ``"target"`` (the target (V*, beta*, r*, omega_F*,
    omega_R*), steering, equilibrium torques, radius), ``"plant_params"`` (the sampled plant).
    """

    def __init__(
        self,
        n_envs: int = 16,
        seed: int | None = None,
        threads: bool = True,
        render_mode: str | None = None,
        **env_kwargs: Any,
    ) -> None:
        n_envs = env_count("n_envs", n_envs)
        seed = seed_value("seed", seed)
        self.config = DriftConfig(**env_kwargs)
        if render_mode not in (None, "rgb_array"):
            raise InvalidArgumentError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._frames = BatchFrames(n_envs) if render_mode else None
        self._core = make_core(self.config, [0] * int(n_envs))
        self._threads = checked_bool("threads", threads)
        self._core.set_threads(self._threads)
        self._buffers = StepBuffers(int(n_envs), self._core.obs_dim)
        self._env_seeds = EnvSeeds(int(n_envs))
        self._actions = np.zeros((int(n_envs), self.config.action_dim), dtype=np.float32)
        self.step_seconds = 0.0  # wall time spent inside the env's steps (for throughput reports)
        super().__init__(int(n_envs), observation_space(self.config), action_space(self.config))
        # One frame per control step (VecVideoRecorder reads the rate from here; SB3 sets only the modes).
        self.metadata: dict[str, Any] = {**self.metadata, "render_fps": round(self.config.control_hz)}
        if seed is not None:
            self.seed(seed)

    def reset(self):
        seeds = self._seeds if any(s is not None for s in self._seeds) else None
        obs = self._env_seeds.reset(self._core, self._buffers, seeds)
        if self._frames is not None:
            self._frames.reset(self._core, np.arange(self.num_envs))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        # Exactly (n_envs, action_dim): a (2, n_envs) or (2 n_envs,) array is an error, never reshaped.
        shape = (self.num_envs, self.config.action_dim)
        # A copy: the caller may reuse its array before step_wait.
        self._actions = core_actions(actions, shape, ACTIONS[self.config.action_mode]).copy()

    def step_wait(self) -> VecEnvStepReturn:
        start = time.perf_counter()
        # SB3 reads info only for ended episodes (and the frames need every step's).
        r = self._buffers.step(self._core, self._actions, "same_step", info_when_ended=self._frames is None)
        dones = r.terminated | r.truncated
        if self._frames is not None:
            self._frames.record(self._core, r.info, dones, same_step=True)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = r.final_obs[i]
            infos[i]["TimeLimit.truncated"] = bool(r.truncated[i] and not r.terminated[i])
            infos[i]["is_success"] = bool(r.info["is_success"][i])  # what EvalCallback and Monitor read
            infos[i]["termination"] = str(r.info["termination"][i])
        out = (r.obs, r.reward.astype(np.float32), dones, infos)
        self.step_seconds += time.perf_counter() - start
        return out

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        source = self.config if hasattr(self.config, attr_name) else self
        value = getattr(source, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        if hasattr(self.config, attr_name):
            raise InvalidArgumentError(f"{attr_name} is a setting of the envs; create a new DriftVecEnv to change it")
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None, **method_kwargs) -> list[Any]:
        methods = {"target": self._core.target, "plant_params": self._core.plant_params}
        if method_name not in methods:
            raise InvalidArgumentError(f"env_method supports {sorted(methods)}, got {method_name!r}")
        return [methods[method_name](i, *method_args, **method_kwargs) for i in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self) -> Sequence[np.ndarray | None]:
        """A frame of every env with ``render_mode="rgb_array"`` (what ``VecVideoRecorder``
        records, tiled), else Nones."""
        if self._frames is None:
            return [None for _ in range(self.num_envs)]
        return list(self._frames.frames(self._core))


class ResidualOnController(VecEnvWrapper):
    """Turns the agent's actions into corrections of a controller: the envs receive
    ``residual_action(controller(obs), action, scale)`` (``drift_env.baselines``), the
    controller (``residual_base``: the sliding-mode controller, or on a course the course
    controller) acting on the raw observation of each env's current episode. Wrap a
    ``DriftVecEnv`` in it before ``VecNormalize``."""

    def __init__(self, venv: DriftVecEnv, scale: float) -> None:
        from drift_env.baselines import checked_residual_scale, residual_base

        self.scale = checked_residual_scale(scale)
        super().__init__(venv)
        self.controller = residual_base(venv.config)
        self._action_shape = (venv.num_envs, venv.config.action_dim)
        self._obs: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        self._obs = np.asarray(self.venv.reset())
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        from drift_env.baselines import residual_action

        if self._obs is None:
            raise RuntimeError("reset() before step()")
        base, _ = self.controller.predict(self._obs)
        self.venv.step_async(residual_action(base, checked_actions(actions, self._action_shape), self.scale))

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = np.asarray(obs)  # after an auto-reset: the new episode's first observation
        return obs, rewards, dones, infos
