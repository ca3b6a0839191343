"""Reproduce Sections VI-VII of Velenis, Frazzoli and Tsiotras (CDC 2009).

Runs cases (a) and (b) from the paper's starts under the sliding-mode controller, on the base
model and on the suspension model, at 1 kHz and 100 Hz control (zero-order hold), and the same
starts under constant equilibrium torques (no feedback). Writes, under ``--out``:

- ``table_closed_loop.md`` / ``.csv``: equilibria, settling time, final-second errors, peak torque;
- ``table_open_loop.md`` / ``.csv``: the no-feedback runs;
- ``fig_trajectories.png`` (like the paper's Fig. 2) and ``fig_states_a.png``,
  ``fig_states_b.png`` (V, beta, r and torques over time, like Figs. 3-4);
- ``README.md``: the page with Table II and both tables.

    python -m training.reproduce_paper [--out docs/paper] [--seconds 5]
"""

from __future__ import annotations

import argparse
import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drift_env import Equilibrium, SlidingModeController, rollout
from drift_env.scenarios import PAPER_CASES
from drift_env.scenarios import SUCCESS_BAND as BAND


@dataclass
class Run:
    case: str
    model: str
    control_hz: float
    feedback: bool
    states: np.ndarray  # (n + 1, k): V, beta, r, omega_F, omega_R, X, Y, psi, ...
    torques: np.ndarray  # (n, 2)
    eq: Equilibrium

    @property
    def time(self) -> np.ndarray:
        return np.arange(len(self.states)) / self.control_hz

    def errors(self) -> np.ndarray:
        target = np.array([self.eq.speed, self.eq.sideslip, self.eq.yaw_rate])
        return self.states[:, :3] - target

    def settling_time(self) -> float:
        """First time after which every later sample stays in the band (nan if never)."""
        inside = np.all(np.abs(self.errors()) <= BAND, axis=1)
        outside = np.flatnonzero(~inside)
        if len(outside) == 0:
            return 0.0
        last = outside[-1]
        return math.nan if last == len(inside) - 1 else self.time[last + 1]

    def final_second_max_errors(self) -> np.ndarray:
        tail = self.errors()[-round(self.control_hz) :]
        return np.abs(tail).max(axis=0)


def simulate(case: str, model: str, control_hz: float, feedback: bool, seconds: float) -> Run:
    spec = PAPER_CASES[case]
    eq = spec.equilibrium()
    start = spec.start(eq)
    steps = round(seconds * control_hz)
    dt = 1.0 / control_hz
    if feedback:
        states, torques = SlidingModeController(eq).simulate(start, steps, dt, model=model)
    else:
        torques = np.tile([eq.torque_front, eq.torque_rear], (steps, 1))
        states = rollout(eq.params, eq.steering, start, torques, dt, model=model)
    return Run(case, model, control_hz, feedback, states, torques, eq)


def write_table(path: Path, header: list[str], rows: list[list[str]]) -> None:
    with open(path.with_suffix(".csv"), "w", newline="") as f:
        csv.writer(f).writerows([header, *rows])
    path.with_suffix(".md").write_text(markdown(header, rows) + "\n")


def closed_loop_table(runs: list[Run]) -> tuple[list[str], list[list[str]]]:
    header = [
        "case",
        "model",
        "control",
        "delta (deg)",
        "T_F* (N m)",
        "T_R* (N m)",
        "paper delta / T_F / T_R",
        "settling time (s)",
        "final-second max |dV| (m/s)",
        "max |dbeta| (deg)",
        "max |dr| (rad/s)",
        "peak |T| (N m)",
    ]
    rows = []
    for r in runs:
        dv, db, dr = r.final_second_max_errors()
        paper = PAPER_CASES[r.case].table_ii
        rows.append(
            [
                f"({r.case})",
                r.model,
                f"{r.control_hz:.0f} Hz",
                f"{math.degrees(r.eq.steering):.2f}",
                f"{r.eq.torque_front:.0f}",
                f"{r.eq.torque_rear:.0f}",
                f"{paper[0]} / {paper[1]:.0f} / {paper[2]:.0f}",
                f"{r.settling_time():.2f}",
                f"{dv:.4f}",
                f"{math.degrees(db):.3f}",
                f"{dr:.4f}",
                f"{np.abs(r.torques).max():.0f}",
            ]
        )
    return header, rows


