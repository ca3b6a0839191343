"""The record files a run's evaluation leaves and the pages read: per-episode rows
(``episodes.csv``, ``validation.csv``), a run's comparison with the controller during training
(``time_to_result.csv``), a trial's ``trial.json``, and the shipping rule over
them."""

from __future__ import annotations

import csv
import json
import shutil
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drift_env.baselines import POLICY_DIR, POLICY_FILE
from training.rollout import EPISODE_COLUMNS, exact_start_suites

BASELINES = "baselines"


@dataclass(frozen=True)
class Trial:
    config: str
    seed: int

    def folder(self, out: Path) -> Path:
        return out / self.config / f"seed-{self.seed}"


def read_record(folder: Path) -> dict[str, Any]:
    path = folder / "trial.json"
    return json.loads(path.read_text()) if path.exists() else {}


def write_record(folder: Path, record: dict[str, Any]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    tmp = folder / "trial.tmp.json"
    tmp.write_text(json.dumps(record, indent=2) + "\n")
    tmp.replace(folder / "trial.json")


def write_episodes(path: Path, per_suite: dict[tuple[str, str], dict[str, np.ndarray]]) -> None:
    """One row per episode: suite, policy, episode index, then EPISODE_COLUMNS."""
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["suite", "policy", "episode", *EPISODE_COLUMNS])
        for (suite, policy), columns in per_suite.items():
            for i in range(len(columns["success"])):
                values = [columns[c][i] for c in EPISODE_COLUMNS]
                writer.writerow(
                    [suite, policy, i, *(int(v) if isinstance(v, np.bool_) else f"{float(v):.6g}" for v in values)]
                )


TIME_TO_RESULT = "time_to_result.csv"
TIME_TO_RESULT_COLUMNS = (
    "timesteps",
    "wall_seconds",
    "suite",
    "episodes",
    "success",
    "controller_success",
    "rms_dV",
    "controller_rms_dV",
    "rms_dbeta_deg",
    "controller_rms_dbeta_deg",
    "beats",
)


def write_time_to_result(path: Path, rows: list[dict[str, Any]]) -> None:
    """A run's time_to_result.csv (TIME_TO_RESULT_COLUMNS), replaced whole."""
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=TIME_TO_RESULT_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)


def read_time_to_result(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def validation_score(folder: Path) -> float:
    """Mean return over the validation episodes of a trial, the exact-start suites' aside (the
    records of trials run before those left validation still hold them: their test episodes)."""
    exact = set(exact_start_suites())
    with open(folder / "validation.csv") as f:
        return float(np.mean([float(row["return"]) for row in csv.DictReader(f) if row.get("suite") not in exact]))


def median_trial(folders: list[Path]) -> Path:
    """The shipping rule: the median validation score (the lower median for an even count)."""
    ranked = sorted(folders, key=validation_score)
    return ranked[(len(ranked) - 1) // 2]


def read_episodes(path: Path) -> dict[tuple[str, str], dict[str, np.ndarray]]:
    """episodes.csv -> {(suite, policy): {column: per-episode values}}."""
    columns: dict[tuple[str, str], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    with open(path) as f:
        for row in csv.DictReader(f):
            for c in EPISODE_COLUMNS:
                columns[(row["suite"], row["policy"])][c].append(float(row[c]))
    return {key: {c: np.array(v) for c, v in cols.items()} for key, cols in columns.items()}


def ship_policy(run_dir: Path, name: str) -> None:
    """Copies a run's best model (as arrays, and as the SB3 zip with its normalisation for
    fine-tuning) and its records into drift_env/policies/."""
    POLICY_DIR.mkdir(exist_ok=True)
    shutil.copy(run_dir / POLICY_FILE, POLICY_DIR / f"ppo_{name}.npz")
    shutil.copy(run_dir / "best_model.zip", POLICY_DIR / f"ppo_{name}.zip")
    shutil.copy(run_dir / "vecnormalize.pkl", POLICY_DIR / f"ppo_{name}_vecnormalize.pkl")
    for extra in (
        "learning_curve.csv",
        "learning_curve.png",
        "config.json",
        "command.txt",
        "versions.json",
        "throughput.json",
    ):
        shutil.copy(run_dir / extra, POLICY_DIR / f"ppo_{name}_{extra}")
    print(f"shipped {run_dir / 'best_model.zip'} as {POLICY_DIR / f'ppo_{name}.zip'}")
