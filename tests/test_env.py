"""DriftCornering-v0: API conformance, determinism, batching, baselines, rendering, errors."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from helpers import assert_vector_env_equals_single_envs
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from drift_env.baselines import EquilibriumTorquePolicy, SlidingModePolicy
from drift_env.envs import DriftCorneringEnv, DriftCorneringVectorEnv, rendering
from drift_env.errors import InvalidArgumentError
from drift_env.sb3 import DriftVecEnv


@pytest.mark.parametrize(
    "kwargs", [{"scenario": "a"}, {"scenario": "b"}, {"scenario": "random"}, {"model": "suspension"}]
)
def test_checkers_pass_without_warnings(kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("DriftCornering-v0", **kwargs)
        # The render check would open every render mode, "human" included, which needs a
        # display; rgb_array frames are tested below and human's refusal headless too.
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)


def test_registration():
    env = gym.make("drift_env:DriftCornering-v0")
    assert env.spec.max_episode_steps == 500 and gym.spec("DriftCornering-v0").max_episode_steps is None
    assert isinstance(env.unwrapped, DriftCorneringEnv)
    venv = gym.make_vec("DriftCornering-v0", num_envs=4)
    assert isinstance(venv, DriftCorneringVectorEnv)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP  # Gymnasium's default


def rollout_single(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append(np.concatenate([obs, [reward, terminated, truncated], info["state"]]))
        if terminated or truncated:
            obs, _ = env.reset()
            out.append(obs)
    return out


def test_same_seed_same_actions_same_trajectory():
    actions = np.random.default_rng(0).uniform(-1, 1, size=(300, 2)).astype(np.float32)
    first = rollout_single(DriftCorneringEnv(scenario="random"), 3, actions)
    second = rollout_single(DriftCorneringEnv(scenario="random"), 3, actions)
    assert len(first) == len(second)
    for x, y in zip(first, second, strict=True):
        np.testing.assert_array_equal(x, y)
    other = rollout_single(DriftCorneringEnv(scenario="random"), 4, actions)
    assert not np.array_equal(first[0], other[0])


def test_vector_env_i_equals_single_env_seeded_alike():
    actions = np.random.default_rng(1).uniform(-1, 1, size=(400, 4, 2)).astype(np.float32)
    ended = assert_vector_env_equals_single_envs("DriftCornering-v0", {"scenario": "a"}, actions, seed=11)
    assert ended, "random actions should end some episodes (autoreset covered)"


def test_env_pickles_mid_episode_and_continues_identically():
    env = DriftCorneringEnv(scenario="random", model="suspension")
    env.reset(seed=5)
    for _ in range(20):
        env.step(np.array([0.1, 0.3], dtype=np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(30):
        a = np.array([0.0, 0.25], dtype=np.float32)
        np.testing.assert_array_equal(env.step(a)[0], clone.step(a)[0])
    np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])


def test_random_family_spans_sideslip_and_radius():
    venv = DriftCorneringVectorEnv(num_envs=300, scenario="random")
    venv.reset(seed=0)
    targets = [venv._core.target(i) for i in range(300)]
    sideslip = np.degrees([t.state[1] for t in targets])
    radius = np.array([t.radius for t in targets])
    assert sideslip.min() <= -40 and sideslip.max() < 0
    assert radius.min() < 6 and radius.max() > 19
    assert np.all((radius >= 5) & (radius <= 20))


def evaluate(policy, n=200, scenario="random", **kwargs):
    venv = DriftCorneringVectorEnv(num_envs=n, scenario=scenario, **kwargs)
    obs, _ = venv.reset(seed=10_000)
    returns, alive, survived = np.zeros(n), np.ones(n, bool), np.zeros(n, bool)
    for _ in range(venv.config.episode_steps):
        obs, rew, term, trunc, _ = venv.step(policy.predict(obs)[0])
        returns += rew * alive
        survived |= alive & trunc & ~term
        alive &= ~(term | trunc)
    return survived.mean(), returns.mean()


@pytest.mark.slow
def test_sliding_mode_keeps_95_percent_and_beats_equilibrium_torques():
    smc_survival, smc_return = evaluate(SlidingModePolicy())
    _eq_survival, eq_return = evaluate(EquilibriumTorquePolicy())
    assert smc_survival >= 0.95
    assert smc_return > 2 * eq_return and smc_return > eq_return + 100


def test_baselines_predict_single_and_batched():
    env = DriftCorneringEnv(scenario="b")
    obs, _ = env.reset(seed=0)
    for policy in (SlidingModePolicy(), EquilibriumTorquePolicy()):
        single, state = policy.predict(obs)
        assert state is None and single.shape == (2,) and single.dtype == np.float32
        batch, _ = policy.predict(np.stack([obs, obs]))
        assert batch.shape == (2, 2)
        np.testing.assert_array_equal(batch[0], single)
    with pytest.raises(ValueError, match="observation"):
        SlidingModePolicy().predict(np.zeros(5))


def test_info_and_reward_terms():
    env = DriftCorneringEnv(scenario="a")
    _, info = env.reset(seed=0)
    assert info["target"].dtype == np.float64 and info["target"].shape == (5,)
    _, reward, _, _, info = env.step(np.array([2.0, -3.0]))  # clipped to [-1, 1]
    np.testing.assert_allclose(info["torques"], [5000.0, -5000.0])
    assert info["state"].dtype == np.float64 and info["state"].shape == (5,)
    assert 0.0 <= reward <= 1.0
    assert reward == pytest.approx(info["reward_narrow"] + info["reward_wide"] + info["reward_effort"])
    assert info["reward_effort"] == pytest.approx(0.1 * (1 - 0.5 * 2))


def test_termination_gives_no_reward_and_requires_reset():
    env = DriftCorneringEnv(scenario="b")
    env.reset(seed=0)
    for _ in range(500):
        _, reward, terminated, _truncated, info = env.step(np.array([0.0, 1.0]))
        if terminated:
            break
    assert terminated and reward == 0.0
    assert abs(info["state"][1]) >= math.pi / 2 or info["state"][0] < 1.0
    with pytest.raises(ValueError, match="reset"):
        env.step(np.zeros(2))


def test_truncation_at_the_episode_length():
    env = DriftCorneringEnv(scenario="a", episode_seconds=0.5)
    obs, _ = env.reset(seed=0)
    policy = SlidingModePolicy()
    for k in range(50):
        obs, _, terminated, truncated, _ = env.step(policy.predict(obs)[0])
        assert not terminated
        assert truncated == (k == 49)


def headless(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr(rendering, "_warned_headless", False)


def test_human_rendering_without_a_display_warns_once_and_shows_nothing(monkeypatch):
    headless(monkeypatch)
    with pytest.warns(RuntimeWarning, match="needs a display"):
        env = gym.make("DriftCornering-v0", render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per process: a second env says nothing
        second = gym.make("DriftCornering-v0", render_mode="human")
        second.reset(seed=0)
        assert second.render() is None
    env.close()
    second.close()


@pytest.mark.parametrize("env_id", [i for i in gym.registry if i.startswith(("DriftCornering", "DriftCourse"))])
def test_standard_checker_passes_headless_with_its_render_check(monkeypatch, env_id):
    headless(monkeypatch)
    monkeypatch.setattr(rendering, "_warned_headless", True)  # the warning itself is tested above
    check_env(gym.make(env_id).unwrapped)


def test_rendered_frame():
    env = DriftCorneringEnv(scenario="b", render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(10):
        env.step(np.array([0.0, 0.3]))
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] >= 300 and frame.shape[1] >= 300
    assert frame.std() > 10 and len(np.unique(frame.reshape(-1, 3), axis=0)) > 20
    assert env.metadata["render_fps"] == 100
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"scenario": "c"}, "scenario"),
        ({"scenario": (5.0, 20.0, -0.2)}, "steady state"),
        ({"scenario": (7.0, 7.0)}, "scenario"),
        ({"scenario": (7.0, 7.0, -0.18, 9)}, "branch"),
        ({"control_hz": -1.0}, "control_hz"),
        ({"control_hz": "fast"}, "control_hz"),
        ({"episode_seconds": 0.0}, "episode_seconds"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"model": "rigid"}, "model"),
        ({"params": "heavy"}, "params"),
        ({"friction_scale": (1.0, 0.5)}, "friction_scale"),
        ({"mass_scale": -1.0}, "mass_scale"),
        ({"start_noise": {"speed": -1.0}}, "start_noise"),
        ({"start_noise": {"spin": 1.0}}, "start_noise"),
        ({"reward_narrow": 0.9}, "reward"),
        ({"reward_effort": -0.1}, "reward_effort"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"random_family": {"radius": (20.0, 5.0)}}, "radius"),
    ],
)
def test_bad_kwargs_raise_clear_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DriftCorneringEnv(**kwargs)


def test_unknown_kwarg_is_a_type_error():
    with pytest.raises(TypeError, match="speed_limit"):
        DriftCorneringEnv(speed_limit=3)


def test_bad_actions_raise():
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    for bad in [np.array([np.nan, 0.0]), np.array([np.inf, 0.0]), np.zeros(3), np.zeros((1, 2))]:
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
    venv = DriftCorneringVectorEnv(num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.zeros((2, 2)))


@pytest.mark.slow
def test_batch_sizes_are_bounded():
    for n in (0, 2**21):
        with pytest.raises(ValueError, match="num_envs"):
            DriftCorneringVectorEnv(num_envs=n)


@pytest.mark.parametrize("make", [gym.make, lambda *args, **kwargs: gym.make_vec(*args, num_envs=2, **kwargs)])
def test_either_length_keyword_alone_sets_the_episode_and_a_contradiction_names_both(make):
    for kwargs, steps in (
        ({"max_episode_steps": 300}, 300),
        ({"episode_seconds": 10.0}, 1000),
        ({"control_hz": 1000.0}, 5000),
        ({"control_hz": 1000.0, "max_episode_steps": 300}, 300),
        ({"episode_seconds": 3.0, "max_episode_steps": 300}, 300),
        ({"max_episode_steps": -1}, 500),  # Gymnasium's "no TimeLimit"
    ):
        env = make("DriftCornering-v0", **kwargs)
        assert env.unwrapped.config.episode_steps == steps and env.unwrapped.spec.max_episode_steps == steps
    with pytest.raises(InvalidArgumentError, match="max_episode_steps = 300 disagrees with episode_seconds = 10"):
        make("DriftCornering-v0", episode_seconds=10.0, max_episode_steps=300)
    # A registered length (the course's 30 s) is not the user's: the limit alone replaces it.
    assert make("DriftCourse-v0", max_episode_steps=700).unwrapped.config.episode_steps == 700
    for bad in (0, 2.5, True):
        with pytest.raises(InvalidArgumentError, match="max_episode_steps"):
            make("DriftCornering-v0", max_episode_steps=bad)


def test_time_limit_of_make_follows_gymnasium():
    env = gym.make("DriftCornering-v0", control_hz=50.0, max_episode_steps=5)
    assert env.spec.max_episode_steps == 5
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(5)] == [False] * 4 + [True]
    # Without a TimeLimit (-1, or none registered) the env still ends the episode itself, and
    # its spec says where; make(spec) rebuilds the same env.
    env = gym.make("DriftCornering-v0", control_hz=50.0, max_episode_steps=-1)
    assert env.spec.max_episode_steps == 250 and env.unwrapped.episode_steps == 250
    again = gym.make(gym.make("DriftCornering-v0", episode_seconds=2.0).spec)
    assert again.unwrapped.episode_steps == 200
    assert DriftCorneringEnv(control_hz=50.0).episode_steps == 250


def test_sb3_vec_env_infos_and_methods():
    venv = DriftVecEnv(n_envs=3, seed=0, scenario="a", episode_seconds=0.2)
    obs = venv.reset()
    assert obs.shape == (3, 13)
    saw_truncation = False
    for _ in range(20):
        obs, rewards, dones, infos = venv.step(np.zeros((3, 2), dtype=np.float32))
        assert rewards.dtype == np.float32
        for done, info in zip(dones, infos, strict=True):
            if done:
                assert info["terminal_observation"].shape == (13,)
                saw_truncation |= info["TimeLimit.truncated"]
    assert saw_truncation
    assert venv.get_attr("control_hz") == [100.0] * 3
    targets = venv.env_method("target", indices=[0, 2])
    assert len(targets) == 2 and targets[0].radius == 7.0
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3


def test_sb3_vec_env_matches_gymnasium_vector_env():
    a = DriftVecEnv(n_envs=2, seed=3)
    b = DriftCorneringVectorEnv(num_envs=2)
    np.testing.assert_array_equal(a.reset(), b.reset(seed=3)[0])


@pytest.mark.slow
def test_ppo_runs_on_the_sb3_vec_env():
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", DriftVecEnv(n_envs=4, seed=0), n_steps=32, batch_size=64, n_epochs=1, device="cpu")
    model.learn(total_timesteps=256)
    action, _ = model.predict(np.zeros(13, dtype=np.float32), deterministic=True)
    assert action.shape == (2,)


def test_rendered_forces_are_those_of_the_suspension_model():
    """The renderer's tire forces come from the simulated model's loads (springs and dampers
    under model="suspension"), checked against the independent pure-Python tire."""
    from benchmarks.python_model import PythonModel

    env = DriftCorneringEnv(scenario="a", model="suspension")
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([0.0, 0.5], dtype=np.float32))
    core = env._core
    x = core.full_state(0)
    p = core.plant_params(0).to_dict()
    model = PythonModel(p, core.target(0).steering)
    vx, vy, r, wf, wr = x[:5]
    z, z_dot, pitch, pitch_rate = x[8:12]
    static_front = p["mass"] * p["gravity"] * p["l_rear"] / (p["l_front"] + p["l_rear"])
    static_rear = p["mass"] * p["gravity"] * p["l_front"] / (p["l_front"] + p["l_rear"])
    s, c = math.sin(pitch), math.cos(pitch)
    load_front = (
        static_front
        - p["spring_front"] * (z + p["l_front"] * s)
        - p["damper_front"] * (z_dot + p["l_front"] * c * pitch_rate)
    )
    load_rear = (
        static_rear
        - p["spring_rear"] * (z - p["l_rear"] * s)
        - p["damper_rear"] * (z_dot - p["l_rear"] * c * pitch_rate)
    )
    (vfx, vfy), (vrx, vry) = model.axles(vx, vy, r)
    mfx, mfy = model.friction(vfx, vfy, wf * p["wheel_radius_front"])
    mrx, mry = model.friction(vrx, vry, wr * p["wheel_radius_rear"])
    front = (
        mfx * load_front * model.cos_d - mfy * load_front * model.sin_d,
        mfx * load_front * model.sin_d + mfy * load_front * model.cos_d,
    )
    want = np.array([front, (mrx * load_rear, mry * load_rear)])
    got = np.array(core.body_forces(0))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-6)
    base = DriftCorneringEnv(scenario="a")
    base.reset(seed=0)
    base._core.restore(core.snapshot())
    assert np.abs(np.array(base._core.body_forces(0)) - got).max() > 10.0, "static transfer would give other forces"


@pytest.mark.parametrize("kind", ["vector", "sb3"])
def test_vector_envs_pickle_and_deepcopy_mid_episode_and_continue_identically(kind):
    import copy

    n = 3
    venv = (
        DriftCorneringVectorEnv(num_envs=n, model="suspension") if kind == "vector" else DriftVecEnv(n_envs=n, seed=2)
    )
    venv.reset(seed=2) if kind == "vector" else venv.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, size=(120, n, 2)).astype(np.float32)
    for a in actions[:40]:
        venv.step(a)
    for clone in (pickle.loads(pickle.dumps(venv)), copy.deepcopy(venv)):
        original = copy.deepcopy(venv)
        for a in actions[40:]:
            got, want = clone.step(a), original.step(a)
            np.testing.assert_array_equal(got[0], want[0])
            np.testing.assert_array_equal(got[1], want[1])


def test_restore_refuses_non_finite_snapshots():
    env = DriftCorneringEnv(scenario="a")
    env.reset(seed=0)
    snapshot = env._core.snapshot()
    rebuild, (slots,) = snapshot.__reduce__()  # what pickle stores
    first = list(slots[0])
    first[3] = [math.nan, *first[3][1:]]  # the state
    with pytest.raises(InvalidArgumentError, match="non-finite"):
        env._core.restore(rebuild([tuple(first)]))
    np.testing.assert_array_equal(env._core.full_state(0), snapshot.full_state(0))  # unchanged


def test_info_reports_success_termination_pose_and_dt():
    env = DriftCorneringEnv(scenario="b", start_noise=0)
    obs, _ = env.reset(seed=0)
    assert env.dt == 0.01
    policy, flags = SlidingModePolicy(), []
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        flags.append(info["is_success"])
        np.testing.assert_array_equal(info["pose"], env._core.full_state(0)[5:8])
        assert info["termination"] == "none"
        if terminated or truncated:
            break
    assert truncated and flags[-1] is True and not any(flags[:-1])
    obs, _ = env.reset(seed=0)
    while True:
        obs, _, terminated, _, info = env.step(EquilibriumTorquePolicy().predict(obs)[0])
        if terminated:
            break
    assert info["termination"] == "spun_out" and info["is_success"] is False
    env = DriftCorneringEnv(scenario="a", start_noise=0, speed_floor=8.0)  # starts at 8.4 m/s
    env.reset(seed=0)
    terminated = False
    while not terminated:
        _, _, terminated, _, info = env.step(np.array([-0.3, -0.3]))
    assert info["termination"] == "stalled"


def test_sb3_infos_carry_success_for_eval_callback():
    venv = DriftVecEnv(n_envs=2, seed=0, scenario="b", start_noise=0)
    obs, policy = venv.reset(), SlidingModePolicy()
    for _ in range(500):
        obs, _, dones, infos = venv.step(policy.predict(obs)[0])
    assert dones.all() and all(info["is_success"] is True and info["termination"] == "none" for info in infos)


def test_record_video_on_the_single_env(tmp_path):
    env = gym.wrappers.RecordVideo(
        gym.make("DriftCornering-v0", scenario="b", render_mode="rgb_array", episode_seconds=0.5, max_episode_steps=50),
        str(tmp_path / "videos"),
        episode_trigger=lambda k: True,
        disable_logger=True,
    )
    env.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(2, dtype=np.float32))
        done = terminated or truncated
    env.close()
    assert [p.suffix for p in (tmp_path / "videos").iterdir()] == [".mp4"]


def test_vec_video_recorder_on_the_sb3_vec_env(tmp_path):
    from stable_baselines3.common.vec_env import VecVideoRecorder

    venv = VecVideoRecorder(
        DriftVecEnv(n_envs=2, seed=0, scenario="b", render_mode="rgb_array", control_hz=50.0),
        str(tmp_path),
        record_video_trigger=lambda step: step == 0,
        video_length=30,
    )
    assert venv.frames_per_sec == 50  # one frame per control step, not the recorder's default 30
    venv.reset()
    for _ in range(40):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.close()
    assert any(p.suffix == ".mp4" for p in tmp_path.iterdir())


def test_vector_env_renders_every_env():
    venv = DriftCorneringVectorEnv(num_envs=3, scenario="a", render_mode="rgb_array")
    venv.reset(seed=0)
    for _ in range(5):
        venv.step(np.zeros((3, 2), dtype=np.float32))
    frames = venv.render()
    assert len(frames) == 3 and all(f.shape == (500, 500, 3) and f.dtype == np.uint8 for f in frames)
    assert not np.array_equal(frames[0], frames[1]), "each env's own state"


def test_named_variants_are_registered():
    a = gym.make("DriftCorneringPaperA-v0")
    assert a.unwrapped.config.scenario == "a" and a.spec.max_episode_steps == 500
    assert gym.make("DriftCorneringPaperB-v0").unwrapped.config.scenario == "b"
    dr = gym.make_vec("DriftCorneringRandomised-v0", num_envs=2)
    assert dr.config.friction_scale == (0.75, 1.05) and dr.config.mass_scale == (0.9, 1.3)
    from training.configs import DOMAIN_RANDOMISED

    assert {k: DOMAIN_RANDOMISED.env_kwargs[k] for k in ("friction_scale", "mass_scale")} == {
        "friction_scale": dr.config.friction_scale,
        "mass_scale": dr.config.mass_scale,
    }


def test_the_sim_to_real_variant_turns_every_randomisation_axis_on():
    from gymnasium.utils.env_checker import check_env

    from drift_env.registration import SIM_TO_REAL
    from training.configs import CONFIGS

    env = gym.make("DriftCorneringSimToReal-v0")
    check_env(env.unwrapped, skip_render_check=True)
    config = env.unwrapped.config
    assert all(getattr(config, k) == v for k, v in SIM_TO_REAL.items())
    assert {k: CONFIGS["sim_to_real"].env_kwargs[k] for k in SIM_TO_REAL} == SIM_TO_REAL
    nominal = gym.make("DriftCornering-v0")
    obs, _ = env.reset(seed=0)
    nominal_obs, _ = nominal.reset(seed=0)
    assert obs.shape == nominal_obs.shape and not np.array_equal(obs, nominal_obs)


def test_reset_options_fix_one_episodes_target_and_start():
    env = DriftCorneringEnv(scenario="random")
    _, info = env.reset(seed=0, options={"target": "b", "start": (7.5, -0.6, 1.05)})
    b = DriftCorneringEnv(scenario="b")
    _, info_b = b.reset(seed=0)
    np.testing.assert_array_equal(info["target"], info_b["target"])
    np.testing.assert_allclose(info["state"][:3], [7.5, -0.6, 1.05], rtol=1e-12)
    _, info = env.reset(options={"target": (10.0, 8.0, -0.35)})  # started around itself, with noise
    assert info["radius"] == 10.0 and abs(info["state"][0] - 8.0) <= 0.5
    _, info = env.reset()  # back to the random family
    assert info["radius"] != 10.0
    for bad, name in [({"targets": "a"}, "target"), ({"target": "random"}, "target"), ({"start": (1.0,)}, "start")]:
        with pytest.raises(InvalidArgumentError, match=name):
            env.reset(options=bad)


@pytest.mark.parametrize("model", ["four_wheel", "suspension"])
@pytest.mark.parametrize("action_mode", ["torques", "steering_and_torques"])
def test_the_four_wheel_and_suspension_plants_run_in_every_env(model, action_mode):
    kwargs = {"model": model, "action_mode": action_mode}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(DriftCorneringEnv(**kwargs), skip_render_check=True)
        sb3_check_env(DriftCorneringEnv(**kwargs))
    width = 3 if action_mode == "steering_and_torques" else 2
    actions = np.random.default_rng(0).uniform(-1, 1, size=(200, 2, width)).astype(np.float32)
    assert_vector_env_equals_single_envs("DriftCornering-v0", kwargs, actions, seed=5)
    course = gym.make("DriftCourse-v0", course="figure8", model=model)
    course.reset(seed=0)
    course.step(course.action_space.sample())


def test_the_four_wheel_plant_is_not_the_single_track():
    """Under the same torques from the same start the four-wheel car drifts differently, but
    stays close over a short horizon; rollout and rates know the model too."""
    import drift_env

    params = drift_env.VehicleParams.paper()
    start = np.array([7.0, -0.6, 1.0, 20.0, 30.0])
    torques = np.tile([0.0, 1200.0], (50, 1))
    base = drift_env.rollout(params, 0.1, start, torques, 0.01, model="base")
    four = drift_env.rollout(params, 0.1, start, torques, 0.01, model="four_wheel")
    assert base.shape == four.shape and not np.allclose(base, four)
    assert np.abs(base[-1, :3] - four[-1, :3]).max() < 0.5
    narrow = params.replace(cg_height=0.0, track_front=1e-6, track_rear=1e-6)
    state = np.array([6.5, -3.0, 1.0, 20.0, 30.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(
        drift_env.rates(narrow, 0.1, state, (0.0, 1200.0), model="four_wheel"),
        drift_env.rates(narrow, 0.1, state, (0.0, 1200.0), model="base"),
        rtol=1e-6,
        atol=1e-6,
    )
    with pytest.raises(drift_env.InvalidParameterError, match="roll_stiffness_front"):
        params.replace(roll_stiffness_front=1.5)
    with pytest.raises(InvalidArgumentError, match="four_wheel"):
        DriftCorneringEnv(model="four_wheels")


def test_the_core_counts_the_integrators_model_evaluations():
    """The benchmark's count (docs/speed.md): at least one accepted 5(4) step (six evaluations)
    per control step, and the same count for the same seed and actions."""
    counts = []
    for torques in (None, 1.0):
        venv = DriftCorneringVectorEnv(num_envs=4, scenario="a")
        obs, _ = venv.reset(seed=0)
        assert venv._core.evaluations() == 0
        for _ in range(10):
            action = SlidingModePolicy().predict(obs)[0] if torques is None else np.full((4, 2), 1.0, np.float32)
            obs, *_ = venv.step(action)
        counts.append(venv._core.evaluations() / 40)
    assert min(counts) >= 6 and counts[0] != counts[1]
    again = DriftCorneringVectorEnv(num_envs=4, scenario="a")
    again.reset(seed=0)
    for _ in range(10):
        again.step(np.full((4, 2), 1.0, np.float32))
    assert again._core.evaluations() / 40 == counts[1]


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("DriftCornering-v0", {}),
        ("DriftCornering-v0", {"model": "suspension"}),
        ("DriftCornering-v0", {"model": "four_wheel"}),
        ("DriftCorneringTenthScale-v0", {}),
        # Short courses: a course's episodes last at least 1.5 times its nominal duration.
        ("DriftCourse-v0", {"course_family": {"legs": 1, "duration": (0.2, 0.3)}}),
        ("DriftCourse-v0", {"model": "four_wheel", "course_family": {"legs": 1, "duration": (0.2, 0.3)}}),
    ],
)
def test_simd_lanes_step_exactly_as_the_scalar_integrator(env_id, kwargs):
    """The vector env integrates the base model on SIMD lanes (docs/model.md §12): every output
    equals the scalar integrator's bit for bit, with every plant different and resets mid-run
    (on a course with the steering as an action, the rack's angle a state on the lanes)."""
    n, steps = 9, 150
    width = gym.make_vec(env_id, num_envs=1).single_action_space.shape[0]
    actions = np.random.default_rng(4).uniform(-1, 1, size=(steps, n, width)).astype(np.float32)
    runs = []
    for lanes in (True, False):
        venv = gym.make_vec(
            env_id,
            num_envs=n,
            friction_scale=(0.8, 1.1),
            torque_lag=(0.0, 0.03),
            episode_seconds=0.4,
            max_episode_steps=40,
            **kwargs,
        )
        venv.unwrapped._core.set_lanes(lanes)
        outputs = [venv.reset(seed=3)[0]]
        for a in actions:
            obs, reward, terminated, truncated, info = venv.step(a)
            outputs += [obs, reward, terminated, truncated, info["state"]]
        runs.append((outputs, venv.unwrapped._core.evaluations()))
    (lanes, lanes_count), (scalar, scalar_count) = runs
    ended = [t | u for t, u in zip(scalar[3::5], scalar[4::5], strict=True)]  # terminated or truncated
    assert any(e.any() for e in ended), "episodes should end (resets covered)"
    for got, want in zip(lanes, scalar, strict=True):
        np.testing.assert_array_equal(got, want)
    assert lanes_count == scalar_count


def test_the_pose_method_is_validated_by_name():
    venv = DriftCorneringVectorEnv(num_envs=2)
    with pytest.raises(InvalidArgumentError, match="method"):
        venv._core.set_pose_method("euler")
