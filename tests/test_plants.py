"""Each plant's own targets and a controller for them (docs/model.md section 15,
docs/vehicles.md): the four-wheel steady states, ``target_model``, ``for_env``, and the
registered 1/10-scale envs posing the paper's cases and the named courses at their size."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from helpers import target_equilibria
from stable_baselines3.common.vec_env import VecNormalize

import drift_env
from drift_env import VehicleParams, drifting_equilibrium, steady_states
from drift_env.baselines import CourseController, SlidingModePolicy, TorqueLqrPolicy
from drift_env.envs import DriftCorneringEnv
from drift_env.envs.config import COURSES, FOUR_WHEEL_REAR_SPIN, DriftConfig
from drift_env.envs.core import decode
from drift_env.errors import InvalidArgumentError, NoSteadyStateError
from drift_env.registration import TENTH_SCALE, TENTH_SCALE_COURSE
from drift_env.sb3 import DriftVecEnv
from drift_env.scaling import Similarity, scaled_case, scaled_course
from drift_env.scenarios import PAPER_CASES
from training.rollout import run_batch

# Starts no other test or page uses.
HELD_OUT_SEED = 7_300_000


@pytest.mark.parametrize("params", [VehicleParams.paper(), VehicleParams.tenth_scale()])
def test_four_wheel_steady_states_are_steady_states_of_the_four_wheel_plant(params):
    k = Similarity.of(params)
    found = 0
    for name in ("a", "b"):
        radius, speed, sideslip = scaled_case(name, params)
        for eq in steady_states(radius, speed, sideslip, params, model="four_wheel"):
            assert eq.model == "four_wheel"
            v, beta, r, wf, wr = eq.state
            state = np.array([v * math.cos(beta), v * math.sin(beta), r, wf, wr, 0.0, 0.0, 0.0])
            rates = drift_env.rates(params, eq.steering, state, (eq.torque_front, eq.torque_rear), model="four_wheel")
            accel = params.tire_d * params.gravity
            assert np.all(np.abs(rates[:3] / np.array([accel, accel, accel / (params.l_front + params.l_rear)])) < 1e-9)
            assert np.all(np.abs(rates[3:5] / eq.state[3:5]) < 1e-9)
            found += 1
    assert found >= 2, f"{found} four-wheel steady states on {k}"


def test_the_four_wheel_targets_are_the_plants_own_unless_asked_for_the_single_tracks():
    radius, speed, sideslip = PAPER_CASES["a"].triple
    paper = VehicleParams.paper()
    four = drifting_equilibrium(radius, speed, sideslip, paper, model="four_wheel")
    single = drifting_equilibrium(radius, speed, sideslip, paper)
    assert abs(four.steering - single.steering) > 1e-3
    for target_model, eq in ((None, four), ("four_wheel", four), ("base", single)):
        env = DriftCorneringEnv(scenario="a", model="four_wheel", target_model=target_model)
        obs, info = env.reset(seed=0)
        assert decode(obs, ("steering",))[0] == pytest.approx(eq.steering, abs=1e-6)
        assert info["target"][3] == pytest.approx(eq.omega_front)
    # The suspension plant's targets stay the single track's.
    assert DriftConfig(model="suspension").targets_on == "base"
    with pytest.raises(InvalidArgumentError, match="target_model"):
        DriftConfig(target_model="suspension")
    with pytest.raises(InvalidArgumentError, match="model"):
        steady_states(radius, speed, sideslip, paper, model="four_wheels")


def test_no_four_wheel_steady_state_is_a_typed_error():
    with pytest.raises(NoSteadyStateError):
        drifting_equilibrium(7.0, 7.0, math.radians(-89.0), VehicleParams.paper(), model="four_wheel")


@pytest.mark.parametrize("scenario", ["a", "b", "random"])
def test_the_controller_for_the_four_wheel_plant_holds_its_drifts(scenario):
    """docs/vehicles.md: the single track's controller missed the band on (a) and (b) of the
    four-wheel plant from every start; designed on its own equilibria it holds them and at
    least 90 % of the random family (its rear wheels spinning at most ``FOUR_WHEEL_REAR_SPIN``
    times their free-rolling speed)."""
    kwargs = {"model": "four_wheel", "scenario": scenario}
    policy = SlidingModePolicy.for_env(gym.make("DriftCornering-v0", **kwargs))
    assert policy.model == "four_wheel"
    episodes = run_batch(policy, kwargs, 200 if scenario == "random" else 100, HELD_OUT_SEED)
    assert episodes.success.mean() >= (0.9 if scenario == "random" else 0.95)
    mismatched = run_batch(SlidingModePolicy("paper"), {**kwargs, "target_model": "base"}, 50, HELD_OUT_SEED)
    assert mismatched.success.mean() < episodes.success.mean() - 0.3


def _rear_spins(env_kwargs, episodes=100):
    """The rear wheels' spin at the target equilibrium of each of ``episodes`` resets."""
    spins = []
    for eq, (speed, sideslip, _, _, omega_rear) in target_equilibria(env_kwargs, episodes, seed=HELD_OUT_SEED):
        assert eq.rear_spin == pytest.approx(omega_rear * eq.params.wheel_radius_rear / (speed * math.cos(sideslip)))
        spins.append(eq.rear_spin)
    return np.array(spins)


