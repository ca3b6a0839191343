"""Evaluate the course baselines on the course suites; write docs/courses.md and the figure.

    python -m training.courses                 # -> results/courses/, docs/courses.md
    python -m training.courses --episodes 10 --out /tmp/courses
    python -m training.courses --ppo runs/course-0-.../   # a PPO course policy beside the baselines

Suites (starts and random courses from seed 1,000,000 on; every policy sees the same ones),
each course with the steering as an action (``DriftCourse-v0``'s defaults):

| suite | course | plant |
|---|---|---|
| transition, radius_change, figure8 | the named course, the default start distribution | nominal |
| random | a held-out random course per episode | nominal |
| random_same_direction | the same family without direction reversals | nominal |
| {course}_friction_0.9 | as above | tire friction D x 0.9 |

Policies: ``course_controller`` (``drift_env.baselines.CourseController``: the sliding-mode
torques of each leg's equilibrium, its steering as feed-forward plus our path feedback) and
``feed_forward`` (each leg's equilibrium steering and torques, no feedback: the open-loop floor).

Metrics per policy and suite: completion rate (the episode ends at the course's end), mean
fraction of the course covered, the fraction of the episode's steps within the success band
of the current leg's target (|dV| <= 0.25 m/s, |dbeta| <= 2 deg, |dr| <= 0.1 rad/s: whether
the car drifts as the leg asks, which completion alone does not say), the fraction of the
transitions (target changes between legs) after which the car settled into the band for the
rest of the leg and the mean time that took, RMS and maximum lateral error (m) over the episode, RMS sideslip
and yaw-rate errors from the current leg's target (deg, rad/s) over the episode, and the same
only over completed episodes.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from drift_env.baselines import CourseController, EquilibriumTorquePolicy, policy_of_run
from drift_env.envs import DriftCorneringVectorEnv
from drift_env.envs.config import COURSES, DriftConfig
from drift_env.envs.core import OBS_DIM, decode
from drift_env.registration import COURSE_DEFAULTS
from training.evaluate import BAND, EVAL_SEED, IN_SOURCE_TREE, ROOT, write_results_block

PAGE = ROOT / "docs" / "courses.md"
COURSE_SUITES = (*COURSES, "random")
PLANTS = {"": {}, "_friction_0.9": {"friction_scale": 0.9}}
# The car's outline in the figures, m from the centre of mass: forward, left (as the frames draw it).
FOOTPRINT = np.array([[2.6, 0.85], [-2.0, 0.85], [-2.0, -0.85], [2.6, -0.85]])


class FeedForward:
    """Each leg's equilibrium steering and torques, no feedback (the open-loop floor)."""

    def __init__(self, config: DriftConfig) -> None:
        self.torques = EquilibriumTorquePolicy(config.torque_limit)
        self.max_steering = config.steering_rack["max_angle"]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.atleast_2d(observation)[:, :OBS_DIM]
        steering = np.clip(decode(obs, ("steering",)) / self.max_steering, -1, 1).astype(np.float32)
        return np.concatenate([steering, self.torques.predict(obs)[0]], axis=1), None


POLICIES = {"course_controller": CourseController, "feed_forward": FeedForward}


@dataclass(frozen=True)
class Suite:
    name: str
    env_kwargs: dict[str, Any]


def suites() -> list[Suite]:
    out = [
        Suite(f"{course}{label}", {**COURSE_DEFAULTS, "course": course, **plant})
        for label, plant in PLANTS.items()
        for course in COURSE_SUITES
    ]
    # The random family without direction reversals, to show what the reversals cost.
    same_direction = {**COURSE_DEFAULTS, "course": "random", "course_family": {"reverse_probability": 0.0}}
    out.insert(len(COURSE_SUITES), Suite("random_same_direction", same_direction))
    return out


class Settling:
    """Settling after each transition (a change of the target between legs): the time from the
    transition until the car stays in the success band for the rest of the leg. A transition
    settles if the leg's last step is in the band and its episode did not terminate early."""

    def __init__(self, n: int, dt: float) -> None:
        self.dt = dt
        self.joint = np.full(n, -1)  # step of the last transition (-1: none yet)
        self.last_out = np.full(n, -1)  # last step out of the band since it
        self.times: list[float] = []
        self.transitions = 0

    def close(self, indices: NDArray[np.intp], last_step: int, settled: NDArray[np.bool_]) -> None:
        for i in indices:
            if self.joint[i] >= 0:
                self.transitions += 1
                if settled[i] and self.last_out[i] < last_step:
                    self.times.append((self.last_out[i] + 1 - self.joint[i]) * self.dt)
            self.joint[i] = -1

    def record(self, step: int, changed, inside, alive, ended, completed) -> None:
        """After step ``step``: ``changed`` envs entered a new leg on it, ``ended`` ones ended."""
        self.close(np.flatnonzero(alive & changed), step - 1, np.ones_like(changed))
        self.joint[alive & changed] = step
        self.last_out[alive & changed] = step - 1
        self.last_out[alive & ~inside] = step
        self.close(np.flatnonzero(alive & ended), step, completed)


