"""Cross-check of the Rust physics against the independent NumPy/Python implementation."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.python_model import rollout as python_rollout
from drift_env import VehicleParams, rollout
from drift_env.scenarios import PAPER_CASES


@pytest.mark.parametrize("case", ["a", "b"])
def test_same_trajectories_within_1e_9(case):
    params = VehicleParams.paper()
    spec = PAPER_CASES[case]
    eq = spec.equilibrium(params)
    torques = np.random.default_rng(0).uniform(-3000, 3000, size=(100, 2))
    got = rollout(params, eq.steering, spec.start(eq), torques, 0.01)
    want = np.array(python_rollout(params.to_dict(), eq.steering, spec.start(eq), torques, 0.01))
    rel = np.abs(got - want) / np.maximum(np.abs(want), 1.0)
    assert rel.max() < 1e-9, rel.max()