def test_the_four_wheel_targets_keep_the_rear_wheels_within_their_spin_bound():
    """On the four-wheel model's own targets the random families bound the rear wheels' spin
    (the single track's targets and the paper's family keep none); without the bound the same
    family draws targets beyond it."""
    assert DriftConfig(model="four_wheel")._random_family()["max_rear_spin"] == FOUR_WHEEL_REAR_SPIN
    assert DriftConfig(model="four_wheel", course="random")._course_family()["max_rear_spin"] == FOUR_WHEEL_REAR_SPIN
    assert DriftConfig(model="four_wheel", target_model="base")._random_family()["max_rear_spin"] is None
    assert DriftConfig()._course_family()["max_rear_spin"] is None
    assert _rear_spins({"model": "four_wheel"}).max() <= FOUR_WHEEL_REAR_SPIN
    unbounded = {"model": "four_wheel", "random_family": {"max_rear_spin": None}}
    assert _rear_spins(unbounded).max() > FOUR_WHEEL_REAR_SPIN


def test_for_env_reads_the_config_through_wrappers_and_vector_envs():
    kwargs = {"model": "four_wheel", "params": "paper", "torque_limit": 4000.0}
    envs = [
        gym.make("DriftCornering-v0", **kwargs),
        DriftCorneringEnv(**kwargs),
        gym.make_vec("DriftCornering-v0", num_envs=2, **kwargs),
        DriftVecEnv(n_envs=2, **kwargs),
        VecNormalize(DriftVecEnv(n_envs=2, **kwargs)),  # SB3's wrappers hand attributes through
        DriftConfig(**kwargs),
    ]
    for env in envs:
        policy = SlidingModePolicy.for_env(env)
        assert (policy.model, policy.torque_limit, policy.params) == ("four_wheel", 4000.0, VehicleParams.paper())
    with pytest.raises(InvalidArgumentError, match="env must be"):
        SlidingModePolicy.for_env(gym.make("CartPole-v1"))
    with pytest.raises(InvalidArgumentError, match="model must be"):
        SlidingModePolicy(model="suspension")
    course = CourseController.for_env(gym.make("DriftCourse-v0", course="figure8", model="four_wheel"))
    assert course.torques.model == "four_wheel"
    with pytest.raises(InvalidArgumentError, match="course"):
        CourseController.for_env(gym.make("DriftCornering-v0"))


@pytest.mark.parametrize("name", ["a", "b"])
def test_the_tenth_scale_env_poses_the_papers_cases_at_its_size(name):
    env = gym.make("DriftCorneringTenthScale-v0", scenario=name)
    config = env.unwrapped.config
    assert config.scenario == scaled_case(name, "tenth_scale")
    assert config.random_family is None
    factors = PAPER_CASES[name].start_factors
    assert config.start_factors == dict(zip(("speed", "sideslip", "yaw_rate"), factors, strict=True))
    obs, _ = env.reset(seed=0)
    speed = scaled_case(name, "tenth_scale")[1]
    assert decode(obs, ("target_speed",))[0] == pytest.approx(speed, rel=1e-6)
    vector = gym.make_vec("DriftCorneringTenthScale-v0", num_envs=2, scenario=name)
    assert vector.unwrapped.config == config
    # What the user passes wins; the registered ids still build their defaults.
    assert (
        gym.make("DriftCorneringTenthScale-v0", scenario=name, start_factors=None).unwrapped.config.start_factors
        is None
    )
    assert gym.make("DriftCorneringTenthScale-v0").unwrapped.config == DriftConfig(**TENTH_SCALE)


CARRIED_COURSES = sorted(set(COURSES) - {"figure8_60"})
"""The paper car's named courses that have drifting equilibria at the 1/10-scale car's size (its
60 deg figure-eight has none there: the small car's own is figure8_57)."""


