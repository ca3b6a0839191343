"""The timed workloads of ``benchmarks/run.py``, one definition for both of its uses.

``run.py`` imports them to time this build. Run as a script, this file times them in whichever
``drift_env`` its interpreter imports:

    python benchmarks/workloads.py STEPS_SCALE NAME...

It prints one JSON object, ``{NAME: rate}``, one repeat each. With ``PYTHONPATH`` set to
another build's package folder, that is the other build. So this file uses only the API
that every build since the batched core has: ``gymnasium.make``, ``gymnasium.make_vec``,
``DriftVecEnv`` and the core's ``bench``.

Workload: a 10 ms control step with uniform random actions in [-1, 1] (full +-5 kN m torques
switching every step: wheels lock, reverse and spin, the integrator's hardest regime), resets
included. Batched workloads at the same N start from the same seed and take the same actions.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import drift_env  # noqa: F401  (registers the envs)


def median_rate(fn: Callable[[], object], steps_per_call: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        rates.append(steps_per_call / (time.perf_counter() - start))
    return statistics.median(rates)


def single_env(env_id: str, steps: int, repeats: int, **kwargs) -> float:
    """Env steps/s through ``gymnasium.make`` (its standard wrappers included)."""
    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]

    def run():
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()

    return median_rate(run, steps, repeats)


def batch_actions(n: int, steps: int, width: int = 2) -> np.ndarray:
    """The batched workload: the same uniform random actions for every batched row."""
    return np.random.default_rng(0).uniform(-1, 1, size=(steps, n, width)).astype(np.float32)


def fresh_vector_env(n: int, threads: bool, env_id: str = "DriftCornering-v0", **kwargs):
    venv = gym.make_vec(env_id, num_envs=n, threads=threads, **kwargs)
    venv.reset(seed=0)
    return venv


def batched_rate(make_env: Callable[[], object], n: int, steps: int, repeats: int) -> float:
    """Median env steps/s of ``make_env()``'s step; each repeat a fresh env on the same actions."""
    rates = []
    for _ in range(repeats):
        venv = make_env()
        space = getattr(venv, "single_action_space", venv.action_space)
        actions = batch_actions(n, steps, space.shape[0])
        start = time.perf_counter()
        for a in actions:
            venv.step(a)
        rates.append(steps * n / (time.perf_counter() - start))
    return statistics.median(rates)


def vector_env(n: int, steps: int, repeats: int, threads: bool, env_id: str = "DriftCornering-v0", **kwargs) -> float:
    """Env steps/s of the vector env's step through ``gymnasium.make_vec`` (``kwargs``: its keywords)."""
    return batched_rate(lambda: fresh_vector_env(n, threads, env_id, **kwargs), n, steps, repeats)


def sb3_env(n: int, steps: int, repeats: int) -> float:
    """Env steps/s of the stable-baselines3 adapter's step (what PPO steps)."""
    from drift_env.sb3 import DriftVecEnv

    def make():
        venv = DriftVecEnv(n_envs=n, seed=0)
        venv.reset()
        return venv

    return batched_rate(make, n, steps, repeats)


def kernel(n: int, steps: int, repeats: int, threads: bool, lanes: bool = True) -> float:
    """The same work as ``vector_env`` (same seed, same actions) stepped inside Rust; with
    ``lanes=False`` on the scalar integrator instead of the SIMD lanes."""
    actions = batch_actions(n, steps)

    def one() -> float:
        core = fresh_vector_env(n, threads).unwrapped._core
        if not lanes:
            core.set_lanes(False)
        return steps * n / core.bench(actions)

    return statistics.median(one() for _ in range(repeats))


def reset_rate(env_id: str, n: int, resets: int) -> float:
    """Env resets/s of a vector env of ``n`` envs on one thread: each reset draws new targets and
    solves their equilibria (a course's: every leg's and ramp's)."""
    venv = gym.make_vec(env_id, num_envs=n, threads=False)
    venv.reset(seed=0)
    start = time.perf_counter()
    for k in range(resets):
        venv.reset(seed=k + 1)
    return resets * n / (time.perf_counter() - start)


def batched_steps(n: int, scale: float) -> int:
    """Control steps of a batched workload of N envs: about 20,000 env steps at full scale."""
    return max(2, int(scale * max(20, 20_000 // max(n, 1))))


def single_steps(scale: float) -> int:
    return int(2_000 * scale)


COMPARED: dict[str, tuple[str, Callable[[float], float]]] = {
    "single": (
        "DriftCornering-v0 via gymnasium.make",
        lambda scale: single_env("DriftCornering-v0", single_steps(scale), 1),
    ),
    "vector": (
        "vector env via make_vec, N = 1024, one thread",
        lambda scale: vector_env(1024, batched_steps(1024, scale), 1, threads=False),
    ),
    "course": (
        "DriftCourse-v0 via make_vec, N = 256, one thread",
        lambda scale: vector_env(256, batched_steps(256, scale), 1, False, "DriftCourse-v0"),
    ),
    "four wheel": (
        'vector env via make_vec, N = 1024, one thread, model="four_wheel"',
        lambda scale: vector_env(1024, batched_steps(1024, scale), 1, False, model="four_wheel"),
    ),
    "sb3": (
        "stable-baselines3 DriftVecEnv, N = 16 (PPO's)",
        lambda scale: sb3_env(16, batched_steps(16, scale), 1),
    ),
    "kernel": (
        "raw Rust kernel, N = 1024, one thread",
        lambda scale: kernel(1024, batched_steps(1024, scale), 1, threads=False),
    ),
    "reset": (
        "reset of DriftCornering-v0 via make_vec, N = 256, one thread (env resets/s)",
        lambda scale: reset_rate("DriftCornering-v0", 256, max(1, round(4 * scale))),
    ),
    "course reset": (
        "reset of DriftCourse-v0 via make_vec, N = 16, one thread (env resets/s)",
        lambda scale: reset_rate("DriftCourse-v0", 16, max(1, round(4 * scale))),
    ),
}
"""The workloads timed against an earlier build: key -> (row name, one repeat at a steps scale).
The rates are env steps/s, the resets' env resets/s."""


if __name__ == "__main__":
    scale = float(sys.argv[1])
    print(json.dumps({key: COMPARED[key][1](scale) for key in sys.argv[2:]}))
