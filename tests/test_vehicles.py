"""The 1/10-scale car, the magic formula's curvature factor and the scaling of the task
(docs/model.md sections 3 and 16)."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import target_equilibria

from drift_env import VehicleParams, drifting_equilibrium, steady_states
from drift_env.baselines import SlidingModePolicy
from drift_env.envs import DriftCorneringEnv
from drift_env.envs.config import (
    DEFAULT_COURSE_FAMILY,
    DEFAULT_RANDOM_FAMILY,
    DEFAULT_START_NOISE,
    DEFAULT_TRANSITION_RAMP,
    DriftConfig,
)
from drift_env.errors import InvalidArgumentError, InvalidParameterError
from drift_env.registration import TENTH_SCALE
from drift_env.scaling import (
    TENTH_SCALE_FRONT_SLIP,
    Similarity,
    scaled_case,
    scaled_course_keywords,
    scaled_keywords,
)
from drift_env.scenarios import PAPER_CASES, SUCCESS_BAND
from training import vehicles
from training.rollout import metrics, run_batch


def test_the_tenth_scale_preset_is_its_sources_car():
    """The values of docs/model.md section 16 (the source's per-wheel inertia doubled per axle)."""
    p = VehicleParams.tenth_scale()
    source = {"mass": 4.84, "yaw_inertia": 0.086, "l_front": 0.175, "l_rear": 0.175, "cg_height": 0.1}
    source |= {"wheel_radius_front": 0.0565, "wheel_radius_rear": 0.0565, "gravity": 9.8}
    source |= {"tire_b": 4.5, "tire_c": 1.8, "tire_d": 0.35, "tire_e": 1.0, "track_front": 0.26, "track_rear": 0.26}
    source |= {"wheel_inertia_front": 2 * 0.0024, "wheel_inertia_rear": 2 * 0.0024}
    assert {k: getattr(p, k) for k in source} == source
    assert VehicleParams.paper().tire_e == 0.0


@pytest.mark.parametrize("value", [-0.1, 1.5, math.nan])
def test_the_curvature_factor_is_validated(value):
    with pytest.raises(InvalidParameterError, match="tire_e"):
        VehicleParams.paper(tire_e=value)


def test_the_curvature_factor_changes_the_steady_states():
    triple = PAPER_CASES["a"].triple
    plain = drifting_equilibrium(*triple, VehicleParams.paper())
    curved = drifting_equilibrium(*triple, VehicleParams.paper(tire_e=0.5))
    assert abs(curved.steering - plain.steering) > 1e-3


def test_the_paper_car_scales_to_itself():
    k = Similarity.of(VehicleParams.paper())
    assert (k.length, k.speed, k.yaw_rate, k.torque) == (1.0, 1.0, 1.0, 1.0)
    kw = scaled_keywords("paper")
    assert DriftConfig(**kw)._random_family() == DEFAULT_RANDOM_FAMILY
    assert kw["start_noise"] == DEFAULT_START_NOISE
    assert kw["torque_limit"] == DriftConfig.torque_limit
    assert kw["success_band"] == SUCCESS_BAND
    course = scaled_course_keywords("paper")
    assert DriftConfig(**course, course="random")._course_family() == DEFAULT_COURSE_FAMILY
    assert course["transition_ramp"] == DEFAULT_TRANSITION_RAMP
    assert scaled_case("b", "paper") == PAPER_CASES["b"].triple


def test_the_scaled_cases_have_the_papers_kind_of_drifting_equilibrium():
    """At the small car's size (a) is still a small-steering drift and (b) a counter-steer one,
    both driven at the rear and open-loop unstable, with the paper's rear slips within 0.05."""
    params = VehicleParams.tenth_scale()
    for name, sign in (("a", 1.0), ("b", -1.0)):
        eq = drifting_equilibrium(*scaled_case(name, params), params)
        paper = PAPER_CASES[name].equilibrium()
        assert sign * eq.steering > 0 and eq.torque_rear > 0 and not eq.is_stable
        assert abs(eq.slip_rear - paper.slip_rear) < 0.05
        assert eq.torque_rear < TENTH_SCALE["torque_limit"]
        assert len(steady_states(*scaled_case(name, params), params)) >= 1


def _front_slips(env_kwargs, episodes=60):
    """The front tire's combined slip at the target equilibrium of each of ``episodes`` resets."""
    assert env_kwargs["params"] == "tenth_scale"
    slips = []
    for eq, _ in target_equilibria(env_kwargs, episodes, seed=11):
        assert eq.front_slip == math.hypot(eq.slip_front, eq.lateral_slip_front)
        slips.append(eq.front_slip)
    return np.array(slips)


def test_the_small_cars_targets_keep_the_front_tire_within_its_bound():
    """DriftCorneringTenthScale-v0's family (and its courses') bounds the front tire's slip at
    the target; without the bound the same family draws targets beyond it. The paper car's
    families have no bound."""
    assert TENTH_SCALE["random_family"]["max_front_slip"] == TENTH_SCALE_FRONT_SLIP
    assert scaled_course_keywords("tenth_scale")["course_family"]["max_front_slip"] == TENTH_SCALE_FRONT_SLIP
    assert DEFAULT_RANDOM_FAMILY["max_front_slip"] is None and DEFAULT_COURSE_FAMILY["max_front_slip"] is None
    assert _front_slips(TENTH_SCALE).max() <= TENTH_SCALE_FRONT_SLIP
    unbounded = {**TENTH_SCALE, "random_family": {**TENTH_SCALE["random_family"], "max_front_slip": None}}
    assert _front_slips(unbounded).max() > TENTH_SCALE_FRONT_SLIP


@pytest.mark.parametrize("family", ["random_family", "course_family"])
@pytest.mark.parametrize("key", ["max_front_slip", "max_rear_spin"])
@pytest.mark.parametrize("bound", [0.0, -0.3, "0.3", math.inf])
def test_a_bad_family_bound_names_itself(family, key, bound):
    kwargs = {"course": "random"} if family == "course_family" else {}
    with pytest.raises(InvalidArgumentError, match=f"{family}\\['{key}'\\] must be None or a positive"):
        DriftConfig(**kwargs, **{family: {key: bound}}).core_settings()


@pytest.mark.parametrize("model", ["base", "suspension", "four_wheel"])
def test_every_plant_runs_on_the_tenth_scale_car(model):
    env = gym.make("DriftCorneringTenthScale-v0", model=model)
    obs, _ = env.reset(seed=3)
    for _ in range(50):
        obs, _, terminated, truncated, _ = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs))
        if terminated or truncated:
            obs, _ = env.reset()
    assert env.unwrapped.config.vehicle == VehicleParams.tenth_scale()


