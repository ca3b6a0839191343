"""Bad actions are refused, never reshaped or coerced; one env used from two threads never
mixes their results."""

from __future__ import annotations

import math
import subprocess
import sys
import threading

import gymnasium as gym
import numpy as np
import pytest
from helpers import assert_pickled_copy_continues_identically, assert_vector_env_equals_single_envs

import drift_env
from drift_env import SimulationError, SlidingModeController, VehicleParams, rolling_wheel_speeds, rollout
from drift_env._core import TorqueLqrController
from drift_env.baselines import SlidingModePolicy
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv
from drift_env.envs.core import observation_fields
from drift_env.errors import InvalidArgumentError
from drift_env.sb3 import DriftVecEnv, ResidualOnController

N = 3


@pytest.mark.parametrize("shape", [(2, N), (2 * N,), (N, 2, 1), (1, N, 2)])
def test_sb3_vec_env_refuses_other_shapes_instead_of_reshaping(shape):
    venv = DriftVecEnv(n_envs=N, seed=0)
    venv.reset()
    with pytest.raises(InvalidArgumentError, match=r"shape \(3, 2\)"):
        venv.step(np.zeros(shape, dtype=np.float32))


@pytest.mark.parametrize("bad", [np.array(["0.5", "0.5"]), np.array([0.5 + 1j, 0.5]), np.array([True, False])])
def test_non_real_actions_are_refused_by_every_env(bad):
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match="real numbers"):
        env.step(bad)
    venv = DriftCorneringVectorEnv(num_envs=N, scenario="a")
    venv.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match="real numbers"):
        venv.step(np.stack([bad] * N))
    sb3 = DriftVecEnv(n_envs=N, seed=0, scenario="a")
    sb3.reset()
    with pytest.raises(InvalidArgumentError, match="real numbers"):
        sb3.step(np.stack([bad] * N))


@pytest.mark.parametrize("huge", [1e39, 1e300, -1e300])
def test_huge_finite_actions_clip_as_documented(huge):
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([huge, -huge]))
    np.testing.assert_array_equal(info["torques"], [np.sign(huge) * 5000.0, -np.sign(huge) * 5000.0])
    for bad in (np.inf, np.nan):
        with pytest.raises(InvalidArgumentError, match="finite"):
            env.step(np.array([bad, 0.0]))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_float32_actions_are_refused_by_every_env(bad):
    # float32 actions go to the core unchecked in Python: the core refuses them.
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    with pytest.raises(InvalidArgumentError, match=r"actions.*finite"):
        env.step(np.array([bad, 0.0], dtype=np.float32))
    venv = DriftCorneringVectorEnv(num_envs=N, scenario="a")
    venv.reset(seed=0)
    actions = np.zeros((N, 2), dtype=np.float32)
    actions[1, 1] = bad
    with pytest.raises(InvalidArgumentError, match=r"actions.*finite"):
        venv.step(actions)
    sb3 = DriftVecEnv(n_envs=N, seed=0, scenario="a")
    sb3.reset()
    with pytest.raises(InvalidArgumentError, match=r"actions.*finite"):
        sb3.step(actions)
    residual = ResidualOnController(DriftVecEnv(n_envs=N, seed=0, scenario="a"), scale=0.5)
    residual.reset()
    with pytest.raises(InvalidArgumentError, match=r"actions.*finite"):
        residual.step(actions)


def test_float32_actions_beyond_the_box_clip_in_the_core():
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([3.0, -1e30], dtype=np.float32))
    np.testing.assert_array_equal(info["torques"], [5000.0, -5000.0])


