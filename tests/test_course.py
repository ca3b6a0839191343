"""DriftCourse-v0: the course scenarios through every env flavour. The geometry (arcs, progress,
errors, mirrored targets) is tested in rust/drift-core/src/env/course.rs."""

from __future__ import annotations

import math
import warnings
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import assert_pickled_copy_continues_identically, assert_vector_env_equals_single_envs
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from drift_env.baselines import CourseController
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv
from drift_env.envs.config import COURSES, DriftConfig
from drift_env.envs.core import OBS_DIM
from drift_env.errors import InvalidArgumentError
from drift_env.registration import COURSE_DEFAULTS, COURSE_EPISODE_STEPS
from drift_env.sb3 import DriftVecEnv

COURSE_NAMES = [*COURSES, "random"]


@pytest.mark.parametrize("course", COURSE_NAMES)
@pytest.mark.parametrize("action_mode", ["torques", "steering_and_torques"])
def test_checkers_pass_without_warnings(course, action_mode):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("DriftCourse-v0", course=course, action_mode=action_mode)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)
    assert env.spec.max_episode_steps is None  # each course's own limit, at least COURSE_EPISODE_STEPS
    assert env.unwrapped.config.episode_steps == COURSE_EPISODE_STEPS
    structure = env.unwrapped.observation_structure
    assert structure["lateral_error"] == OBS_DIM
    assert ("steering_error" in structure) == (action_mode == "steering_and_torques")
    assert env.observation_space.shape == (len(structure),)


def test_a_course_is_driven_and_reported():
    env = gym.make("DriftCourse-v0", course="transition", start_noise=0)
    obs, _ = env.reset(seed=0)
    structure = env.unwrapped.observation_structure
    assert obs[structure["lateral_error"]] == 0.0, "the car starts on the path"
    assert abs(obs[structure["heading_error"]]) < 1e-7, "heading along the path at the target's sideslip"
    held = np.array([obs[structure["steering"]] / math.radians(50.0), 0.0, 0.2], dtype=np.float32)
    distances = []
    for _ in range(100):
        obs, _, terminated, _, info = env.step(held)
        distances.append(info["path_point"][2])
        assert info["reward_path"] > 0.0
        np.testing.assert_allclose(info["path_errors"][0], obs[structure["lateral_error"]], atol=1e-6)
        if terminated:
            break
    assert np.all(np.diff(distances) > 0), "the car moves along the path"
    assert info["termination"] in ("none", "left_corridor", "spun_out", "stalled")


