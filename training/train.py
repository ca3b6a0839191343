"""Train PPO (stable-baselines3, CPU) on the batched DriftCornering env.

    python -m training.train --config nominal            # goal-conditioned, random family
    python -m training.train --config domain_randomised  # the same with friction and mass randomised
    python -m training.train --config smoke              # a few thousand steps, for tests
    python -m training.train --config nominal --ship     # also copy the best model into drift_env/policies/

Each run writes into its own folder ``runs/<name>-<seed>-<time>/``: ``config.json``,
``command.txt``, TensorBoard logs (``tb/``), periodic evaluations (``evaluations.npz``) with the
best model kept (``best_model.zip``, and as plain arrays in ``policy.npz``: what
``policy_of_run`` reads), the final model, stable-baselines3's ``VecNormalize``
statistics of the best and the final model (``vecnormalize.pkl``, ``vecnormalize_final.pkl``;
``VecNormalize.load`` reads them), the learning curve (``learning_curve.csv`` and ``.png``) and
``throughput.json`` (env steps/s during PPO, and the env's share of the wall time).
``--run-dir DIR`` trains into ``DIR`` itself; until the run completes, ``DIR/checkpoint/`` holds
its state after the last evaluation, and the same command continues from there.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from training.configs import CONFIGS
from training.learn import train


def key_values(option: str, items: list[str]) -> dict[str, object]:
    """KEY=JSON pairs of a command-line option (a bare word that is not JSON is a string)."""
    out: dict[str, object] = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{option} takes KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(text)
        except json.JSONDecodeError:
            out[key] = text
    return out


def main(argv: list[str] | None = None) -> Path:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--config", choices=sorted(CONFIGS), default="nominal", help="training preset (training/configs.py)"
    )
    parser.add_argument("--timesteps", type=int, help="override total_timesteps")
    parser.add_argument("--seed", type=int, help="override the seed")
    parser.add_argument(
        "--out", type=Path, default=Path("runs"), help="parent folder of the run folder (default: runs/)"
    )
    parser.add_argument(
        "--run-dir",
        type=Path,
        help="train into exactly this folder; one holding an unfinished run of the same config continues it",
    )
    parser.add_argument("--ship", action="store_true", help="copy the best model into drift_env/policies/")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument(
        "--config-file",
        type=Path,
        help='JSON with training settings over the preset, e.g. {"total_timesteps": 1000000, "env_kwargs": '
        '{"friction_scale": [0.8, 1.0]}, "ppo": {"learning_rate": 1e-4}}',
    )
    parser.add_argument(
        "--env", action="append", default=[], metavar="KEY=JSON", help="an env keyword, e.g. --env mass_scale=1.2"
    )
    parser.add_argument(
        "--ppo", action="append", default=[], metavar="KEY=JSON", help="a PPO setting, e.g. --ppo n_epochs=5"
    )
    args = parser.parse_args(argv)
    # Every setting is checked here, before a run folder exists: a usage error (exit 2), not a
    # traceback from inside stable-baselines3.
    try:
        config = CONFIGS[args.config]
        if args.config_file is not None:
            config = config.with_settings(json.loads(args.config_file.read_text()))
        assigned = {"env_kwargs": key_values("--env", args.env), "ppo": key_values("--ppo", args.ppo)}
        config = config.with_settings({k: v for k, v in assigned.items() if v})
        config = config.with_overrides(total_timesteps=args.timesteps, seed=args.seed)
    except (ValueError, TypeError, OSError) as error:
        parser.error(str(error))
    return train(config, args.out, ship=args.ship, progress_bar=not args.no_progress, run_dir=args.run_dir)


def cli() -> None:
    """The ``drift-train`` command."""
    main()


if __name__ == "__main__":
    main()
