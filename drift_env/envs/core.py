"""The Rust core's interface for the envs: its output layout, the step buffers, its seeding.

Data flows one way: ``DriftConfig.core_settings()`` -> ``_core.BatchEnv`` -> the buffers here
-> observations, rewards and ``info``. The layout (observation entries, reward terms, info
fields) is published by the core (``drift_core::env::task``); nothing here hard-codes an index.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from types import FrameType
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec
from numpy.typing import NDArray

from drift_env import _core
from drift_env.envs.config import ACTIONS, DriftConfig
from drift_env.errors import InvalidArgumentError


@dataclass(frozen=True)
class ObservationField:
    """One observation entry: observation = value / scale."""

    index: int
    name: str
    meaning: str
    unit: str
    scale: float


OBSERVATION = tuple(ObservationField(i, *entry) for i, entry in enumerate(_core.OBSERVATION))
"""The observation of one held target with the torques as the action; every other observation
starts with it."""
OBS_DIM = len(OBSERVATION)
OBS_INDEX = {f.name: f.index for f in OBSERVATION}
OBS_SCALE = np.array([f.scale for f in OBSERVATION])


def observation_batch(observation: Any, width: int = OBS_DIM) -> tuple[np.ndarray, bool]:
    """Observations as (n, width) float64, and whether a single one was given."""
    raw = np.asarray(observation)
    if raw.dtype.kind not in "iuf":
        raise InvalidArgumentError(f"observation must hold real numbers, got dtype {raw.dtype}")
    obs = raw.astype(np.float64)
    single = obs.ndim == 1
    obs = obs.reshape(1, -1) if single else obs
    if obs.ndim != 2 or obs.shape[1] != width:
        raise InvalidArgumentError(
            f"observation must have shape ({width},) or (n, {width}), got {np.shape(observation)}"
        )
    if not np.all(np.isfinite(obs)):
        raise InvalidArgumentError("observation must be finite")
    return obs, single


REWARD_TERMS: tuple[tuple[str, str], ...] = tuple(_core.REWARD_TERMS)
"""(name, formula) of each reward term; its weight is the keyword ``reward_<name>``."""
INFO_FIELDS: tuple[tuple[str, int], ...] = tuple(_core.INFO_FIELDS)
"""(key, width) of each per-step ``info`` entry, in the core's buffer order."""
TERMINATIONS: tuple[str, ...] = tuple(_core.TERMINATIONS)
"""Why an episode terminated, by ``info["termination"]`` code ("none" if it did not)."""
_TERMINATION_NAMES = np.array(TERMINATIONS)
# Info entries the core writes as numbers that Python shows as what they mean.
_INFO_SLOTS = tuple((key, sum(w for _, w in INFO_FIELDS[:k]), width) for k, (key, width) in enumerate(INFO_FIELDS))
"""(key, first column, width) of each info entry."""
_DECODE_ONE: dict[str, Callable[[float], Any]] = {
    "is_success": bool,
    "termination": lambda code: TERMINATIONS[int(code)],
}
# One env's info, built per step: its keys in order, then its numbers (already Python floats
# after tolist()), decoded entries and array entries (views of the step's own row copy).
_ONE_KEYS = dict.fromkeys(key for key, _, _ in _INFO_SLOTS)
_ONE_FLOATS = tuple((key, at) for key, at, width in _INFO_SLOTS if width == 1 and key not in _DECODE_ONE)
_ONE_DECODED = tuple((key, at, _DECODE_ONE[key]) for key, at, width in _INFO_SLOTS if key in _DECODE_ONE)
_ONE_ARRAYS = tuple((key, at, at + width) for key, at, width in _INFO_SLOTS if width > 1)
_DECODE_ALL: dict[str, Callable[[NDArray[np.float64]], NDArray[Any]]] = {
    "is_success": lambda v: v.astype(bool),
    "termination": lambda v: _TERMINATION_NAMES[v.astype(np.intp)],
}


def obs_indices(*names: str) -> NDArray[np.intp]:
    """Indices of the named observation entries, in the order given."""
    unknown = [n for n in names if n not in OBS_INDEX]
    if unknown:
        raise KeyError(f"no observation entries {unknown}; the entries are {list(OBS_INDEX)}")
    return np.array([OBS_INDEX[n] for n in names], dtype=np.intp)


def decode(observation: NDArray[Any], names: tuple[str, ...]) -> NDArray[np.float64]:
    """The physical values (SI units) of the named entries: observation * scale, float64."""
    idx = obs_indices(*names)
    return np.asarray(observation, dtype=np.float64)[..., idx] * OBS_SCALE[idx]


def _appended(entries: list[tuple[str, str, str, float]]) -> tuple[ObservationField, ...]:
    return tuple(ObservationField(-1, *entry) for entry in entries)


COURSE_OBSERVATION = _appended(_core.COURSE_OBSERVATION)
"""Entries that follow ``OBSERVATION`` on a course (their index depends on the config)."""
STEERING_OBSERVATION = _appended(_core.STEERING_OBSERVATION)
"""Entries that follow (on a course, after ``COURSE_OBSERVATION``) when the steering is an action."""


