"""``DriftCorneringVectorEnv``: N DriftCornering envs stepped in one call into Rust."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from drift_env.envs.config import ACTIONS, DriftConfig, checked_bool, env_count, seed_value
from drift_env.envs.core import (
    INFO_FIELDS,
    EpisodeLimitSpec,
    RebuildsCore,
    StepBuffers,
    core_actions,
    make_core,
    seed_from,
    time_limit_of_make,
)
from drift_env.envs.drift_cornering import action_space, observation_space, reset_options
from drift_env.envs.rendering import BatchFrames
from drift_env.errors import InvalidArgumentError

INFO_KEYS = tuple(key for key, _ in INFO_FIELDS)
CORE_AUTORESET = {
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.DISABLED: "disabled",
}


def per_env_seeds(seed: Any, num_envs: int) -> list[int | None]:
    """Gymnasium's convention: None for all, an int for seed + i, or one seed per env."""
    if seed is None:
        return [None] * num_envs
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
        seed_value("seed", seed)  # refuses negative seeds
        return [int(seed) + i for i in range(num_envs)]
    if not isinstance(seed, (list, tuple, np.ndarray)):
        raise InvalidArgumentError(f"seed must be None, an int >= 0 or a list of {num_envs} seeds, got {seed!r}")
    seeds = [seed_value(f"seed[{i}]", s) for i, s in enumerate(seed)]
    if len(seeds) != num_envs:
        raise InvalidArgumentError(f"seed must be None, an int or {num_envs} seeds, got {len(seeds)}")
    return seeds


class EnvSeeds:
    """The per-env seeding of a batch, matching single envs: env i seeded with s behaves as
    ``DriftCorneringEnv().reset(seed=s)``; an unseeded reset continues each env's stream."""

    def __init__(self, num_envs: int) -> None:
        self.seeded = [False] * num_envs

    def reset(
        self,
        core,
        buffers: StepBuffers,
        seed: int | list[int | None] | None,
        mask: np.ndarray | None = None,
        target: dict[str, Any] | None = None,
        start: tuple[float, float, float] | None = None,
    ) -> np.ndarray:
        """Resets every env (or those of ``mask``), each with ``target`` and ``start`` if given
        (as the single env's reset options); returns every env's observation (N, OBS_DIM)."""
        obs = []
        for i, s in enumerate(per_env_seeds(seed, len(self.seeded))):
            if mask is not None and not mask[i]:
                obs.append(buffers.obs[i].copy())
                continue
            core_seed = None
            if s is not None or not self.seeded[i]:
                rng, _ = seeding.np_random(s)
                core_seed = seed_from(rng)
            self.seeded[i] = True
            obs.append(buffers.reset(core, i, core_seed, target, start))
        return np.stack(obs)