def test_a_named_course_without_equilibria_at_the_cars_size_is_refused_by_name():
    env = gym.make("DriftCourseTenthScale-v0", course="figure8_60")
    with pytest.raises(InvalidArgumentError, match=r"course.*no steady state"):
        env.reset(seed=0)


@pytest.mark.parametrize("name", CARRIED_COURSES)
def test_the_tenth_scale_course_env_drives_the_named_courses_at_its_size(name):
    env = gym.make("DriftCourseTenthScale-v0", course=name)
    legs = env.unwrapped.config.course
    assert legs == scaled_course(name, "tenth_scale")
    k = Similarity.of(VehicleParams.tenth_scale())
    assert legs[0]["radius"] == pytest.approx(COURSES[name][1][0].radius * k.length)
    env.reset(seed=0)
    assert gym.make("DriftCourseTenthScale-v0").unwrapped.config == DriftConfig(**TENTH_SCALE_COURSE)
    with pytest.raises(InvalidArgumentError, match="course"):
        scaled_course("no_such_course", "tenth_scale")


@pytest.mark.parametrize("course", ["random", "figure8"])
def test_the_course_controller_completes_the_small_cars_courses(course):
    """docs/vehicles.md: ``CourseController.for_env`` completes at least 90 % of held-out random
    courses of DriftCourseTenthScale-v0 and of its figure-eight, whose transition ramp is the
    paper car's carried to its time scale (an S-bend as long in car lengths as the paper car's)."""
    from training import course_rollout

    env = gym.make("DriftCourseTenthScale-v0", course=course)
    config = env.unwrapped.config
    assert config.transition_ramp == pytest.approx(2.0 / Similarity.of(VehicleParams.tenth_scale()).yaw_rate)
    result = course_rollout.run_suite(CourseController.for_env(env), dict(config.__dict__), 30, HELD_OUT_SEED)
    assert result["completed"].mean() >= 0.9


@pytest.mark.parametrize("model", ["base", "four_wheel"])
def test_the_torque_lqr_holds_the_small_cars_paper_cases_at_100_hz(model):
    """docs/vehicles.md: at the 1/10-scale env's 100 Hz the paper's controller holds neither case;
    the torque LQR at the control rate holds both, and more of the random family."""
    for scenario in ("a", "b"):
        env = gym.make("DriftCorneringTenthScale-v0", scenario=scenario, model=model)
        kwargs = dict(env.unwrapped.config.__dict__)
        policy = TorqueLqrPolicy.for_env(env)
        assert policy.model == ("four_wheel" if model == "four_wheel" else "base")
        assert run_batch(policy, kwargs, 50, HELD_OUT_SEED).success.mean() >= 0.95
        assert run_batch(SlidingModePolicy.for_env(env), kwargs, 50, HELD_OUT_SEED).success.mean() < 0.7
    random = dict(gym.make("DriftCorneringTenthScale-v0", model=model).unwrapped.config.__dict__)
    lqr = run_batch(TorqueLqrPolicy.for_env(DriftConfig(**random)), random, 60, HELD_OUT_SEED).success.mean()
    smc = run_batch(SlidingModePolicy.for_env(DriftConfig(**random)), random, 60, HELD_OUT_SEED).success.mean()
    assert lqr > smc + 0.2


def test_the_torque_lqr_refuses_bad_settings_and_takes_empty_batches():
    policy = TorqueLqrPolicy.for_env(DriftConfig())
    actions, _ = policy.predict(np.zeros((0, 13), dtype=np.float32))
    assert actions.shape == (0, 2)
    with pytest.raises(InvalidArgumentError, match="success_band"):
        TorqueLqrPolicy(success_band=(0.1, -1.0, 0.1))
    with pytest.raises(InvalidArgumentError, match="model"):
        TorqueLqrPolicy(model="suspension")
    with pytest.raises(InvalidArgumentError, match="not an equilibrium"):
        TorqueLqrPolicy("tenth_scale").predict(gym.make("DriftCornering-v0").reset(seed=0)[0])


def test_each_car_gets_the_torque_controller_that_holds_it():
    from drift_env.baselines import residual_base, torque_controller

    assert isinstance(torque_controller(gym.make("DriftCornering-v0")), SlidingModePolicy)
    assert isinstance(torque_controller(gym.make("DriftCorneringTenthScale-v0")), TorqueLqrPolicy)
    assert isinstance(residual_base(DriftConfig(**TENTH_SCALE)), TorqueLqrPolicy)
    assert isinstance(residual_base(DriftConfig(model="four_wheel")), SlidingModePolicy)
