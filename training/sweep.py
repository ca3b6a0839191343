"""Train and evaluate a grid of (training config x seed) as Ray tasks; a rerun continues it.

    python -m training.sweep                          # 5 seeds x the configs below -> results/sweep/
    python -m training.sweep --configs smoke --seeds 0 1 --timesteps 8192 --episodes 4 --out /tmp/sweep
    python -m training.sweep --address auto           # the same on a running Ray cluster (or set RAY_ADDRESS;
                                                      # with the cluster's token, docs/training.md)
    python -m training.sweep --ship                   # also ship each config's median trial (see below)
    python -m training.sweep --reevaluate             # the records anew from the trials' kept models
    python -m training.evaluate --sweep results/sweep # intervals over the runs -> docs/sweep.md, the README

Ray Core tasks rather than Ray Tune: the sweep is a fixed grid of independent runs, with no
search, scheduler or early stopping to decide. Each trial is one task whose run folder is the
record (the same folder ``training.train`` writes), a rerun skips what is done, and Ray's task
retries restart a trial whose worker died, from the trial's last checkpoint. Tune would add
its own trial folders, checkpoints and result logs beside ours.

Without an address Ray starts on this machine with one trial per core (``--workers``), and
every trial trains with one PyTorch thread. On a cluster every node needs this package
installed and ``--out`` on a file system all nodes share, at the same path.

Layout of ``--out``:

- ``sweep.json``: the settings every trial of the folder shares (budget, evaluation episodes);
- ``<config>/seed-<k>/``: a ``training.train`` run folder (its model kept as ``policy.npz``, which
  ``--add-suites`` and ``--reevaluate`` evaluate), plus ``trial.json`` (status, attempts,
  worker), ``episodes.csv`` (every episode of the test suites of ``training.evaluate``, starts
  from seed 1,000,000) and ``validation.csv`` (the same suites from seed 2,000,000, but the
  exact-start ones, which would repeat their test episodes);
- ``baselines/``: ``episodes.csv`` of the sliding-mode controller and the open-loop floor on
  the test starts.

The default configs are nominal, domain_randomised and the precision levers of
``training/configs.py`` (residual, narrow_reward, residual_narrow_reward,
small_residual_narrow_reward, residual_narrow_reward_6m); nominal, domain_randomised and
small_residual_narrow_reward are shipped.

Shipping rule (``--ship``): for each shipped config, the trial with the median validation score (mean
return over the validation episodes; the lower median for an even count) becomes
``drift_env/policies/ppo_<config>*``. Test-suite results never choose a policy.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import socket
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drift_env.baselines import POLICY_DIR
from training.configs import CONFIGS, SHIPPED_CONFIGS, SWEEP_CONFIGS, TrainConfig
from training.records import (
    BASELINES,
    Trial,
    median_trial,
    read_episodes,
    read_record,
    ship_policy,
    validation_score,
    write_episodes,
    write_record,
)
from training.rollout import EVAL_SEED, VALIDATION_SEED, episode_metrics, exact_start_suites, run_batch, suites

# The trials are evaluated on the suites of training.rollout, which hold one target each; the
# course configs are evaluated by training.courses instead.
SWEEPABLE = sorted(name for name, c in CONFIGS.items() if "course" not in c.env_kwargs)
DEFAULT_SEEDS = (0, 1, 2, 3, 4)


@dataclass(frozen=True)
class SweepSettings:
    """What every trial in one sweep folder shares; recorded in sweep.json."""

    timesteps: int | None  # None: each config's own budget
    episodes: int  # per suite with a start distribution


def evaluate_policies(
    policies: dict[str, Any], episodes: int, seed: int, only: list[str] | None = None
) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """Per-episode metrics of each policy on every suite of training.evaluate (or ``only``
    those)."""
    return {
        (suite.name, name): episode_metrics(run_batch(policy, suite.env_kwargs, suite.episodes or episodes, seed))
        for suite in suites()
        if only is None or suite.name in only
        for name, policy in policies.items()
    }


def add_suites(out: Path, names: list[str], trials: list[Trial], settings: SweepSettings) -> None:
    """Evaluates the finished trials and the baselines on the suites ``names`` (new in
    training.evaluate since they ran) and merges the episodes into their records, each suite's
    rows replaced; the models are the trials' own, so nothing is retrained."""
    from drift_env.baselines import EquilibriumTorquePolicy, SlidingModePolicy, policy_of_run

    order = [s.name for s in suites()]
    baselines = {"sliding_mode": SlidingModePolicy(), "equilibrium_torques": EquilibriumTorquePolicy()}
    folders = [(out / BASELINES, baselines)]
    for trial in trials:
        folder = trial.folder(out)
        if read_record(folder).get("status") != "done":
            raise SystemExit(f"error: {folder} is not finished; run the sweep first")
        folders.append((folder, {f"ppo_{trial.config}": policy_of_run(folder)}))
    for folder, policies in folders:
        kept = {k: v for k, v in read_episodes(folder / "episodes.csv").items() if k[0] not in names}
        merged = {**kept, **evaluate_policies(policies, settings.episodes, EVAL_SEED, names)}
        write_episodes(folder / "episodes.csv", dict(sorted(merged.items(), key=lambda kv: order.index(kv[0][0]))))
        print(f"{folder}: {', '.join(names)}", flush=True)


