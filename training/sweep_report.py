"""Interval estimates over a sweep's runs: ``python -m training.evaluate --sweep DIR``.

A run's score on a suite is the mean over the suite's episodes (success, survival, return) or
over its surviving episodes (the final-second RMS errors). A PPO family (one training config)
is summarised over its runs by the interquartile mean (the mean below 5 runs), with a 95 %
stratified-bootstrap confidence interval over runs (rliable; Agarwal et al., NeurIPS 2021).
The controller and the open-loop floor are deterministic per start: their figure is the mean
over the starts and their interval a bootstrap over the starts. The resampling is rliable's
stratified bootstrap written as one NumPy draw (rliable's own calls the statistic once per
resample, minutes per page); a test checks that both agree to within their Monte-Carlo error.
P(PPO > controller) is the probability that a run of the family has a higher mean return on a
suite than the controller (ties count half), averaged over the suites of a group that the
family was evaluated on, with its interval over runs; the same on each final-second RMS error.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path

import numpy as np

from training.configs import SHIPPED_CONFIGS, SWEEP_CONFIGS
from training.pages import write_results_block
from training.records import (
    BASELINES,
    TIME_TO_RESULT,
    Trial,
    median_trial,
    read_episodes,
    read_record,
    read_time_to_result,
    validation_score,
)
from training.rollout import VALIDATION_SEED, suites
from training.stats import (
    EXACT_MAX_RUNS,
    IQM_MIN_RUNS,
    SWEEP_RESAMPLES,
    iqm_or_mean,
    paired_runs,
    percentile_interval,
    run_interval,
    stratified_resamples,
)

CONTROLLER = "sliding_mode"
# Per column of episodes.csv (EPISODE_COLUMNS): (label, factor to the shown unit, digits shown).
SHOWN = {
    "success": ("success rate (%)", 100.0, 0),
    "survived": ("survival rate (%)", 100.0, 0),
    "return": ("mean return", 1.0, 1),
    "rms_dV": ("final-second RMS dV (m/s)", 1.0, 3),
    "rms_dbeta_deg": ("final-second RMS dbeta (deg)", 1.0, 2),
    "rms_dr": ("final-second RMS dr (rad/s)", 1.0, 3),
}


@dataclass(frozen=True)
class Estimate:
    point: float
    low: float
    high: float
    n: int  # runs (PPO) or starts (baselines) behind it
    over: str  # "runs" or "starts"

    def shown(self, metric: str) -> str:
        _, scale, digits = SHOWN[metric]
        if not math.isfinite(self.point):
            return "–"
        p, lo, hi = (f"{scale * v:.{digits}f}" for v in (self.point, self.low, self.high))
        return f"{p} [{lo}, {hi}]"


@dataclass
class SweepData:
    suites: list[str]
    groups: dict[str, str]  # suite -> "nominal" / "robustness"
    runs: dict[tuple[str, str], np.ndarray]  # (suite, PPO family) -> (runs, metrics) per-run scores
    run_episodes: dict[tuple[str, str], list[dict[str, np.ndarray]]]  # (suite, family) -> per run, per episode
    starts: dict[tuple[str, str], dict[str, np.ndarray]]  # (suite, baseline) -> per-episode values
    families: list[str]
    baselines: list[str]
    settings: dict
    trials: dict[str, list[int]]  # family -> seeds
    estimates: dict[tuple[str, str, str], Estimate] = field(default_factory=dict)  # computed once each


def run_score(values: dict[str, np.ndarray]) -> np.ndarray:
    """One run's score per metric (SHOWN's order): means over episodes, RMS over survivors."""
    out = []
    for metric in SHOWN:
        v = values[metric]
        finite = v[np.isfinite(v)]
        out.append(float(finite.mean()) if len(finite) else float("nan"))
    return np.array(out)


def load(sweep: Path) -> SweepData:
    settings = json.loads((sweep / "sweep.json").read_text())
    if read_record(sweep / BASELINES).get("status") != "done":
        raise SystemExit(f"error: {sweep} has no finished baselines; run python -m training.sweep --out {sweep}")
    starts = read_episodes(sweep / BASELINES / "episodes.csv")
    runs: dict[tuple[str, str], list[np.ndarray]] = defaultdict(list)
    run_episodes: dict[tuple[str, str], list[dict[str, np.ndarray]]] = defaultdict(list)
    trials: dict[str, list[int]] = defaultdict(list)
    order = {name: k for k, name in enumerate(SWEEP_CONFIGS)}  # the pages list configs in this order
    config_dirs = [p for p in sweep.iterdir() if p.is_dir() and p.name != BASELINES]
    for config_dir in sorted(config_dirs, key=lambda p: (order.get(p.name, len(order)), p.name)):
        for seed_dir in sorted(config_dir.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
            trial = Trial(config_dir.name, int(seed_dir.name.split("-")[1]))
            if read_record(seed_dir).get("status") != "done":
                raise SystemExit(f"error: {seed_dir} is not finished; rerun python -m training.sweep --out {sweep}")
            trials[f"ppo_{trial.config}"].append(trial.seed)
            for (suite, policy), values in read_episodes(seed_dir / "episodes.csv").items():
                runs[(suite, policy)].append(run_score(values))
                run_episodes[(suite, policy)].append(values)
    if not trials:
        raise SystemExit(f"error: {sweep} holds no trials")
    # A family is evaluated on a suite by every one of its runs or by none (a suite added to the
    # evaluation after a family's models were gone): a cell never mixes different sets of runs.
    for (suite, policy), scores in runs.items():
        if len(scores) != len(trials[policy]):
            raise SystemExit(
                f"error: {len(scores)} of the {len(trials[policy])} trials of {policy} have the suite {suite}; "
                f"run python -m training.sweep --out {sweep} --configs {policy.removeprefix('ppo_')} --add-suites {suite}"
            )
    known = {s.name: s.group for s in suites()}
    seen = list(dict.fromkeys(suite for suite, _ in starts))
    return SweepData(
        suites=seen,
        groups={s: known[s] for s in seen},
        runs={k: np.array(v) for k, v in runs.items()},
        run_episodes=dict(run_episodes),
        starts=starts,
        families=list(trials),
        baselines=list(dict.fromkeys(policy for _, policy in starts)),
        settings=settings,
        trials=dict(trials),
    )


def run_estimate(scores: np.ndarray) -> Estimate:
    """iqm_or_mean of one score per run, with the run bootstrap's interval."""
    low, high = run_interval(scores)
    return Estimate(iqm_or_mean(scores[:, None]), low, high, len(scores), "runs")