def test_the_cores_single_step_refuses_batches_and_other_shapes():
    from drift_env.envs.config import DriftConfig
    from drift_env.envs.core import make_core

    core = make_core(DriftConfig(scenario="a"), [0, 1])
    for i in range(2):
        core.reset(i, np.zeros(core.obs_dim, dtype=np.float32), seed=i)
    with pytest.raises(InvalidArgumentError, match="batch of one env, this one has 2"):
        core.step_one(np.zeros(2, dtype=np.float32), "disabled")
    single = make_core(DriftConfig(scenario="a"), [0])
    single.reset(0, np.zeros(single.obs_dim, dtype=np.float32), seed=0)
    with pytest.raises(InvalidArgumentError, match=r"action.*shape \(2,\), got \[3\]"):
        single.step_one(np.zeros(3, dtype=np.float32), "disabled")
    obs, reward, terminated, truncated, info = single.step_one(np.zeros(2, dtype=np.float32), "disabled")
    assert obs.shape == (single.obs_dim,) and info.shape == (drift_env._core.INFO_WIDTH,)
    assert isinstance(reward, float) and not terminated and not truncated


def test_one_vector_env_stepped_from_two_threads_keeps_each_threads_results():
    # Same-step autoreset: every step applies each env's action (a next-step reset applies none).
    venv = DriftCorneringVectorEnv(num_envs=4, scenario="random", autoreset_mode="SameStep")
    venv.reset(seed=0)
    errors: list[BaseException] = []
    mixed: list[str] = []

    def drive(value: float) -> None:
        actions = np.full((4, 2), value, dtype=np.float32)
        try:
            for _ in range(300):
                _, _, _, _, info = venv.step(actions)
                if not np.all(info["torques"] == value * 5000.0):
                    mixed.append(f"thread {value} got torques {info['torques'][0]}")
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=drive, args=(v,)) for v in (0.75, -0.25)]
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as the interpreter can
    try:
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        sys.setswitchinterval(interval)
    assert not errors, errors
    assert not mixed, mixed[:3]


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: DriftCorneringEnv(episode_seconds=1e20), "episode_seconds"),
        (lambda: DriftCorneringEnv(control_hz=1e-3), "control_hz"),
        (lambda: DriftCorneringVectorEnv(num_envs=True), "num_envs"),
        (lambda: DriftCorneringVectorEnv(num_envs=10**9), "num_envs"),
        (lambda: DriftVecEnv(n_envs=10**8), "n_envs"),
        (lambda: DriftCorneringEnv(friction_scale=3.0), "friction_scale"),
        (lambda: DriftCorneringEnv(friction_scale=(1.0, 3.0)), "friction_scale"),
        (lambda: DriftCorneringEnv(scenario="a", random_family={"radius": (6.0, 8.0)}), "random_family"),
        (lambda: DriftVecEnv(n_envs=2, seed="x"), "seed"),
        (lambda: DriftCorneringEnv().reset(seed=1.5), "seed"),
        (lambda: DriftCorneringEnv().reset(options={"targte": (7, 7, -0.2)}), "options"),
        (lambda: rolling_wheel_speeds(VehicleParams.paper(), 0.05, math.nan, -0.2, 1.0), "speed"),
        # A family that holds nothing fails when the env is made, naming what to change.
        (lambda: gym.make("DriftCourse-v0", course_family={"sideslip": (0.1, 0.5)}), "course family sideslip"),
        (lambda: gym.make("DriftCourse-v0", course_family={"legs": -1}), r"course_family\['legs'\]"),
        (lambda: gym.make("DriftCourse-v0", max_steering=1e-6), "max_steering"),
        (lambda: DriftCorneringEnv(action_mode="steering_and_torques", max_steering=1e-6), "max_steering"),
        (lambda: DriftCorneringEnv().reset(options={"start": (-7, 0, 0)}), r"options\['start'\] speed"),
        (lambda: DriftCorneringEnv().reset(options={"start": (7, 2.0, 0)}), r"options\['start'\] sideslip"),
        (lambda: DriftCorneringVectorEnv(num_envs=2, threads="no"), "threads"),
        (lambda: DriftVecEnv(n_envs=2, threads=1), "threads"),
        (lambda: DriftCorneringEnv(yaw_inertia_scale=(1e-10, 1e-6)), "yaw_inertia_scale"),
        (lambda: DriftCorneringEnv(mass_scale=(0.5, 20.0)), "mass_scale"),
    ],
)
def test_bad_configuration_gets_a_typed_error_naming_it(build, name):
    with pytest.raises(InvalidArgumentError, match=name):
        build()


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: drift_env.steady_states("x", 7.0, -0.2), "radius"),
        (lambda: drift_env.steady_states(7.0, 7.0, -0.2, 1), "params"),
        (lambda: drift_env.steady_states(7.0, 7.0, -0.2, None, 1), "model"),
        (lambda: drift_env.drifting_equilibrium(7.0, None, -0.2), "speed"),
        (lambda: drift_env.rates(1, 0.05, np.zeros(8), (0.0, 0.0)), "params"),
        (lambda: drift_env.rates(VehicleParams.paper(), "x", np.zeros(8), (0.0, 0.0)), "steering"),
        (lambda: drift_env.rolling_wheel_speeds(1, 0.05, 7.0, -0.2, 1.0), "params"),
        (lambda: drift_env.rollout("p", 0.05, np.zeros(5), np.zeros((1, 2)), 0.01), "params"),
        (lambda: drift_env.rollout(VehicleParams.paper(), "x", np.zeros(5), np.zeros((1, 2)), 0.01), "steering"),
        (lambda: drift_env.rollout(VehicleParams.paper(), 0.05, np.zeros(5), np.zeros((1, 2)), "x"), "dt"),
    ],
)
def test_a_wrong_type_for_a_core_function_names_the_argument_in_the_message(call, name):
    with pytest.raises(TypeError, match=rf"argument {name}:"):
        call()