def _in_log(folder: Path):
    """The trial's output goes to its log.txt, not to the sweep's terminal."""
    stack = contextlib.ExitStack()
    log = stack.enter_context(open(folder / "log.txt", "a", buffering=1))
    stack.enter_context(contextlib.redirect_stdout(log))
    stack.enter_context(contextlib.redirect_stderr(log))
    return stack


def evaluate_trial(trial: Trial, out: Path, settings: SweepSettings) -> None:
    """The trial's records from the model its folder keeps (``policy.npz``): every suite of
    training.rollout on the test starts (``episodes.csv``), and those whose starts depend on
    the seed, the out-of-family ones aside, on the validation starts (``validation.csv``: no
    test episode among them)."""
    from drift_env.baselines import policy_of_run

    folder = trial.folder(out)
    policy = {f"ppo_{trial.config}": policy_of_run(folder)}
    write_episodes(folder / "episodes.csv", evaluate_policies(policy, settings.episodes, EVAL_SEED))
    exact = set(exact_start_suites())
    # The out-of-family suites stay a test: no trial is chosen on them.
    seeded = [s.name for s in suites() if s.name not in exact and s.group != "out_of_family"]
    validation = evaluate_policies(policy, settings.episodes, VALIDATION_SEED, seeded)
    write_episodes(folder / "validation.csv", validation)


def reevaluate(out: Path, trials: list[Trial], settings: SweepSettings) -> None:
    """Every finished trial of ``trials`` and the baselines evaluated anew from the models
    they keep, on every suite: after a change to the env the records follow it, without
    retraining (on an unchanged env the records come out the same)."""
    for trial in trials:
        if read_record(trial.folder(out)).get("status") != "done":
            raise SystemExit(f"error: {trial.folder(out)} is not finished; run the sweep first")
    run_baselines(out, settings)
    print(f"{out / BASELINES}: re-evaluated", flush=True)
    for trial in trials:
        evaluate_trial(trial, out, settings)
        print(f"{trial.folder(out)}: re-evaluated", flush=True)


def run_trial(trial: Trial, out: Path, settings: SweepSettings) -> str:
    """Trains (or continues) one trial and evaluates its best model; returns its folder."""
    import torch

    from training.learn import train

    torch.set_num_threads(1)
    folder = trial.folder(out)
    folder.mkdir(parents=True, exist_ok=True)
    record = read_record(folder)
    record.update(
        config=trial.config,
        seed=trial.seed,
        status="running",
        attempts=record.get("attempts", 0) + 1,
        host=socket.gethostname(),
        pid=os.getpid(),
        started=time.strftime("%Y-%m-%dT%H:%M:%S"),
    )
    write_record(folder, record)
    recorded = (folder / "config.json").exists()
    config = trial_config(trial, folder, settings)
    command = (
        f"python -m training.train --config {trial.config} --seed {trial.seed} --timesteps {config.total_timesteps}"
    )
    if recorded:  # the settings of record, all of them (the run folder's config.json has every field)
        command = f"python -m training.train --config {trial.config} --config-file {folder / 'config.json'}"
    command += f" --run-dir {folder}"
    with _in_log(folder):
        if not (folder / "throughput.json").exists():  # trained, perhaps not yet evaluated
            train(config, folder.parent, progress_bar=False, run_dir=folder, command=command)
        evaluate_trial(trial, out, settings)
    record.update(status="done", finished=time.strftime("%Y-%m-%dT%H:%M:%S"))
    write_record(folder, record)
    return str(folder)