def test_leaving_the_corridor_terminates():
    env = DriftCorneringEnv(**{**COURSE_DEFAULTS, "course": "figure8"}, corridor=0.5)
    env.reset(seed=1)
    for _ in range(2000):
        *_, terminated, truncated, info = env.step(np.array([1.0, -1.0, 1.0], dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and info["termination"] in ("left_corridor", "spun_out")
    assert not info["is_success"]


def test_vector_env_i_equals_single_env_seeded_alike():
    actions = np.random.default_rng(3).uniform(-0.3, 0.3, size=(400, 3, 3)).astype(np.float32)
    assert_vector_env_equals_single_envs("DriftCourse-v0", {}, actions, seed=6)


@pytest.mark.parametrize("kind", ["single", "sb3"])
def test_pickles_mid_course_and_continues_identically(kind):
    if kind == "single":
        env = DriftCorneringEnv(**COURSE_DEFAULTS)
        env.reset(seed=3)
        shape: tuple[int, ...] = (3,)
    else:
        env = DriftVecEnv(n_envs=2, seed=1, **COURSE_DEFAULTS)
        env.reset()
        shape = (2, 3)
    actions = np.random.default_rng(5).uniform(-0.3, 0.3, size=(80, *shape)).astype(np.float32)
    assert_pickled_copy_continues_identically(env, actions, warmup=30)


def test_random_courses_differ_by_seed_and_repeat_with_it():
    def legs(seed):
        env = DriftCorneringEnv(**COURSE_DEFAULTS)
        env.reset(seed=seed)
        return env._core.snapshot().course_legs(0)

    assert legs(1) == legs(1) and legs(1) != legs(2)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"course": "oval"}, "course"),
        ({"course": [{"radius": 7.0}]}, "course leg 0"),
        ({"course": [{"radius": 7.0, "direction": 1, "speed": 7, "sideslip": -0.2, "turn": "x"}]}, "turn"),
        ({"course": [{"radius": 7.0, "direction": 2, "speed": 7, "sideslip": -0.2, "turn": 1}]}, "direction"),
        ({"course": [{"radius": 7.0, "direction": 1, "speed": 7, "sideslip": 0.4, "turn": 1}]}, "leg 0"),
        ({"course": "figure8", "scenario": "a"}, "course replaces scenario"),
        ({"corridor": 2.0}, "corridor"),
        ({"course_family": {"legs": 3}}, "course_family"),
        ({"course": "figure8", "course_family": {"legs": 3}}, "course_family"),
        ({"course": "random", "course_family": {"legs": (0, 2)}}, "legs"),
        ({"course": "random", "course_family": {"legs": 2.5}}, "legs"),
        ({"course": "random", "course_family": {"reverse_probability": 2.0}}, "reverse_probability"),
        ({"course": "figure8", "corridor": -1.0}, "corridor"),
        ({"course": "figure8", "transition_ramp": -1.0}, "transition_ramp"),
        ({"course": "figure8", "transition_ramp": "long"}, "transition_ramp"),
        ({"transition_ramp": 2.0}, "transition_ramp"),
        ({"reward_path": 0.2, "reward_narrow": 0.25}, "reward_path"),
        ({"course": "transition", "action_mode": "steering_and_torques", "max_steering": 0.5}, "max_steering"),
    ],
)
def test_bad_course_settings_get_a_typed_error_naming_them(kwargs, name):
    with pytest.raises(InvalidArgumentError, match=name):
        env = DriftCorneringEnv(**kwargs)
        env.reset(seed=0)  # a course's legs are solved when its episode starts


def test_reset_options_cannot_replace_a_courses_target():
    env = DriftCorneringEnv(**COURSE_DEFAULTS)
    with pytest.raises(InvalidArgumentError, match="target"):
        env.reset(seed=0, options={"target": "a"})


def drive(policy, venv, seed=1_000_000):
    """Runs every env of ``venv`` to its first episode's end: (completed, max |lateral error|)."""
    obs, _ = venv.reset(seed=seed)
    n = venv.num_envs
    alive, completed, worst = np.ones(n, bool), np.zeros(n, bool), np.zeros(n)
    for _ in range(venv.config.episode_steps):
        obs, _, terminated, truncated, info = venv.step(policy.predict(obs)[0])
        worst = np.where(alive, np.maximum(worst, np.abs(info["path_errors"][:, 0])), worst)
        completed |= alive & info["is_success"]
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    return completed, worst


@pytest.mark.parametrize("course", ["transition", "radius_change", "figure8", "random"])
def test_the_scheduled_controller_completes_the_courses(course):
    venv = DriftCorneringVectorEnv(num_envs=8, **{**COURSE_DEFAULTS, "course": course})
    completed, worst = drive(CourseController(venv.config), venv)
    assert completed.all() and worst.max() < 3.0
    # Without its path feedback the same controller loses the paper's (a) -> (b) transition.
    if course == "transition":
        open_path = CourseController(venv.config, lateral_gain=0.0, heading_gain=0.0)
        assert not drive(open_path, venv)[0].any()


def test_the_shipped_course_policy_completes_the_named_courses():
    """The shipped PPO correction of the controller (docs/courses.md) from the first test starts."""
    from drift_env.baselines import POLICY_DIR, load_ppo

    if not (POLICY_DIR / "ppo_residual_course.zip").exists():
        pytest.fail(f"the shipped policy ppo_residual_course.zip is missing from {POLICY_DIR}")
    policy = load_ppo("residual_course")
    for course in ("transition", "radius_change", "figure8"):
        venv = DriftCorneringVectorEnv(num_envs=4, **{**COURSE_DEFAULTS, "course": course})
        completed, worst = drive(policy, venv)
        assert completed.all() and worst.max() < 1.0, course


