"""Smoke test of the training and evaluation pipeline, and the shipped policies."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from drift_env.baselines import POLICY_DIR, PPO_VARIANTS, load_ppo
from drift_env.envs import DriftCorneringEnv
from drift_env.scenarios import SUCCESS_BAND
from training import evaluate, train
from training.records import TIME_TO_RESULT, read_time_to_result
from training.rollout import NOMINAL_SUITES


@pytest.mark.slow
def test_train_a_few_thousand_steps_then_evaluate_one_episode_per_policy(tmp_path):
    run_dir = train.main(["--config", "smoke", "--out", str(tmp_path / "runs"), "--no-progress"])
    for name in (
        "config.json",
        "command.txt",
        "versions.json",
        "best_model.zip",
        "final_model.zip",
        "vecnormalize.pkl",
        "vecnormalize_final.pkl",
        "learning_curve.csv",
        "learning_curve.png",
        "throughput.json",
        "evaluations.npz",
        "policy.npz",
    ):
        assert (run_dir / name).exists(), name
    assert (run_dir / "policy.npz").stat().st_mtime >= (run_dir / "best_model.zip").stat().st_mtime
    config = json.loads((run_dir / "config.json").read_text())
    assert config["seed"] == 0 and config["total_timesteps"] == 4096
    throughput = json.loads((run_dir / "throughput.json").read_text())
    assert throughput["env_steps_per_second"] > 0 and 0 < throughput["env_share_of_wall_time"] < 1
    assert any((run_dir / "tb").iterdir())
    recorded = json.loads((run_dir / "versions.json").read_text())
    assert len(recorded["git_commit"]) == 40 and recorded["packages"]["torch"]
    assert recorded["cpu"]["torch_capability"] and "model" in recorded["cpu"]

    out = tmp_path / "results"
    evaluate.main(
        ["--episodes", "1", "--out", str(out), "--ppo", str(run_dir), "--suites", "a_paper", "random_friction_0.8"]
    )
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    policies = {r["policy"] for r in rows}
    assert f"ppo[{run_dir.name}]" in policies and {"sliding_mode", "equilibrium_torques"} <= policies
    assert {r["suite"] for r in rows} == {"a_paper", "random_friction_0.8"}
    sliding = next(r for r in rows if r["policy"] == "sliding_mode" and r["suite"] == "a_paper")
    assert float(sliding["success_rate"]) == 1.0
    assert (
        (out / "summary.md").exists()
        and (out / "fig_trajectories.png").exists()
        and (out / "fig_states_a.png").exists()
    )


@pytest.mark.slow
def test_a_budget_below_the_first_evaluation_still_gives_a_complete_run_folder(tmp_path):
    settings = tmp_path / "settings.json"
    settings.write_text(json.dumps({"env_kwargs": {"friction_scale": [0.9, 1.0]}, "ppo": {"learning_rate": 1e-4}}))
    argv = ["--config", "smoke", "--timesteps", "64", "--out", str(tmp_path), "--no-progress"]
    argv += ["--config-file", str(settings), "--env", "mass_scale=1.1", "--ppo", "n_epochs=2"]
    run_dir = train.main(argv)
    for name in ("evaluations.npz", "best_model.zip", "vecnormalize.pkl", "learning_curve.csv", "policy.npz"):
        assert (run_dir / name).exists(), name
    evaluations = np.load(run_dir / "evaluations.npz")
    assert evaluations["successes"].shape == (1, 2)  # the one evaluation records its successes too
    assert np.isfinite(evaluations["results"]).all()
    recorded = json.loads((run_dir / "config.json").read_text())
    assert recorded["env_kwargs"]["friction_scale"] == [0.9, 1.0] and recorded["env_kwargs"]["mass_scale"] == 1.1
    assert recorded["ppo"]["learning_rate"] == 1e-4 and recorded["ppo"]["n_epochs"] == 2
    assert recorded["env_kwargs"]["scenario"] == "random"  # the preset's other keywords stay


@pytest.mark.parametrize(
    "argv",
    [
        ["--timesteps", "0"],
        ["--timesteps", "-5"],
        ["--seed", "-1"],
        ["--ppo", "n_epochs=-1"],
        ["--ppo", "learning_rate=abc"],
        ["--ppo", "gamma=2"],
        ["--ppo", "n_epoch=3"],
        ["--env", "mass_scael=1.1"],
        ["--env", "friction_scale=9"],
        ["--env", "novalue"],
    ],
)
def test_bad_training_settings_are_usage_errors_before_any_run_folder(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as stop:
        train.main(["--config", "smoke", "--out", str(tmp_path / "runs"), *argv])
    assert stop.value.code == 2  # argparse's usage error
    err = capsys.readouterr().err
    assert "error:" in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


def test_training_settings_refuse_unknown_keys_and_bad_env_keywords():
    from drift_env.errors import InvalidArgumentError
    from training.configs import NOMINAL

    with pytest.raises(ValueError, match="total_timestep"):
        NOMINAL.with_settings({"total_timestep": 10})
    with pytest.raises(ValueError, match="learning_rat"):
        NOMINAL.with_settings({"ppo": {"learning_rat": 1e-4}})
    with pytest.raises(InvalidArgumentError, match="friction_scale"):
        NOMINAL.with_settings({"env_kwargs": {"friction_scale": 3.0}})


@pytest.mark.parametrize("variant", PPO_VARIANTS)
def test_shipped_policy_loads_and_acts_on_raw_observations(variant):
    for suffix in (".npz", ".zip"):  # the arrays that act, the SB3 zip that fine-tunes
        if not (POLICY_DIR / f"ppo_{variant}{suffix}").exists():
            pytest.fail(f"the shipped policy ppo_{variant}{suffix} is missing from {POLICY_DIR}")
    policy = load_ppo(variant)
    env = DriftCorneringEnv(scenario="a", start_noise=0)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    assert state is None and action.shape == (2,) and np.all(np.abs(action) <= 1)
    batch, _ = policy.predict(np.stack([obs, obs]))
    np.testing.assert_array_equal(batch[0], action)


@pytest.mark.parametrize("variant", PPO_VARIANTS)
def test_shipped_policy_holds_case_b_from_the_papers_start(variant):
    """Every shipped policy holds (b) in the success band for the whole last second."""
    policy = load_ppo(variant)
    env = DriftCorneringEnv(scenario="b", start_noise=0)
    obs, _ = env.reset(seed=0)
    errors = []
    for _ in range(env.episode_steps):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        assert not terminated
        errors.append(np.abs(info["state"][:3] - info["target"][:3]))
    assert truncated
    assert np.all(np.array(errors[-100:]) <= np.array(SUCCESS_BAND))


def test_load_ppo_rejects_unknown_variants():
    with pytest.raises(ValueError, match="variant"):
        load_ppo("huge")


@pytest.mark.slow
def test_shipped_policy_fine_tunes_the_stable_baselines3_way(tmp_path):
    """The shipped files are PPO.save and VecNormalize.save files: loaded as SB3 loads them,
    the policy acts as load_ppo's arrays do (to float32's precision) and trains on."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from drift_env.sb3 import DriftVecEnv

    env = VecNormalize.load(str(POLICY_DIR / "ppo_nominal_vecnormalize.pkl"), DriftVecEnv(n_envs=4, seed=0))
    model = PPO.load(str(POLICY_DIR / "ppo_nominal.zip"), env=env, device="cpu", n_steps=64, batch_size=64)
    env.training = False  # a reset in training mode would update the statistics first
    obs = env.reset()
    raw = env.get_original_obs()
    np.testing.assert_allclose(
        model.predict(obs, deterministic=True)[0].clip(-1, 1), load_ppo().predict(raw)[0], atol=2e-6
    )
    env.training = True
    count = env.obs_rms.count
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256 and env.obs_rms.count > count


