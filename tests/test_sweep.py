"""training.sweep (Ray tasks, retries, reruns) and the interval estimates of training.evaluate --sweep."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from training.records import BASELINES, Trial, median_trial, write_record
from training.rollout import EPISODE_COLUMNS, suites
from training.sweep import SweepSettings, check_settings
from training.sweep_report import estimate, load, probability_of_improvement


def fake_episodes(path: Path, policy: str, success: float, ret: float, episodes: int = 10) -> None:
    """An episodes.csv on every suite: the first success*episodes episodes succeed, all survive,
    every return is ret."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["suite", "policy", "episode", *EPISODE_COLUMNS])
        for suite in suites():
            for i in range(suite.episodes or episodes):
                writer.writerow([suite.name, policy, i, int(i < success * episodes), 1, ret, 0.1, 1.0, 0.01])


def fake_sweep(tmp_path: Path, successes: list[float], returns: list[float]) -> Path:
    sweep = tmp_path / "sweep"
    check_settings(sweep, SweepSettings(timesteps=None, episodes=10))
    for seed, (success, ret) in enumerate(zip(successes, returns, strict=True)):
        folder = Trial("nominal", seed).folder(sweep)
        fake_episodes(folder / "episodes.csv", "ppo_nominal", success, ret)
        write_record(folder, {"status": "done"})
    fake_episodes(sweep / BASELINES / "episodes.csv", "sliding_mode", 0.5, 400.0)
    write_record(sweep / BASELINES, {"status": "done"})
    return sweep


def test_the_report_shows_every_recorded_column():
    from training.sweep_report import HIGHER_IS_BETTER, SHOWN

    assert tuple(SHOWN) == EPISODE_COLUMNS and set(HIGHER_IS_BETTER) == set(SHOWN)


def test_five_runs_give_the_interquartile_mean_fewer_the_mean(tmp_path):
    successes = [0.0, 0.6, 0.7, 0.8, 1.0]
    data = load(fake_sweep(tmp_path / "five", successes, [300.0, 390.0, 410.0, 420.0, 500.0]))
    e = estimate(data, "a", "ppo_nominal", "success")
    assert e.point == pytest.approx(0.7) and e.n == 5 and e.over == "runs"  # the middle three of five
    assert 0.0 <= e.low <= e.point <= e.high <= 1.0 and e.low < e.high
    data = load(fake_sweep(tmp_path / "three", successes[:3], [300.0, 390.0, 410.0]))
    assert estimate(data, "a", "ppo_nominal", "success").point == pytest.approx(np.mean(successes[:3]))


def test_the_controllers_interval_is_over_its_starts_and_the_improvement_counts_runs(tmp_path):
    data = load(fake_sweep(tmp_path, [0.5] * 4, [300.0, 390.0, 410.0, 420.0]))
    e = estimate(data, "random", "sliding_mode", "success")
    assert e.point == pytest.approx(0.5) and e.n == 10 and e.over == "starts" and e.low < 0.5 < e.high
    one_start = estimate(data, "a_paper", "sliding_mode", "success")
    assert one_start.n == 1 and one_start.low == one_start.high == one_start.point
    # Two runs of four have a higher return than the controller's 400 on every suite.
    assert probability_of_improvement(data, "ppo_nominal", "nominal", "return").point == pytest.approx(0.5)
    # Every RMS error is the same as the controller's: ties count half.
    assert probability_of_improvement(data, "ppo_nominal", "nominal", "rms_dV").point == pytest.approx(0.5)


def test_up_to_six_runs_the_bootstrap_is_every_resample_and_so_needs_no_seed():
    from training.stats import SWEEP_RESAMPLES, run_interval, run_resamples

    for runs in (1, 2, 5, 6):
        resamples = run_resamples(runs)
        assert resamples.shape == (runs**runs, runs)
        assert len({tuple(r) for r in resamples}) == runs**runs  # each ordered resample once
    assert run_resamples(7).shape == (SWEEP_RESAMPLES, 7)
    scores = np.array([0.2, 0.9, 0.4, 0.7, 0.5])
    # The same interval whatever order the runs come in: nothing random is left in it.
    assert run_interval(scores) == run_interval(scores[::-1]) == run_interval(np.roll(scores, 2))


