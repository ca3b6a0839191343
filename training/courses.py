"""Evaluate the course baselines and PPO course policies on the course suites; write
docs/courses.md and the figure.

    python -m training.courses                 # -> results/courses/, docs/courses.md
    python -m training.courses --episodes 10 --out /tmp/courses
    python -m training.courses --record runs/residual_course-0 runs/residual_course-1 ...
    python -m training.courses --ship residual_course

Suites (starts and random courses from seed 1,000,000 on; every policy sees the same ones),
each course with the steering as an action (``DriftCourse-v0``'s defaults):

| suite | course | plant |
|---|---|---|
| transition, radius_change, figure8 | the named course, the default start distribution | nominal |
| transition_step, figure8_step | the same without the transition ramps (``transition_ramp=0``) | nominal |
| random | a held-out random course per episode | nominal |
| random_steps | the same courses without the transition ramps | nominal |
| random_same_direction | the family without direction reversals | nominal |
| {course}_friction_0.9 | as above, for the ramped courses | tire friction D x 0.9 |
| random_suspension, figure8_suspension | as random and figure8 | the suspension model (the single track's targets) |
| random_four_wheel, figure8_four_wheel | as random and figure8 | the four-wheel model, on its own equilibria |
| random_tenth_scale, figure8_tenth_scale | ``DriftCourseTenthScale-v0``'s random courses and its figure-eight | the 1/10-scale car |
| figure8_57_tenth_scale | its ``course="figure8_57"``: XCAR's figure-eight, 1 m circles at 57 deg | the 1/10-scale car |
| fast_transition | R 10 m at 9 m/s, sideslip 15 -> 45 -> 15 deg, half a turn each | nominal |

Policies: ``course_controller`` (``drift_env.baselines.CourseController``: the sliding-mode
torques of each leg's equilibrium, its steering as feed-forward plus our path feedback),
``general_path`` (``drift_env.general_path.GeneralPathController``: the model inverted for the
path's motion, what ``CourseController.for_env`` gives on the full-size car's single-track and
suspension plants), ``feed_forward`` (each leg's equilibrium steering and torques, no feedback:
the open-loop floor) and every PPO course config recorded under ``results/courses/runs/``.
Each PPO config is also compared with each controller per course: a run's score is its mean
over the suite's episodes of (its episode - the controller's from the same start and course),
and the page shows the IQM over runs (the mean below 5) with the exact run bootstrap's
interval (``paired_table``).

``--record RUN...`` evaluates training.train run folders of course configs on the ramped
suites, nominal and at 0.9 D, and the field's edge (the test starts), and on the validation suite (random courses
from seed 2,000,000 on), and writes their per-episode records to
``results/courses/runs/<config>-<seed>/``. The page shows each recorded config over its runs:
the interquartile mean over runs (the mean below 5 runs) of each run's mean, with a 95 %
stratified-bootstrap interval (training.sweep_report's statistics); a baseline's interval is
over its episodes. ``--ship CONFIG`` ships the run of
CONFIG with the median validation score (mean return over its validation episodes), as
training.sweep does.

Metrics per policy and suite: completion rate (the episode ends at the course's end), mean
fraction of the course covered, the fraction of the episode's steps within the success band
of the current arc's target (|dV| <= 0.25 m/s, |dbeta| <= 2 deg, |dr| <= 0.1 rad/s: whether
the car drifts as the course asks, which completion alone does not say), the fraction of the
transitions (from one leg into the next, its ramp included) after which the car settled into
the band for the rest of the leg and the mean time that took from the transition's start, RMS
and maximum lateral error (m) over the episode, and RMS sideslip and yaw-rate errors from the
current arc's target (deg, rad/s) over the episode.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drift_env.baselines import COURSE_PPO_VARIANTS, POLICY_FILE, CourseController, policy_of_run
from drift_env.envs.config import COURSES
from drift_env.envs.core import OBS_DIM, decode
from drift_env.envs.rendering import PATH_STEP
from drift_env.registration import COURSE_DEFAULTS
from training.course_rollout import (
    EPISODE_FIELDS,
    INTERVAL_METRICS,
    POLICIES,
    course_of,
    recorded_suites,
    run_suite,
    suites,
    summary,
    table,
    validation_suites,
)
from training.pages import IN_SOURCE_TREE, ROOT, write_results_block
from training.records import median_trial, ship_policy, validation_score
from training.rollout import EVAL_SEED, VALIDATION_SEED, Rollout, suite_env
from training.stats import paired_runs

PAGE = ROOT / "docs" / "courses.md"
# The car's outline in the figures, m from the centre of mass: forward, left (as the frames draw it).
FOOTPRINT = np.array([[2.6, 0.85], [-2.0, 0.85], [-2.0, -0.85], [2.6, -0.85]])


def record(course: str) -> dict[str, Any]:
    """One episode of ``CourseController.for_env``'s controller on ``course`` (seed EVAL_SEED):
    per step the pose, state, target, steering, its target, torques and their targets, and the
    course's geometry."""
    venv = suite_env({**COURSE_DEFAULTS, "course": course}, 1)
    rollout = Rollout(CourseController.for_env(venv.config), venv, EVAL_SEED)
    view = course_of(venv, 0)
    keys = ("pose", "state", "target", "steering", "steering_target", "torques", "torque_targets")
    rows: dict[str, list[Any]] = {k: [] for k in keys}
    for step in rollout:
        info = step.info
        targets = decode(step.observation[:, :OBS_DIM], ("steering", "target_torque_front", "target_torque_rear"))[0]
        for key, value in (
            ("pose", info["pose"][0]),
            ("state", info["state"][0]),
            ("target", info["target"][0]),
            ("steering", info["steering"][0]),
            ("steering_target", targets[0]),
            ("torques", info["torques"][0]),
            ("torque_targets", targets[1:]),
        ):
            rows[key].append(value)
    out: dict[str, Any] = {k: np.array(v) for k, v in rows.items()}
    out.update(view=view, dt=venv.config.control_dt, termination=str(info["termination"][0]))
    return out