def observation_fields(config: DriftConfig) -> tuple[ObservationField, ...]:
    """The observation entries of an env of ``config``, indexed (the core's
    ``observation_fields``)."""
    extra = (COURSE_OBSERVATION if config.is_course else ()) + (STEERING_OBSERVATION if config.action_dim == 3 else ())
    return OBSERVATION + tuple(replace(f, index=OBS_DIM + k) for k, f in enumerate(extra))


def observation_table() -> str:
    """The Markdown table of the observation (for the env's docstring)."""
    rows = [f"| {f.index} | {f.name} | {f.meaning} | {f.scale:g} {f.unit} |" for f in OBSERVATION]
    for when, extra in (("courses", COURSE_OBSERVATION), ("steering_and_torques", STEERING_OBSERVATION)):
        rows += [f"| then | {f.name} | {f.meaning} ({when} only) | {f.scale:g} {f.unit} |" for f in extra]
    return "\n".join(["| index | name | value | scale |", "|---|---|---|---|", *rows])


def reward_table() -> str:
    """The Markdown table of the reward terms (for the env's docstring)."""
    rows = [f"| {name} | reward_{name} | {formula} |" for name, formula in REWARD_TERMS]
    return "\n".join(["| term | weight | value before weighting |", "|---|---|---|", *rows])


def seed_from(rng: np.random.Generator) -> int:
    """The core's episode-stream seed drawn from a Gymnasium ``np_random``."""
    return int(rng.integers(0, 2**63 - 1, dtype=np.int64))


def make_core(config: DriftConfig, seeds: list[int]) -> _core.BatchEnv:
    """The Rust batch of ``len(seeds)`` envs for ``config``."""
    return _core.BatchEnv(config.core_settings(), seeds)


def time_limit_of_make(kwargs: dict[str, Any]) -> tuple[int | None, dict[str, Any]]:
    """The ``TimeLimit`` steps that ``gymnasium.make`` or ``make_vec`` is building the env
    under (None outside them, without a limit, or with ``max_episode_steps=-1``), and the
    keywords the user gave them (``kwargs`` outside: the env's own). make adds the limit after
    the env is built and tells the env nothing, so this reads make's own arguments from its
    frame; a test pins it to the installed Gymnasium."""
    frame: FrameType | None = sys._getframe(1)
    while frame is not None and frame.f_code not in _MAKE_CODES:
        frame = frame.f_back
    user_kwargs, steps = kwargs, kwargs.get("max_episode_steps")
    if frame is not None:
        user_kwargs = frame.f_locals["kwargs"]
        if frame.f_code is _MAKE_CODES[0]:  # make_vec passes the limit on as a keyword, make does not
            steps = frame.f_locals["max_episode_steps"]
            if steps is None:
                steps = frame.f_locals["env_spec"].max_episode_steps
    return (None if steps is None or steps == -1 else steps), user_kwargs


_MAKE_CODES = (gym.envs.registration.make.__code__, gym.envs.registration.make_vec.__code__)


class EpisodeLimitSpec:
    """``spec.max_episode_steps`` is the env's episode length. The ids register no limit (the
    env truncates itself, so ``episode_seconds`` alone sets the length), and make sets the
    spec it builds the env from; this fills the length in, so that ``env.spec`` still says
    where episodes end and ``gymnasium.make(env.spec)`` rebuilds the same env. On a course the
    length is the course's own (``drift_core::env::course::Course::step_limit``), so there is
    no one number and it stays None."""

    config: DriftConfig
    _spec: EnvSpec | None = None

    @property
    def spec(self) -> EnvSpec | None:
        return self._spec

    @spec.setter
    def spec(self, value: EnvSpec | None) -> None:
        if value is not None and value.max_episode_steps is None and not self.config.is_course:
            value = replace(value, max_episode_steps=self.config.episode_steps)
        self._spec = value


class RebuildsCore:
    """Pickling and deepcopy for the envs: the Rust core is rebuilt from the env's settings and
    restored from its snapshot (every episode and the position in its random stream), so a copy
    continues exactly where the original was. Attributes named in ``_not_copied`` (a renderer)
    start afresh."""

    _core: _core.BatchEnv
    config: DriftConfig
    _threads: bool = True
    _not_copied: tuple[str, ...] = ()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_core"] = (len(self._core), self._core.snapshot())
        for name in self._not_copied:
            state[name] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        n, snapshot = state.pop("_core")
        self.__dict__.update(state)
        self._core = make_core(self.config, [0] * n)
        self._core.set_threads(self._threads)
        self._core.restore(snapshot)


