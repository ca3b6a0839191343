"""The package builds as a manylinux2014 wheel that works without the source tree, its scripts
run from the installed package, and a source build without Rust stops with a message."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

SMOKE = """
import gymnasium as gym
import drift_env
from drift_env.baselines import SlidingModePolicy
assert drift_env.__file__.startswith({site!r}), drift_env.__file__
env = gym.make("DriftCornering-v0", scenario="a")
obs, _ = env.reset(seed=0)
obs, reward, terminated, truncated, info = env.step(SlidingModePolicy().predict(obs)[0])
assert 0 <= reward <= 1 and not terminated
print("ok")
"""


@pytest.mark.slow
def test_manylinux_wheel_installs_and_runs(tmp_path):
    bin_dir = Path(sys.executable).parent
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    subprocess.run(
        [
            str(bin_dir / "maturin"),
            "build",
            "--release",
            "--zig",
            "--compatibility",
            "manylinux2014",
            "-o",
            str(tmp_path),
        ],
        cwd=ROOT,
        env=env,
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("*.whl")
    assert "manylinux2014_x86_64" in wheel.name and "abi3" in wheel.name
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    # The installed wheel, not the source tree, must be what imports (the cwd is elsewhere).
    run = subprocess.run(
        [sys.executable, "-c", SMOKE.format(site=str(site))],
        cwd=tmp_path,
        env={**env, "PYTHONPATH": str(site)},
        check=True,
        capture_output=True,
        text=True,
    )
    assert run.stdout.strip() == "ok"

    # The scripts of training/ run from the installed package as commands: the evaluation of
    # the shipped policies writes its tables into the working folder and no docs anywhere. It
    # needs no PyTorch or stable-baselines3 (the policies are plain arrays): here both fail to
    # import, as without the train extra.
    blocked = tmp_path / "without_train_extra"
    blocked.mkdir()
    for module in ("torch", "stable_baselines3"):
        (blocked / f"{module}.py").write_text(f"raise ImportError('{module} is not installed')\n")
    script = site / "bin" / "drift-evaluate"
    argv = [str(script), "--episodes", "2", "--suites", "b_paper", "--no-figures", "--out", "res"]
    path = f"{blocked}{os.pathsep}{site}"
    run = subprocess.run(argv, cwd=tmp_path, env={**env, "PYTHONPATH": path}, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "ppo_nominal" in (tmp_path / "res" / "summary.md").read_text()
    assert not (site / "docs").exists() and not (site / "README.md").exists()
    for command in ("drift-train", "drift-reproduce-paper", "drift-bench"):
        assert (site / "bin" / command).exists(), command


@pytest.mark.slow
def test_a_source_build_without_cargo_says_so_instead_of_fetching_rust(tmp_path):
    without_cargo = os.pathsep.join(d for d in os.environ["PATH"].split(os.pathsep) if not (Path(d) / "cargo").exists())
    run = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-build-isolation", "--no-deps", "-w", str(tmp_path), str(ROOT)],
        env={**os.environ, "PATH": without_cargo},
        capture_output=True,
        text=True,
    )
    assert run.returncode != 0 and "DRIFT_ENV_FETCH_RUST=1" in run.stdout + run.stderr
    assert not list(tmp_path.glob("*.whl"))