def plot_courses(out: Path, names: list[str] | None = None, name: str = "fig_courses.png") -> Path:
    """The course controller on each named course (or ``names``): the path with the corridor
    and the car's footprint every second, and the time series of V, beta, r, delta, T_F, T_R
    against their targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    names = names or list(COURSES)
    fig, axes = plt.subplots(
        len(names), 3, figsize=(15, 4.2 * len(names)), gridspec_kw={"width_ratios": [1.2, 1, 1]}, squeeze=False
    )
    for row, course in zip(axes, names, strict=True):
        run = record(course)
        view, pose = run["view"], run["pose"]
        xy = row[0]
        for side in (-1.0, 1.0):
            xy.plot(*view.points(PATH_STEP, side * view.corridor).T, color="0.8", lw=0.8)
        xy.plot(*view.points(PATH_STEP).T, color="0.4", lw=1.2, label="path")
        xy.plot(pose[:, 0], pose[:, 1], color="tab:orange", lw=1.2, label="car")
        every = round(1.0 / run["dt"])
        for x, y, psi in pose[::every]:
            c, s = np.cos(psi), np.sin(psi)
            corners = FOOTPRINT @ np.array([[c, s], [-s, c]])
            xy.add_patch(Polygon(np.add(corners, (x, y)), closed=True, fill=False, color="tab:blue", lw=0.8))
        xy.set_aspect("equal")
        xy.set_title(f"{course}: {run['termination']}")
        xy.legend(loc="upper right", fontsize=8)
        t = np.arange(1, len(pose) + 1) * run["dt"]
        state, target = run["state"], run["target"]
        ax = row[1]
        ax.plot(t, np.degrees(state[:, 1]), color="tab:blue", label="beta (deg)")
        ax.plot(t, np.degrees(target[:, 1]), color="tab:blue", ls="--", lw=0.8)
        ax.plot(t, np.degrees(run["steering"]), color="tab:green", label="delta (deg)")
        ax.plot(t, np.degrees(run["steering_target"]), color="tab:green", ls="--", lw=0.8)
        ax.plot(t, 10 * state[:, 2], color="tab:red", label="10 r (rad/s)")
        ax.plot(t, 10 * target[:, 2], color="tab:red", ls="--", lw=0.8)
        ax.plot(t, state[:, 0], color="k", label="V (m/s)")
        ax.plot(t, target[:, 0], color="k", ls="--", lw=0.8)
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8, ncol=2)
        ax.set_title("state (solid) and target (dashed)")
        ax = row[2]
        for k, (label, colour) in enumerate((("T_F", "tab:purple"), ("T_R", "tab:brown"))):
            ax.plot(t, run["torques"][:, k], color=colour, lw=0.8, label=f"{label} (N m)")
            ax.plot(t, run["torque_targets"][:, k], color=colour, ls="--")
        ax.set_xlabel("t (s)")
        ax.legend(fontsize=8)
        ax.set_title("torques and the legs' equilibrium torques (dashed)")
    fig.tight_layout()
    path = out / name
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


RECORDS = ROOT / "results" / "courses" / "runs"


def write_episodes(path: Path, results: dict[str, dict[str, NDArray[np.float64]]]) -> None:
    """Per-episode records: one row per (suite, episode)."""
    with path.open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["suite", "episode", *EPISODE_FIELDS])
        for suite, values in results.items():
            for i in range(len(values["return"])):
                writer.writerow([suite, i, *(f"{values[k][i]:.6g}" for k in EPISODE_FIELDS)])


def read_episodes(path: Path) -> dict[str, dict[str, NDArray[np.float64]]]:
    rows: dict[str, list[dict[str, str]]] = {}
    with path.open() as f:
        for row in csv.DictReader(f):
            rows.setdefault(row["suite"], []).append(row)
    return {suite: {k: np.array([float(r[k]) for r in rs]) for k in EPISODE_FIELDS} for suite, rs in rows.items()}


def record_run(run_dir: Path, episodes: int, records: Path) -> Path:
    """Evaluates a training.train run folder of a course config on every suite (test starts)
    and the validation suites; writes ``records/<config>-<seed>/`` with the run's model
    (``policy.npz``) and ``config.json``, so that the record folder itself can be recorded
    again (it then keeps its ``run.json``, which names the training folder ``--ship`` copies)."""
    config = json.loads((run_dir / "config.json").read_text())
    if "course" not in config.get("env_kwargs", {}):
        raise SystemExit(f"{run_dir} is not a run of a course config (its env_kwargs have no course)")
    policy = policy_of_run(run_dir)
    folder = records / f"{config['name']}-{config['seed']}"
    folder.mkdir(parents=True, exist_ok=True)
    for name, chosen, seed in (
        ("test", recorded_suites(), EVAL_SEED),
        ("validation", validation_suites(), VALIDATION_SEED),
    ):
        results = {}
        for suite in chosen:
            results[suite.name] = run_suite(policy, suite.env_kwargs, episodes, seed)
            done = results[suite.name]["completed"].mean()
            print(f"{folder.name} {name:10s} {suite.name:26s} completed {done:.0%}")
        write_episodes(folder / f"{name}.csv", results)
    where = run_dir.resolve()
    if where != folder.resolve():  # the model stays with its records: --record FOLDER evaluates it again
        for kept in (POLICY_FILE, "config.json"):
            shutil.copy(run_dir / kept, folder / kept)
        shown = where.relative_to(ROOT) if where.is_relative_to(ROOT) else where  # the checkout's runs/ stays relative
        run = {"config": config["name"], "seed": config["seed"], "run_dir": str(shown), "episodes": episodes}
        (folder / "run.json").write_text(json.dumps(run, indent=1) + "\n")
    return folder


def recorded(records: Path) -> dict[str, list[Path]]:
    """The record folders under ``records``, by config, in seed order."""
    out: dict[str, list[Path]] = {}
    runs = [json.loads(p.read_text()) | {"folder": p.parent} for p in sorted(records.glob("*/run.json"))]
    for run in sorted(runs, key=lambda r: (r["config"], r["seed"])):
        out.setdefault(run["config"], []).append(run["folder"])
    return out


def ship(config: str, records: Path) -> Path:
    """Ships the recorded run of ``config`` with the median validation score (training.sweep's
    rule) as ``drift_env/policies/ppo_<config>``; returns its record folder."""
    folders = recorded(records).get(config)
    if not folders:
        raise SystemExit(f"no records of {config} under {records}: run --record on its runs first")
    chosen = median_trial(folders)
    ship_policy(ROOT / json.loads((chosen / "run.json").read_text())["run_dir"], config)
    return chosen


def shipped_table(records: Path) -> str:
    lines = ["| config | validation score per seed | shipped |", "|---|---|---|"]
    for config, folders in recorded(records).items():
        if config not in COURSE_PPO_VARIANTS:
            continue
        seeds = [json.loads((f / "run.json").read_text())["seed"] for f in folders]
        scores = ", ".join(f"{k}: {validation_score(f):.1f}" for k, f in zip(seeds, folders, strict=True))
        chosen = seeds[folders.index(median_trial(folders))]
        lines.append(f"| {config} | {scores} | seed {chosen} |")
    return "\n".join(lines)


PAIRED_METRICS = {"completed": "%", "rms_lateral_m": ".3f", "in_band": "%"}
"""The paired comparisons' metrics and their formats: finishing, the path, the drift."""
CONTROLLERS = ("general_path", "course_controller")