def core_actions(actions: Any, shape: tuple[int, ...], meaning: str = ACTIONS["torques"]) -> NDArray[np.float32]:
    """Actions as the core takes them: real numbers of exactly ``shape`` (nothing is reshaped)
    as C-contiguous float32. The core clips them to [-1, 1] and refuses NaN and inf, naming
    ``actions``. Another dtype is clipped here before its cast to float32, so that a huge
    finite value clips instead of overflowing to inf."""
    a = np.asarray(actions)
    if a.dtype == np.float32 and a.shape == shape:
        # The common case (Gymnasium's and SB3's actions): every check left is the core's. A
        # numpy call costs microseconds here, as much as a tenth of a single env's step.
        return np.ascontiguousarray(a)
    if a.dtype.kind not in "iuf":
        raise InvalidArgumentError(f"actions must be real numbers (integer or float), got dtype {a.dtype}")
    if a.shape != shape:
        raise InvalidArgumentError(f"actions must have shape {shape} = {meaning} per env, got shape {a.shape}")
    wide = a.astype(np.float64)
    if not np.all(np.isfinite(wide)):
        raise InvalidArgumentError("actions must be finite (NaN and inf are rejected)")
    return np.ascontiguousarray(np.clip(wide, -1.0, 1.0), dtype=np.float32)


def checked_actions(actions: Any, shape: tuple[int, ...], meaning: str = ACTIONS["torques"]) -> NDArray[np.float32]:
    """``core_actions`` checked and clipped here, for callers that compute with the actions
    before the core sees them (a residual policy's correction)."""
    a = core_actions(actions, shape, meaning)
    if not np.isfinite(a).all():
        raise InvalidArgumentError("actions must be finite (NaN and inf are rejected)")
    return np.clip(a, -1.0, 1.0)


@dataclass(frozen=True)
class StepResult:
    """One step's outputs, copied out of the buffers."""

    obs: NDArray[np.float32]
    reward: NDArray[np.float64]
    terminated: NDArray[np.bool_]
    truncated: NDArray[np.bool_]
    final_obs: NDArray[np.float32]
    info: dict[str, Any]


class StepBuffers:
    """Preallocated outputs of one batched core step (N envs).

    Every call into the core that writes these buffers, and the copies out of them, run under
    one lock: an env used from several threads at once serialises their calls instead of
    handing one thread another's results.
    """

    def __init__(self, n: int, obs_dim: int) -> None:
        self.obs = np.zeros((n, obs_dim), dtype=np.float32)
        self.final_obs = np.zeros((n, obs_dim), dtype=np.float32)
        self.reward = np.zeros(n, dtype=np.float64)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self.info = np.zeros((n, _core.INFO_WIDTH), dtype=np.float64)
        self._lock = threading.Lock()

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        del state["_lock"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    def step(
        self, core: _core.BatchEnv, actions: NDArray[np.float32], autoreset: str, info_when_ended: bool = False
    ) -> StepResult:
        """Steps every env (``autoreset``: "same_step", "next_step" or "disabled"); ``info`` has
        one row per env (see ``batch_info``). With ``info_when_ended`` it is built only on steps
        where some env ended, and is empty otherwise (for callers that read no other info)."""
        with self._lock:
            core.step(
                actions, self.obs, self.reward, self.terminated, self.truncated, self.final_obs, self.info, autoreset
            )
            terminated, truncated = self.terminated.copy(), self.truncated.copy()
            wanted = not info_when_ended or bool((terminated | truncated).any())
            return StepResult(
                self.obs.copy(),
                self.reward.copy(),
                terminated,
                truncated,
                self.final_obs.copy(),
                self.batch_info() if wanted else {},
            )

    def reset(
        self,
        core: _core.BatchEnv,
        index: int,
        seed: int | None,
        target: dict[str, Any] | None = None,
        start: tuple[float, float, float] | None = None,
    ) -> NDArray[np.float32]:
        """Starts a new episode in env ``index`` (``target`` and ``start`` fix this episode's
        target and exact start); returns its first observation."""
        with self._lock:
            core.reset(index, self.obs[index], seed=seed, target=target, start=start)
            return self.obs[index].copy()

    def batch_info(self) -> dict[str, Any]:
        """The last step's ``info`` entries of all envs, as arrays with one row per env (one
        env's: ``info_of_row``)."""
        out: dict[str, Any] = {}
        for key, at, width in _INFO_SLOTS:
            columns = self.info[:, at] if width == 1 else self.info[:, at : at + width]
            out[key] = _DECODE_ALL[key](columns) if key in _DECODE_ALL else columns.copy()
        return out

    def step_one(
        self, core: _core.BatchEnv, action: NDArray[np.float32], autoreset: str
    ) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """A batch of one: ``step`` of its env with ``action`` (shape (action_dim,)), its
        results in new arrays (the core's ``step_one``: a single env's step is short enough
        that passing every buffer costs a visible share of it)."""
        with self._lock:
            obs, reward, terminated, truncated, row = core.step_one(action, autoreset)
        return obs, reward, terminated, truncated, info_of_row(row)


def info_of_row(row: NDArray[np.float64]) -> dict[str, Any]:
    """One env's ``info`` from its row of the core's info buffer, which the dict takes over
    (its array entries are views of it). A few microseconds per step of a single env, so as
    few numpy calls as there can be."""
    values = row.tolist()  # one conversion for every scalar entry
    info = _ONE_KEYS.copy()
    for key, at in _ONE_FLOATS:
        info[key] = values[at]
    for key, at, decode in _ONE_DECODED:
        info[key] = decode(values[at])
    for key, start, end in _ONE_ARRAYS:
        info[key] = row[start:end]
    return info