def test_without_its_ramp_the_figure_eight_defeats_the_scheduled_controller():
    """The reversal in a step: beta*, r* and delta* change sign at once, and the car leaves
    (the general-path law ramps through it itself: test_the_best_course_baseline_drives_at_the_fields_edge)."""
    venv = DriftCorneringVectorEnv(num_envs=4, **{**COURSE_DEFAULTS, "course": "figure8", "transition_ramp": 0.0})
    assert not drive(CourseController(venv.config), venv)[0].any()


def test_a_ramp_joins_the_figure_eights_loops_through_zero_sideslip():
    env = DriftCorneringEnv(**{**COURSE_DEFAULTS, "course": "figure8"})
    env.reset(seed=0)
    arcs = env._core.course(0).arcs
    legs = [arc.leg_index for arc in arcs]
    assert legs == [0] + [1] * 11  # the ramp's ten arcs belong to the clockwise loop they lead into
    directions = [arc.leg.direction for arc in arcs]
    assert directions == [1.0] * 6 + [-1.0] * 6
    radii = [arc.leg.radius for arc in arcs]
    assert radii[0] == radii[-1] == 7.0 and max(radii) == pytest.approx(70.0)  # curvature 1/10 of the loops'
    step = DriftCorneringEnv(**{**COURSE_DEFAULTS, "course": "figure8", "transition_ramp": 0.0})
    step.reset(seed=0)
    assert len(step._core.course(0).arcs) == 2


def test_the_course_geometry_crosses_from_the_core():
    """The tangent circles of the step figure-eight, as CourseView and Arc give them: lengths,
    points along the path and beside it."""
    env = DriftCorneringEnv(**{**COURSE_DEFAULTS, "course": "figure8", "transition_ramp": 0.0})
    env.reset(seed=0)
    course = env._core.course(0)
    first, second = course.arcs
    assert course.length == pytest.approx(4 * math.pi * 7.0) and first.length == pytest.approx(2 * math.pi * 7.0)
    assert (first.centre, first.curvature, second.curvature) == (pytest.approx((0.0, 7.0)), 1 / 7.0, -1 / 7.0)
    assert course.point_at(0.0) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert course.point_at(first.length / 4) == pytest.approx((7.0, 7.0))  # a quarter of the left turn
    assert course.point_at(first.length + second.length / 4) == pytest.approx((7.0, -7.0))  # then right
    assert course.point_at(10 * course.length) == pytest.approx(course.point_at(course.length))  # past the end
    assert second.point(0.0, left=1.0) == pytest.approx((0.0, 1.0), abs=1e-12)  # left of a right turn: outward
    ends = math.ceil(first.length / 0.25) + 1  # the first circle's points, then the second's
    for left in (0.0, 1.0):
        x, y = course.points(0.25, left).T
        np.testing.assert_allclose(np.hypot(x[:ends], y[:ends] - 7.0), 7.0 - left, atol=1e-9)
        np.testing.assert_allclose(np.hypot(x[ends:], y[ends:] + 7.0), 7.0 + left, atol=1e-9)
    assert np.hypot(*np.diff(course.points(0.25), axis=0).T).max() <= 0.25
    assert [leg.as_dict() for leg in course.legs] == [leg.as_dict() for leg in COURSES["figure8"][1]]
    with pytest.raises(InvalidArgumentError, match="step"):
        course.points(0.0)