def _equilibrium():
    return drift_env.drifting_equilibrium(7.0, 7.0, -0.18)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: SlidingModeController(1), "equilibrium"),
        (lambda: SlidingModeController(_equilibrium(), params="paper"), "params"),
        (lambda: SlidingModeController(_equilibrium(), q="abc"), "q"),
        (lambda: SlidingModeController(_equilibrium(), r=[1.0, "x"]), "r"),
        (lambda: SlidingModeController(_equilibrium(), lam="x"), "lam"),
        (lambda: SlidingModeController(_equilibrium(), torque_limit=True), "torque_limit"),
        (lambda: SlidingModeController(_equilibrium()).simulate([7.0, -0.18, 1.0, 22.3, 32.2], "x", 0.01), "steps"),
        (lambda: SlidingModeController(_equilibrium()).simulate([7.0, -0.18, 1.0, 22.3, 32.2], 5, None), "control_dt"),
        (lambda: SlidingModeController(_equilibrium()).simulate([7.0, -0.18, 1.0, 22.3, 32.2], 5, 0.01, 3), "model"),
        (lambda: TorqueLqrController(_equilibrium(), [1.0] * 5, [1.0] * 2, "0.01", 1.0), "dt"),
    ],
)
def test_a_wrong_type_for_a_controller_names_the_argument_in_the_message(call, name):
    with pytest.raises(TypeError, match=rf"^{name} must be"):
        call()


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda c: drift_env.rollout(VehicleParams.paper(), 0.05, "abcde", np.zeros((1, 2)), 0.01), "initial_state"),
        (lambda c: drift_env.rollout(VehicleParams.paper(), 0.05, [7.0] * 5, [[True, False]], 0.01), "torques"),
        (lambda c: drift_env.rates(VehicleParams.paper(), 0.05, [[1, 2], [3]], (0.0, 0.0)), "state"),
        (lambda c: c.torques("state"), "state"),
        (lambda c: c.simulate(None, 10, 0.01), "initial_state"),
    ],
)
def test_an_array_argument_that_is_not_real_numbers_names_itself(call, name):
    controller = SlidingModeController(drift_env.drifting_equilibrium(7.0, 7.0, -0.18))
    with pytest.raises(InvalidArgumentError, match=rf"{name}.*must be an array of real numbers|{name}.*shape"):
        call(controller)