def _sweep_with_episodes(tmp_path: Path, ppo_rms: list[np.ndarray], controller_rms: np.ndarray) -> Path:
    """A sweep whose runs and controller differ only in their per-start RMS dV on every suite."""
    sweep = tmp_path / "sweep"
    check_settings(sweep, SweepSettings(timesteps=None, episodes=len(controller_rms)))

    def write(path: Path, policy: str, rms: np.ndarray) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["suite", "policy", "episode", *EPISODE_COLUMNS])
            for suite in suites():
                for i in range(suite.episodes or len(rms)):
                    writer.writerow([suite.name, policy, i, 1, 1, 400.0, rms[i], 1.0, 0.01])

    for seed, rms in enumerate(ppo_rms):
        folder = Trial("nominal", seed).folder(sweep)
        write(folder / "episodes.csv", "ppo_nominal", rms)
        write_record(folder, {"status": "done"})
    write(sweep / BASELINES / "episodes.csv", "sliding_mode", controller_rms)
    write_record(sweep / BASELINES, {"status": "done"})
    return sweep


def test_verdicts_are_paired_per_start(tmp_path):
    """The starts differ far more than the policies do: every run is 0.01 m/s below the
    controller on every start, which the paired difference finds and the two intervals, over
    runs and over starts, do not separate."""
    from training.sweep_report import paired_difference, verdict

    starts = np.linspace(0.05, 1.0, 10)
    runs = [starts - 0.01 + 0.001 * k for k in range(5)]
    data = load(_sweep_with_episodes(tmp_path, runs, starts))
    ppo, controller = (
        estimate(data, "random", "ppo_nominal", "rms_dV"),
        estimate(data, "random", "sliding_mode", "rms_dV"),
    )
    assert ppo.low <= controller.high and controller.low <= ppo.high  # the unpaired intervals overlap
    d = paired_difference(data, "random", "ppo_nominal", "rms_dV")
    assert d.point == pytest.approx(-0.008) and d.high < 0
    assert verdict(data, "random", "ppo_nominal", "rms_dV") == "better"
    assert verdict(data, "random", "ppo_nominal", "success") == "≈"  # no difference at all


def test_an_unfinished_trial_or_other_settings_are_refused(tmp_path):
    sweep = fake_sweep(tmp_path, [0.5], [400.0])
    with pytest.raises(SystemExit, match="swept with"):
        check_settings(sweep, SweepSettings(timesteps=1000, episodes=10))
    write_record(Trial("nominal", 1).folder(sweep), {"status": "running"})
    with pytest.raises(SystemExit, match="seed-1 is not finished"):
        load(sweep)


def drop_suite(path: Path, suite: str) -> None:
    rows = path.read_text().splitlines(keepends=True)
    path.write_text("".join(r for r in rows if not r.startswith(f"{suite},")))


def test_a_suite_a_family_lacks_is_a_gap_and_a_suite_some_runs_lack_is_refused(tmp_path):
    from training.sweep_report import coverage

    sweep = fake_sweep(tmp_path, [0.5, 0.6], [300.0, 500.0])
    for seed in (0, 1):
        drop_suite(Trial("nominal", seed).folder(sweep) / "episodes.csv", "a_four_wheel")
    data = load(sweep)
    gap = estimate(data, "a_four_wheel", "ppo_nominal", "success")
    assert gap.n == 0 and np.isnan(gap.point) and gap.shown("success") == "–"
    assert estimate(data, "a_four_wheel", "sliding_mode", "success").n == 10
    assert "ppo_nominal on `a_four_wheel`" in coverage(data)
    # The improvement averages over the suites the family has, so the gap does not count.
    assert probability_of_improvement(data, "ppo_nominal", "robustness", "return").point == pytest.approx(0.5)
    drop_suite(Trial("nominal", 0).folder(sweep) / "episodes.csv", "b_four_wheel")
    with pytest.raises(SystemExit, match="1 of the 2 trials of ppo_nominal have the suite b_four_wheel"):
        load(sweep)


def test_the_shipped_trial_is_the_median_by_validation_score(tmp_path):
    folders = []
    for seed, ret in enumerate([300.0, 100.0, 500.0, 200.0]):
        folder = Trial("nominal", seed).folder(tmp_path)
        fake_episodes(folder / "validation.csv", "ppo_nominal", 1.0, ret)
        folders.append(folder)
    assert median_trial(folders) == folders[3]  # 100, [200], 300, 500: the lower median
    assert median_trial(folders[:3]) == folders[0]