def test_a_residual_policy_corrects_the_course_controller():
    from drift_env.baselines import ResidualPolicy, residual_base
    from drift_env.general_path import GeneralPathController
    from drift_env.sb3 import DriftVecEnv, ResidualOnController

    config = DriftCorneringVectorEnv(num_envs=1, **COURSE_DEFAULTS).config
    assert isinstance(residual_base(config), GeneralPathController)  # CourseController.for_env's choice here
    assert isinstance(residual_base(DriftConfig(**COURSE_DEFAULTS, model="four_wheel")), CourseController)
    with pytest.raises(InvalidArgumentError, match="action_mode"):
        residual_base(DriftCorneringEnv(action_mode="steering_and_torques").config)

    class Zero:
        def predict(self, obs, deterministic=True):
            return np.zeros((len(obs), 3), np.float32), None

    venv = DriftVecEnv(n_envs=2, **COURSE_DEFAULTS)
    wrapped = ResidualOnController(venv, scale=0.1)
    obs = wrapped.reset()
    expected, _ = CourseController.for_env(venv.config).predict(obs)
    np.testing.assert_array_equal(ResidualPolicy(residual_base(venv.config), Zero(), 0.1).predict(obs)[0], expected)
    wrapped.step_async(np.zeros((2, 3), np.float32))
    wrapped.step_wait()
    with pytest.raises(InvalidArgumentError, match=r"\(2, 3\)"):
        wrapped.step_async(np.zeros((2, 2), np.float32))


def test_the_controller_refuses_envs_it_was_not_built_for():
    with pytest.raises(InvalidArgumentError, match="course"):
        CourseController(DriftCorneringEnv().config)
    controller = CourseController(DriftCorneringEnv(**COURSE_DEFAULTS).config)
    with pytest.raises(InvalidArgumentError, match=r"\(25,\)"):
        controller.predict(np.zeros(24, dtype=np.float32))