def test_controllers_take_lists_and_float32_states_as_numpy_would():
    controller = SlidingModeController(drift_env.drifting_equilibrium(7.0, 7.0, -0.18))
    state = [7.2, -0.2, 1.0, 23.0, 33.0]
    reference = controller.torques(np.array(state))
    np.testing.assert_array_equal(controller.torques(state), reference)
    as_float32 = np.array(state, dtype=np.float32)
    np.testing.assert_array_equal(controller.torques(as_float32), controller.torques(as_float32.astype(np.float64)))
    states, torques = controller.simulate(state, 5, 0.01)
    assert states.shape == (6, 8) and torques.shape == (5, 2)


def test_vehicle_parameters_refuse_booleans():
    with pytest.raises(TypeError, match="mass must be a real number"):
        VehicleParams(mass=True)


def test_baselines_refuse_non_numeric_observations_and_another_cars_targets():
    from drift_env.baselines import EquilibriumTorquePolicy, SlidingModePolicy

    env = DriftCorneringEnv(scenario="a", params="physical")
    obs, _ = env.reset(seed=0)
    for policy in (SlidingModePolicy(params="physical"), EquilibriumTorquePolicy()):
        with pytest.raises(InvalidArgumentError, match="real numbers"):
            policy.predict(obs.astype(str))
    SlidingModePolicy(params="physical").predict(obs)  # its own car: fine
    with pytest.raises(InvalidArgumentError, match="not an equilibrium of this policy's car"):
        SlidingModePolicy(params="paper").predict(obs)


@pytest.mark.parametrize("inertia", [1e-300, 1e-6])
def test_stiff_wheels_fail_fast_with_a_simulation_error(inertia):
    """Parameters that pass validation but make the wheels absurdly stiff end in a typed error
    at the integrator's step floor instead of hanging (1e-300 never returned, 1e-6 took
    seconds per step)."""
    params = VehicleParams.paper(wheel_inertia_front=inertia)
    with pytest.raises(SimulationError, match="step below"):
        rollout(params, 0.05, [7.0, -0.18, 1.0, 22.3, 32.2], [[0.0, 0.0]], 0.01)
    env = DriftCorneringEnv(scenario="a", params=params)
    env.reset(seed=0)
    with pytest.raises(SimulationError, match="step below"):
        env.step(np.zeros(2, dtype=np.float32))


def test_a_vector_step_error_names_the_env():
    venv = DriftCorneringVectorEnv(num_envs=3, scenario="a", params=VehicleParams.paper(wheel_inertia_front=1e-6))
    venv.reset(seed=0)
    with pytest.raises(SimulationError, match=r"step below.*\(env 0\)"):
        venv.step(np.zeros((3, 2), dtype=np.float32))


def test_the_vector_env_resets_with_the_single_envs_target_and_start():
    options = {"target": "b", "start": (8.4, -0.45, 0.6)}
    venv = DriftCorneringVectorEnv(num_envs=3)
    obs, info = venv.reset(seed=0, options=options)
    single, _ = DriftCorneringEnv().reset(seed=0, options=options)
    np.testing.assert_array_equal(obs, np.stack([single] * 3))
    assert np.allclose(info["target"][:, 0], 7.0)
    # With a mask, only the masked envs take them.
    obs, _ = venv.reset(
        options={"target": "a", "start": (8.4, -0.36, 1.2), "reset_mask": np.array([False, True, False])}
    )
    assert np.array_equal(obs[0], single) and not np.array_equal(obs[1], single)
    with pytest.raises(InvalidArgumentError, match="reset options"):
        venv.reset(options={"targte": "a"})


@pytest.mark.slow
def test_ctrl_c_stops_a_long_rollout():
    import _thread
    import signal

    params = VehicleParams.paper()
    # A process started in the background by a non-interactive shell inherits SIGINT ignored,
    # and then interrupt_main does nothing: install Python's handler for the test.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        timer = threading.Timer(0.5, _thread.interrupt_main)
        timer.start()
        with pytest.raises(KeyboardInterrupt):
            rollout(params, 0.05, [7.0, -0.18, 1.0, 22.3, 32.2], np.zeros((2_000_000, 2)), 0.01)
        timer.join()
    finally:
        signal.signal(signal.SIGINT, previous)


