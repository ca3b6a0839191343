"""Evaluate policies side by side on a fixed scenario suite; write tables and figures.

    python -m training.evaluate                      # shipped PPO policies + the baselines -> results/
    python -m training.evaluate --episodes 10 --out /tmp/results --ppo runs/nominal-0-.../

The suite (held-out seeds from 1,000,000 on; every policy sees the same starts):

| suite | scenario | plant |
|---|---|---|
| a_paper, b_paper | the paper's case, its exact start (start_noise 0: one episode) | nominal |
| a, b | the paper's case, the default start distribution | nominal |
| random | the "random" family, default start distribution | nominal |
| {a,b,random}_friction_0.9 / _0.8 | as above | tire friction D x 0.9 / x 0.8 |
| {a,b,random}_mass_1.2 | as above | mass + 20 % |
| {a,b,random}_suspension | as above | suspension (heave/pitch) model |
| {a,b,random}_four_wheel | as above | four-wheel model (a tire at each corner, lateral load transfer) with the single track's targets (`target_model="base"`) |
| random_speed_12_14, random_radius_20_30, random_sideslip_55_65 | the "random" family with V, R or beta beyond the training family's edge (out of family) | nominal |

The plant changes are hidden from the policies: the targets (and the sliding-mode controller's
model) stay nominal. With the steering held at the nominal delta the nominal triple is in
general no longer an equilibrium of the changed car, so there survival and RMS errors are the
robustness figures, not success.

Metrics per policy and suite: success rate (no termination, and every step of the last second
within |dV| <= 0.25 m/s, |dbeta| <= 2 deg, |dr| <= 0.1 rad/s of the target), survival rate,
mean return, final-second RMS errors of V, beta, r (surviving episodes), settling time (first
time after which the state stays in that band; successful episodes), mean |torque|.
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from drift_env.baselines import (
    POLICY_DIR,
    PPO_VARIANTS,
    EquilibriumTorquePolicy,
    PPOPolicy,
    SlidingModePolicy,
    load_ppo,
    policy_of_run,
)
from drift_env.envs import DriftCorneringEnv
from training.pages import IN_SOURCE_TREE, README, RESULTS_PAGE, ROOT, SWEEP, SWEEP_PAGE
from training.rollout import EVAL_SEED, metrics, run_batch, suites

CONTROL_HZ = 100.0
# Digits kept in metrics.csv: what the number means (more digits only record float noise).
DIGITS = {"mean_return": 2, "rms_dV": 4, "rms_dbeta_deg": 3, "rms_dr": 4, "settling_time": 3, "mean_abs_torque": 1}


def rounded(row: dict[str, Any]) -> dict[str, Any]:
    """A metrics row with the digits that mean something (for metrics.csv)."""
    return {k: round(v, DIGITS[k]) if k in DIGITS and math.isfinite(v) else v for k, v in row.items()}


def available_policies(ppo_dirs: list[Path], trusted: bool = False, raw_observations: bool = False) -> dict[str, Any]:
    """The shipped policies (plain arrays: no PyTorch), those of ``ppo_dirs``
    (``policy_of_run``) and the controllers."""
    policies: dict[str, Any] = {}
    for variant in PPO_VARIANTS:
        if (POLICY_DIR / f"ppo_{variant}.npz").exists():
            policies[f"ppo_{variant}"] = load_ppo(variant)
    for d in ppo_dirs:
        policies[f"ppo[{d.name}]"] = policy_of_run(d, trusted=trusted, raw_observations=raw_observations)
    if any(
        isinstance(p, PPOPolicy) or isinstance(getattr(p, "correction", None), PPOPolicy) for p in policies.values()
    ):
        import torch

        # One thread: the fastest setting on small batches here.
        torch.set_num_threads(1)
    policies["sliding_mode"] = SlidingModePolicy()
    policies["equilibrium_torques"] = EquilibriumTorquePolicy()
    return policies


def fmt(v: float, digits: int) -> str:
    return "–" if not np.isfinite(v) else f"{v:.{digits}f}"


def write_tables(rows: list[dict[str, Any]], out: Path) -> str:
    keys = [
        "suite",
        "group",
        "policy",
        "episodes",
        "success_rate",
        "survival_rate",
        "mean_return",
        "rms_dV",
        "rms_dbeta_deg",
        "rms_dr",
        "settling_time",
        "mean_abs_torque",
    ]
    with open(out / "metrics.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rounded(r) for r in rows)
    header = (
        "| suite | policy | episodes | success | survival | mean return | RMS dV (m/s) | RMS dbeta (deg) | "
        "RMS dr (rad/s) | settling (s) | mean abs T (N m) |\n|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for group in ("nominal", "robustness", "out_of_family"):
        lines.append(f"\n### {group}\n\n" + header)
        for r in (r for r in rows if r["group"] == group):
            lines.append(
                f"| {r['suite']} | {r['policy']} | {r['episodes']} | {100 * r['success_rate']:.0f} % | {100 * r['survival_rate']:.0f} % | "
                f"{r['mean_return']:.1f} | {fmt(r['rms_dV'], 3)} | {fmt(r['rms_dbeta_deg'], 2)} | {fmt(r['rms_dr'], 3)} | "
                f"{fmt(r['settling_time'], 2)} | {r['mean_abs_torque']:.0f} |\n"
            )
    text = "".join(lines)
    (out / "summary.md").write_text(
        "# Evaluation\n\nWritten by `python -m training.evaluate`; see its docstring for the suite.\n" + text
    )
    return text


def _by(rows: list[dict[str, Any]]) -> tuple[list[str], list[str], dict[tuple[str, str], dict[str, Any]]]:
    suites_seen = list(dict.fromkeys(r["suite"] for r in rows))
    policies_seen = list(dict.fromkeys(r["policy"] for r in rows))
    return suites_seen, policies_seen, {(r["suite"], r["policy"]): r for r in rows}


def success_table(rows: list[dict[str, Any]]) -> str:
    """Success rate per nominal suite (rows) and policy (columns)."""
    nominal = [r for r in rows if r["group"] == "nominal"]
    suites_seen, policies, cell = _by(nominal)
    lines = ["| suite | " + " | ".join(policies) + " |", "|---|" + "---|" * len(policies)]
    for suite in suites_seen:
        lines.append(
            f"| {suite} | " + " | ".join(f"{100 * cell[(suite, p)]['success_rate']:.0f} %" for p in policies) + " |"
        )
    return "\n".join(lines)


def robustness_table(rows: list[dict[str, Any]], group: str = "robustness") -> str:
    """Survival / success / final-second RMS |dbeta| per suite of ``group`` and policy."""
    robust = [r for r in rows if r["group"] == group]
    suites_seen, policies, cell = _by(robust)
    lines = ["| suite | " + " | ".join(policies) + " |", "|---|" + "---|" * len(policies)]
    for suite in suites_seen:
        entries = []
        for p in policies:
            r = cell[(suite, p)]
            entries.append(
                f"{100 * r['survival_rate']:.0f} % / {100 * r['success_rate']:.0f} % / "
                + (f"{r['rms_dbeta_deg']:.2f}°" if np.isfinite(r["rms_dbeta_deg"]) else "–")
            )
        lines.append(f"| {suite} | " + " | ".join(entries) + " |")
    return "\n".join(lines)


RESULTS_TEMPLATE = """# Results: learned policies against the paper's controller