def run_suite(
    policy_name: str, suite: Suite, episodes: int, seed: int = EVAL_SEED, ppo: Path | None = None
) -> dict[str, float]:
    venv = DriftCorneringVectorEnv(num_envs=episodes, **suite.env_kwargs)
    policy = policy_of_run(ppo) if policy_name == "ppo" else POLICIES[policy_name](venv.config)
    obs, _ = venv.reset(seed=seed)
    alive = np.ones(episodes, dtype=bool)
    completed = np.zeros(episodes, dtype=bool)
    covered = np.zeros(episodes)
    length = np.array([sum(arc[2] * arc[5] for arc in venv._core.course(i)[0]) for i in range(episodes)])  # R * turn
    sums = {k: np.zeros(episodes) for k in ("lateral", "sideslip", "yaw_rate")}
    in_band = np.zeros(episodes)
    worst, steps = np.zeros(episodes), np.zeros(episodes)
    settling = Settling(episodes, venv.config.control_dt)
    previous = None
    for k in range(venv.config.episode_steps):
        obs, _, terminated, truncated, info = venv.step(policy.predict(obs)[0])
        err = info["state"] - info["target"]
        inside = np.all(np.abs(err[:, :3]) <= BAND, axis=1)
        changed = np.zeros(episodes, bool) if previous is None else np.any(info["target"] != previous, axis=1)
        previous = info["target"]
        ended = terminated | truncated
        settling.record(k, changed, inside, alive, ended, info["is_success"])
        lateral = info["path_errors"][:, 0]
        for key, value in (("lateral", lateral), ("sideslip", np.degrees(err[:, 1])), ("yaw_rate", err[:, 2])):
            sums[key] += np.where(alive, value**2, 0.0)
        worst = np.where(alive, np.maximum(worst, np.abs(lateral)), worst)
        in_band += alive & inside
        covered = np.where(alive, info["path_point"][:, 2], covered)
        steps += alive
        completed |= alive & info["is_success"]
        alive &= ~(terminated | truncated)
        if not alive.any():
            break
    rms = {k: np.sqrt(v / np.maximum(steps, 1)) for k, v in sums.items()}
    row = {
        "completed": float(completed.mean()),
        "covered": float(np.mean(np.clip(covered / length, 0.0, 1.0))),
        "in_band": float(np.mean(in_band / np.maximum(steps, 1))),
        "settled": settling_fraction(settling),
        "settle_s": float(np.mean(settling.times)) if settling.times else float("nan"),
        "rms_lateral_m": float(rms["lateral"].mean()),
        "max_lateral_m": float(worst.mean()),
        "rms_dbeta_deg": float(rms["sideslip"].mean()),
        "rms_dr": float(rms["yaw_rate"].mean()),
    }
    for key, name in (("rms_lateral_m", "lateral"), ("rms_dbeta_deg", "sideslip"), ("rms_dr", "yaw_rate")):
        row[f"{key}_completed"] = float(rms[name][completed].mean()) if completed.any() else float("nan")
    return row


def settling_fraction(settling: Settling) -> float:
    """Fraction of the transitions that settled (nan for courses without transitions)."""
    return len(settling.times) / settling.transitions if settling.transitions else float("nan")


COLUMNS = (
    "completed",
    "covered",
    "in_band",
    "settled",
    "settle_s",
    "rms_lateral_m",
    "max_lateral_m",
    "rms_dbeta_deg",
    "rms_dr",
    "rms_lateral_m_completed",
    "rms_dbeta_deg_completed",
    "rms_dr_completed",
)


def table(rows: list[dict[str, Any]]) -> str:
    head = (
        "| suite | policy | completed | covered | in band | settled | settling (s) | RMS lateral (m) | max lateral (m) "
        "| RMS dbeta (deg) | RMS dr (rad/s) |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r['suite']} | {r['policy']} | {r['completed']:.0%} | {r['covered']:.0%} | {r['in_band']:.0%} | "
            f"{_shown(r['settled'], '.0%')} | {_shown(r['settle_s'], '.2f')} | {r['rms_lateral_m']:.2f} | "
            f"{r['max_lateral_m']:.2f} | {r['rms_dbeta_deg']:.1f} | {r['rms_dr']:.3f} |"
        )
    return "\n".join(lines)