@pytest.mark.parametrize(("option", "value"), [("--timesteps", "0"), ("--episodes", "-1"), ("--max-retries", "-1")])
def test_sweep_options_out_of_range_name_themselves(tmp_path, option, value):
    done = subprocess.run(
        [sys.executable, "-m", "training.sweep", option, value, "--out", str(tmp_path)], capture_output=True, text=True
    )
    assert done.returncode == 2 and f"{option} must be at least" in done.stderr


def _wait_for(condition, what: str, process: subprocess.Popen, seconds: float = 180.0) -> None:
    deadline = time.monotonic() + seconds
    while not condition():
        assert process.poll() is None, f"the sweep ended before {what}"
        assert time.monotonic() < deadline, f"no {what} within {seconds} s"
        time.sleep(0.05)


def _record(folder: Path) -> dict:
    try:
        return json.loads((folder / "trial.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


@pytest.mark.slow
def test_a_killed_trial_is_retried_a_lost_one_reported_and_a_rerun_finishes_it(tmp_path):
    out = tmp_path / "sweep"
    argv = [sys.executable, "-m", "training.sweep", "--configs", "smoke", "--seeds", "0", "1", "--timesteps", "30720"]
    argv += ["--episodes", "2", "--out", str(out), "--workers", "2", "--max-retries", "1"]
    killed, lost = Trial("smoke", 0).folder(out), Trial("smoke", 1).folder(out)
    sweep = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        # Kill the first attempt's worker after its first checkpoint: Ray restarts the trial.
        _wait_for(lambda: (killed / "checkpoint" / "model.zip").exists(), "checkpoint", sweep)
        first = _record(killed)
        os.kill(first["pid"], signal.SIGKILL)
        # Kill the second attempt too: with --max-retries 1 the trial is lost, and the sweep says so.
        _wait_for(lambda: _record(killed).get("attempts") == 2, "second attempt", sweep)
        os.kill(_record(killed)["pid"], signal.SIGKILL)
        stdout, _ = sweep.communicate(timeout=300)
    finally:  # on a failure above, no sweep or open pipe outlives the test (into the next one's warnings)
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait()
        assert sweep.stdout is not None
        sweep.stdout.close()
    assert sweep.returncode == 1, stdout
    assert "FAILED smoke/seed-0" in stdout and "0 running, 1 failed" in stdout
    assert _record(killed)["status"] == "failed" and _record(lost)["status"] == "done"
    finished = (lost / "episodes.csv").stat().st_mtime_ns

    rerun = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stdout + rerun.stderr
    assert "1 already done" in rerun.stdout
    assert (lost / "episodes.csv").stat().st_mtime_ns == finished  # skipped, not redone
    record = _record(killed)
    assert record["status"] == "done" and record["attempts"] == 3
    assert "continuing" in (killed / "log.txt").read_text()
    evaluations = np.load(killed / "evaluations.npz")
    assert list(evaluations["timesteps"]) == list(range(2048, 30721, 2048))

    report = subprocess.run(
        [sys.executable, "-m", "training.evaluate", "--sweep", str(out)], capture_output=True, text=True, timeout=300
    )
    assert report.returncode == 0, report.stderr
    assert "ppo_smoke" in report.stdout  # the sweep's own config, though no shipped policy has it
    with open(out / "intervals.csv") as f:
        rows = {(r["suite"], r["policy"], r["metric"]): r for r in csv.DictReader(f)}
    assert rows[("random", "ppo_smoke", "success")]["n"] == "2"
    assert rows[("random", "sliding_mode", "success")]["over"] == "starts"
    assert (out / "fig_intervals.png").stat().st_size > 10_000

    # A suite added to the evaluation later is evaluated on the trials' own models and merged
    # into their records; re-adding one they have reproduces its rows exactly.
    before = {folder: (folder / "episodes.csv").read_text() for folder in (killed, lost, out / "baselines")}
    added = subprocess.run([*argv, "--add-suites", "a"], capture_output=True, text=True, timeout=300)
    assert added.returncode == 0, added.stdout + added.stderr
    assert {folder: (folder / "episodes.csv").read_text() for folder in before} == before
    # Every trial keeps its model (policy.npz), so the whole sweep re-evaluates without
    # retraining; on the same env its records come out the same.
    validation = {folder: (folder / "validation.csv").read_text() for folder in (killed, lost)}
    again = subprocess.run([*argv, "--reevaluate"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stdout + again.stderr
    assert {folder: (folder / "episodes.csv").read_text() for folder in before} == before
    assert {folder: (folder / "validation.csv").read_text() for folder in validation} == validation
    assert all((folder / "policy.npz").exists() for folder in (killed, lost))


@pytest.mark.slow
def test_the_committed_sweep_records_give_the_committed_pages(tmp_path):
    from training.pages import README, RESULTS_BEGIN, RESULTS_END, ROOT, SWEEP, SWEEP_PAGE
    from training.sweep_report import headline_table, load, report

    copy = tmp_path / SWEEP.relative_to(ROOT)
    for path in SWEEP.rglob("*"):
        if path.name in ("sweep.json", "trial.json", "episodes.csv", "validation.csv"):
            (copy / path.parent.relative_to(SWEEP)).mkdir(parents=True, exist_ok=True)
            (copy / path.relative_to(SWEEP)).write_bytes(path.read_bytes())
    page = tmp_path / "sweep.md"
    printed = report(copy, page, None, tmp_path)
    headline = headline_table(load(copy))
    assert page.read_text() == SWEEP_PAGE.read_text()
    assert printed.splitlines()[0].count("|") > headline.splitlines()[0].count(
        "|"
    )  # every config, not the shipped ones
    assert (copy / "intervals.csv").read_text() == (SWEEP / "intervals.csv").read_text()
    readme = README.read_text()
    assert f"{RESULTS_BEGIN}\n{headline}\n{RESULTS_END}" in readme


@pytest.mark.slow
def test_the_vectorised_bootstrap_gives_rliables_intervals():
    import warnings

    from rliable import library, metrics

    from training.stats import iqm_or_mean, iqm_or_mean_of_resamples, percentile_interval, stratified_resamples
    from training.sweep_report import improvement_over

    rng = np.random.default_rng(7)
    scores = rng.uniform(size=(7, 1))
    x, y = rng.uniform(size=(6, 3)), rng.uniform(size=(1, 3))
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "random_state is deprecated", FutureWarning)
        point, interval = library.get_interval_estimates(
            {"x": scores},
            lambda s: np.array([metrics.aggregate_iqm(s)]),
            reps=2000,
            random_state=np.random.RandomState(0),
        )
        p_point, p_interval = library.get_interval_estimates(
            {"p": (x, y)},
            lambda a, b: np.array([metrics.probability_of_improvement(a, b)]),
            reps=2000,
            random_state=np.random.RandomState(0),
        )
    assert iqm_or_mean(scores) == pytest.approx(point["x"][0])
    ours = percentile_interval(iqm_or_mean_of_resamples(stratified_resamples(scores, 1)))
    np.testing.assert_allclose(ours, interval["x"][:, 0], atol=0.03)  # Monte-Carlo error of 2000 resamples
    assert float(improvement_over(x, y)) == pytest.approx(p_point["p"][0])
    ours = percentile_interval(improvement_over(stratified_resamples(x, 1), y))
    np.testing.assert_allclose(ours, p_interval["p"][:, 0], atol=0.06)


@pytest.mark.slow
def test_a_sweep_runs_on_a_ray_cluster_started_with_a_token_and_without_it_says_so(tmp_path):
    """Ray 2.61's `ray start --head` requires an auth token; the driver needs the same one."""
    import secrets
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    token = tmp_path / "token"
    token.write_text(secrets.token_hex(32))
    env = {**os.environ, "RAY_AUTH_TOKEN_PATH": str(token)}
    ray = str(Path(sys.executable).parent / "ray")
    head = [ray, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false"]
    subprocess.run([*head, "--disable-usage-stats"], env=env, check=True, capture_output=True, timeout=180)
    try:
        argv = [sys.executable, "-m", "training.sweep", "--address", f"127.0.0.1:{port}", "--configs", "smoke"]
        argv += ["--seeds", "0", "--timesteps", "2048", "--episodes", "1", "--out", str(tmp_path / "sweep")]
        done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=900)
        assert done.returncode == 0, done.stdout + done.stderr
        assert _record(tmp_path / "sweep" / "smoke" / "seed-0")["status"] == "done"
        without = {k: v for k, v in env.items() if k != "RAY_AUTH_TOKEN_PATH"}
        refused = subprocess.run(
            [*argv[:-1], str(tmp_path / "other")], env=without, capture_output=True, text=True, timeout=300
        )
        assert refused.returncode != 0 and "RAY_AUTH_TOKEN_PATH" in refused.stderr
        assert "Traceback" not in refused.stderr
    finally:
        subprocess.run([ray, "stop", "--force"], env=env, capture_output=True, timeout=120)


def test_validation_holds_no_test_episode(tmp_path):
    """The exact-start suites start alike at any seed, so their validation episodes would be their
    test episodes: validation leaves them out, and a record that still holds them (from before)
    is scored without them."""
    from drift_env.baselines import SlidingModePolicy
    from training.records import validation_score
    from training.rollout import EVAL_SEED, VALIDATION_SEED, exact_start_suites, run_batch

    assert exact_start_suites() == ["a_paper", "b_paper"]
    exact = next(s for s in suites() if s.name == "a_paper")
    test, validation = (
        run_batch(SlidingModePolicy(), exact.env_kwargs, 1, seed) for seed in (EVAL_SEED, VALIDATION_SEED)
    )
    assert np.array_equal(test.states, validation.states)
    folder = tmp_path / "trial"
    folder.mkdir()
    with open(folder / "validation.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["suite", "policy", "episode", *EPISODE_COLUMNS])
        for suite, ret in (("a_paper", 1000.0), ("b_paper", 1000.0), ("a", 10.0), ("random", 20.0)):
            w.writerow([suite, "ppo_x", 0, 1, 1, ret, 0.1, 0.1, 0.1])
    assert validation_score(folder) == 15.0


def test_a_trial_first_beats_the_controller_where_every_compared_suite_does(tmp_path):
    from training.records import TIME_TO_RESULT, write_time_to_result
    from training.sweep_report import first_beats

    def rows(steps: int, wall: float, beats: tuple[int, ...]) -> list[dict]:
        return [
            {"timesteps": steps, "wall_seconds": wall, "suite": s, "episodes": 4, "beats": b}
            for s, b in zip(("a", "b", "random"), beats, strict=True)
        ]

    path = tmp_path / TIME_TO_RESULT
    write_time_to_result(path, rows(100, 5.0, (1, 1, 0)) + rows(200, 9.0, (1, 1, 1)) + rows(300, 14.0, (0, 1, 1)))
    assert first_beats(tmp_path) == (200, 9.0)
    write_time_to_result(path, rows(100, 5.0, (1, 0, 1)) + rows(200, 9.0, (0, 1, 1)))
    assert first_beats(tmp_path) is None


def test_paired_runs_compare_start_by_start_over_the_starts_both_have():
    from training.stats import paired_runs

    reference = np.array([1.0, 2.0, np.nan, 4.0])
    runs = [np.array([2.0, 2.0, 5.0, np.nan]), np.array([1.0, 3.0, 1.0, 6.0])]
    estimate, low, high = paired_runs(runs, reference)
    assert estimate == pytest.approx(np.mean([0.5, 1.0]))  # (1 + 0) / 2 and (0 + 1 + 2) / 3
    assert 0.5 <= low < estimate < high <= 1.0  # the bootstrap over the two runs
    assert paired_runs([np.full(4, np.nan)], reference) is None


def test_a_trial_retrains_the_settings_its_folder_records(tmp_path):
    """A trial folder holding a config.json trains that (a trial retrained as it once ran, its
    missing fields TrainConfig's defaults); without one, its config's of today."""
    from training.configs import CONFIGS, TrainConfig
    from training.sweep import trial_config

    settings = SweepSettings(timesteps=None, episodes=10)
    trial = Trial("smoke", 3)
    folder = trial.folder(tmp_path)
    assert trial_config(trial, folder, settings) == CONFIGS["smoke"].with_overrides(seed=3)
    recorded = CONFIGS["smoke"].with_overrides(seed=3, total_timesteps=1234, n_envs=2).to_dict()
    for added_since in ("comparison_episodes", "best_model"):
        del recorded[added_since]
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps(recorded))
    config = trial_config(trial, folder, settings)
    assert (config.total_timesteps, config.n_envs, config.seed) == (1234, 2, 3)
    defaults = TrainConfig(name="smoke")
    assert (config.comparison_episodes, config.best_model) == (defaults.comparison_episodes, defaults.best_model)
    with pytest.raises(SystemExit, match="is not the config of smoke seed 4"):
        trial_config(Trial("smoke", 4), folder, settings)