Generated by `python -m training.evaluate` (`make results`, the main job of `make run`), which
also writes `results/metrics.csv`, `results/summary.md` and the figures. Every policy sees the
same held-out starts: {episodes} per suite with a start distribution, one for the paper's exact
starts (`a_paper`, `b_paper`); 100 Hz control, 5 s episodes. The suites are listed in the
docstring of `training/evaluate.py`.

Success: no termination, and every step of the last second within |dV| <= 0.25 m/s,
|dbeta| <= 2 deg and |dr| <= 0.1 rad/s of the target (docs/model.md §11).

The PPO rows are the shipped policies: for each training config the trial with the median
validation score among the sweep's seeds (docs/training.md, "Many seeds"). One policy per
config is still one run; the intervals over runs, against the controller's over starts, are
in [sweep.md](sweep.md).

## Nominal suites, success rate

{success}

## Robustness

The plant changes while the targets and the controller's model stay nominal. With the
steering held at the nominal delta the nominal triple is in general no longer an equilibrium
of the changed car, so survival and the RMS errors are the figures that count. Each cell:
survival / success / final-second RMS |dbeta| (surviving episodes).

{robustness}

## Out of the training family

Targets the policies were not trained on: the random family with one axis beyond the training
family's edge (R in [5, 20] m, V in [4, 12] m/s, beta in [-55, -5] deg, docs/model.md §10):
faster (`random_speed_12_14`), wider (`random_radius_20_30`) or deeper in sideslip
(`random_sideslip_55_65`). The controller is designed for each target, as always. Each cell:
survival / success / final-second RMS |dbeta| (surviving episodes).