def trial_config(trial: Trial, folder: Path, settings: SweepSettings) -> TrainConfig:
    """What a trial trains: the settings its folder records (``config.json``, written when it
    started, or put there to retrain a trial as it once ran), else its config's of today. Fields
    a record lacks (added since) take TrainConfig's defaults, not today's config's."""
    recorded = folder / "config.json"
    if recorded.exists():
        settings_of_record = json.loads(recorded.read_text())
        if (settings_of_record.get("name"), settings_of_record.get("seed")) != (trial.config, trial.seed):
            raise SystemExit(f"error: {recorded} is not the config of {trial.config} seed {trial.seed}")
        return TrainConfig(name=trial.config).with_settings(settings_of_record)
    return CONFIGS[trial.config].with_overrides(seed=trial.seed, total_timesteps=settings.timesteps)


def run_baselines(out: Path, settings: SweepSettings) -> str:
    """The controller and the open-loop floor on the test starts (deterministic: once per sweep)."""
    from drift_env.baselines import EquilibriumTorquePolicy, SlidingModePolicy

    folder = out / BASELINES
    folder.mkdir(parents=True, exist_ok=True)
    policies = {"sliding_mode": SlidingModePolicy(), "equilibrium_torques": EquilibriumTorquePolicy()}
    write_episodes(folder / "episodes.csv", evaluate_policies(policies, settings.episodes, EVAL_SEED))
    write_record(folder, {"status": "done", "finished": time.strftime("%Y-%m-%dT%H:%M:%S")})
    return str(folder)


def ship_median(config: str, folders: list[Path]) -> None:
    """Ships the median trial of a config. Its model is local (git keeps only the records), so
    where it is missing the shipped policy must already be that trial's."""
    chosen = median_trial(folders)
    score = f"median validation score {validation_score(chosen):.2f}"
    if (chosen / "best_model.zip").exists():
        ship_policy(chosen, config)
        print(f"shipped {chosen} as ppo_{config} ({score})")
        return
    shipped = json.loads((POLICY_DIR / f"ppo_{config}_config.json").read_text())
    if shipped != json.loads((chosen / "config.json").read_text()):
        raise SystemExit(
            f"error: the median trial {chosen} ({score}) has no model here and is not the shipped ppo_{config}; "
            "rerun that trial in a fresh --out to ship it"
        )
    print(f"ppo_{config} is already the median trial {chosen} ({score})")


def check_settings(out: Path, settings: SweepSettings) -> None:
    """A sweep folder holds one set of settings: a rerun with others would mix runs that differ."""
    path = out / "sweep.json"
    if path.exists():
        recorded = json.loads(path.read_text())
        if recorded != asdict(settings):
            raise SystemExit(
                f"error: {out} was swept with {recorded}, not {asdict(settings)}; use those settings or another --out"
            )
    else:
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(asdict(settings), indent=2) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", choices=SWEEPABLE, default=list(SWEEP_CONFIGS))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    parser.add_argument("--timesteps", type=int, help="training budget of every trial (default: each config's own)")
    parser.add_argument("--episodes", type=int, default=100, help="episodes per suite with a start distribution")
    parser.add_argument("--out", type=Path, default=Path("results/sweep"), help="sweep folder (default: results/sweep)")
    parser.add_argument("--address", help="a running Ray cluster (default: RAY_ADDRESS, else Ray on this machine)")
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count(), help="trials at once on this machine (default: one per core)"
    )
    parser.add_argument("--max-retries", type=int, default=2, help="restarts of a trial whose worker died (default 2)")
    parser.add_argument(
        "--ship", action="store_true", help="ship the median trial by validation score of each shipped config"
    )
    parser.add_argument(
        "--add-suites",
        nargs="+",
        metavar="SUITE",
        help="evaluate the finished trials and baselines on these suites of training.evaluate (new since the sweep "
        "ran) and merge them into the records, without training",
    )
    parser.add_argument(
        "--reevaluate",
        action="store_true",
        help="evaluate the finished trials and baselines anew from their kept models (policy.npz) on every suite, "
        "test and validation starts, without training",
    )
    args = parser.parse_args(argv)
    for name in ("timesteps", "episodes", "workers"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name} must be at least 1, got {value}")
    if args.max_retries < 0:
        parser.error(f"--max-retries must be at least 0, got {args.max_retries}")
    out = args.out.resolve()
    settings = SweepSettings(timesteps=args.timesteps, episodes=args.episodes)
    check_settings(out, settings)
    trials = [Trial(c, s) for c in args.configs for s in dict.fromkeys(args.seeds)]
    if args.add_suites:
        unknown = set(args.add_suites) - {s.name for s in suites()}
        if unknown:
            parser.error(f"--add-suites: unknown suites {sorted(unknown)}")
        add_suites(out, args.add_suites, trials, settings)
        print(f"suites added: python -m training.evaluate --sweep {args.out}")
        return 0
    if args.reevaluate:
        reevaluate(out, trials, settings)
        print(f"re-evaluated: python -m training.evaluate --sweep {args.out}")
        return 0
    todo = [t for t in trials if read_record(t.folder(out)).get("status") != "done"]
    skipped = len(trials) - len(todo)
    print(f"sweep {out}: {len(trials)} trials ({skipped} already done)", flush=True)

    failed = run_on_ray(todo, out, settings, args.address, args.workers, args.max_retries, skipped, len(trials))
    if failed:
        print(f"failed: {', '.join(failed)}; the same command continues them (each folder's log.txt says why)")
        return 1
    if args.ship:
        for config in (c for c in args.configs if c in SHIPPED_CONFIGS):
            ship_median(config, [Trial(config, s).folder(out) for s in dict.fromkeys(args.seeds)])
    print(f"sweep done: python -m training.evaluate --sweep {args.out}")
    return 0