def test_construction_probes_the_family_once_and_stepping_first_needs_a_reset():
    """Building a batch draws one target of its family, whatever the batch's size (a family
    without equilibria fails when built, not at some later reset; a million envs still build
    quickly); a step before any reset is a clear error, not a step of a placeholder state."""
    with pytest.raises(InvalidArgumentError, match="random_family hold no drifting equilibrium"):
        DriftCorneringVectorEnv(num_envs=4, random_family={"radius": (5.0, 5.0), "speed": (30.0, 30.0)})
    fresh = DriftCorneringVectorEnv(num_envs=2)
    with pytest.raises(InvalidArgumentError, match="not been reset"):
        fresh._core.step(
            np.zeros((2, 2), np.float32),
            fresh._buffers.obs,
            fresh._buffers.reward,
            fresh._buffers.terminated,
            fresh._buffers.truncated,
            fresh._buffers.final_obs,
            fresh._buffers.info,
            "same_step",
        )


def test_missing_stable_baselines3_names_the_extra(monkeypatch):
    import importlib

    from drift_env.baselines import POLICY_DIR, PPOPolicy

    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # as if not installed
    monkeypatch.setitem(sys.modules, "stable_baselines3.common.vec_env.base_vec_env", None)
    with pytest.raises(ImportError, match=r"drift-env\[train\]"):
        PPOPolicy.load(POLICY_DIR / "ppo_nominal.zip", None, trusted=True)
    monkeypatch.delitem(sys.modules, "drift_env.sb3")
    with pytest.raises(ImportError, match=r"drift-env\[train\]"):
        importlib.import_module("drift_env.sb3")


def _step_in_child(venv, actions, queue):
    queue.put(venv.step(actions)[0])


@pytest.mark.slow
def test_a_process_forked_after_the_thread_pool_ran_can_step():
    """A child forked after a large batch stepped on rayon's threads used to deadlock when it
    stepped its own copy; it now steps on one thread, with the same results."""
    import multiprocessing

    n = 512  # at least PARALLEL_MIN_BATCH: stepped on all cores
    venv = DriftCorneringVectorEnv(num_envs=n)
    venv.reset(seed=0)
    actions = np.zeros((n, 2), dtype=np.float32)
    venv.step(actions)
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_step_in_child, args=(venv, actions, queue))
    child.start()
    try:
        got = queue.get(timeout=60)
        child.join(timeout=60)
    finally:
        if child.is_alive():
            child.kill()
    assert child.exitcode == 0
    np.testing.assert_array_equal(got, venv.step(actions)[0])


def test_fortran_ordered_actions_reach_the_right_envs():
    """A Fortran-ordered (N, 2) array (what fancy indexing of an observation batch gives) is
    applied row by row, as a C-ordered one: the core once read its memory as rows."""
    actions = np.asfortranarray(np.array([[-0.1, 0.2], [0.3, -0.4], [0.5, 0.6]], dtype=np.float32))
    assert not actions.flags.c_contiguous
    venv = DriftCorneringVectorEnv(num_envs=3, scenario="a")
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(actions)
    np.testing.assert_array_equal(info["torques"], 5000.0 * np.ascontiguousarray(actions, dtype=np.float64))
    core = venv._core
    b = venv._buffers
    core.reset(0, b.obs[0], seed=0)
    core.reset(1, b.obs[1], seed=1)
    core.reset(2, b.obs[2], seed=2)
    core.step(actions, b.obs, b.reward, b.terminated, b.truncated, b.final_obs, b.info, "same_step")
    from drift_env.envs.core import INFO_FIELDS

    keys = [key for key, _ in INFO_FIELDS]
    at = sum(width for _, width in INFO_FIELDS[: keys.index("torques")])
    np.testing.assert_array_equal(b.info[:, at : at + 2], 5000.0 * actions.astype(np.float64))