class DriftCorneringVectorEnv(EpisodeLimitSpec, RebuildsCore, VectorEnv):
    """N independent DriftCornering envs, stepped together in Rust with the GIL released.

    Takes every keyword argument of :class:`drift_env.envs.DriftCorneringEnv` (same defaults),
    plus ``num_envs``, ``threads`` (step batches of at least
    ``drift_env._core.PARALLEL_MIN_BATCH`` envs on all cores; default True) and
    ``autoreset_mode`` (a ``gymnasium.vector.AutoresetMode`` or its value):

    - ``NEXT_STEP`` (default, as Gymnasium's own vector envs): an ended env returns its last
      observation; the next step resets it instead (its action is ignored, reward 0, flags
      False). Gymnasium's vector wrappers (``NormalizeObservation``, ``TransformObservation``,
      ...) need this mode or ``DISABLED``.
    - ``SAME_STEP``: when env i ends, the returned observation is the first of its
      next episode, ``info["final_obs"][i]`` the last of the ended one, and the other info
      entries (those of the single env's ``step``) describe the step that ended it.
      (``gymnasium.make_vec("DriftCornering-v0", num_envs=8, autoreset_mode="SameStep")``; the
      SB3 adapter ``drift_env.sb3.DriftVecEnv`` keeps SB3's own semantics, which are these).
    - ``DISABLED``: stepping an ended env is an error; reset the ended ones with
      ``reset(options={"reset_mask": mask})``, as Gymnasium's ``DISABLED`` mode does.

    ``reset(options=...)`` takes the single env's ``target`` and ``start`` (each env it resets
    gets them) and ``reset_mask`` (reset only these envs).

    ``render_mode="rgb_array"``: ``render()`` returns a frame of every env.

    Buffers are preallocated; a step does no per-env Python work.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 100}  # noqa: RUF012 (Gymnasium declares it a plain attribute)

    def __init__(
        self,
        num_envs: int = 1,
        *,
        max_episode_steps: int | None = None,
        threads: bool = True,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        num_envs = env_count("num_envs", num_envs)
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            modes = [m.value for m in AutoresetMode]
            raise InvalidArgumentError(f"autoreset_mode must be one of {modes}, got {autoreset_mode!r}") from None
        limit, user_kwargs = time_limit_of_make({**kwargs, "max_episode_steps": max_episode_steps})
        self.config = DriftConfig.limited(kwargs, limit, user_kwargs)
        # Gymnasium's wrappers read the mode from the instance's metadata (as SyncVectorEnv sets
        # it); one frame per control step, so the frame rate is the control rate.
        self.metadata = {
            **type(self).metadata,
            "autoreset_mode": self.autoreset_mode,
            "render_fps": round(self.config.control_hz),
        }
        self.num_envs = int(num_envs)
        if render_mode not in (None, "rgb_array"):
            raise InvalidArgumentError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._frames = BatchFrames(self.num_envs) if render_mode else None
        self.single_observation_space = observation_space(self.config)
        self.single_action_space = action_space(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._core = make_core(self.config, [0] * self.num_envs)
        self._threads = checked_bool("threads", threads)
        self._core.set_threads(self._threads)
        self._buffers = StepBuffers(self.num_envs, self._core.obs_dim)
        self._seeds = EnvSeeds(self.num_envs)
        self._all = np.ones(self.num_envs, dtype=np.bool_)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """A frame of every env (``render_mode="rgb_array"``), as ``SyncVectorEnv`` returns."""
        if self._frames is None:
            return None
        return self._frames.frames(self._core)

    @property
    def dt(self) -> float:
        """The control step, s."""
        return self.config.control_dt

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        target, start = reset_options(options)  # refuses any other option
        if mask is not None:
            mask = np.asarray(mask)
            if mask.dtype != np.bool_ or mask.shape != (self.num_envs,):
                raise InvalidArgumentError(f"reset_mask must be a bool array of shape ({self.num_envs},), got {mask!r}")
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) else None)
        obs = self._seeds.reset(self._core, self._buffers, seed, mask, target, start)
        if self._frames is not None:
            self._frames.reset(self._core, np.flatnonzero(np.ones(self.num_envs, bool) if mask is None else mask))
        info = {
            "target": np.array([self._core.target(i).state for i in range(self.num_envs)]),
            "_target": self._all.copy(),
        }
        return obs, info

    def step(self, actions):
        actions = core_actions(actions, (self.num_envs, self.config.action_dim), ACTIONS[self.config.action_mode])
        r = self._buffers.step(self._core, actions, autoreset=CORE_AUTORESET[self.autoreset_mode])
        info = r.info
        for key in INFO_KEYS:
            info["_" + key] = self._all
        done = r.terminated | r.truncated
        if self._frames is not None:
            self._frames.record(self._core, info, done, self.autoreset_mode == AutoresetMode.SAME_STEP)
        if self.autoreset_mode == AutoresetMode.SAME_STEP and done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            for i in np.flatnonzero(done):
                final_obs[i] = r.final_obs[i]
            info["final_obs"] = final_obs
            info["_final_obs"] = done
            info["final_info"] = {**{k: info[k] for k in INFO_KEYS}, **{"_" + k: done for k in INFO_KEYS}}
            info["_final_info"] = done
        return r.obs, r.reward, r.terminated, r.truncated, info