def _shown(value: float, spec: str) -> str:
    return "–" if np.isnan(value) else format(value, spec)


def write_page(rows: list[dict[str, Any]], episodes: int) -> None:
    """Replaces the page's results block."""
    write_results_block(
        PAGE,
        f"Written by `python -m training.courses` ({episodes} episodes per suite, seed {EVAL_SEED:,} on; RMS and "
        f"maximum over each episode, averaged over episodes).\n\n{table(rows)}",
    )


def record(course: str) -> dict[str, Any]:
    """One episode of the course controller on ``course`` (seed EVAL_SEED): per step the pose,
    state, target, steering, its target, torques and their targets, and the course's geometry."""
    from drift_env.envs.rendering import CourseView

    venv = DriftCorneringVectorEnv(num_envs=1, **{**COURSE_DEFAULTS, "course": course})
    policy = CourseController(venv.config)
    obs, _ = venv.reset(seed=EVAL_SEED)
    view = CourseView(*venv._core.course(0))
    keys = ("pose", "state", "target", "steering", "steering_target", "torques", "torque_targets")
    rows: dict[str, list[Any]] = {k: [] for k in keys}
    for _ in range(venv.config.episode_steps):
        targets = decode(obs[:, :OBS_DIM], ("steering", "target_torque_front", "target_torque_rear"))[0]
        obs, _, terminated, truncated, info = venv.step(policy.predict(obs)[0])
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
        if terminated[0] or truncated[0]:
            break
    out = {k: np.array(v) for k, v in rows.items()}
    out.update(view=view, dt=venv.config.control_dt, termination=str(info["termination"][0]))
    return out


def plot_courses(out: Path) -> Path:
    """The course controller on each named course: the path with the corridor and the car's
    footprint every second, and the time series of V, beta, r, delta, T_F, T_R against their
    targets."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    names = list(COURSES)
    fig, axes = plt.subplots(len(names), 3, figsize=(15, 4.2 * len(names)), gridspec_kw={"width_ratios": [1.2, 1, 1]})
    for row, name in zip(axes, names, strict=True):
        run = record(name)
        view, pose = run["view"], run["pose"]
        xy = row[0]
        for side in (-1.0, 1.0):
            xy.plot(*view.points(side * view.corridor).T, color="0.8", lw=0.8)
        xy.plot(*view.points().T, color="0.4", lw=1.2, label="path")
        xy.plot(pose[:, 0], pose[:, 1], color="tab:orange", lw=1.2, label="car")
        every = round(1.0 / run["dt"])
        for x, y, psi in pose[::every]:
            c, s = np.cos(psi), np.sin(psi)
            corners = FOOTPRINT @ np.array([[c, s], [-s, c]])
            xy.add_patch(Polygon(np.add(corners, (x, y)), closed=True, fill=False, color="tab:blue", lw=0.8))
        xy.set_aspect("equal")
        xy.set_title(f"{name}: {run['termination']}")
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
    path = out / "fig_courses.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per suite (default 100)")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "courses")
    parser.add_argument("--suites", nargs="+", choices=[s.name for s in suites()], help="only these suites")
    parser.add_argument(
        "--ppo", type=Path, help="a training.train run folder of a course config, evaluated beside the baselines"
    )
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
    rows = []
    names = [*POLICIES, *(["ppo"] if args.ppo else [])]
    for suite in (s for s in suites() if args.suites is None or s.name in args.suites):
        n = args.episodes
        for name in names:
            row = {"suite": suite.name, "policy": name, **run_suite(name, suite, n, args.seed, args.ppo)}
            rows.append(row)
            print(
                f"{suite.name:26s} {name:18s} completed {row['completed']:.0%}, max lateral {row['max_lateral_m']:.2f} m"
            )
    args.out.mkdir(parents=True, exist_ok=True)
    with (args.out / "metrics.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=["suite", "policy", *COLUMNS])
        writer.writeheader()
        writer.writerows({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()} for r in rows)
    print(f"figure: {plot_courses(args.out)}")
    complete = args.seed == EVAL_SEED and not args.ppo and args.suites is None
    if IN_SOURCE_TREE and args.out == ROOT / "results" / "courses" and complete:
        write_page(rows, args.episodes)
    return rows


def cli() -> None:
    main()


if __name__ == "__main__":
    cli()
