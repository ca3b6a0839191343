"""A result in a minute: trains ``small_residual_narrow_reward`` with its defaults once per seed
(what ``python -m training.train --config small_residual_narrow_reward --seed K --run-dir DIR``
does), times each whole run, and compares each run's policy (``policy_of_run``) with the
sliding-mode controller on the held-out starts (seed 1,000,000 on) of (a), (b), random and the
same at 0.9 D, per start; writes the table into docs/training.md.

    python -m training.minute                          # seeds 10-14 into runs/minute/
    python -m training.minute --runs DIR --seeds 10 11 # finished run folders are reused

A run beats the controller on a nominal suite when it succeeds at least as often and its
final-second RMS of dV and dbeta, over the starts where both survived, is no larger; at 0.9 D
when it succeeds at least as often (the issue's rule for the precision config).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from drift_env.baselines import SlidingModePolicy, policy_of_run
from drift_env.envs.config import DriftConfig
from training.configs import CONFIGS
from training.learn import train
from training.pages import IN_SOURCE_TREE, ROOT, write_results_block
from training.rollout import (
    COMPARED_METRICS,
    EVAL_SEED,
    NOMINAL_SUITES,
    compare_with_controller,
    episode_metrics,
    run_batch,
    suites,
)
from training.stats import iqm_or_mean, run_interval

CONFIG = "small_residual_narrow_reward"
PAGE = ROOT / "docs" / "training.md"
OFF_DESIGN = ("a_friction_0.9", "b_friction_0.9", "random_friction_0.9")
TIMING = "minute.json"  # in each run folder: the whole run's wall time


def run(seed: int, runs: Path) -> tuple[Path, float]:
    """The run folder of ``seed`` and the seconds its training took, training it if needed."""
    folder = runs / f"seed-{seed}"
    if (folder / TIMING).exists():
        return folder, float(json.loads((folder / TIMING).read_text())["seconds"])
    config = CONFIGS[CONFIG].with_overrides(seed=seed)
    command = f"python -m training.train --config {CONFIG} --seed {seed} --run-dir {folder}"
    start = time.perf_counter()
    train(config, runs, progress_bar=False, run_dir=folder, command=command)
    seconds = time.perf_counter() - start
    (folder / TIMING).write_text(json.dumps({"seconds": seconds, "command": command}))
    return folder, seconds


def episodes(policy: Any, env_kwargs: dict[str, Any], n: int, seed: int = EVAL_SEED) -> dict[str, np.ndarray]:
    return episode_metrics(run_batch(policy, env_kwargs, n, seed))


def table(rows: list[dict[str, Any]], seconds: list[float], seeds: list[int], n: int) -> str:
    shown = ", ".join(f"{s}: {t:.0f} s" for s, t in zip(seeds, seconds, strict=True))
    lines = [
        f"Written by `python -m training.minute` ({len(seeds)} runs of `{CONFIG}` with its defaults, training "
        f"seeds {', '.join(map(str, seeds))}, one at a time on this 2-core machine; {n} held-out starts per suite "
        f"from seed {EVAL_SEED:,}; final-second RMS: the controller's over the starts it survived, a run's over the "
        "starts where it and the controller both survived; PPO: the interquartile mean (the mean below 5 runs) over "
        "the runs with the 95 % bootstrap interval over them, every resample enumerated).",
        "",
        f"Whole command per run (training, its one evaluation, the policy's export): {shown}.",
        "",
        "| suite | success: controller | success: PPO | RMS dV (m/s): controller | RMS dV: PPO "
        "| RMS dbeta (deg): controller | RMS dbeta: PPO | runs that beat the controller |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        cells = [row["suite"]]
        for key, spec in zip(COMPARED_METRICS, ("{:.0%}", "{:.4f}", "{:.3f}"), strict=True):
            est, low, high = row["ppo"][key]
            cells += [
                spec.format(row["controller"][key]),
                f"{spec.format(est)} [{spec.format(low)}, {spec.format(high)}]",
            ]
        cells.append(f"{row['beats']} of {len(seeds)}")
        lines.append("| " + " | ".join(cells).replace("%", " %") + " |")
    everywhere = [seed for seed in seeds if all(seed in row["beaten_by"] for row in rows)]
    lines += [
        "",
        f"Runs that beat the controller on every suite: {len(everywhere)} of {len(seeds)} "
        f"(seeds {', '.join(map(str, everywhere)) or 'none'}).",
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[10, 11, 12, 13, 14])
    parser.add_argument("--runs", type=Path, default=Path("runs") / "minute", help="parent of the run folders")
    parser.add_argument("--episodes", type=int, default=100, help="held-out starts per suite")
    args = parser.parse_args(argv)
    if args.episodes < 1 or any(s < 0 for s in args.seeds):
        parser.error("--episodes must be positive and --seeds non-negative")
    timed = [run(seed, args.runs) for seed in args.seeds]
    policies = [policy_of_run(folder) for folder, _ in timed]
    rows = []
    for suite in (s for s in suites() if s.name in NOMINAL_SUITES + OFF_DESIGN):
        base = episodes(SlidingModePolicy.for_env(DriftConfig(**suite.env_kwargs)), suite.env_kwargs, args.episodes)
        compared = [
            compare_with_controller(episodes(p, suite.env_kwargs, args.episodes), base, suite.name in NOMINAL_SUITES)
            for p in policies
        ]
        per_run = {key: np.array([means[key] for means, _, _ in compared]) for key in COMPARED_METRICS}
        rows.append(
            {
                "suite": suite.name,
                "controller": {
                    "success": float(base["success"].mean()),
                    **{k: float(np.nanmean(base[k][base["survived"]])) for k in COMPARED_METRICS[1:]},
                },
                "ppo": {k: (iqm_or_mean(v[:, None]), *run_interval(v)) for k, v in per_run.items()},
                "beats": sum(beats for _, _, beats in compared),
                "beaten_by": [seed for seed, (_, _, beats) in zip(args.seeds, compared, strict=True) if beats],
            }
        )
    body = table(rows, [seconds for _, seconds in timed], args.seeds, args.episodes)
    print(body)
    if IN_SOURCE_TREE:
        write_results_block(PAGE, body)
        print(f"wrote {PAGE}")
    return rows


if __name__ == "__main__":
    main()