def run_on_ray(
    todo: list[Trial],
    out: Path,
    settings: SweepSettings,
    address: str | None,
    workers: int,
    max_retries: int,
    done: int,
    total: int,
) -> list[str]:
    """Runs the unfinished trials (and the baselines, once) as Ray tasks; returns what failed."""
    baselines_done = read_record(out / BASELINES).get("status") == "done"
    if not todo and baselines_done:
        return []
    import ray

    address = address or os.environ.get("RAY_ADDRESS")
    local: dict[str, Any] = {} if address else {"num_cpus": workers, "include_dashboard": False}
    try:
        ray.init(address=address, log_to_driver=False, **local)
    except ray.exceptions.AuthenticationError as error:
        # Ray 2.61 clusters require a token by default (docs/training.md, "On a Ray cluster").
        raise SystemExit(
            f"error: the Ray cluster at {address} refused this driver's token: {error}\n"
            "Start the head and run the sweep with the same token: RAY_AUTH_TOKEN_PATH=<file> for both"
        ) from None
    trial_task = ray.remote(num_cpus=1, max_retries=max_retries)(run_trial)
    pending: dict[Any, Trial | None] = {trial_task.remote(t, out, settings): t for t in todo}
    if not baselines_done:
        pending[ray.remote(num_cpus=1, max_retries=max_retries)(run_baselines).remote(out, settings)] = None
    failed: list[str] = []
    start, shown = time.monotonic(), ""
    while pending:
        ready, _ = ray.wait(list(pending), num_returns=1, timeout=5.0)
        for ref in ready:
            trial = pending.pop(ref)
            try:
                ray.get(ref)
            except ray.exceptions.RayError as error:  # the task raised, or its worker died for good
                cause = getattr(error, "cause", None)  # what the task raised, where it raised
                reason = repr(cause) if cause is not None else str(error).strip().splitlines()[0]
                name = BASELINES
                if trial is not None:
                    name = f"{trial.config}/seed-{trial.seed}"
                    write_record(
                        trial.folder(out), {**read_record(trial.folder(out)), "status": "failed", "error": reason}
                    )
                failed.append(name)
                print(f"FAILED {name}: {reason}", flush=True)
                continue
            done += trial is not None
        running = sum(1 for t in pending.values() if t and read_record(t.folder(out)).get("status") == "running")
        line = f"trials: {done}/{total} done, {running} running, {len(failed)} failed"
        if line != shown:
            print(f"[{time.monotonic() - start:6.0f} s] {line}", flush=True)
            shown = line
    ray.shutdown()
    return failed


def cli() -> None:
    """The ``drift-sweep`` command."""
    sys.exit(main())


if __name__ == "__main__":
    sys.exit(main())
