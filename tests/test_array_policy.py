"""Policies as plain arrays: they act as their SB3 models do, without PyTorch, bit for bit
alike whatever SIMD NumPy dispatches to, and a run folder loads without unpickling."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drift_env.array_policy import ArrayPolicy, exp_nonpositive, tanh
from drift_env.baselines import (
    POLICY_DIR,
    POLICY_FILE,
    SHIPPED_VARIANTS,
    PPOPolicy,
    ResidualPolicy,
    load_ppo,
    policy_of_run,
)
from drift_env.errors import InvalidArgumentError, UntrustedFileError


def observations(width: int, n: int = 200) -> np.ndarray:
    return (np.random.default_rng(0).normal(size=(n, width)) * 3).astype(np.float32)


def test_tanh_and_exp_from_basic_operations_are_within_a_few_ulp():
    x = np.concatenate([np.linspace(-30, 30, 100_001), np.geomspace(1e-300, 1, 2000), -np.geomspace(1e-300, 1, 2000)])
    reference = np.tanh(x)
    assert np.max(np.abs(tanh(x) - reference) / np.spacing(np.abs(reference))) <= 4
    assert np.array_equal(tanh(np.array([0.0, -0.0, 1e308, -np.inf])), [0.0, -0.0, 1.0, -1.0])
    u = -np.linspace(0, 700, 100_001)
    assert np.max(np.abs(exp_nonpositive(u) - np.exp(u)) / np.spacing(np.exp(u))) <= 2


@pytest.mark.parametrize("variant", SHIPPED_VARIANTS)
def test_each_shipped_array_policy_acts_as_its_sb3_model(variant):
    stem = POLICY_DIR / f"ppo_{variant}"
    arrays = ArrayPolicy.load(stem.with_suffix(".npz"))
    sb3 = PPOPolicy.load(stem.with_suffix(".zip"), POLICY_DIR / f"{stem.name}_vecnormalize.pkl", trusted=True)
    obs = observations(arrays.obs_dim)
    # PyTorch ran the float32 forward pass the policy trained with; the arrays run float64.
    np.testing.assert_allclose(arrays.predict(obs)[0], sb3.predict(obs)[0], atol=2e-6)
    single, _ = arrays.predict(obs[3])
    assert np.array_equal(single, arrays.predict(obs)[0][3])  # a row is computed alike in any batch


SIMD_PROBE = """
import sys
import numpy as np
from drift_env.baselines import load_ppo
obs = (np.random.default_rng(0).normal(size=(200, {width})) * 3).astype(np.float32)
sys.stdout.buffer.write(load_ppo({variant!r}).correction.predict(obs)[0].tobytes())
"""


def test_actions_are_bit_identical_whatever_simd_numpy_dispatches():
    """NumPy picks AVX-512, AVX2 or SSE kernels at run time by CPU; its own tanh differs between
    them in the last bits (the reason a PyTorch or np.tanh forward pass is not reproducible
    across CPUs). With the dispatch capped at the x86-64 baseline the actions are the same."""
    variant = "small_residual_narrow_reward"
    out = []
    for disabled in ("", "X86_V4 X86_V3 AVX512_ICL AVX512_SPR"):
        env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": disabled}
        probe = SIMD_PROBE.format(width=13, variant=variant)
        out.append(subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, check=True).stdout)
    assert len(out[0]) == 200 * 2 * 4 and out[0] == out[1]


def test_shipped_policies_act_without_pytorch_or_stable_baselines3():
    probe = """
import sys
sys.modules["torch"] = None  # any import of them fails
sys.modules["stable_baselines3"] = None
import numpy as np
from drift_env.baselines import load_ppo
from drift_env.envs import DriftCorneringEnv
obs, _ = DriftCorneringEnv(scenario="b").reset(seed=0)
for variant in ("nominal", "small_residual_narrow_reward"):
    action, _ = load_ppo(variant).predict(obs)
    assert action.shape == (2,) and action.dtype == np.float32
print("ok")
"""
    run = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr


class _Trap:
    """Unpickling this writes a marker file: what a booby-trapped pickle would run."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (Path.write_text, (self.marker, "ran"))


def _run_folder(tmp_path: Path, marker: Path, with_arrays: bool) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(POLICY_DIR / "ppo_nominal.zip", run / "best_model.zip")
    (run / "vecnormalize.pkl").write_bytes(pickle.dumps(_Trap(marker)))
    if with_arrays:
        shutil.copy(POLICY_DIR / "ppo_nominal.npz", run / POLICY_FILE)
    return run


def test_a_booby_trapped_pickle_in_a_run_folder_does_not_run(tmp_path):
    from training import evaluate

    marker = tmp_path / "marker"
    run = _run_folder(tmp_path, marker, with_arrays=False)
    with pytest.raises(UntrustedFileError, match="trusted=True"):
        policy_of_run(run)
    with pytest.raises(UntrustedFileError, match="--trusted"):
        evaluate.main(["--episodes", "1", "--out", str(tmp_path / "res"), "--ppo", str(run), "--suites", "b_paper"])
    assert not marker.exists()
    # With the arrays beside them the pickles are never opened.
    (tmp_path / "second").mkdir()
    folder = _run_folder(tmp_path / "second", marker, with_arrays=True)
    obs = observations(13)
    np.testing.assert_array_equal(policy_of_run(folder).predict(obs)[0], load_ppo("nominal").predict(obs)[0])
    assert not marker.exists()
    # Said trusted, the pickle is unpickled, and so it runs: the flag is what stands in between.
    with pytest.raises(AttributeError):
        policy_of_run(run, trusted=True)
    assert marker.read_text() == "ran"


def test_a_run_without_its_normalisation_is_refused_unless_it_saw_raw_observations(tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(POLICY_DIR / "ppo_nominal.zip", run / "best_model.zip")
    with pytest.raises(FileNotFoundError, match="raw_observations=True"):
        policy_of_run(run, trusted=True)
    policy = policy_of_run(run, trusted=True, raw_observations=True)
    assert isinstance(policy, PPOPolicy) and np.all(policy.obs_std == 1.0)


def test_the_residual_variants_carry_their_config_in_the_file():
    policy = load_ppo("small_residual_narrow_reward")
    assert isinstance(policy, ResidualPolicy) and isinstance(policy.correction, ArrayPolicy)
    assert policy.scale == policy.correction.config["residual_scale"] == 0.1
    assert isinstance(load_ppo("nominal"), ArrayPolicy)


def test_a_policy_file_of_another_format_or_shape_is_refused(tmp_path):
    policy = ArrayPolicy.load(POLICY_DIR / "ppo_nominal.npz")
    policy.save(tmp_path / "p.npz")
    with np.load(tmp_path / "p.npz") as data:
        arrays = dict(data)
    np.savez(tmp_path / "future.npz", **{**arrays, "format_version": np.array(99)})
    with pytest.raises(InvalidArgumentError, match="format_version 99"):
        ArrayPolicy.load(tmp_path / "future.npz")
    np.savez(tmp_path / "bad.npz", **{**arrays, "hidden_1_weight": arrays["hidden_1_weight"][:, :5]})
    with pytest.raises(InvalidArgumentError, match="layer 1"):
        ArrayPolicy.load(tmp_path / "bad.npz")
    with pytest.raises(FileNotFoundError):
        ArrayPolicy.load(tmp_path / "none.npz")