@pytest.mark.slow
def test_evaluate_takes_an_sb3_run_folder_laid_out_as_rl_zoo3_does(tmp_path):
    """rl-zoo3 keeps best_model.zip, the final <env id>.zip and <env id>/vecnormalize.pkl."""
    import shutil

    run = tmp_path / "logs" / "ppo" / "DriftCornering-v0_1"
    (run / "DriftCornering-v0").mkdir(parents=True)
    shutil.copy(POLICY_DIR / "ppo_nominal.zip", run / "best_model.zip")
    shutil.copy(POLICY_DIR / "ppo_nominal.zip", run / "DriftCornering-v0.zip")
    shutil.copy(POLICY_DIR / "ppo_nominal_vecnormalize.pkl", run / "DriftCornering-v0" / "vecnormalize.pkl")
    from drift_env.baselines import PPOPolicy

    obs = np.stack([DriftCorneringEnv(scenario=s).reset(seed=0)[0] for s in ("a", "b")])
    np.testing.assert_allclose(
        PPOPolicy.from_run(run, trusted=True).predict(obs)[0], load_ppo().predict(obs)[0], atol=2e-6
    )
    (run / "best_model.zip").unlink()
    with pytest.raises(FileNotFoundError, match=r"best_model\.zip"):
        PPOPolicy.from_run(run.parent, trusted=True)  # a folder with no model names what it looked for
    argv = ["--episodes", "1", "--out", str(tmp_path / "results"), "--ppo", str(run), "--suites", "b_paper"]
    evaluate.main([*argv, "--trusted"])
    with open(tmp_path / "results" / "metrics.csv") as f:
        rows = {r["policy"]: r for r in csv.DictReader(f)}
    assert float(rows["ppo[DriftCornering-v0_1]"]["success_rate"]) == 1.0