def open_loop_table(runs: list[Run]) -> tuple[list[str], list[list[str]]]:
    header = [
        "case",
        "model",
        "max |beta| (deg)",
        "spun (|beta| > 90 deg)",
        "time out of band (s)",
        "final V (m/s)",
        "final beta (deg)",
        "final r (rad/s)",
    ]
    rows = []
    for r in runs:
        inside = np.all(np.abs(r.errors()) <= BAND, axis=1)
        # The starts are outside the band; report the last time the run was inside it, if ever.
        leaves = r.time[np.flatnonzero(inside)[-1] + 1] if inside.any() else 0.0
        final = r.states[-1]
        rows.append(
            [
                f"({r.case})",
                r.model,
                f"{np.degrees(np.abs(r.states[:, 1])).max():.1f}",
                "yes" if np.degrees(np.abs(r.states[:, 1])).max() > 90 else "no",
                f"{leaves:.2f}",
                f"{final[0]:.2f}",
                f"{math.degrees(final[1]):.1f}",
                f"{final[2]:.3f}",
            ]
        )
    return header, rows


def plot_trajectories(runs: list[Run], open_loop: list[Run], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    for ax, case in zip(axes, "ab", strict=True):
        for r in [x for x in runs if x.case == case and x.control_hz == 1000]:
            style = "-" if r.model == "base" else "--"
            ax.plot(r.states[:, 5], r.states[:, 6], style, label=f"sliding mode, {r.model} model")
        base = next(x for x in runs if x.case == case and x.control_hz == 1000 and x.model == "base")
        # The target circle through the settled state: centre R to the left of the velocity.
        x, y, course = base.states[-1, 5], base.states[-1, 6], base.states[-1, 7] + base.states[-1, 1]
        centre = (x - base.eq.radius * math.sin(course), y + base.eq.radius * math.cos(course))
        ax.add_patch(
            plt.Circle(
                centre,
                base.eq.radius,
                fill=False,
                color="grey",
                linestyle=":",
                label=f"target circle R = {base.eq.radius:g} m",
            )
        )
        # Car heading every 0.25 s along the base run.
        every = int(0.25 * base.control_hz)
        s = base.states[::every]
        ax.quiver(
            s[:, 5],
            s[:, 6],
            np.cos(s[:, 7]),
            np.sin(s[:, 7]),
            angles="xy",
            scale=12,
            width=0.004,
            color="C0",
            alpha=0.6,
        )
        ol = next(x for x in open_loop if x.case == case and x.model == "base")
        ax.plot(ol.states[:, 5], ol.states[:, 6], ":", color="C3", label="equilibrium torques, no feedback")
        ax.set_aspect("equal")
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
        beta_deg = math.degrees(base.eq.sideslip)
        ax.set_title(f"case ({case}): R = 7 m, V = 7 m/s, beta* = {beta_deg:.1f} deg, 5 s")
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_states(runs: list[Run], case: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    labels = ["V (m/s)", "beta (deg)", "r (rad/s)", "T_F (N m)", "T_R (N m)"]
    selected = [r for r in runs if r.case == case]
    eq = selected[0].eq
    targets = [eq.speed, math.degrees(eq.sideslip), eq.yaw_rate, eq.torque_front, eq.torque_rear]
    for r in selected:
        name = f"{r.model} model, {r.control_hz:.0f} Hz"
        style = {("base", 1000): "-", ("suspension", 1000): "--", ("base", 100): "-", ("suspension", 100): "--"}[
            (r.model, int(r.control_hz))
        ]
        fast = r.control_hz == 1000
        # 100 Hz runs in the background: their zero-order-hold chatter would hide the rest.
        look = {"lw": 1.6 if fast else 0.7, "alpha": 1.0 if fast else 0.45, "zorder": 3 if fast else 1, "label": name}
        t = r.time
        series = [r.states[:, 0], np.degrees(r.states[:, 1]), r.states[:, 2]]
        for ax, y in zip(axes[:3], series, strict=True):
            ax.plot(t, y, style, **look)
        for ax, y in zip(axes[3:], r.torques.T, strict=True):
            ax.step(t[:-1], y, style, where="post", **look)
    for ax, label, target in zip(axes, labels, targets, strict=True):
        ax.axhline(target, color="grey", ls=":", lw=1, label="equilibrium")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=3)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(f"case ({case}): sliding-mode control from the paper's start")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def table_ii() -> tuple[list[str], list[list[str]]]:
    """The paper's Table II beside our equilibria (paper preset), with their eigenvalues."""
    header = [
        "case",
        "R (m)",
        "V (m/s)",
        "beta (deg)",
        "delta paper / ours (deg)",
        "T_F paper / ours (N m)",
        "T_R paper / ours (N m)",
        "unstable eigenvalues, torque model (1/s)",
        "slip-input model (1/s)",
        "closed loop A - BK, default LQR (1/s)",
    ]
    rows = []
    for name, spec in PAPER_CASES.items():
        eq = spec.equilibrium()
        delta, tf, tr = spec.table_ii
        unstable = sorted(e.real for e in eq.eigenvalues if e.real > 0)
        slip = [e for e in eq.slip_model_eigenvalues if e.real > 0 and e.imag > 0]
        closed_loop = SlidingModeController(eq).closed_loop_eigenvalues
        rows.append(
            [
                f"({name})",
                f"{spec.radius:g}",
                f"{spec.speed:g}",
                f"{spec.sideslip_deg:g}",
                f"{delta} / {math.degrees(eq.steering):.3f}",
                f"{tf:.0f} / {eq.torque_front:.1f}",
                f"{tr:.0f} / {eq.torque_rear:.1f}",
                ", ".join(f"{v:.2f}" for v in unstable),
                ", ".join(f"{e.real:.2f} ± {e.imag:.2f}i" for e in slip),
                ", ".join(
                    f"{e.real:.1f}" if e.imag == 0 else f"{e.real:.1f} ± {abs(e.imag):.1f}i" for e in closed_loop
                ),
            ]
        )
    return header, rows


PAGE = """# The paper's experiment

Generated by `python -m training.reproduce_paper` (`make paper`, about 2 s): Sections VI-VII of
the paper rerun on our implementation (docs/model.md), paper preset (g = 10 m/s²).

## Table II

The steady states of the paper's cases (docs/model.md §6, §11), the paper's values beside ours:

{table_ii}

Both are open-loop unstable: at constant equilibrium torques the torque-driven model has two
real positive eigenvalues, the slip-input model a complex pair with positive real part. The
last column is the closed loop A - BK of the slip-input LQR with the default weights
(docs/model.md §8).

## Sliding-mode control from the paper's starts

Settling time: the first time after which |dV| <= 0.25 m/s, |dbeta| <= 2 deg and
|dr| <= 0.1 rad/s hold to the end; errors are the maximum over the last of {seconds:g} s.

{closed}

## Equilibrium torques without feedback

{opened}

![trajectories](fig_trajectories.png)
![case (a)](fig_states_a.png)
![case (b)](fig_states_b.png)
"""


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("docs/paper"), help="output folder (default: docs/paper)")
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time per run (default: 5)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    closed = [
        simulate(c, m, hz, True, args.seconds) for c in "ab" for hz in (1000.0, 100.0) for m in ("base", "suspension")
    ]
    opened = [simulate(c, m, 100.0, False, args.seconds) for c in "ab" for m in ("base", "suspension")]

    header, rows = closed_loop_table(closed)
    write_table(args.out / "table_closed_loop", header, rows)
    header_ol, rows_ol = open_loop_table(opened)
    write_table(args.out / "table_open_loop", header_ol, rows_ol)
    plot_trajectories(closed, opened, args.out / "fig_trajectories.png")
    for case in "ab":
        plot_states(closed, case, args.out / f"fig_states_{case}.png")

    page = PAGE.format(
        table_ii=markdown(*table_ii()),
        seconds=args.seconds,
        closed=markdown(header, rows),
        opened=markdown(header_ol, rows_ol),
    )
    (args.out / "README.md").write_text(page)
    print(page)
    print(f"figures and tables written to {args.out}/")


if __name__ == "__main__":
    main()