def estimate(data: SweepData, suite: str, policy: str, metric: str) -> Estimate:
    key = (suite, policy, metric)
    if key not in data.estimates:
        data.estimates[key] = _estimate(data, suite, policy, metric)
    return data.estimates[key]


def _estimate(data: SweepData, suite: str, policy: str, metric: str) -> Estimate:
    index = list(SHOWN).index(metric)
    seed = index  # fixed, so the pages are reproducible
    if policy in data.families:
        if (suite, policy) not in data.runs:  # the family was not evaluated on this suite
            return Estimate(math.nan, math.nan, math.nan, 0, "runs")
        scores = data.runs[(suite, policy)][:, index]
        scores = scores[np.isfinite(scores)]
        if len(scores) == 0:
            return Estimate(math.nan, math.nan, math.nan, 0, "runs")
        return run_estimate(scores)
    values = data.starts[(suite, policy)][metric]
    values = values[np.isfinite(values), None]
    if len(values) == 0:
        return Estimate(math.nan, math.nan, math.nan, 0, "starts")
    mean = float(values.mean())
    if len(values) == 1:  # a paper start: one deterministic episode, no interval
        return Estimate(mean, mean, mean, 1, "starts")
    low, high = percentile_interval(stratified_resamples(values, seed, SWEEP_RESAMPLES).mean(axis=(1, 2)))
    return Estimate(mean, low, high, len(values), "starts")


