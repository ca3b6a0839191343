"""Speed of DriftCornering against its peers, in one table from one run.

    python -m benchmarks.run [--quick]

Workload: a 10 ms control step with uniform random actions in [-1, 1]^2 (full +-5 kN m
torques switching every step: wheels lock, reverse and spin, the integrator's hardest regime),
resets included. The vector-env, SB3 and raw-kernel rows at the same N start from the same seed
and take the same actions, so they do the same physics and differ only in the Python around it. Every figure is the median over repeats of env steps per second, with its
ratio to the pure-Python implementation of the same model and integrator measured in the same
run (``benchmarks/python_model.py``), so a noisy shared machine moves all rows together.

Rows: the pure-Python model; Gymnasium's Pendulum-v1 through ``gymnasium.make`` (the floor of
a minimal Python env); the single env through ``gymnasium.make``; the vector env through
``gymnasium.make_vec`` at N = 1 ... 4096 on one thread and on all cores; the stable-baselines3
adapter; the raw Rust kernel at N = 1 and 1024 (the same actions, no Python), so that the
Python-boundary overhead of the vector step is the ratio of the two.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import drift_env  # noqa: F401  (registers the env)
from benchmarks.python_model import PythonModel
from drift_env import VehicleParams, _core
from drift_env.scenarios import PAPER_CASES


def median_rate(fn, steps_per_call: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        rates.append(steps_per_call / (time.perf_counter() - start))
    return statistics.median(rates)


def python_model(steps: int, repeats: int) -> float:
    params = VehicleParams.paper()
    eq = PAPER_CASES["a"].equilibrium(params)
    start = PAPER_CASES["a"].start(eq)
    model = PythonModel(params.to_dict(), eq.steering)
    rng = np.random.default_rng(0)
    torques = rng.uniform(-5000, 5000, size=(steps, 2)).tolist()

    def run():
        v, b = start[0], start[1]
        x = [v * np.cos(b), v * np.sin(b), start[2], start[3], start[4], 0.0, 0.0, 0.0]
        for u in torques:
            x = model.advance(x, u, 0.01)
            if abs(np.arctan2(x[1], x[0])) >= np.pi / 2 or np.hypot(x[0], x[1]) < 1.0:
                x = [v * np.cos(b), v * np.sin(b), start[2], start[3], start[4], 0.0, 0.0, 0.0]

    return median_rate(run, steps, repeats)


def single_env(env_id: str, steps: int, repeats: int, **kwargs) -> float:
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


def batch_actions(n: int, steps: int) -> np.ndarray:
    """The batched workload: the same uniform random actions for every batched row."""
    return np.random.default_rng(0).uniform(-1, 1, size=(steps, n, 2)).astype(np.float32)


def fresh_vector_env(n: int, threads: bool):
    venv = gym.make_vec("DriftCornering-v0", num_envs=n, threads=threads)
    venv.reset(seed=0)
    return venv


def batched_rate(make_env, n: int, steps: int, repeats: int) -> float:
    """Median env steps/s of ``make_env()``'s step; each repeat a fresh env on the same actions."""
    actions = batch_actions(n, steps)
    rates = []
    for _ in range(repeats):
        venv = make_env()
        start = time.perf_counter()
        for a in actions:
            venv.step(a)
        rates.append(steps * n / (time.perf_counter() - start))
    return statistics.median(rates)


def vector_env(n: int, steps: int, repeats: int, threads: bool) -> float:
    return batched_rate(lambda: fresh_vector_env(n, threads), n, steps, repeats)


def sb3_env(n: int, steps: int, repeats: int) -> float:
    from drift_env.sb3 import DriftVecEnv

    def make():
        venv = DriftVecEnv(n_envs=n, seed=0)
        venv.reset()
        return venv

    return batched_rate(make, n, steps, repeats)


def kernel(n: int, steps: int, repeats: int, threads: bool) -> float:
    """The same work as ``vector_env`` (same seed, same actions) stepped inside Rust."""
    actions = batch_actions(n, steps)
    return statistics.median(
        steps * n / fresh_vector_env(n, threads).unwrapped._core.bench(actions) for _ in range(repeats)
    )


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory_per_env(n: int = 4096) -> tuple[float, int]:
    before = rss_bytes()
    venv = gym.make_vec("DriftCornering-v0", num_envs=n)
    venv.reset(seed=0)
    used = rss_bytes() - before
    del venv
    return used / n, used


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer steps and repeats (a smoke run)")
    args = parser.parse_args()
    reps = 3 if args.quick else 5
    scale = 0.2 if args.quick else 1.0

    def steps(n: int) -> int:
        return max(2, int(scale * max(20, 20_000 // max(n, 1))))

    rows: list[tuple[str, float]] = []
    base = python_model(int(200 * scale) + 10, reps)
    rows.append(("pure-Python model (same equations and integrator)", base))
    rows.append(("Pendulum-v1 via gymnasium.make", single_env("Pendulum-v1", int(20_000 * scale), reps)))
    rows.append(("DriftCornering-v0 via gymnasium.make", single_env("DriftCornering-v0", int(2_000 * scale), reps)))
    sizes = [1, 16, 256, 1024, 4096]
    for n in sizes:
        rows.append((f"vector env via make_vec, N = {n}, one thread", vector_env(n, steps(n), reps, threads=False)))
    for n in (1024, 4096):
        rows.append((f"vector env via make_vec, N = {n}, all cores", vector_env(n, steps(n), reps, threads=True)))
    for n in (16, 1024):
        rows.append((f"stable-baselines3 DriftVecEnv, N = {n}", sb3_env(n, steps(n), reps)))
    rows.append(("raw Rust kernel, N = 1", kernel(1, steps(1), reps, threads=False)))
    for n in (1024,):
        rows.append((f"raw Rust kernel, N = {n}, one thread", kernel(n, steps(n), reps, threads=False)))
        rows.append((f"raw Rust kernel, N = {n}, all cores", kernel(n, steps(n), reps, threads=True)))
    per_env, total = memory_per_env()

    print(f"\n{'workload':58s} {'env steps/s':>14s} {'x pure Python':>14s}")
    print(f"{'-' * 58} {'-' * 14} {'-' * 14}")
    for name, rate in rows:
        print(f"{name:58s} {rate:14,.0f} {rate / base:14.1f}")
    table = dict(rows)
    one = table["vector env via make_vec, N = 1024, one thread"]
    raw = table["raw Rust kernel, N = 1024, one thread"]
    print(
        f"\nPython-boundary overhead of the vector step at N = 1024: {100 * (raw / one - 1):.1f} % over the raw kernel"
    )
    single = table["DriftCornering-v0 via gymnasium.make"]
    print(
        f"Python share of a single env's step via gymnasium.make: "
        f"{100 * (1 - single / table['raw Rust kernel, N = 1']):.0f} %"
    )
    print(f"all cores / one thread at N = 1024: {table['vector env via make_vec, N = 1024, all cores'] / one:.2f}x")
    print(
        f"memory: {per_env:,.0f} bytes per env measured as RSS growth for 4096 envs ({total / 2**20:.1f} MB); "
        f"Rust state {_core.BatchEnv.bytes_per_env()} bytes per env"
    )
    print(f"cores: {os.cpu_count()}")


if __name__ == "__main__":
    main()
