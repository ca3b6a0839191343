"""Cross-check of the Rust physics against the independent NumPy/Python implementation."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.python_model import PythonModel
from benchmarks.python_model import rollout as python_rollout
from drift_env import VehicleParams, _core, rollout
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


def random_states(rng: np.random.Generator, n: int) -> np.ndarray:
    """(V_x, V_y, r, omega_F, omega_R, X, Y, psi): forward, sideways and backward motion, with
    wheels rolling, locked (omega = 0), creeping under the slip floor and turning backwards."""
    x = np.zeros((n, 8))
    x[:, 0] = rng.uniform(-3.0, 15.0, n)
    x[:, 1] = rng.uniform(-8.0, 8.0, n)
    x[:, 2] = rng.uniform(-2.0, 2.0, n)
    for k in (3, 4):
        kind = rng.integers(0, 4, n)
        rolling = x[:, 0] / 0.3 * rng.uniform(0.5, 1.5, n)
        x[:, k] = np.select(
            [kind == 0, kind == 1, kind == 2], [rolling, 0.0, rng.uniform(-0.3, 0.3, n)], rng.uniform(-30.0, 0.0, n)
        )
    x[:, 7] = rng.uniform(-np.pi, np.pi, n)
    x[: n // 10, 0] = 0.0  # V_x exactly 0
    return x


def test_same_rates_at_random_states():
    """The right-hand sides agree state by state (fastmath's atan and sin are within a few ulp
    of the library's), including V_x <= 0 and locked or reversing wheels."""
    rng = np.random.default_rng(42)
    params = VehicleParams.paper()
    states = random_states(rng, 400)
    steerings = rng.uniform(-0.7, 0.7, len(states))
    torques = rng.uniform(-5000.0, 5000.0, (len(states), 2))
    for x, steering, u in zip(states, steerings, torques, strict=True):
        got = _core.rates(params, float(steering), x, (float(u[0]), float(u[1])))
        want = np.array(PythonModel(params.to_dict(), float(steering)).rates(list(x), tuple(u)))
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(
            got, want, rtol=1e-11, atol=1e-9, err_msg=f"state {x}, steering {steering}, torques {u}"
        )
    assert (states[:, 0] <= 0).sum() > 50 and (states[:, 3] == 0).sum() > 50 and (states[:, 4] < 0).sum() > 50