def improvement_over(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) + P(X = Y) / 2 averaged over tasks, for (..., runs, tasks) x against one run
    y (1, tasks): rliable's probability_of_improvement (Mann-Whitney U / (n_x n_y) per task)."""
    return ((x > y) + 0.5 * (x == y)).mean(axis=(-2, -1))


def probability_of_improvement(data: SweepData, family: str, group: str, metric: str) -> Estimate:
    """P(a run of family scores better on a suite than the controller, ties half), averaged over
    the group's suites that the family was evaluated on, the controller being one deterministic
    run. A score without surviving episodes (an RMS error) counts as the worst."""
    chosen = [s for s in data.suites if data.groups[s] == group and (s, family) in data.runs]
    index = list(SHOWN).index(metric)
    sign = 1.0 if HIGHER_IS_BETTER[metric] else -1.0

    def better_is_higher(scores: np.ndarray) -> np.ndarray:
        return np.where(np.isfinite(scores), sign * scores, -np.inf)

    x = better_is_higher(np.stack([data.runs[(s, family)][:, index] for s in chosen], axis=1))  # (runs, suites)
    y = better_is_higher(np.array([[run_score(data.starts[(s, CONTROLLER)])[index] for s in chosen]]))
    low, high = percentile_interval(improvement_over(stratified_resamples(x, index, SWEEP_RESAMPLES), y))
    return Estimate(float(improvement_over(x, y)), low, high, len(x), "runs")


def policies(data: SweepData) -> list[str]:
    return [*data.families, *data.baselines]


def table(data: SweepData, metric: str, group: str | None = None, shown: list[str] | None = None) -> str:
    """``metric`` per suite (of ``group``, or all) for the policies ``shown`` (default: all)."""
    shown = policies(data) if shown is None else shown
    lines = ["| suite | " + " | ".join(shown) + " |", "|---|" + "---|" * len(shown)]
    for suite in data.suites:
        if group is None or data.groups[suite] == group:
            lines.append(
                f"| {suite} | " + " | ".join(estimate(data, suite, p, metric).shown(metric) for p in shown) + " |"
            )
    return "\n".join(lines)


IMPROVEMENT_METRICS = ("return", "rms_dV", "rms_dbeta_deg", "rms_dr")