def test_tenth_scale_envs_pass_the_checker():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for env_id in ("DriftCorneringTenthScale-v0", "DriftCourseTenthScale-v0"):
            check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def _case_kwargs(name: str, **changes):
    """The keywords of training.vehicles' suite of case ``name`` from the paper's exact start."""
    suite = {suite_name: change for suite_name, change, _ in vehicles.suites()}[f"{name}_paper_start"]
    return {**TENTH_SCALE, **suite, **changes}


def test_the_controller_settles_the_small_cars_case_a_at_one_kilohertz_not_at_100_hz():
    """docs/vehicles.md: the paper's controller on the scaled (a) from its paper start misses the
    band at the env's 100 Hz (it chatters at the torque limit) and settles it at 1 kHz."""
    policy = SlidingModePolicy("tenth_scale", torque_limit=TENTH_SCALE["torque_limit"])
    slow = metrics(run_batch(policy, _case_kwargs("a"), 1, 0))
    fast = metrics(run_batch(policy, _case_kwargs("a", control_hz=1000.0), 1, 0))
    assert slow["survival_rate"] == 1.0 and slow["success_rate"] == 0.0
    assert slow["mean_abs_torque"] > 0.8 * TENTH_SCALE["torque_limit"]
    assert fast["success_rate"] == 1.0
    assert fast["mean_abs_torque"] < 0.4 * TENTH_SCALE["torque_limit"]


def test_the_success_band_is_a_validated_keyword_that_decides_success():
    for bad in ((0.1, 0.0, 0.1), (0.1, 0.1), "wide"):
        with pytest.raises(InvalidArgumentError, match="success_band"):
            DriftCorneringEnv(success_band=bad)
    policy = SlidingModePolicy("tenth_scale", torque_limit=TENTH_SCALE["torque_limit"])
    wide = metrics(run_batch(policy, _case_kwargs("a", success_band=(0.3, 0.1, 0.3)), 1, 0))
    assert wide["success_rate"] == 1.0