{out_of_family}

## Every metric

{summary}

![trajectories](../results/fig_trajectories.png)
![case (a)](../results/fig_states_a.png)
![case (b)](../results/fig_states_b.png)
![learning curves](../results/fig_learning_curve.png)
"""


def write_pages(rows: list[dict[str, Any]], summary: str, episodes: int) -> None:
    """docs/results.md (the README's headline table comes from the sweep: training.sweep_report)."""
    RESULTS_PAGE.write_text(
        RESULTS_TEMPLATE.format(
            episodes=episodes,
            success=success_table(rows),
            robustness=robustness_table(rows),
            out_of_family=robustness_table(rows, "out_of_family"),
            summary=summary.strip(),
        )
    )


def single_episode(policy, env_kwargs: dict[str, Any], seed: int) -> dict[str, np.ndarray]:
    """One episode on the single env, with the pose (for trajectory plots)."""
    env = DriftCorneringEnv(**env_kwargs)
    obs, info = env.reset(seed=seed)
    full, states, torques = [env._core.full_state(0)], [info["state"]], []
    target = info["target"]
    while True:
        obs, _, terminated, truncated, info = env.step(policy.predict(obs, deterministic=True)[0])
        full.append(env._core.full_state(0))
        states.append(info["state"])
        torques.append(info["torques"])
        if terminated or truncated:
            break
    return {
        "full": np.array(full),
        "states": np.array(states),
        "torques": np.array(torques),
        "target": target,
        "radius": env._core.target(0).radius,
    }


def plot_figures(policies: dict[str, Any], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    compared = {k: v for k, v in policies.items() if k.startswith("ppo") or k == "sliding_mode"}
    written = []
    runs = {
        (case, name): single_episode(p, {"scenario": case, "start_noise": 0}, EVAL_SEED)
        for case in "ab"
        for name, p in compared.items()
    }
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    for ax, case in zip(axes, "ab", strict=True):
        for name in compared:
            run = runs[(case, name)]
            ax.plot(run["full"][:, 5], run["full"][:, 6], label=name)
        ref = runs[(case, "sliding_mode")]
        x, y, psi, vx, vy = (
            ref["full"][-1, 5],
            ref["full"][-1, 6],
            ref["full"][-1, 7],
            ref["full"][-1, 0],
            ref["full"][-1, 1],
        )
        course = psi + math.atan2(vy, vx)
        radius = float(ref["radius"])
        ax.add_patch(
            plt.Circle(
                (x - radius * math.sin(course), y + radius * math.cos(course)),
                radius,
                fill=False,
                ls=":",
                color="grey",
                label="target circle",
            )
        )
        ax.set_aspect("equal")
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        ax.set_title(f"case ({case}) from the paper's start, 5 s at 100 Hz")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    path = out / "fig_trajectories.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    written.append(path)

    for case in "ab":
        fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
        labels = ["V (m/s)", "beta (deg)", "r (rad/s)", "T_F (N m)", "T_R (N m)"]
        for name in compared:
            run = runs[(case, name)]
            t = np.arange(len(run["states"])) / CONTROL_HZ
            series = [run["states"][:, 0], np.degrees(run["states"][:, 1]), run["states"][:, 2]]
            for ax, y in zip(axes[:3], series, strict=True):
                ax.plot(t, y, label=name)
            # The sliding-mode torques chatter at 100 Hz: draw them behind the others.
            look = {"alpha": 0.45, "zorder": 1} if name == "sliding_mode" else {"alpha": 0.9, "zorder": 3}
            for ax, y in zip(axes[3:], run["torques"].T, strict=True):
                ax.step(t[1:], y, where="pre", label=name, lw=0.9, **look)
        target = runs[(case, "sliding_mode")]["target"]
        for ax, label, value in zip(
            axes, labels, [target[0], math.degrees(target[1]), target[2], None, None], strict=True
        ):
            if value is not None:
                ax.axhline(value, color="grey", ls=":", lw=1, label="target")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(fontsize=8, ncol=3)
        axes[0].set_title(f"case ({case}): learned policy vs sliding-mode controller, same start (paper's), 100 Hz")
        axes[-1].set_xlabel("time (s)")
        fig.tight_layout()
        path = out / f"fig_states_{case}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)

    curves = [(v, POLICY_DIR / f"ppo_{v}_learning_curve.csv") for v in PPO_VARIANTS]
    curves = [(v, p) for v, p in curves if p.exists()]
    if curves:
        fig, ax = plt.subplots(figsize=(7, 4))
        for variant, p in curves:
            data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
            ax.plot(data[:, 0], data[:, 1], marker="o", ms=3, label=f"PPO {variant}")
            ax.fill_between(data[:, 0], data[:, 1] - data[:, 2], data[:, 1] + data[:, 2], alpha=0.15)
        ax.axhline(500, color="grey", ls=":", label="maximum")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("evaluation return")
        ax.set_title("learning curves of the shipped policies (training distribution)")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right")
        fig.tight_layout()
        path = out / "fig_learning_curve.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--episodes", type=int, default=100, help="episodes per suite with a start distribution (default 100)"
    )
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder (default: results/)")
    parser.add_argument(
        "--ppo",
        type=Path,
        action="append",
        default=[],
        help="also evaluate the best PPO of this run folder (its policy.npz; else, with --trusted, an SB3 or rl-zoo3 "
        "run's best_model.zip)",
    )
    parser.add_argument(
        "--trusted",
        action="store_true",
        help="the --ppo folders are trusted: their SB3 zips and VecNormalize pickles may be unpickled",
    )
    parser.add_argument(
        "--raw-observations",
        action="store_true",
        help="a --ppo folder without a VecNormalize file holds a model trained on raw observations",
    )
    parser.add_argument(
        "--sweep",
        type=Path,
        help="instead: interval estimates over the runs of a training.sweep folder (results/sweep rewrites docs/sweep.md and the README's table)",
    )
    parser.add_argument("--suites", nargs="*", help="only these suites (default: all)")
    parser.add_argument("--no-figures", action="store_true")
    parser.add_argument(
        "--no-pages",
        action="store_true",
        help="do not rewrite docs/results.md (always skipped with --out, --ppo or --suites) or, with --sweep, docs/sweep.md and the README's table",
    )
    args = parser.parse_args(argv)
    if args.sweep is not None:
        from training.console import missing_extras

        missing = sorted({module for _, module in missing_extras(("sweep",))})
        if missing:
            parser.error(f"--sweep needs {', '.join(missing)}: pip install 'drift-env[sweep]'")
        from training.sweep_report import report

        sweep = args.sweep.resolve()
        pages = IN_SOURCE_TREE and not args.no_pages and sweep == SWEEP
        print(report(sweep, SWEEP_PAGE if pages else None, README if pages else None, ROOT))
        print(
            f"wrote {sweep / 'intervals.csv'}, {sweep / 'fig_intervals.png'}"
            + (f", {SWEEP_PAGE}, {README}" if pages else "")
        )
        return []
    args.out.mkdir(parents=True, exist_ok=True)
    policies = available_policies(args.ppo, args.trusted, args.raw_observations)
    chosen = [s for s in suites() if not args.suites or s.name in args.suites]
    rows = []
    start = time.perf_counter()
    for suite in chosen:
        for name, policy in policies.items():
            n = suite.episodes or args.episodes
            m = metrics(run_batch(policy, suite.env_kwargs, n, EVAL_SEED))
            rows.append({"suite": suite.name, "group": suite.group, "policy": name, **m})
            print(
                f"{suite.name:24s} {name:22s} success {100 * m['success_rate']:5.1f} %  survival {100 * m['survival_rate']:5.1f} %  "
                f"return {m['mean_return']:6.1f}",
                flush=True,
            )
    summary = write_tables(rows, args.out)
    print(summary)
    if IN_SOURCE_TREE and not (args.no_pages or args.ppo or args.suites or args.out != Path("results")):
        write_pages(rows, summary, args.episodes)
        print(f"wrote {RESULTS_PAGE}")
    if not args.no_figures:
        for path in plot_figures(policies, args.out):
            print(f"wrote {path}")
    print(f"evaluation took {time.perf_counter() - start:.0f} s; results in {args.out}/")
    return rows


def cli() -> None:
    """The ``drift-evaluate`` command."""
    main()


if __name__ == "__main__":
    main()
