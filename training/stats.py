"""Interval statistics shared by the pages: the stratified bootstrap over starts or runs,
the exact run bootstrap for a few runs, the interquartile mean over runs (rliable)."""

from __future__ import annotations

import numpy as np

BOOTSTRAP_REPS = 2000  # resamples of the per-start intervals of training.vehicles and training.courses


SWEEP_RESAMPLES = 10_000  # resamples of a bootstrap here that is not enumerated exactly


EXACT_MAX_RUNS = 6  # up to this many runs, every resample of the runs is enumerated (6**6 = 46,656)


IQM_MIN_RUNS = 5


def stratified_resamples(scores: np.ndarray, seed: int, reps: int = BOOTSTRAP_REPS) -> np.ndarray:
    """(reps, runs, tasks) resamples of a (runs, tasks) score matrix: each task's runs drawn
    with replacement, independently per task (rliable's stratified bootstrap), vectorised."""
    runs, tasks = scores.shape
    idx = np.random.default_rng(seed).integers(0, runs, size=(reps, runs, tasks))
    return scores[idx, np.arange(tasks)]


def run_resamples(runs: int) -> np.ndarray:
    """(resamples, runs) indices of bootstrap resamples of ``runs`` runs (with replacement):
    every one of the runs**runs ordered resamples up to EXACT_MAX_RUNS runs, so that the
    interval is the bootstrap's own, the same on every call (no resampling seed to move a
    bound or a verdict); beyond, SWEEP_RESAMPLES drawn from a fixed seed."""
    if runs <= EXACT_MAX_RUNS:
        return np.stack(np.meshgrid(*[np.arange(runs)] * runs, indexing="ij"), axis=-1).reshape(-1, runs)
    return np.random.default_rng(0).integers(0, runs, size=(SWEEP_RESAMPLES, runs))


def run_interval(scores: np.ndarray) -> tuple[float, float]:
    """The 95 % percentile interval of iqm_or_mean over the resamples of ``scores`` (one per run)."""
    resampled = scores[run_resamples(len(scores))]  # (resamples, runs)
    return percentile_interval(iqm_or_mean_of_resamples(resampled[:, :, None]))


def percentile_interval(statistics: np.ndarray) -> tuple[float, float]:
    low, high = np.percentile(statistics, [2.5, 97.5])
    return float(low), float(high)


def iqm_or_mean(scores: np.ndarray) -> float:
    """The aggregate of (runs, tasks) scores: rliable's IQM from IQM_MIN_RUNS runs, else the mean."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(scores)) if scores.shape[0] >= IQM_MIN_RUNS else float(np.mean(scores))


def iqm_or_mean_of_resamples(samples: np.ndarray) -> np.ndarray:
    """iqm_or_mean of each (runs, tasks) resample: the same trimmed mean rliable's IQM takes."""
    from scipy import stats

    flat = samples.reshape(len(samples), -1)
    return stats.trim_mean(flat, 0.25, axis=1) if samples.shape[1] >= IQM_MIN_RUNS else flat.mean(axis=1)


def runs_estimate(runs: list[np.ndarray], seed: int) -> tuple[float, float, float]:
    """(estimate, low, high) of one metric from its per-episode values in each run (NaN, no value,
    left out): for one run the mean over its episodes with the bootstrap over them, for several
    the IQM (the mean below IQM_MIN_RUNS) of the runs' means with the bootstrap over the runs."""
    if len(runs) == 1:
        values = runs[0][np.isfinite(runs[0])][:, None]
        resampled = stratified_resamples(values, seed=seed).mean(axis=(1, 2))
        return (float(values.mean()), *percentile_interval(resampled))
    means = np.array([[np.nanmean(run)] for run in runs])
    resampled = iqm_or_mean_of_resamples(stratified_resamples(means, seed=seed))
    return (iqm_or_mean(means), *percentile_interval(resampled))


def paired_runs(runs: list[np.ndarray], reference: np.ndarray) -> tuple[float, float, float] | None:
    """(estimate, low, high) of runs minus a reference, paired per start: each run's mean, over
    the starts where both have a value (NaN: none, e.g. an RMS error of an episode that did not
    survive), of its value minus the reference's from the same start; iqm_or_mean over the runs
    with the run bootstrap's 95 % interval. None where no run has such a start."""
    per_run = []
    for run in runs:
        difference = run - reference
        finite = difference[np.isfinite(difference)]
        if len(finite):
            per_run.append(float(finite.mean()))
    if not per_run:
        return None
    scores = np.array(per_run)
    return (iqm_or_mean(scores[:, None]), *run_interval(scores))