@pytest.mark.slow
def test_rl_zoo3_trains_with_the_packaged_hyperparameters_and_evaluate_reads_its_run(tmp_path):
    import subprocess
    import sys

    import yaml

    from drift_env.baselines import PPOPolicy
    from drift_env.presets import hyperparams

    argv = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", "DriftCornering-v0"]
    argv += ["--gym-packages", "drift_env", "--conf-file", "drift_env.presets", "--num-threads", "1"]
    argv += ["-f", str(tmp_path), "-n", "512", "--eval-freq", "256", "--eval-episodes", "1", "--seed", "0"]
    argv += ["-params", "n_envs:2", "n_steps:64", "batch_size:64"]
    subprocess.run(argv, check=True, capture_output=True, text=True)
    run = tmp_path / "ppo" / "DriftCornering-v0_1"
    used = dict(yaml.unsafe_load((run / "DriftCornering-v0" / "config.yml").read_text()))
    # The packaged settings reached the run (other than the three overridden above).
    for key in ("learning_rate", "gamma", "n_epochs", "policy_kwargs", "normalize"):
        assert used[key] == hyperparams["DriftCornering-v0"][key], key
    assert used["env_kwargs"]["start_factors"] == hyperparams["DriftCornering-v0"]["env_kwargs"]["start_factors"]
    obs, _ = DriftCorneringEnv(scenario="a").reset(seed=0)
    action, _ = PPOPolicy.from_run(run, trusted=True).predict(obs)
    assert action.shape == (2,) and np.all(np.abs(action) <= 1)