def improvement_table(data: SweepData) -> str:
    header = [f"{group}: {SHOWN[m][0]}" for group in ("nominal", "robustness") for m in IMPROVEMENT_METRICS]
    lines = ["| PPO family | runs | " + " | ".join(header) + " |", "|---|---|" + "---|" * len(header)]
    for family in data.families:
        cells = []
        for group in ("nominal", "robustness"):
            for metric in IMPROVEMENT_METRICS:
                e = probability_of_improvement(data, family, group, metric)
                cells.append(f"{e.point:.2f} [{e.low:.2f}, {e.high:.2f}]")
        lines.append(f"| {family} | {len(data.trials[family])} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


HIGHER_IS_BETTER = {
    "success": True,
    "survived": True,
    "return": True,
    "rms_dV": False,
    "rms_dbeta_deg": False,
    "rms_dr": False,
}
VERDICT_METRICS = ("success", "survived", "rms_dV", "rms_dbeta_deg", "rms_dr")


def paired_difference(data: SweepData, suite: str, family: str, metric: str, baseline: str = CONTROLLER) -> Estimate:
    """The family minus ``baseline`` on ``metric``, paired per start: each run's score is its
    mean over the suite's starts of (its episode - the baseline's episode from the same start),
    over the starts where both have a value (for an RMS error: both survived; survival has its
    own difference); then iqm_or_mean over the runs, with the run bootstrap's interval."""
    if (suite, family) not in data.run_episodes:
        return Estimate(math.nan, math.nan, math.nan, 0, "runs")
    runs = [episodes[metric] for episodes in data.run_episodes[(suite, family)]]
    paired = paired_runs(runs, data.starts[(suite, baseline)][metric])
    if paired is None:
        return Estimate(math.nan, math.nan, math.nan, 0, "runs")
    return Estimate(*paired, len(runs), "runs")


def verdict(data: SweepData, suite: str, family: str, metric: str) -> str:
    """ "better" / "worse" where the paired difference's interval excludes 0, else "≈"."""
    d = paired_difference(data, suite, family, metric)
    if not math.isfinite(d.point):
        return "–"
    if d.low > 0:
        return "better" if HIGHER_IS_BETTER[metric] else "worse"
    if d.high < 0:
        return "worse" if HIGHER_IS_BETTER[metric] else "better"
    return "≈"


def verdict_table(data: SweepData, family: str) -> str:
    header = ["success", "survival", "RMS dV", "RMS dbeta", "RMS dr"]
    lines = ["| suite | " + " | ".join(header) + " |", "|---|" + "---|" * len(header)]
    for suite in data.suites:
        lines.append(f"| {suite} | " + " | ".join(verdict(data, suite, family, m) for m in VERDICT_METRICS) + " |")
    return "\n".join(lines)


def trial_hours(sweep: Path) -> float:
    """The trials' wall time from their records (start to finish of the attempt that finished), h."""
    seconds = 0.0
    for path in sweep.glob("*/seed-*/trial.json"):
        record = json.loads(path.read_text())
        seconds += (
            datetime.fromisoformat(record["finished"]) - datetime.fromisoformat(record["started"])
        ).total_seconds()
    return seconds / 3600


def coverage(data: SweepData) -> str:
    """A sentence naming the suites each family was not evaluated on (none: empty)."""
    missing = {f: [s for s in data.suites if (s, f) not in data.runs] for f in data.families}
    parts = [f"{f} on {', '.join(f'`{s}`' for s in m)}" for f, m in missing.items() if m]
    if not parts:
        return ""
    return (
        " Not evaluated (a suite added to the evaluation after these families' models were gone;"
        " `--add-suites` evaluates a sweep's kept models on it): " + "; ".join(parts) + "."
    )


def shipped_table(sweep: Path, data: SweepData) -> str:
    lines = ["| config | validation score per seed | shipped |", "|---|---|---|"]
    for config in SHIPPED_CONFIGS:
        seeds = data.trials.get(f"ppo_{config}", [])
        if not seeds:
            continue
        folders = [Trial(config, k).folder(sweep) for k in seeds]
        scores = ", ".join(f"{k}: {validation_score(f):.1f}" for k, f in zip(seeds, folders, strict=True))
        lines.append(f"| {config} | {scores} | seed {median_trial(folders).name.split('-')[1]} |")
    return "\n".join(lines)


def first_beats(folder: Path) -> tuple[int, float] | None:
    """(env steps, training wall seconds) of the first evaluation at which a trial's model beat
    the controller on every suite its time_to_result.csv compares (None: at none of them)."""
    rows = read_time_to_result(folder / TIME_TO_RESULT)
    by_step: dict[int, list[dict[str, str]]] = defaultdict(list)
    for row in rows:
        by_step[int(row["timesteps"])].append(row)
    for steps in sorted(by_step):
        if all(row["beats"] == "1" for row in by_step[steps]):
            return steps, float(by_step[steps][0]["wall_seconds"])
    return None


def time_to_result_table(sweep: Path, data: SweepData) -> str:
    """Per config: when each trial first beat the controller, and when every one had."""
    lines = [
        "| config | validation starts per suite | first beat the controller: env steps (training wall time) "
        "per seed | every seed by |",
        "|---|---|---|---|",
    ]
    for family, seeds in data.trials.items():
        folders = [Trial(family.removeprefix("ppo_"), k).folder(sweep) for k in seeds]
        if not all((f / TIME_TO_RESULT).exists() for f in folders):
            lines.append(f"| {family.removeprefix('ppo_')} | – | not recorded (trained before the record) | – |")
            continue
        firsts = [first_beats(f) for f in folders]
        cells = ", ".join(
            f"{k}: " + ("never" if hit is None else f"{hit[0] / 1e6:.2f}M ({hit[1]:.0f} s)")
            for k, hit in zip(seeds, firsts, strict=True)
        )
        reached = [hit for hit in firsts if hit is not None]
        every = (
            f"{max(h[0] for h in reached) / 1e6:.2f}M steps, {max(h[1] for h in reached):.0f} s"
            if len(reached) == len(firsts)
            else f"{len(reached)} of {len(firsts)} seeds ever beat it"
        )
        starts = sorted({row["episodes"] for f in folders for row in read_time_to_result(f / TIME_TO_RESULT)})
        lines.append(f"| {family.removeprefix('ppo_')} | {', '.join(starts)} | {cells} | {every} |")
    return "\n".join(lines)


def write_csv(data: SweepData, path: Path) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["suite", "group", "policy", "metric", "estimate", "low", "high", "n", "over"])
        for suite in data.suites:
            for policy in policies(data):
                for metric in SHOWN:
                    e = estimate(data, suite, policy, metric)
                    writer.writerow(
                        [
                            suite,
                            data.groups[suite],
                            policy,
                            metric,
                            *(f"{v:.6g}" for v in (e.point, e.low, e.high)),
                            e.n,
                            e.over,
                        ]
                    )