def test_submodules_are_attributes_of_the_package():
    # The docstrings write drift_env.baselines.SlidingModePolicy; it must work after a bare import.
    code = "import drift_env; print(drift_env.baselines.SlidingModePolicy.__name__, drift_env.scenarios.SUCCESS_BAND)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.startswith("SlidingModePolicy")
    with pytest.raises(AttributeError, match="no attribute 'baseline'"):
        drift_env.baseline  # noqa: B018 (the access is the test)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"yaw_inertia_scale": 0.0}, "yaw_inertia_scale"),
        ({"tire_b_scale": (0.5, -1.0)}, "tire_b_scale"),
        ({"tire_c_scale": 1.5}, "tire_c_scale"),  # C = 2.4: outside the magic formula's (0, 2)
        ({"rear_friction_scale": 0.0}, "rear_friction_scale"),
        ({"rear_tire_b_scale": "stiff"}, "rear_tire_b_scale"),
        ({"rear_tire_c_scale": (1.0, 1.3)}, "rear_tire_c_scale"),  # rear C = 2.08
        # Each factor alone is a valid car (D = 2 and D_R = 1.5), both at once are not (D_R = 3 > l_F / h):
        ({"friction_scale": 2.0, "rear_friction_scale": 1.5}, "friction_scale, rear_friction_scale"),
        ({"torque_gain": 0.0}, "torque_gain"),
        ({"torque_gain": "high"}, "torque_gain"),
        ({"torque_lag": -0.01}, "torque_lag"),
        ({"torque_lag": (0.05, 0.01)}, "torque_lag"),
        ({"disturbance": 100.0}, "disturbance"),
        ({"disturbance": {"force": 100.0}}, "disturbance"),
        ({"disturbance": {"force": -1.0, "correlation_time": 0.5}}, "disturbance.force"),
        ({"disturbance": {"force": 100.0, "correlation_time": 0.0}}, "disturbance.correlation_time"),
        ({"observation_noise": 0.1}, "observation_noise"),
        ({"observation_noise": {"speeed": 0.1}}, "observation_noise"),
        ({"observation_noise": {"speed": -0.1}}, "observation_noise.speed"),
        ({"observation_noise": {"yaw_rate": float("nan")}}, "yaw_rate"),
    ],
)
def test_randomisation_axes_are_validated_by_name(kwargs, name):
    with pytest.raises(InvalidArgumentError, match=name):
        DriftCorneringEnv(**kwargs)


def test_randomisation_axes_change_the_plant_and_the_torques_as_drawn():
    env = DriftCorneringEnv(
        scenario="a", yaw_inertia_scale=(0.8, 1.2), tire_b_scale=0.9, tire_c_scale=(1.0, 1.1), torque_gain=0.5
    )
    nominal = VehicleParams.paper()
    seen = set()
    for seed in range(5):
        env.reset(seed=seed)
        plant = env._core.plant_params(0)
        assert 0.8 <= plant.yaw_inertia / nominal.yaw_inertia <= 1.2
        assert plant.tire_b == pytest.approx(0.9 * nominal.tire_b)
        assert 1.0 <= plant.tire_c / nominal.tire_c <= 1.1
        seen.add(plant.yaw_inertia)
        info = env.step(np.array([0.4, -0.2], dtype=np.float32))[4]
        np.testing.assert_allclose(info["torques"], [0.5 * 0.4 * 5000.0, -0.5 * 0.2 * 5000.0], rtol=1e-6)
    assert len(seen) == 5, "the yaw inertia is drawn per episode"