def test_tenth_scale_courses_build_and_the_course_controller_drives_them():
    """Every one of 100 seeds builds a course (reversals are off for this car, see below), and the
    scheduled controller, its lateral gain scaled to the car, drives them."""
    from drift_env.baselines import COURSE_LATERAL_GAIN, CourseController
    from drift_env.envs import DriftCorneringVectorEnv
    from drift_env.registration import TENTH_SCALE_COURSE

    venv = DriftCorneringVectorEnv(num_envs=100, **TENTH_SCALE_COURSE)
    obs, _ = venv.reset(seed=0)
    controller = CourseController(venv.config)
    assert controller.gains[0] == COURSE_LATERAL_GAIN / Similarity.of(VehicleParams.tenth_scale()).length
    for _ in range(20):
        obs, *_ = venv.step(controller.predict(obs)[0])
    assert np.all(np.isfinite(obs))
    paper = gym.make("DriftCourse-v0").unwrapped
    assert CourseController(paper.config).gains[0] == COURSE_LATERAL_GAIN


def test_ppo_trains_on_the_tenth_scale_car_and_its_run_evaluates_there(tmp_path):
    import json

    from drift_env.baselines import policy_of_run
    from training import train

    run_dir = train.main(["--config", "smoke_tenth_scale", "--out", str(tmp_path), "--no-progress"])
    config = json.loads((run_dir / "config.json").read_text())
    assert config["env_kwargs"]["params"] == "tenth_scale"
    assert config["env_kwargs"]["torque_limit"] == TENTH_SCALE["torque_limit"]
    episodes = run_batch(policy_of_run(run_dir), TENTH_SCALE, 2, 0)
    assert np.all(np.isfinite(episodes.rewards)) and episodes.length.min() > 0


@pytest.mark.slow
def test_with_reversals_a_tenth_scale_course_past_a_dead_end_is_drawn_again():
    """With the paper family's reverse probability seed 81 first draws a leg after which no
    reversed leg has a drifting equilibrium along its ramp (it raised before courses were drawn
    again past a dead end); the reset now gives a course of the family."""
    from drift_env.envs import DriftCorneringVectorEnv
    from drift_env.registration import TENTH_SCALE_COURSE

    family = {
        **TENTH_SCALE_COURSE["course_family"],
        "reverse_probability": DEFAULT_COURSE_FAMILY["reverse_probability"],
    }
    venv = DriftCorneringVectorEnv(num_envs=1, **{**TENTH_SCALE_COURSE, "course_family": family})
    venv.reset(seed=81)
    legs = venv._core.course(0).legs
    assert 3 <= len(legs) <= 5


def test_the_small_car_drives_xcars_figure_eight_as_a_named_course():
    """course="figure8_57": 1 m circles at 57 deg sideslip, where the car's drifting equilibria
    exist; it is the 1/10-scale car's own, not a course of the paper's car."""
    env = gym.make("DriftCourseTenthScale-v0", course="figure8_57")
    env.reset(seed=0)
    legs = env.unwrapped.config.course
    assert [leg["direction"] for leg in legs] == [1.0, -1.0]
    for leg in legs:
        assert (leg["radius"], leg["speed"], round(math.degrees(leg["sideslip"]))) == (1.0, 1.8, -57)
        drifting_equilibrium(leg["radius"], leg["speed"], leg["sideslip"], VehicleParams.tenth_scale())
    with pytest.raises(InvalidArgumentError, match="course must be"):
        gym.make("DriftCourse-v0", course="figure8_57")


def test_the_shipped_small_car_policy_corrects_its_torque_lqr_and_holds_case_b():
    """load_ppo("tenth_scale") is the torque LQR plus a correction of at most 0.1, and it holds
    the scaled case (b) from the paper's start."""
    from drift_env.baselines import ResidualPolicy, TorqueLqrPolicy, load_ppo

    policy = load_ppo("tenth_scale")
    assert isinstance(policy, ResidualPolicy) and isinstance(policy.base, TorqueLqrPolicy) and policy.scale == 0.1
    env = gym.make("DriftCorneringTenthScale-v0", scenario="b", start_noise=0)
    obs, _ = env.reset(seed=0)
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
    assert truncated and not terminated and info["is_success"]