def test_frames_show_the_path_and_its_preview():
    from drift_env.envs.rendering import PREVIEW

    env = gym.make("DriftCourse-v0", course="figure8", render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (500, 500, 3)
    assert (frame == np.array(PREVIEW, dtype=np.uint8)).all(axis=2).sum() > 20, "preview points drawn"
    plain = gym.make("DriftCornering-v0", render_mode="rgb_array")
    plain.reset(seed=0)
    assert not (plain.render() == np.array(PREVIEW, dtype=np.uint8)).all(axis=2).any()


def test_settling_counts_the_time_from_a_transition_to_staying_in_the_band():
    from training.course_rollout import Settling

    s = Settling(2, dt=0.1)
    alive = np.ones(2, bool)
    inside_steps = {0: [True, True], 1: [True, True], 2: [False, False], 3: [False, True], 4: [False, True]}
    for k in range(10):
        changed = np.array([k == 2, k == 2])
        inside = np.array(inside_steps.get(k, [True, k < 9]))
        ended = np.array([k == 9, k == 9])
        s.record(k, changed, inside, alive, ended, completed=np.array([True, False]))
    # Env 0: out of the band on steps 2-4 after the transition at 2, in it to the end: 0.3 s.
    # Env 1: its episode ended outside the band: the transition never settled.
    assert list(s.transitions) == [1, 1] and list(s.settled) == [1, 0]
    assert s.time == pytest.approx([0.3, 0.0])


def test_the_leg_of_a_distance_counts_a_ramp_with_the_leg_it_leads_into():
    from training.course_rollout import LegOf

    def arc(length, leg_index):
        return SimpleNamespace(length=length, leg_index=leg_index)

    arcs = [arc(7.0, 0), arc(7.0, 1), arc(7.0, 1)]
    short = [arc(10.0, 0)]
    leg_of = LegOf([arcs, short])
    np.testing.assert_array_equal(leg_of(np.array([6.9, 5.0])), [0, 0])
    np.testing.assert_array_equal(leg_of(np.array([7.1, 50.0])), [1, 0])  # past the end: the last leg
    np.testing.assert_array_equal(leg_of(np.array([20.0, 9.0])), [1, 0])


def test_a_config_over_its_runs_is_their_interquartile_mean_with_an_interval():
    from training.course_rollout import EPISODE_FIELDS, summary

    def run(value):
        return {k: np.full(10, value if k == "in_band" else 0.0) for k in EPISODE_FIELDS}

    row = summary([run(v) for v in (0.1, 0.5, 0.6, 0.7, 0.9, 0.95, 0.2, 0.3)])
    estimate, low, high = row["in_band"]
    assert estimate == pytest.approx(np.mean([0.3, 0.5, 0.6, 0.7]))  # the middle half of the 8 runs
    assert low < estimate < high
    one = summary([run(0.4)])
    assert one["runs"] == 1 and one["in_band"] == pytest.approx((0.4, 0.4, 0.4))
    assert np.isnan(one["settled"])  # no transitions


def test_a_config_is_compared_with_a_controller_per_course():
    """Paired differences: the same courses' episodes are subtracted before averaging, so a
    config that is the controller plus a constant differs by that constant with no spread,
    however much the courses vary; five runs take the exact bootstrap (the same every call)."""
    from training.courses import paired, paired_table

    courses = np.linspace(0.0, 1.0, 20) ** 2  # the controller's error varies widely by course
    baseline = {"rms_lateral_m": courses}
    runs = [{"rms_lateral_m": courses + offset} for offset in (0.01, 0.02, 0.02, 0.03, 0.05)]
    estimate, low, high = paired(runs, baseline, "rms_lateral_m")
    assert estimate == pytest.approx(np.mean([0.02, 0.02, 0.03]))  # the IQM of the five runs' offsets
    assert 0.01 <= low < estimate < high <= 0.05
    assert paired(runs, baseline, "rms_lateral_m") == (estimate, low, high)
    same = paired([{"rms_lateral_m": courses}] * 5, baseline, "rms_lateral_m")
    assert same == (0.0, 0.0, 0.0)
    row = {"suite": "random", "policy": "ppo_x", "paired": {"general_path": {"completed": (0.01, 0.0, 0.02)}}}
    row["paired"]["general_path"].update(rms_lateral_m=(-0.012, -0.02, -0.005), in_band=(0.03, 0.01, 0.05))
    assert "| random | ppo_x | general_path | +1 pp [+0, +2] | -0.012 [-0.020, -0.005] | +3 pp [+1, +5] |" in (
        paired_table([row])
    )


def test_a_course_longer_than_the_episode_seconds_is_driven_to_its_end():
    """The limit follows the course: 1.5 times its nominal duration when that is longer than
    episode_seconds (here 40 s of circle against 5 s)."""
    from drift_env.baselines import CourseController

    circle = [{"radius": 7.0, "direction": 1.0, "speed": 7.0, "sideslip": -0.35, "turn": 40.0}]
    env = DriftCorneringEnv(**{**COURSE_DEFAULTS, "course": circle, "episode_seconds": 5.0})
    policy = CourseController.for_env(env)
    obs, _ = env.reset(seed=0)
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        steps += 1
        if terminated or truncated:
            break
    assert steps > 3900 and terminated and info["termination"] == "completed"


def test_the_general_path_law_inverts_the_model_exactly_at_the_target():
    """At each leg's equilibrium (every error zero) the inversion gives back the equilibrium's
    steering and torques, the law's model being the env's, wherever the front tire is on the
    rising side of its peak (past it the law holds the peak: docs/courses.md)."""
    from drift_env.envs.core import observation_fields
    from drift_env.general_path import GeneralPathController

    exact = 0
    for course, n in (("random", 40), ("figure8", 1), ("transition", 1)):
        venv = DriftCorneringVectorEnv(num_envs=n, **{**COURSE_DEFAULTS, "course": course})
        obs, _ = venv.reset(seed=5)
        fields = {f.name: f for f in observation_fields(venv.config)}
        errors = ("speed_error", "sideslip_error", "yaw_rate_error", "omega_front_error", "omega_rear_error")
        for name in (*errors, "lateral_error", "heading_error", "steering_error"):
            obs[:, fields[name].index] = 0.0
        controller = GeneralPathController(venv.config)
        actions, _ = controller.predict(obs)
        p = venv.config.vehicle
        for i in range(n):
            target = venv._core.target(i)
            (v, beta, r, omega_front, _), delta = target.state, target.steering
            vx, vy = v * math.cos(beta), v * math.sin(beta) + p.l_front * r
            rim = omega_front * p.wheel_radius_front
            along, across = vx * math.cos(delta) + vy * math.sin(delta), vy * math.cos(delta) - vx * math.sin(delta)
            if math.hypot((along - rim) / rim, across / rim) >= controller._front_slip[-1]:
                continue
            limit = venv.config.torque_limit
            expected = [delta / venv.config.steering_rack["max_angle"], *(t / limit for t in target.torques)]
            np.testing.assert_allclose(actions[i], expected, atol=1e-5)
            exact += 1
    assert exact >= 30


def test_the_general_path_law_stays_finite_at_an_arcs_centre():
    """A lateral offset of one radius (the arc's centre, which a course narrower than its corridor
    lets the car reach) leaves the law's actions finite and within the action space."""
    from drift_env.envs.core import observation_fields
    from drift_env.general_path import GeneralPathController

    venv = DriftCorneringVectorEnv(num_envs=4, **{**COURSE_DEFAULTS, "course": "figure8"})
    obs, _ = venv.reset(seed=0)
    fields = {f.name: f for f in observation_fields(venv.config)}
    lateral = fields["lateral_error"]
    radius = venv._core.target(0).radius
    for offset in (radius, -radius):
        obs[:, lateral.index] = offset / lateral.scale
        actions, _ = GeneralPathController(venv.config).predict(obs)
        assert np.isfinite(actions).all() and np.abs(actions).max() <= 1.0


@pytest.mark.parametrize(
    ("suite", "episodes", "completed", "rms_lateral", "in_band"),
    [
        ("random", 40, 0.95, 0.10, 0.70),
        ("figure8_step", 10, 0.8, None, None),
        ("fast_transition", 5, 1.0, 0.15, None),
    ],
)
def test_the_best_course_baseline_drives_at_the_fields_edge(suite, episodes, completed, rms_lateral, in_band):
    """``CourseController.for_env`` on the field's-edge courses, on seeds neither the validation
    (2,000,000 on) nor docs/courses.md (1,000,000 on) uses: random courses (to 60 deg sideslip),
    the figure-eight joined directly, and the fast 15 -> 45 -> 15 deg transition."""
    from drift_env.baselines import CourseController
    from training.course_rollout import run_suite, suites

    kwargs = next(s for s in suites() if s.name == suite).env_kwargs
    result = run_suite(CourseController.for_env(DriftConfig(**kwargs)), kwargs, episodes, 7_500_000)
    assert result["completed"].mean() >= completed
    if rms_lateral is not None:
        assert result["rms_lateral_m"].mean() <= rms_lateral
    if in_band is not None:
        assert result["in_band"].mean() >= in_band


def test_for_env_gives_the_general_path_law_where_it_was_validated():
    from drift_env.baselines import CourseController
    from drift_env.general_path import GeneralPathController

    chosen = {
        kw.get("model", "base") + kw.get("action_mode", ""): type(
            CourseController.for_env(gym.make("DriftCourse-v0", **kw))
        )
        for kw in ({}, {"model": "suspension"}, {"model": "four_wheel"}, {"action_mode": "torques"})
    }
    assert chosen == {
        "base": GeneralPathController,
        "suspension": GeneralPathController,
        "four_wheel": CourseController,
        "basetorques": CourseController,
    }
    assert type(CourseController.for_env(gym.make("DriftCourseTenthScale-v0"))) is CourseController
    with pytest.raises(InvalidArgumentError, match="steering_and_torques"):
        GeneralPathController(DriftConfig(**{**COURSE_DEFAULTS, "action_mode": "torques"}))
    with pytest.raises(InvalidArgumentError, match="course"):
        GeneralPathController(DriftConfig())
    with pytest.raises(InvalidArgumentError, match=r"yaw_gain must be a finite number > 0, got -1"):
        GeneralPathController(DriftConfig(**COURSE_DEFAULTS), yaw_gain=-1.0)


def test_every_named_course_is_a_recorded_suite():
    from training.course_rollout import recorded_suites

    recorded = {s.name for s in recorded_suites()}
    assert set(COURSES) | {"random", "figure8_step", "fast_transition"} <= recorded
    assert {f"{name}_friction_0.9" for name in (*COURSES, "random")} <= recorded