@pytest.mark.slow
def test_a_killed_run_continues_from_its_last_evaluation(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    run_dir = tmp_path / "run"
    argv = [sys.executable, "-m", "training.train", "--config", "smoke", "--timesteps", "30720"]
    argv += ["--run-dir", str(run_dir), "--no-progress"]
    first = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (run_dir / "checkpoint" / "model.zip").exists():
        assert first.poll() is None and time.monotonic() < deadline, "no checkpoint before the run ended"
        time.sleep(0.02)
    first.send_signal(signal.SIGKILL)
    first.wait()
    assert not (run_dir / "throughput.json").exists()
    done = subprocess.run(argv, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "continuing" in done.stdout
    throughput = json.loads((run_dir / "throughput.json").read_text())
    assert throughput["resumed_from_timesteps"] >= 2048 and throughput["timesteps"] == 30720
    evaluations = np.load(run_dir / "evaluations.npz")
    # Every scheduled evaluation is there once, the ones before the kill included.
    assert list(evaluations["timesteps"]) == list(range(2048, 30721, 2048))
    compared = [int(row["timesteps"]) for row in read_time_to_result(run_dir / TIME_TO_RESULT)]
    assert compared == [t for t in range(2048, 30721, 2048) for _ in NOMINAL_SUITES]
    assert not (run_dir / "checkpoint").exists()
    again = subprocess.run(argv, capture_output=True, text=True)
    assert again.returncode != 0 and "holds a completed run" in again.stderr


@pytest.mark.parametrize("rule", ["return", "comparison"])
def test_each_evaluation_compares_the_current_model_with_the_controller_per_start(tmp_path, rule):
    """time_to_result.csv: at each evaluation, per nominal suite, the model of that moment and the
    controller from the same validation starts (checked at the evaluation whose model the run
    keeps: by the best mean return, or by the best comparison with the controller)."""
    from drift_env.baselines import PPOPolicy, SlidingModePolicy, as_trained
    from training.configs import CONFIGS
    from training.learn import comparison_score
    from training.learn import train as train_run
    from training.rollout import VALIDATION_SEED, compare_with_controller, episode_metrics, run_batch, suites

    config = CONFIGS["smoke_residual"].with_overrides(best_model=rule)
    run_dir = train_run(config, tmp_path, progress_bar=False, run_dir=tmp_path / "run")
    rows = read_time_to_result(run_dir / TIME_TO_RESULT)
    assert [(int(r["timesteps"]), r["suite"]) for r in rows] == [(t, s) for t in (2048, 4096) for s in NOMINAL_SUITES]
    walls = [float(r["wall_seconds"]) for r in rows]
    assert 0 < walls[0] < walls[-1]
    if rule == "return":
        evaluations = np.load(run_dir / "evaluations.npz")
        best = int(np.argmax(evaluations["results"].mean(axis=1)))  # the first best: the one best_model.zip holds
    else:
        scores = [comparison_score(rows[3 * k : 3 * k + 3]) for k in range(2)]
        best = scores.index(max(scores))
    kept = as_trained(
        PPOPolicy.load(run_dir / "best_model.zip", run_dir / "vecnormalize.pkl", trusted=True), config.to_dict()
    )
    n = config.comparison_episodes
    for row, suite in zip(
        rows[3 * best : 3 * best + 3], (s for s in suites() if s.name in NOMINAL_SUITES), strict=True
    ):
        learned, base = (
            episode_metrics(run_batch(p, suite.env_kwargs, n, VALIDATION_SEED)) for p in (kept, SlidingModePolicy())
        )
        means, base_means, beats = compare_with_controller(learned, base, nominal=True)
        assert int(row["episodes"]) == n and row["beats"] == str(int(beats))
        for key, value in means.items():
            assert float(row[key]) == pytest.approx(value, rel=1e-5)
            assert float(row[f"controller_{key}"]) == pytest.approx(base_means[key], rel=1e-5)


def test_the_comparison_score_ranks_suites_beaten_then_success_then_rms():
    from training.learn import comparison_score

    def rows(beats, success, rms_dv):
        return [
            {
                "beats": b,
                "success": s,
                "controller_success": 1.0,
                "rms_dV": v,
                "controller_rms_dV": 0.02,
                "rms_dbeta_deg": 0.3,
                "controller_rms_dbeta_deg": 0.3,
            }
            for b, s, v in zip(beats, success, rms_dv, strict=True)
        ]

    ranked = [
        rows([0, 0, 1], [0.9, 1.0, 1.0], [0.01, 0.01, 0.01]),
        rows([0, 1, 1], [0.9, 1.0, 1.0], [0.03, 0.03, 0.03]),
        rows([0, 1, 1], [1.0, 1.0, 1.0], [0.03, 0.03, float("nan")]),
        rows([0, 1, 1], [1.0, 1.0, 1.0], [0.03, 0.03, 0.03]),
        rows([1, 1, 1], [1.0, 1.0, 1.0], [0.019, 0.019, 0.019]),
    ]
    scores = [comparison_score(r) for r in ranked]
    assert scores == sorted(scores) and len(set(scores)) == len(scores)


def test_bad_model_keeping_rules_are_refused_naming_the_setting():
    from drift_env.errors import InvalidArgumentError
    from training.configs import CONFIGS

    with pytest.raises(InvalidArgumentError, match=r"best_model must be one of \('return', 'comparison'\)"):
        CONFIGS["smoke"].with_overrides(best_model="latest")
    for config, change in (("smoke", {"comparison_episodes": 0}), ("smoke_course", {}), ("smoke_tenth_scale", {})):
        with pytest.raises(InvalidArgumentError, match=r"comparison_episodes > 0, on the paper car's single drifts"):
            CONFIGS[config].with_overrides(best_model="comparison", **change)


def test_the_residual_env_adds_the_correction_to_the_controllers_action():
    from drift_env.baselines import ResidualPolicy, SlidingModePolicy, residual_action
    from drift_env.errors import InvalidArgumentError
    from drift_env.presets import NOMINAL_ENV_KWARGS
    from drift_env.sb3 import DriftVecEnv, ResidualOnController

    controller = SlidingModePolicy()
    plain = DriftVecEnv(n_envs=4, seed=3, **NOMINAL_ENV_KWARGS)
    residual = ResidualOnController(DriftVecEnv(n_envs=4, seed=3, **NOMINAL_ENV_KWARGS), 0.2)
    obs, obs_r = plain.reset(), residual.reset()
    correction = np.tile(np.array([[0.5, -1.0]], dtype=np.float32), (4, 1))
    for _ in range(600):  # past the first auto-resets: the controller acts on each new episode's start
        base, _ = controller.predict(obs)
        obs, _, done, _ = plain.step(residual_action(base, correction, 0.2))
        obs_r, _, done_r, _ = residual.step(correction)
        np.testing.assert_array_equal(obs_r, obs)
        np.testing.assert_array_equal(done_r, done)

    class Zero:
        def predict(self, observation, deterministic=True):
            return np.zeros((len(observation), 2), dtype=np.float32), None

    np.testing.assert_array_equal(ResidualPolicy(controller, Zero(), 0.2).predict(obs)[0], controller.predict(obs)[0])
    with pytest.raises(InvalidArgumentError, match="scale"):
        ResidualOnController(DriftVecEnv(n_envs=1), 0.0)
    with pytest.raises(InvalidArgumentError, match="scale"):
        ResidualPolicy(controller, Zero(), True)


@pytest.mark.slow
def test_a_residual_run_evaluates_as_the_controller_plus_its_correction(tmp_path):
    from drift_env.baselines import ResidualPolicy, policy_of_run

    run_dir = train.main(["--config", "smoke_residual", "--out", str(tmp_path), "--no-progress"])
    policy = policy_of_run(run_dir)
    assert isinstance(policy, ResidualPolicy) and policy.scale == 0.2
    obs, _ = DriftCorneringEnv(scenario="a").reset(seed=0)
    action, _ = policy.predict(obs)
    correction, _ = policy.correction.predict(obs)
    base, _ = policy.base.predict(obs)
    np.testing.assert_allclose(action, np.clip(base + 0.2 * correction, -1, 1), rtol=1e-6)


@pytest.mark.slow
def test_a_course_policy_trains_is_recorded_and_shown_beside_the_course_baselines(tmp_path):
    from training import course_rollout, courses

    run_dir = train.main(["--config", "smoke_course", "--out", str(tmp_path / "runs"), "--no-progress"])
    records, out = tmp_path / "records", tmp_path / "courses"
    courses.main(["--episodes", "2", "--record", str(run_dir), "--records", str(records)])
    recorded = courses.read_episodes(records / "smoke_course-0" / "test.csv")
    assert set(recorded) == {s.name for s in course_rollout.recorded_suites()} and len(recorded) == 12
    assert set(courses.read_episodes(records / "smoke_course-0" / "validation.csv")) == {"random"}
    kept = records / "smoke_course-0"  # the model stays with the records: recorded again, the same episodes
    run_json = (kept / "run.json").read_text()
    courses.main(["--episodes", "2", "--record", str(kept), "--records", str(records)])
    again = courses.read_episodes(kept / "test.csv")
    assert all(np.array_equal(again[s][k], recorded[s][k]) for s in recorded for k in recorded[s])
    assert (kept / "run.json").read_text() == run_json
    rows = courses.main(["--episodes", "2", "--suites", "transition", "--records", str(records), "--out", str(out)])
    assert [r["policy"] for r in rows] == ["course_controller", "general_path", "feed_forward", "ppo_smoke_course"]
    ppo = rows[3]
    assert set(ppo["paired"]) == {"general_path", "course_controller"}  # the same 2 starts: paired
    assert ppo["runs"] == 1 and ppo["completed"][0] == recorded["transition"]["completed"].mean()
    low, high = ppo["max_lateral_m"][1:]
    assert 0.0 <= low <= ppo["max_lateral_m"][0] <= high
    assert (out / "metrics.csv").exists() and (out / "fig_courses.png").exists() and (out / "fig_figure8.png").exists()


@pytest.mark.parametrize(("command", "extra"), [("train", "train"), ("sweep", "train,sweep"), ("bench", "train")])
def test_a_console_command_without_its_extra_names_the_extra(monkeypatch, command, extra):
    import importlib.util

    from training import console

    installed = importlib.util.find_spec
    absent = {"torch", "ray"}
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name in absent else installed(name, *a))
    with pytest.raises(SystemExit, match=rf"pip install 'drift-env\[{extra}\]'"):
        getattr(console, command)()


def test_the_sweep_report_without_its_extra_names_the_extra(monkeypatch, capsys, tmp_path):
    import importlib.util

    installed = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "rliable" else installed(name, *a)
    )
    with pytest.raises(SystemExit) as stop:
        evaluate.main(["--sweep", str(tmp_path)])
    assert stop.value.code == 2 and "pip install 'drift-env[sweep]'" in capsys.readouterr().err