def paired(runs: list[dict[str, np.ndarray]], baseline: dict[str, np.ndarray], metric: str) -> tuple[float, ...]:
    """(estimate, low, high) of a config minus a baseline on ``metric``, paired per course
    (``paired_runs``: each run's mean over the episodes of its episode minus the baseline's on
    the same start and course; the IQM over runs, the mean below 5, with the exact run
    bootstrap's 95 % interval)."""
    estimate = paired_runs([run[metric] for run in runs], baseline[metric])
    return (math.nan,) * 3 if estimate is None else estimate


def paired_table(rows: list[dict[str, Any]]) -> str:
    """Each (suite, PPO config, controller) of ``rows`` (those that carry ``paired``)."""
    head = "| suite | config | against | " + " | ".join(f"Δ {m}" for m in PAIRED_METRICS) + " |"
    lines = [head, "|---|---|---|" + "---|" * len(PAIRED_METRICS)]
    for r in rows:
        for controller, differences in r.get("paired", {}).items():
            cells = []
            for metric, spec in PAIRED_METRICS.items():
                estimate, low, high = differences[metric]
                scale, spec = (100.0, ".0f") if spec == "%" else (1.0, spec)
                unit = " pp" if scale == 100.0 else ""
                cells.append(f"{scale * estimate:+{spec}}{unit} [{scale * low:+{spec}}, {scale * high:+{spec}}]")
            lines.append(f"| {r['suite']} | {r['policy']} | {controller} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_page(rows: list[dict[str, Any]], episodes: int, records: Path) -> None:
    """Replaces the page's results block."""
    write_results_block(
        PAGE,
        f"Written by `python -m training.courses` ({episodes} episodes per suite, seed {EVAL_SEED:,} on; RMS and "
        "maximum over each episode; a baseline's mean over the episodes, a PPO config's interquartile mean over its "
        "runs (the mean below 5) of each run's mean, from its records in `results/courses/runs/`; 95 % "
        f"stratified-bootstrap intervals).\n\n{table(rows)}\n\nEach PPO config against each controller, paired per "
        "course (a run's mean over the episodes of its episode minus the controller's on the same start and course; the "
        "IQM over runs, the mean below 5, with the exact run bootstrap's 95 % interval; pp: percentage points):\n\n"
        f"{paired_table(rows)}\n\nThe shipped course policy, by the median validation "
        f"score (mean return over the validation episodes, seed {VALIDATION_SEED:,} on):\n\n{shipped_table(records)}",
    )


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per suite (default 100)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "courses")
    parser.add_argument("--suites", nargs="+", choices=[s.name for s in suites()], help="only these suites")
    parser.add_argument(
        "--record", nargs="+", type=Path, metavar="RUN", help="training.train run folders of course configs to record"
    )
    parser.add_argument("--ship", metavar="CONFIG", help="ship the recorded run of CONFIG with the median validation")
    parser.add_argument("--records", type=Path, default=RECORDS, help=f"the records' folder (default {RECORDS})")
    parser.add_argument(
        "--seed",
        type=int,
        default=EVAL_SEED,
        help=f"first seed of the starts and random courses (default {EVAL_SEED:,}, the test set; other seeds "
        "write only --out)",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if args.record:
        for run_dir in args.record:
            print(f"recorded {record_run(run_dir, args.episodes, args.records)}")
        return []
    if args.ship:
        print(f"shipped the run of {ship(args.ship, args.records)}")
        return []
    records = {
        config: [read_episodes(f / "test.csv") for f in folders] for config, folders in recorded(args.records).items()
    }
    rows = []
    for suite in (s for s in suites() if args.suites is None or s.name in args.suites):
        episodes = {}
        for name in POLICIES:
            episodes[name] = run_suite(name, suite.env_kwargs, args.episodes, args.seed)
            rows.append({"suite": suite.name, "policy": name, **summary([episodes[name]])})
            print(f"{suite.name:26s} {name:18s} completed {rows[-1]['completed'][0]:.0%}")
        for config, runs in records.items():
            if args.seed == EVAL_SEED and all(suite.name in run for run in runs):
                on_suite = [run[suite.name] for run in runs]
                same_starts = all(len(run["completed"]) == args.episodes for run in on_suite)  # else unpaired
                differences = {
                    c: {m: paired(on_suite, episodes[c], m) for m in PAIRED_METRICS} for c in CONTROLLERS if same_starts
                }
                rows.append(
                    {"suite": suite.name, "policy": f"ppo_{config}", **summary(on_suite), "paired": differences}
                )
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "metrics.csv").open("w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(
            [
                "suite",
                "policy",
                "runs",
                *(f"{m}{part}" for m in INTERVAL_METRICS for part in ("", "_low", "_high")),
                "settled",
                "settle_s",
            ]
        )
        for r in rows:
            values = [v for m in INTERVAL_METRICS for v in r[m]] + [r["settled"], r["settle_s"]]
            writer.writerow([r["suite"], r["policy"], r["runs"], *(f"{v:.4g}" for v in values)])
    print(f"figures: {plot_courses(args.out)}, {plot_courses(args.out, ['figure8'], 'fig_figure8.png')}")
    complete = args.seed == EVAL_SEED and args.suites is None and args.records == RECORDS
    if IN_SOURCE_TREE and args.out == ROOT / "results" / "courses" and complete:
        write_page(rows, args.episodes, args.records)
    return rows


def cli() -> None:
    main()


if __name__ == "__main__":
    cli()