def test_the_rear_tire_is_randomised_on_its_own_and_on_top_of_both_axles():
    env = DriftCorneringEnv(
        scenario="a", friction_scale=0.9, rear_friction_scale=(0.9, 1.1), tire_b_scale=1.1, rear_tire_c_scale=0.95
    )
    nominal = VehicleParams.paper()
    ratios = set()
    for seed in range(4):
        env.reset(seed=seed)
        plant = env._core.plant_params(0)
        assert plant.tire_d == pytest.approx(0.9 * nominal.tire_d)
        assert plant.tire_b == pytest.approx(1.1 * nominal.tire_b)
        assert 0.9 <= plant.rear_tire_d_ratio <= 1.1 and plant.rear_tire_b_ratio == 1.0
        assert plant.rear_tire_c_ratio == pytest.approx(0.95)
        ratios.add(plant.rear_tire_d_ratio)
    assert len(ratios) == 4, "the rear D is drawn per episode"
    # A different rear tire moves the car: the same start and torques part ways.
    states = []
    for kwargs in ({}, {"rear_friction_scale": 0.9}):
        car = DriftCorneringEnv(scenario="a", **kwargs)
        car.reset(seed=0)
        states.append(car.step(np.array([0.1, 0.3], dtype=np.float32))[4]["state"])
    assert np.abs(states[0] - states[1]).max() > 1e-3


def test_observation_noise_perturbs_what_the_policy_sees_and_not_the_car():
    """Noise on the measured state: the observation moves by it, info['state'] and the
    trajectory under the same actions do not; the draws repeat with the seed."""
    sigma = {"speed": 0.2, "sideslip": 0.02, "yaw_rate": 0.05, "omega_front": 1.0, "omega_rear": 2.0}
    clean, noisy, again = (
        DriftCorneringEnv(scenario="a", **kw) for kw in ({}, {"observation_noise": sigma}, {"observation_noise": sigma})
    )
    envs = (clean, noisy, again)
    o_clean, _ = clean.reset(seed=7)
    noisy.reset(seed=7)
    again.reset(seed=7)
    controller = SlidingModePolicy()  # acting on the clean observation, so that every env gets the same actions
    fields = {f.name: f for f in observation_fields(clean.config)}
    names = ("speed_error", "sideslip_error", "yaw_rate_error", "omega_front_error", "omega_rear_error")
    scale = np.array([fields[n].scale for n in names])
    index = [fields[n].index for n in names]
    differences = []
    for _ in range(400):
        action = controller.predict(o_clean)[0]
        (o_clean, *_, i_clean), (o_noisy, *_, i_noisy), (o_again, *_, _) = (env.step(action) for env in envs)
        np.testing.assert_array_equal(i_clean["state"], i_noisy["state"])
        np.testing.assert_array_equal(o_noisy, o_again)
        differences.append((o_noisy[index] - o_clean[index]) * scale)
        untouched = np.setdiff1d(np.arange(len(o_clean)), index)
        np.testing.assert_array_equal(o_noisy[untouched], o_clean[untouched])
    measured = np.std(differences, axis=0)
    np.testing.assert_allclose(measured, list(sigma.values()), rtol=0.15)  # 400 draws: about 4 % error


def test_noisy_envs_batch_and_pickle_like_single_envs():
    noise = {"observation_noise": {"speed": 0.3, "omega_rear": 2.0}, "scenario": "a"}
    actions = np.random.default_rng(0).uniform(-1, 1, size=(600, 3, 2)).astype(np.float32)
    assert assert_vector_env_equals_single_envs("DriftCornering-v0", noise, actions, seed=11)  # episodes ended too
    env = DriftCorneringEnv(**noise)
    env.reset(seed=5)
    assert_pickled_copy_continues_identically(env, actions[:40, 0], warmup=20)


