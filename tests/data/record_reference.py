"""Records the env's outputs for fixed seeds and actions: the reference of
``tests/test_bit_identity.py``.

    python tests/data/record_reference.py     # rewrites tests/data/reference_trajectories.npz

The committed recording was made before the env's code was restructured; rerunning this
script overwrites it, so only do that on purpose (a behaviour change the commit explains).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

RECORDING = Path(__file__).with_name("reference_trajectories.npz")

INFO_KEYS = ("state", "target", "torques", "reward_narrow", "reward_wide", "reward_effort")


def _actions(seed: int, shape: tuple[int, ...]) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=shape).astype(np.float32)


def vector_case(steps: int, num_envs: int, seed: int, **kwargs) -> dict[str, np.ndarray]:
    import gymnasium as gym

    import drift_env  # noqa: F401  (registers the env)

    # The recording is of same-step autoresets (final_obs), as it was made before NextStep was the default.
    venv = gym.make_vec("DriftCornering-v0", num_envs=num_envs, autoreset_mode="SameStep", **kwargs)
    obs, _ = venv.reset(seed=seed)
    out: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": [], "final_obs": []}
    out.update({k: [] for k in INFO_KEYS})
    for a in _actions(seed, (steps, num_envs, 2)):
        obs, reward, terminated, truncated, info = venv.step(a)
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["terminated"].append(terminated)
        out["truncated"].append(truncated)
        final = np.zeros_like(obs)
        for i in np.flatnonzero(terminated | truncated):
            final[i] = info["final_obs"][i]
        out["final_obs"].append(final)
        for k in INFO_KEYS:
            out[k].append(info[k])
    return {k: np.asarray(v) for k, v in out.items()}


def sb3_case(steps: int, num_envs: int, seed: int, **kwargs) -> dict[str, np.ndarray]:
    from drift_env.sb3 import DriftVecEnv

    venv = DriftVecEnv(n_envs=num_envs, seed=seed, **kwargs)
    out: dict[str, list] = {"obs": [venv.reset()], "reward": [], "done": [], "terminal_obs": []}
    for a in _actions(seed, (steps, num_envs, 2)):
        obs, reward, done, infos = venv.step(a)
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["done"].append(done)
        out["terminal_obs"].append([info.get("terminal_observation", np.zeros_like(obs[0])) for info in infos])
    return {k: np.asarray(v) for k, v in out.items()}


def single_case(steps: int, seed: int, policy: str, **kwargs) -> dict[str, np.ndarray]:
    from drift_env.baselines import SlidingModePolicy
    from drift_env.envs import DriftCorneringEnv

    env = DriftCorneringEnv(**kwargs)
    obs, _ = env.reset(seed=seed)
    controller = SlidingModePolicy(params=kwargs.get("params", "paper")) if policy == "sliding_mode" else None
    random_actions = _actions(seed, (steps, 2))
    out: dict[str, list] = {"obs": [obs], "reward": [], "terminated": [], "truncated": []}
    out.update({k: [] for k in INFO_KEYS})
    for k in range(steps):
        action = controller.predict(obs)[0] if controller is not None else random_actions[k]
        obs, reward, terminated, truncated, info = env.step(action)
        out["reward"].append(reward)
        out["terminated"].append(terminated)
        out["truncated"].append(truncated)
        for key in INFO_KEYS:
            out[key].append(info[key])
        if terminated or truncated:
            obs, _ = env.reset()
        out["obs"].append(obs)
    return {k: np.asarray(v) for k, v in out.items()}


CASES = {
    "vector_random": lambda: vector_case(700, 6, 0),
    "vector_a_suspension_randomised": lambda: vector_case(
        300,
        4,
        1,
        scenario="a",
        model="suspension",
        friction_scale=(0.8, 1.05),
        mass_scale=(0.9, 1.3),
        start_factors={"speed": (0.85, 1.2), "sideslip": (0.5, 2.0), "yaw_rate": (0.85, 1.2)},
    ),
    "vector_b_50hz": lambda: vector_case(
        250,
        3,
        2,
        scenario="b",
        control_hz=50.0,
        episode_seconds=2.0,
        max_episode_steps=100,
        start_noise=0,
    ),
    "sb3_random_family": lambda: sb3_case(
        600,
        4,
        3,
        random_family={"radius": (6.0, 12.0), "speed": (5.0, 9.0)},
        torque_limit=4000.0,
        reward_narrow=0.5,
        reward_wide=0.3,
        reward_effort=0.2,
    ),
    "single_b_sliding_mode": lambda: single_case(600, 4, "sliding_mode", scenario="b", model="suspension"),
    "single_explicit_triple": lambda: single_case(
        400,
        5,
        "random",
        scenario=(10.0, 8.0, math.radians(-20.0)),
        params="physical",
        start_noise={"speed": 1.0, "sideslip": 0.1, "yaw_rate": 0.2},
        speed_floor=2.0,
        reward_narrow_scale=(0.4, 0.1, 0.3),
        reward_wide_scale=(3.0, 0.4, 0.6),
    ),
}


def record() -> dict[str, np.ndarray]:
    arrays = {}
    for name, run in CASES.items():
        for key, value in run().items():
            arrays[f"{name}/{key}"] = value
    return arrays


if __name__ == "__main__":
    np.savez_compressed(RECORDING, **record())
    print(f"wrote {RECORDING} ({RECORDING.stat().st_size / 1e3:.0f} kB)")
