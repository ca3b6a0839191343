"""The physics core through its Python API: presets, steady states, rollouts, errors."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

import drift_env
from drift_env import (
    DriftError,
    InvalidArgumentError,
    InvalidParameterError,
    NoSteadyStateError,
    VehicleParams,
    rollout,
    steady_states,
)
from drift_env.scenarios import PAPER_CASES

PAPER = VehicleParams.paper()
STEERING_TOL_DEG = 0.1
TORQUE_TOL_REL = 0.01


def paper_case(name: str) -> drift_env.Equilibrium:
    """The paper's Table II case, picked by its description (independently of the
    drifting-equilibrium rule): (a) small steering with T_R > 0, (b) the counter-steer one."""
    candidates = steady_states(*PAPER_CASES[name].triple, PAPER)
    if name == "a":
        return next(e for e in candidates if abs(e.steering) < math.radians(10) and e.torque_rear > 0)
    return next(e for e in candidates if e.steering < 0 and e.torque_rear > 0)


@pytest.mark.parametrize("name", sorted(PAPER_CASES))
def test_table_ii(name):
    delta_deg, tf, tr = PAPER_CASES[name].table_ii
    eq = paper_case(name)
    assert drift_env.drifting_equilibrium(*PAPER_CASES[name].triple, PAPER).steering == eq.steering
    assert abs(math.degrees(eq.steering) - delta_deg) < STEERING_TOL_DEG
    assert abs(eq.torque_front - tf) < TORQUE_TOL_REL * abs(tf)
    assert abs(eq.torque_rear - tr) < TORQUE_TOL_REL * abs(tr)
    assert not eq.is_stable
    assert eq.eigenvalues.dtype == np.complex128 and eq.eigenvalues.shape == (5,)
    assert np.sum(eq.eigenvalues.real > 0) == 2
    slip = eq.slip_model_eigenvalues
    assert slip.shape == (3,) and np.any((slip.real > 0) & (slip.imag != 0))


def test_equilibrium_attributes_are_consistent():
    eq = paper_case("a")
    assert eq.radius == 7.0 and eq.speed == 7.0
    assert eq.yaw_rate == pytest.approx(1.0)
    assert eq.drivetrains == ("RWD", "AWD")
    # omega = V_x / ((1 + s_x) r) at the rear, where V_Rx = V cos(beta).
    assert eq.omega_rear == pytest.approx(7 * math.cos(eq.sideslip) / (1 + eq.slip_rear) / 0.3)
    assert eq.torque_rear == pytest.approx(eq.force_rear[0] * 0.3)
    assert eq.load_front + eq.load_rear == pytest.approx(1450 * 10)
    np.testing.assert_array_equal(eq.state, [eq.speed, eq.sideslip, eq.yaw_rate, eq.omega_front, eq.omega_rear])
    assert eq.params == PAPER
    assert "unstable" in repr(eq)


def test_equilibrium_is_a_fixed_point_of_the_rollout():
    for name in "ab":
        eq = paper_case(name)
        torques = np.tile([eq.torque_front, eq.torque_rear], (10, 1))
        rows = rollout(PAPER, eq.steering, eq.state, torques, 0.01)
        # Unstable, but over 0.1 s the drift from an exact equilibrium stays at rounding level.
        np.testing.assert_allclose(rows[:, :5], np.tile(eq.state, (11, 1)), rtol=1e-9, atol=1e-9)


def test_presets_and_overrides():
    assert VehicleParams().gravity == 9.81
    assert VehicleParams.paper().gravity == 10.0
    assert VehicleParams.physical() == VehicleParams()
    heavy = PAPER.replace(mass=1740.0)
    assert heavy.mass == 1740.0 and heavy.tire_d == PAPER.tire_d and PAPER.mass == 1450.0
    assert set(PAPER.to_dict()) == set(VehicleParams.field_names)
    assert "mass=1450" in repr(PAPER)
    assert pickle.loads(pickle.dumps(heavy)) == heavy
    with pytest.raises(AttributeError):
        PAPER.not_a_field  # noqa: B018


def test_every_field_round_trips_under_its_own_name():
    """Distinct values for every field: a swapped pair (front/rear, or two neighbours in the
    field list) in replace, to_dict, attribute access, pickle or the core's settings reader
    would show."""
    paper = PAPER.to_dict()
    distinct = {name: paper[name] * (1.0 + 0.003 * k) for k, name in enumerate(VehicleParams.field_names)}
    p = PAPER.replace(**distinct)
    assert p.to_dict() == distinct
    for name, value in distinct.items():
        assert getattr(p, name) == value, name
    assert pickle.loads(pickle.dumps(p)).to_dict() == distinct
    from drift_env.envs import DriftCorneringEnv

    env = DriftCorneringEnv(scenario="b", params=p)
    assert env._core.plant_params(0).to_dict() == distinct


@pytest.mark.parametrize(
    ("overrides", "name"),
    [
        ({"mass": -1.0}, "mass"),
        ({"l_rear": 0.3}, "l_rear"),
        ({"tire_c": 2.5}, "tire_c"),
        ({"gravity": math.nan}, "gravity"),
        ({"masss": 1.0}, "masss"),
    ],
)
def test_bad_parameters_name_the_parameter(overrides, name):
    with pytest.raises(InvalidParameterError, match=name) as info:
        VehicleParams(**overrides)
    assert isinstance(info.value, ValueError) and isinstance(info.value, DriftError)


def test_wheelbase_that_makes_loads_negative_is_rejected():
    with pytest.raises(InvalidParameterError, match="negative normal load"):
        VehicleParams(cg_height=3.0)


def test_infeasible_triples_raise_typed_errors():
    with pytest.raises(NoSteadyStateError, match="mu"):
        steady_states(5.0, 20.0, -0.2)
    for args, name in [((0.0, 7.0, -0.2), "radius"), ((7.0, 0.0, -0.2), "speed"), ((7.0, 7.0, 1.6), "sideslip")]:
        with pytest.raises(InvalidArgumentError, match=name):
            steady_states(*args)


def test_rollout_shapes_and_suspension_columns():
    eq = paper_case("b")
    torques = np.zeros((20, 2))
    base = rollout(PAPER, eq.steering, eq.state, torques, 0.01)
    susp = rollout(PAPER, eq.steering, eq.state, torques, 0.01, model="suspension")
    assert base.shape == (21, 8) and susp.shape == (21, 12)
    assert base.dtype == np.float64
    np.testing.assert_array_equal(base[0, :5], eq.state)
    np.testing.assert_array_equal(susp[0, 8:], 0.0)
    assert np.all(np.isfinite(base)) and np.all(np.isfinite(susp))
    # Heading integrates the yaw rate.
    assert base[1, 7] == pytest.approx(0.01 * eq.yaw_rate, rel=0.05)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"initial_state": [7.0, 0.0, 1.0]}, "initial_state"),
        ({"torques": np.zeros((3, 3))}, "torques"),
        ({"torques": np.zeros(4)}, "torques"),
        ({"torques": [[0.0, math.nan]]}, "torques"),
        ({"initial_state": [7.0, math.inf, 1.0, 20.0, 20.0]}, "initial_state"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.01}, "dt"),
        ({"dt": math.nan}, "dt"),
        ({"model": "rigid"}, "model"),
        ({"steering": 2.0}, "steering"),
        ({"torques": [["a", "b"]]}, "torques"),
    ],
)
def test_rollout_rejects_bad_input(kwargs, match):
    args = {
        "params": PAPER,
        "steering": 0.05,
        "initial_state": [7.0, -0.18, 1.0, 22.0, 32.0],
        "torques": np.zeros((5, 2)),
        "dt": 0.01,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        rollout(**args)


def test_nothing_panics_on_random_input():
    """Random (often absurd) inputs either work or raise a DriftError: never a panic."""
    rng = np.random.default_rng(0)
    outcomes = {"ok": 0, "error": 0}
    for _ in range(300):
        try:
            R, V, beta = rng.uniform(-5, 40), rng.uniform(-5, 40), rng.uniform(-2, 2)
            steady_states(R, V, beta, PAPER)
            state = rng.uniform(-50, 50, size=5)
            torques = rng.uniform(-2e4, 2e4, size=(rng.integers(0, 4), 2))
            rows = rollout(
                PAPER,
                rng.uniform(-1.7, 1.7),
                state,
                torques,
                rng.uniform(-0.01, 0.05),
                model=rng.choice(["base", "suspension"]),
            )
            assert np.all(np.isfinite(rows))
            outcomes["ok"] += 1
        except DriftError:
            outcomes["error"] += 1
    assert outcomes["ok"] > 0 and outcomes["error"] > 0