def test_torque_lag_is_a_first_order_response_at_the_control_rate():
    """Each step's torque moves 1 - exp(-dt / tau) of the way to the command, from zero."""
    env = DriftCorneringEnv(scenario="a", torque_lag=0.05)
    env.reset(seed=0)
    reach = 1.0 - math.exp(-0.01 / 0.05)
    applied = np.zeros(2)
    for command in ([0.4, -0.2], [0.4, -0.2], [-0.1, 0.3], [0.0, 0.0]):
        info = env.step(np.array(command, dtype=np.float32))[4]
        applied = applied + reach * (np.array(command, dtype=np.float32).astype(np.float64) * 5000.0 - applied)
        np.testing.assert_allclose(info["torques"], applied, rtol=1e-9)
    ranged = DriftCorneringEnv(scenario="a", torque_lag=(0.02, 0.1))
    first = [
        ranged.reset(seed=s) and ranged.step(np.array([1.0, 1.0], dtype=np.float32))[4]["torques"][0] for s in range(4)
    ]
    assert len(set(first)) == 4 and all(5000 * (1 - math.exp(-0.1)) < t < 5000 * (1 - math.exp(-0.5)) for t in first)
    actions = np.random.default_rng(1).uniform(-1, 1, size=(300, 2, 2)).astype(np.float32)
    assert_vector_env_equals_single_envs("DriftCornering-v0", {"torque_lag": (0.02, 0.1)}, actions, seed=3)
    env.reset(seed=2)
    assert_pickled_copy_continues_identically(env, actions[:40, 0], warmup=20)


def test_wheel_disturbances_are_an_ar1_process_pushing_the_car():
    """The forces have the documented stationary spread and one-step correlation, change the
    trajectory (not the observation's layout), and batch and pickle like the rest."""
    tau, sigma = 0.3, 400.0
    kwargs = {"scenario": "a", "disturbance": {"force": sigma, "correlation_time": tau}}
    env = DriftCorneringEnv(**kwargs)
    clean = DriftCorneringEnv(scenario="a")
    obs, _ = env.reset(seed=4)
    clean_obs, _ = clean.reset(seed=4)
    controller = SlidingModePolicy()
    draws = []
    for _ in range(400):
        draws.append(np.array(env._core.snapshot().disturbance(0)).ravel())
        obs, _, terminated, _, info = env.step(controller.predict(obs)[0])
        clean_obs, *_, clean_info = clean.step(controller.predict(clean_obs)[0])
        assert not terminated
    draws = np.array(draws)
    assert not np.array_equal(info["state"], clean_info["state"])
    phi = math.exp(-0.01 / tau)
    lag_one = np.mean([np.corrcoef(draws[:-1, k], draws[1:, k])[0, 1] for k in range(4)])
    assert lag_one == pytest.approx(phi, abs=0.03)
    innovations = draws[1:] - phi * draws[:-1]
    assert np.std(innovations) == pytest.approx(sigma * math.sqrt(1 - phi**2), rel=0.1)
    actions = np.random.default_rng(2).uniform(-1, 1, size=(300, 2, 2)).astype(np.float32)
    assert_vector_env_equals_single_envs("DriftCornering-v0", kwargs, actions, seed=9)
    env.reset(seed=1)
    assert_pickled_copy_continues_identically(env, actions[:40, 0], warmup=20)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"target_pool": -1},
        {"target_pool": 2.5},
        {"target_pool": True},
        {"target_pool": 1 << 17},
        {"target_pool": 8, "scenario": "a"},
        {"target_pool": 8, "course": "figure8"},
    ],
)
def test_target_pool_is_validated_by_name(kwargs):
    with pytest.raises(InvalidArgumentError, match="target_pool"):
        DriftCorneringEnv(**kwargs)


def test_resets_draw_from_the_target_pool_the_same_for_the_same_seed():
    """With target_pool, every reset's target is one of the pool's, which depends on the config
    alone (docs/model.md §10): envs built apart share it, and a seed repeats its draws."""
    targets = []
    for n, seed in ((64, 0), (64, 0), (64, 100)):
        venv = DriftCorneringVectorEnv(num_envs=n, target_pool=32)
        venv.reset(seed=seed)
        targets.append({tuple(venv._core.target(i).state) for i in range(n)})
    assert targets[0] == targets[1]
    assert len(targets[0] | targets[2]) <= 32 < len(targets[0]) + len(targets[2])
    solved = DriftCorneringVectorEnv(num_envs=64)
    solved.reset(seed=0)
    assert len({tuple(solved._core.target(i).state) for i in range(64)}) == 64