def plot(data: SweepData, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [*data.families, CONTROLLER]  # the open-loop floor is in the tables; it would set the scale here
    panels = ("success", "survived", "rms_dbeta_deg")
    fig, axes = plt.subplots(1, len(panels), figsize=(15, 0.42 * len(data.suites) + 1.5), sharey=True)
    y = np.arange(len(data.suites))
    width = 0.8 / len(shown)
    for ax, metric in zip(axes, panels, strict=True):
        label, scale, _ = SHOWN[metric]
        for k, policy in enumerate(shown):
            es = [estimate(data, s, policy, metric) for s in data.suites]
            point = np.array([scale * e.point for e in es])
            err = np.array([[scale * (e.point - e.low) for e in es], [scale * (e.high - e.point) for e in es]])
            ax.errorbar(point, y + (k - (len(shown) - 1) / 2) * width, xerr=err, fmt="o", ms=4, capsize=2, label=policy)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
    axes[0].set_yticks(y, data.suites)
    axes[0].invert_yaxis()
    axes[0].legend(fontsize=8, loc="lower left")
    fig.suptitle("point estimate and 95 % interval: PPO over training runs (IQM), the controller over starts (mean)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


PAGE = """# Evidence over seeds: learned policies against the paper's controller

Generated by `python -m training.evaluate --sweep {sweep}` from the trials that
`python -m training.sweep` ran into `{sweep}/`: {runs}; {timesteps}. Each trial's best model
is evaluated on the suites of `training/evaluate.py`, {episodes} episodes per suite with a
start distribution and one for the paper's exact starts (`a_paper`, `b_paper`), the same
starts for every policy. Per-episode records: `{sweep}/<config>/seed-<k>/episodes.csv`;
every number below: `{sweep}/intervals.csv`. The trials' records (`trial.json`, start to finish)
add up to {trial_hours:.1f} hours of trial time.{coverage}

Each cell: point estimate [95 % confidence interval]. PPO rows: the interquartile mean over
training runs (the mean below {iqm_min} runs) with a bootstrap interval over runs, each run's
score being its mean over the suite's episodes; with at most {exact_max} runs the bootstrap is
enumerated exactly (all 5^5 = 3,125 resamples of five runs), so no resampling seed moves a bound.
The sliding-mode controller and the open-loop floor are deterministic per start: their figure
is the mean over the starts, their interval a bootstrap over the starts ({reps:,} resamples;
none for the paper's single start). The two intervals measure different things: PPO's how much
the result depends on the training seed, the controller's how much on the sample of starts.
The RMS errors are over surviving episodes; the survival rate is reported beside them.

## The shipped policies

The median trial of each shipped config by validation score (the mean return over its
validation episodes, starts from seed {validation_seed}, the exact-start suites aside: those
would repeat their test episodes; never the test suites below):

{shipped}

## Time to result

When each run first beat the sliding-mode controller: the first evaluation during training at
which its current model, on validation starts (seed {validation_seed} on) of (a), (b) and
random, succeeded at least as often as the controller from the same starts and had no larger
final-second RMS dV and dbeta over the starts both survived (the run's `time_to_result.csv`,
written at every evaluation). The wall time is the training's own (the comparison's time left
out) on this shared 2-core machine, with whatever ran beside the trial, so it bounds a run
alone from above.

{time_to_result}

## P(PPO > controller)

The probability that a training run of the family does better on a suite than the
sliding-mode controller (ties count half), averaged over the group's suites it was evaluated
on, with its interval over runs: on the mean return (the env's reward, which also pays for
less torque) and on each final-second RMS error (lower is better; a run without surviving
episodes counts as the worst):

{improvement}

## Against the controller, suite by suite

Paired per start: every policy drives the same starts, so each run is compared with the
controller start by start. A run's score is its mean over the starts of (its episode minus the
controller's from the same start); for an RMS error over the starts where both survived (the
survival column compares survival itself). "better" or "worse" where the 95 % interval of the
runs' interquartile mean of that difference (exact bootstrap over runs) excludes 0, "≈" where it
does not, "–" where no start has both values or the family was not evaluated on the suite.

{verdicts}

## Success rate (%)

{success}

## Survival rate (%)

{survived}

## Final-second RMS errors

Speed (m/s):

{rms_dV}

Sideslip (deg):

{rms_dbeta_deg}

Yaw rate (rad/s):

{rms_dr}

## Mean return

{ret}

![intervals]({figure})
"""


def headline_table(data: SweepData) -> str:
    """The README's table: the shipped families and the baselines (docs/sweep.md has every family)."""
    shipped = [p for p in policies(data) if p.removeprefix("ppo_") in SHIPPED_CONFIGS or p in data.baselines]
    return table(data, "success", "nominal", shipped)


def report(sweep: Path, page: Path | None, readme: Path | None, root: Path) -> str:
    """Writes intervals.csv and fig_intervals.png into the sweep folder; with page, the docs page,
    and with readme, its headline block between the results markers (the shipped configs and the
    baselines). Returns the success table of every config and baseline the sweep holds."""
    data = load(sweep)
    write_csv(data, sweep / "intervals.csv")
    plot(data, sweep / "fig_intervals.png")
    headline = headline_table(data)
    if page is not None:
        runs = "; ".join(f"{family}, seeds {', '.join(map(str, seeds))}" for family, seeds in data.trials.items())
        timesteps = data.settings["timesteps"]
        shown_sweep = sweep.relative_to(root) if sweep.is_relative_to(root) else sweep
        page.write_text(
            PAGE.format(
                sweep=shown_sweep,
                runs=runs,
                coverage=coverage(data),
                trial_hours=trial_hours(sweep),
                timesteps="each trained with the settings its folder records (`config.json`: the config's at the time)"
                if timesteps is None
                else f"each trained for {timesteps} steps",
                episodes=data.settings["episodes"],
                iqm_min=IQM_MIN_RUNS,
                exact_max=EXACT_MAX_RUNS,
                reps=SWEEP_RESAMPLES,
                validation_seed=f"{VALIDATION_SEED:,}",
                shipped=shipped_table(sweep, data),
                time_to_result=time_to_result_table(sweep, data),
                improvement=improvement_table(data),
                verdicts="\n\n".join(f"{family}:\n\n{verdict_table(data, family)}" for family in data.families),
                success=table(data, "success"),
                survived=table(data, "survived"),
                rms_dV=table(data, "rms_dV"),
                rms_dbeta_deg=table(data, "rms_dbeta_deg"),
                rms_dr=table(data, "rms_dr"),
                ret=table(data, "return"),
                figure=Path("..") / shown_sweep / "fig_intervals.png",
            )
        )
    if readme is not None:
        write_results_block(readme, headline)
    return table(data, "success", "nominal")
