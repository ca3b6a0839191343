"""The paper's controllers through the Python API."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

import drift_env
from drift_env import ControllerDesignError, InvalidArgumentError, SlidingModeController, rollout
from drift_env._core import sliding_mode_torques
from drift_env.scenarios import PAPER_CASES


@pytest.fixture(scope="module", params=["a", "b"])
def case(request):
    case = PAPER_CASES[request.param]
    return case, case.equilibrium()


def test_riccati_solution_agrees_with_scipy(case):
    _, eq = case
    ctrl = SlidingModeController(eq)
    assert ctrl.riccati_residual < 1e-9
    p_ref = scipy.linalg.solve_continuous_are(ctrl.a, ctrl.b, np.diag(ctrl.q), np.diag(ctrl.r))
    np.testing.assert_allclose(ctrl.riccati_solution, p_ref, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(ctrl.gains, np.diag(1 / np.array(ctrl.r)) @ ctrl.b.T @ p_ref, rtol=1e-8, atol=1e-10)
    eig = ctrl.closed_loop_eigenvalues
    np.testing.assert_allclose(
        np.sort(eig.real), np.sort(np.linalg.eigvals(ctrl.a - ctrl.b @ ctrl.gains).real), rtol=1e-9
    )
    assert np.all(eig.real < 0)


def test_default_weights_and_overrides(case):
    _, eq = case
    ctrl = SlidingModeController(eq)
    assert ctrl.q == (1.0, 10.0, 10.0) and ctrl.r == (10.0, 10.0)
    assert ctrl.lam == 1000.0 and ctrl.torque_limit == 5000.0
    stiffer = SlidingModeController(eq, q=[10, 100, 100])
    assert np.abs(stiffer.gains).max() > np.abs(ctrl.gains).max()
    assert ctrl.equilibrium.steering == eq.steering


def test_torques_single_and_batched(case):
    paper_case, eq = case
    ctrl = SlidingModeController(eq)
    start = paper_case.start(eq)
    single = ctrl.torques(start)
    assert single.shape == (2,)
    batch = ctrl.torques(np.stack([start, eq.state, start]))
    assert batch.shape == (3, 2)
    np.testing.assert_array_equal(batch[0], single)
    # At the equilibrium the controller returns the equilibrium torques.
    np.testing.assert_allclose(batch[1], [eq.torque_front, eq.torque_rear], rtol=1e-9)
    assert np.all(np.abs(batch) <= 5000.0)


def test_one_call_for_many_controllers_equals_each_controllers_own():
    (case_a, eq_a), (case_b, eq_b) = ((PAPER_CASES[c], PAPER_CASES[c].equilibrium()) for c in "ab")
    controllers = [SlidingModeController(eq_a), SlidingModeController(eq_b), SlidingModeController(eq_a)]
    states = np.stack([case_a.start(eq_a), case_b.start(eq_b), eq_a.state])
    batch = sliding_mode_torques(controllers, states)
    assert batch.shape == (3, 2)
    for ctrl, state, torques in zip(controllers, states, batch, strict=True):
        np.testing.assert_array_equal(torques, ctrl.torques(state))
    for bad in (states[:2], states[:, :4], states[0]):
        with pytest.raises(InvalidArgumentError, match="states"):
            sliding_mode_torques(controllers, bad)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"lam": 0.0}, InvalidArgumentError, "lam"),
        ({"torque_limit": -1.0}, InvalidArgumentError, "torque_limit"),
        ({"q": [1.0, 2.0]}, InvalidArgumentError, "q"),
        ({"r": [0.0, 1.0]}, InvalidArgumentError, "r"),
        ({"q": [1.0, -1.0, 1.0]}, InvalidArgumentError, "q"),
    ],
)
def test_bad_controller_arguments(case, kwargs, error, match):
    _, eq = case
    with pytest.raises(error, match=match):
        SlidingModeController(eq, **kwargs)


def test_bad_states(case):
    _, eq = case
    ctrl = SlidingModeController(eq)
    for bad in [np.zeros(4), np.zeros((2, 4)), [7.0, math.nan, 1.0, 20.0, 20.0]]:
        with pytest.raises(ValueError, match="state"):
            ctrl.torques(np.asarray(bad, dtype=float))


def test_simulate_rejects_absurd_step_counts(case):
    paper_case, eq = case
    with pytest.raises(ValueError, match="steps"):
        SlidingModeController(eq).simulate(paper_case.start(eq), 10**12, 0.01)


def test_controller_design_failure_reaches_python_typed(case):
    """A design the Riccati solver cannot do raises ControllerDesignError (a DriftError), not
    a bare RuntimeError, through the bindings' one error mapping."""
    _, eq = case
    with pytest.raises(ControllerDesignError, match="R is singular") as failure:
        SlidingModeController(eq, r=[1e-300, 1e-300])
    assert isinstance(failure.value, drift_env.DriftError)


def final_second_errors(rows, eq, rate_hz):
    tail = rows[-int(rate_hz) :]
    return (
        np.abs(tail[:, 0] - eq.speed).max(),
        np.degrees(np.abs(tail[:, 1] - eq.sideslip).max()),
        np.abs(tail[:, 2] - eq.yaw_rate).max(),
    )


@pytest.mark.parametrize("model", ["base", "suspension"])
def test_paper_starts_settle_at_1khz(case, model):
    paper_case, eq = case
    rows, torques = SlidingModeController(eq).simulate(paper_case.start(eq), 5000, 1e-3, model=model)
    dv, dbeta_deg, dr = final_second_errors(rows, eq, 1000)
    assert dv < 0.05 and dbeta_deg < 0.5 and dr < 0.02, (dv, dbeta_deg, dr)
    assert torques.shape == (5000, 2)


@pytest.mark.parametrize("model", ["base", "suspension"])
def test_paper_starts_hold_at_100hz(case, model):
    paper_case, eq = case
    rows, _ = SlidingModeController(eq).simulate(paper_case.start(eq), 500, 1e-2, model=model)
    _, dbeta_deg, _ = final_second_errors(rows, eq, 100)
    assert dbeta_deg < 1.5
    assert np.degrees(np.abs(rows[:, 1])).max() < 90


def test_without_feedback_both_cases_fail():
    for name in "ab":
        case = PAPER_CASES[name]
        eq = case.equilibrium()
        rows = rollout(
            eq.params, eq.steering, case.start(eq), np.tile([eq.torque_front, eq.torque_rear], (500, 1)), 0.01
        )
        if name == "b":
            assert np.degrees(np.abs(rows[:, 1])).max() > 90
        else:
            dv, dbeta_deg, dr = final_second_errors(rows, eq, 100)
            assert dv > 0.25 or dbeta_deg > 2 or dr > 0.1