@pytest.mark.slow
def test_the_minute_config_beats_the_controller(tmp_path):
    """``small_residual_narrow_reward`` with its defaults (600k steps, about a minute), a
    training seed and starts that neither the validation (training seeds 0-3, seed 2,000,000)
    nor docs/training.md (seeds 10-14, seed 1,000,000) use: at least as successful as the
    controller on (a), (b), random and random at 0.9 D, with no larger RMS dV and dbeta on
    the first three."""
    from drift_env.baselines import SlidingModePolicy, policy_of_run
    from drift_env.envs.config import DriftConfig
    from training.minute import episodes, run
    from training.rollout import NOMINAL_SUITES, compare_with_controller, suites

    folder, _ = run(20, tmp_path)
    policy = policy_of_run(folder)
    for suite in (s for s in suites() if s.name in (*NOMINAL_SUITES, "random_friction_0.9")):
        base, learned = (
            episodes(p, suite.env_kwargs, 40, seed=3_000_000)
            for p in (SlidingModePolicy.for_env(DriftConfig(**suite.env_kwargs)), policy)
        )
        means, _, beats = compare_with_controller(learned, base, suite.name in NOMINAL_SUITES)
        assert beats, (suite.name, means)


def test_the_out_of_family_suites_pose_targets_outside_the_training_family():
    """Each out-of-family suite's targets lie beyond the training family's edge on its axis
    (and within it on the others), and the suites are labelled as such."""
    from drift_env.envs import DriftCorneringVectorEnv
    from drift_env.envs.config import DEFAULT_RANDOM_FAMILY
    from training.configs import CONFIGS
    from training.rollout import beyond_the_family, suites

    assert CONFIGS["small_residual_narrow_reward"].env_kwargs.get("random_family") is None  # trained on the default
    beyond = [s for s in suites() if s.group == "out_of_family"]
    assert [s.name for s in beyond] == [f"random_{label}" for label in beyond_the_family()]
    for suite in beyond:
        venv = DriftCorneringVectorEnv(num_envs=64, **suite.env_kwargs)
        venv.reset(seed=0)
        targets = [venv._core.target(i) for i in range(64)]
        values = {
            "radius": np.array([t.radius for t in targets]),
            "speed": np.array([t.state[0] for t in targets]),
            "sideslip": np.array([t.state[1] for t in targets]),
        }
        (axis,) = suite.env_kwargs["random_family"]
        for key, value in values.items():
            low, high = DEFAULT_RANDOM_FAMILY[key]
            inside = (value >= low - 1e-9) & (value <= high + 1e-9)
            assert (not inside.any()) if key == axis else inside.all(), (suite.name, key)
