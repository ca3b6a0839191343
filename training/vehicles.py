"""The 1/10-scale car (``VehicleParams.tenth_scale``): its parameters, its steady states beside
the paper's, the controllers in closed loop on it, and its PPO policy against them.

    python -m training.vehicles            # -> docs/vehicles.md, results/vehicles/metrics.csv (about five minutes)
    python -m training.vehicles --episodes 10 --out /tmp/vehicles
    python -m training.vehicles --keep runs/tenth_scale-K ...   # keep runs of --config tenth_scale
    python -m training.vehicles --ship                         # ship the kept run of median validation

The task is ``DriftCorneringTenthScale-v0``'s (``drift_env.scaling``: the paper's cases and the
random family carried to the car's size). Closed-loop suites, 100 episodes each from the held-out
seed 1,000,000 (the exact-start ones a single episode), for each plant (base, suspension,
four-wheel) and for two control rates: the env's 100 Hz and 1 kHz. The paper's controller keeps
its settings (LQR weights, lambda = 1000 1/s) and the scaled torque limit; the torque LQR runs at
the env's rate; the paper's design with its weights carried to the car at 1 kHz and more
torque. The paper's car on the four-wheel plant. Then the torque LQR by the front slip at the
target, both controllers by the rear spin on the four-wheel family, the scheduled course
controller on ``DriftCourseTenthScale-v0``'s random courses at both rates and its
figure-eights, and the kept PPO runs (``results/vehicles/ppo/``) against the torque LQR.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drift_env import SlidingModeController, VehicleParams, drifting_equilibrium, steady_states
from drift_env.baselines import POLICY_FILE, SlidingModePolicy, TorqueLqrPolicy, policy_of_run, sliding_stiffness
from drift_env.envs.config import DEFAULT_TRANSITION_RAMP, FOUR_WHEEL_REAR_SPIN, DriftConfig, params_of
from drift_env.registration import TENTH_SCALE, TENTH_SCALE_COURSE
from drift_env.scaling import TENTH_SCALE_FRONT_SLIP, Similarity, scaled_case
from drift_env.scenarios import PAPER_CASES
from training import course_rollout
from training.pages import IN_SOURCE_TREE, ROOT
from training.records import median_trial, ship_policy, write_episodes
from training.rollout import EVAL_SEED, VALIDATION_SEED, episode_metrics, metrics, run_batch
from training.stats import percentile_interval, runs_estimate, stratified_resamples

PAGE = ROOT / "docs" / "vehicles.md"
OUT = ROOT / "results" / "vehicles"
SOURCE = (
    'Y. Zhou, Y. Lu, B. Yang, J. Li and Y. Mo, "Learning to Drift with Individual Wheel Drive: Maneuvering '
    'Autonomous Vehicle at the Handling Limits", arXiv:2507.23339 (2025), and its open-source simulator '
    "(github.com/zhou-yh19/xcar-rlgpu, `xcar-simulation/presets.yaml`, preset `xcar`, commit 7df1b4e)"
)
# Fields the source does not give (docs/model.md section 16 says how each was chosen).
NOT_IN_SOURCE = ("spring_front", "spring_rear", "damper_front", "damper_rear", "pitch_inertia", "roll_stiffness_front")
MODELS = ("base", "suspension", "four_wheel")
CONTROL_RATES = (100.0, 1000.0)
START_KEYS = ("speed", "sideslip", "yaw_rate")


def suites() -> list[tuple[str, dict[str, Any], int | None]]:
    """(name, env keywords on top of TENTH_SCALE, episodes or None for --episodes)."""
    out: list[tuple[str, dict[str, Any], int | None]] = []
    for name, case in PAPER_CASES.items():
        fixed = {
            "random_family": None,
            "scenario": scaled_case(name, "tenth_scale"),
            "start_factors": dict(zip(START_KEYS, case.start_factors, strict=True)),
        }
        out.append((f"{name}_paper_start", {**fixed, "start_noise": 0}, 1))
        out.append((name, fixed, None))
    out.append(("random", {}, None))
    return out


CONTROLLERS: dict[str, type[SlidingModePolicy] | type[TorqueLqrPolicy]] = {
    "sliding_mode": SlidingModePolicy,
    "torque_lqr": TorqueLqrPolicy,
}


def closed_loop_row(
    kwargs: dict[str, Any], episodes: int, controller: str = "sliding_mode", policy: Any = None, **labels: Any
) -> dict[str, Any]:
    """``controller``'s ``for_env`` (or ``policy``, labelled ``controller``) on ``episodes``
    episodes of the env of ``kwargs`` from ``EVAL_SEED``: success and survival with intervals
    over the starts, the RMS errors."""
    if policy is None:
        policy = CONTROLLERS[controller].for_env(DriftConfig(**kwargs))
    ep = run_batch(policy, kwargs, episodes, EVAL_SEED)
    per_episode, summary = episode_metrics(ep), metrics(ep)
    row: dict[str, Any] = {"controller": controller, **labels, "episodes": episodes}
    for k, metric in enumerate(("success", "survived")):
        values = per_episode[metric].astype(float)[:, None]
        low, high = percentile_interval(stratified_resamples(values, seed=k).mean(axis=(1, 2)))
        row[metric] = (float(values.mean()), low, high)
    for metric in ("rms_dV", "rms_dbeta_deg", "rms_dr", "mean_abs_torque"):
        row[metric] = summary[metric]
    return row


def run(episodes: int) -> list[dict[str, Any]]:
    """The 1/10-scale car's suites on every plant, each with its own targets: the paper's
    controller at both rates, the torque LQR at the env's."""
    rows = []
    for controller, hz in (("sliding_mode", 100.0), ("sliding_mode", 1000.0), ("torque_lqr", 100.0)):
        for model in MODELS:
            for name, change, fixed_episodes in suites():
                kwargs = {**TENTH_SCALE, **change, "model": model, "control_hz": hz}
                n = fixed_episodes or episodes
                rows.append(closed_loop_row(kwargs, n, controller, control_hz=hz, model=model, suite=name))
    return rows


# The scaled torque limit times these, for the paper's design with its weights carried to the car.
TORQUE_HEADROOM = (1.0, 3.0, 10.0)


def run_torque_headroom(episodes: int) -> list[dict[str, Any]]:
    """What the paper's design needs on the small car: its LQR weights carried by similarity
    (the paper's weights on V and r over the speed and yaw-rate factors squared, the rest
    kept), at 1 kHz, with the env's and the controller's torque limit the scaled one times each
    of ``TORQUE_HEADROOM``; single-track plant, the suites with a start distribution."""
    car, k = VehicleParams.tenth_scale(), Similarity.of(VehicleParams.tenth_scale())
    q_speed, q_sideslip, q_yaw_rate = SlidingModeController(drifting_equilibrium(*PAPER_CASES["a"].triple)).q
    q = (q_speed / k.speed**2, q_sideslip, q_yaw_rate / k.yaw_rate**2)
    rows = []
    for factor in TORQUE_HEADROOM:
        limit = TENTH_SCALE["torque_limit"] * factor
        policy = SlidingModePolicy(car, limit, q=q)
        for name, change, fixed_episodes in suites():
            if fixed_episodes is None:
                kwargs = {**TENTH_SCALE, **change, "control_hz": 1000.0, "torque_limit": limit}
                label = f"base, torque limit x{factor:g}"
                rows.append(
                    closed_loop_row(
                        kwargs,
                        episodes,
                        "sliding_mode, similar weights",
                        policy,
                        control_hz=1000.0,
                        model=label,
                        suite=name,
                    )
                )
    return rows


FOUR_WHEEL_SUITES = ("a", "b", "random")
# Bins of the front tire's combined slip at the target (docs/model.md section 16) and of the
# rear wheels' spin (section 15).
FRONT_SLIP_BINS = (0.0, 0.15, 0.3, 0.45, 0.6, math.inf)
REAR_SPIN_BINS = (1.0, 3.0, 6.0, 10.0, 20.0, math.inf)
BIN_EPISODES = 300


def success_by_bin(
    kwargs: dict[str, Any], controllers: tuple[str, ...], quantity: str, bins: tuple[float, ...]
) -> list[dict[str, Any]]:
    """Why a family is bounded: each of ``controllers`` on ``BIN_EPISODES`` starts of the env of
    ``kwargs`` (a family without the bound, 100 Hz, from ``EVAL_SEED``), its success by
    ``quantity`` (an ``Equilibrium`` property) of each episode's target equilibrium."""
    config = DriftConfig(**kwargs)
    episodes = {
        name: run_batch(CONTROLLERS[name].for_env(config), kwargs, BIN_EPISODES, EVAL_SEED) for name in controllers
    }
    targets = next(iter(episodes.values())).targets[0, :, :3]
    values = np.array(
        [
            getattr(drifting_equilibrium(v / r, v, beta, config.vehicle, model=config.targets_on), quantity)
            for v, beta, r in targets
        ]
    )
    rows = []
    for low, high in itertools.pairwise(bins):
        inside = (values >= low) & (values < high)
        row: dict[str, Any] = {"low": low, "high": high, "targets": int(inside.sum())}
        for name, ep in episodes.items():
            success = ep.success[inside].astype(float)[:, None]
            row[name] = (success.mean(), *percentile_interval(stratified_resamples(success, seed=0).mean(axis=(1, 2))))
        rows.append(row)
    return rows


def run_front_slip() -> list[dict[str, Any]]:
    """The torque LQR on the small car's family without its front-slip bound."""
    kwargs = {**TENTH_SCALE, "random_family": {**TENTH_SCALE["random_family"], "max_front_slip": None}}
    return success_by_bin(kwargs, ("torque_lqr",), "front_slip", FRONT_SLIP_BINS)


def run_rear_spin() -> list[dict[str, Any]]:
    """Both controllers on the paper car's four-wheel family without its rear-spin bound."""
    kwargs = {"model": "four_wheel", "random_family": {"max_rear_spin": None}}
    return success_by_bin(kwargs, ("sliding_mode", "torque_lqr"), "rear_spin", REAR_SPIN_BINS)


def bin_table(rows: list[dict[str, Any]], quantity: str) -> str:
    names = [name for name in CONTROLLERS if name in rows[0]]
    lines = [
        f"| {quantity} at the target | targets | share | "
        + " | ".join(f"{n.replace('_', ' ')} success" for n in names)
        + " |",
        "|---" * (3 + len(names)) + "|",
    ]
    total = sum(r["targets"] for r in rows)
    for r in rows:
        span = f"{r['low']:g} or more" if math.isinf(r["high"]) else f"{r['low']:g} to {r['high']:g}"
        cells = " | ".join(_cell(r[n]) if r["targets"] else "–" for n in names)
        lines.append(f"| {span} | {r['targets']} | {r['targets'] / total:.0%} | {cells} |")
    return "\n".join(lines)


def run_four_wheel(episodes: int) -> list[dict[str, Any]]:
    """The paper's car on the four-wheel plant: the controller of its own targets, and the single
    track's targets and controller on it (``target_model="base"``, the model-mismatch suites)."""
    rows = []
    for controller, targets in (("sliding_mode", "four_wheel"), ("torque_lqr", "four_wheel"), ("sliding_mode", "base")):
        for name in FOUR_WHEEL_SUITES:
            kwargs = {"model": "four_wheel", "target_model": targets, "scenario": name}
            label = f"four_wheel ({targets} targets)"
            rows.append(closed_loop_row(kwargs, episodes, controller, control_hz=100.0, model=label, suite=name))
    return rows


def run_courses(episodes: int) -> list[dict[str, Any]]:
    """The scheduled course controller on ``DriftCourseTenthScale-v0``'s random courses at each
    control rate and on its two figure-eights at 100 Hz: training.courses' metrics and table rows."""
    named = [(f"{name}, 100 Hz", course_rollout.tenth_scale_course(name)) for name in ("figure8", "figure8_57")]
    random = [(f"random, {hz:.0f} Hz", {**TENTH_SCALE_COURSE, "control_hz": hz}) for hz in CONTROL_RATES]
    rows = []
    for name, kwargs in random + named:
        run = course_rollout.run_suite("course_controller", kwargs, episodes)
        rows.append({"suite": name, "policy": "course_controller", **course_rollout.summary([run])})
    return rows


KEPT = OUT / "ppo"
"""The kept runs of the 1/10-scale car's PPO config: per run its best model (``policy.npz``),
``run.json`` (config, seed, run folder) and its validation episodes (``validation.csv``)."""
PPO_CONFIG = "tenth_scale"
PPO_SUITES = ("a", "b", "random")


def _suite_kwargs(name: str) -> dict[str, Any]:
    """The keywords of PPO_SUITES' suite ``name`` on the single-track plant at 100 Hz."""
    return {**TENTH_SCALE, **{suite: change for suite, change, _ in suites()}[name]}


def keep_run(run_dir: Path, episodes: int) -> Path:
    """Keeps a training run of ``PPO_CONFIG``: its best model and its validation episodes
    (the random suite from ``VALIDATION_SEED``, never the page's starts)."""
    config = json.loads((run_dir / "config.json").read_text())
    if config["name"] != PPO_CONFIG:
        raise SystemExit(f"{run_dir} is a run of {config['name']!r}, not of {PPO_CONFIG!r}")
    folder = KEPT / f"{PPO_CONFIG}-{config['seed']}"
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(run_dir / POLICY_FILE, folder / POLICY_FILE)
    run = {"config": PPO_CONFIG, "seed": config["seed"], "run_dir": str(run_dir)}
    (folder / "run.json").write_text(json.dumps(run, indent=1) + "\n")
    ep = run_batch(policy_of_run(folder), _suite_kwargs("random"), episodes, VALIDATION_SEED)
    write_episodes(folder / "validation.csv", {("random", f"ppo_{PPO_CONFIG}"): episode_metrics(ep)})
    return folder


def kept_runs() -> list[Path]:
    return sorted(KEPT.glob(f"{PPO_CONFIG}-*"), key=lambda f: json.loads((f / "run.json").read_text())["seed"])


def run_ppo(episodes: int) -> list[dict[str, Any]]:
    """The kept PPO runs against the torque LQR on PPO_SUITES, the same starts for both: per
    suite the controller's row (intervals over the starts) and the PPO config's (the IQM over
    its runs of each run's mean, intervals over the runs)."""
    rows = []
    folders = kept_runs()
    for name in PPO_SUITES:
        kwargs = _suite_kwargs(name)
        rows.append(
            {
                "policy": "torque_lqr",
                "suite": name,
                "runs": 1,
                **_scores([TorqueLqrPolicy.for_env(DriftConfig(**kwargs))], kwargs, episodes),
            }
        )
        if folders:
            policies = [policy_of_run(f) for f in folders]
            rows.append(
                {
                    "policy": f"ppo {PPO_CONFIG}",
                    "suite": name,
                    "runs": len(folders),
                    **_scores(policies, kwargs, episodes),
                }
            )
    return rows


PPO_METRICS = ("success", "rms_dV", "rms_dbeta_deg", "rms_dr")


def _scores(policies: list[Any], kwargs: dict[str, Any], episodes: int) -> dict[str, tuple[float, float, float]]:
    """Each metric as (estimate, low, high): over the starts for one policy, else the IQM over the
    policies' means with the interval over the policies. RMS over the surviving episodes."""
    per_policy = [episode_metrics(run_batch(p, kwargs, episodes, EVAL_SEED)) for p in policies]
    return {
        metric: runs_estimate([m[metric].astype(float) for m in per_policy], seed=index)
        for index, metric in enumerate(PPO_METRICS)
    }


def ppo_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| suite | policy | runs | success | RMS dV (m/s) | RMS dbeta (deg) | RMS dr (rad/s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = [_cell(r["success"])]
        for metric, digits in (("rms_dV", 4), ("rms_dbeta_deg", 3), ("rms_dr", 4)):
            estimate, low, high = r[metric]
            cells.append(f"{estimate:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]")
        lines.append(f"| {r['suite']} | {r['policy']} | {r['runs']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def parameter_table() -> str:
    tenth, paper = VehicleParams.tenth_scale().to_dict(), VehicleParams.paper().to_dict()
    lines = ["| field | 1/10-scale car | paper's car |", "|---|---|---|"]
    for name in VehicleParams.tenth_scale().field_names:
        mark = " (ours)" if name in NOT_IN_SOURCE else ""
        lines.append(f"| `{name}` | {tenth[name]:g}{mark} | {paper[name]:g} |")
    return "\n".join(lines)


def keyword_table() -> str:
    lines = ["| keyword | value |", "|---|---|"]
    for key, value in TENTH_SCALE.items():
        if isinstance(value, dict):
            shown = ", ".join(f"{k}: {_number(v)}" for k, v in value.items())
        else:
            shown = _number(value)
        lines.append(f"| `{key}` | {shown} |")
    return "\n".join(lines)


def _number(value: Any) -> str:
    if isinstance(value, tuple):
        return "(" + ", ".join(f"{v:.4g}" for v in value) + ")"
    return f"{value:.4g}" if isinstance(value, float) else repr(value)


def steady_state_table() -> str:
    """Every equilibrium of the scaled cases, and the paper's cases with torques divided by the
    torque factor, so that the two read on one scale."""
    k = Similarity.of(VehicleParams.tenth_scale())
    head = (
        "| car | case | R (m) | V (m/s) | beta (deg) | delta (deg) | T_F (N m) | T_R (N m) | T_R / torque factor "
        "| s_Fx | s_Rx | max Re(eig) (1/s) | drifting |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for car, params in (("1/10 scale", VehicleParams.tenth_scale()), ("paper", VehicleParams.paper())):
        for name, case in PAPER_CASES.items():
            triple = scaled_case(name, "tenth_scale") if car == "1/10 scale" else case.triple
            drifting = drifting_equilibrium(*triple, params)
            factor = k.torque if car == "1/10 scale" else 1.0
            for eq in steady_states(*triple, params):
                lines.append(
                    f"| {car} | ({name}) | {triple[0]:.3f} | {triple[1]:.3f} | {math.degrees(triple[2]):.1f} "
                    f"| {math.degrees(eq.steering):.2f} | {eq.torque_front:.4g} | {eq.torque_rear:.4g} "
                    f"| {eq.torque_rear / factor:.0f} | {eq.slip_front:.3f} | {eq.slip_rear:.3f} "
                    f"| {np.max(eq.eigenvalues.real):.2f} | {'yes' if eq.steering == drifting.steering else ''} |"
                )
    return "\n".join(lines)


def four_wheel_table() -> str:
    """The drifting equilibria of the paper's cases on the single track and on the four-wheel
    model, for both cars; every four-wheel steady state of the triple counted."""
    head = (
        "| car | case | model | steady states | delta (deg) | T_F (N m) | T_R (N m) | s_Fx | s_Rx "
        "| f_Fz (N) | f_Rz (N) | max Re(eig) (1/s) |\n|---|---|---|---|---|---|---|---|---|---|---|---|"
    )
    lines = [head]
    for car, params in (("paper", VehicleParams.paper()), ("1/10 scale", VehicleParams.tenth_scale())):
        for name in PAPER_CASES:
            triple = scaled_case(name, params)
            for model in ("base", "four_wheel"):
                eq = drifting_equilibrium(*triple, params, model=model)
                count = len(steady_states(*triple, params, model=model))
                lines.append(
                    f"| {car} | ({name}) | {model} | {count} | {math.degrees(eq.steering):.2f} | {eq.torque_front:.4g} "
                    f"| {eq.torque_rear:.4g} | {eq.slip_front:.3f} | {eq.slip_rear:.3f} | {eq.load_front:.4g} "
                    f"| {eq.load_rear:.4g} | {np.max(eq.eigenvalues.real):.2f} |"
                )
    return "\n".join(lines)


def _cell(value: tuple[float, float, float]) -> str:
    estimate, low, high = value
    return f"{estimate:.0%} [{100 * low:.0f}, {100 * high:.0f}]"


def _shown(value: float, digits: int) -> str:
    return "–" if not math.isfinite(value) else f"{value:.{digits}f}"


def closed_loop_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| controller | control | plant | suite | episodes | success | survival | RMS dV (m/s) | RMS dbeta (deg) "
        "| RMS dr (rad/s) | mean abs T (N m) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['controller']} | {r['control_hz']:.0f} Hz | {r['model']} | {r['suite']} | {r['episodes']} "
            f"| {_cell(r['success'])} "
            f"| {_cell(r['survived'])} | {_shown(r['rms_dV'], 3)} | {_shown(r['rms_dbeta_deg'], 2)} "
            f"| {_shown(r['rms_dr'], 3)} | {r['mean_abs_torque']:.3f} |"
        )
    return "\n".join(lines)


def write_csv(rows: list[dict[str, Any]], path: Path) -> None:
    keys = [
        "controller",
        "control_hz",
        "model",
        "suite",
        "episodes",
        "success",
        "success_low",
        "success_high",
        "survived",
    ]
    keys += ["survived_low", "survived_high", "rms_dV", "rms_dbeta_deg", "rms_dr", "mean_abs_torque"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        for r in rows:
            flat = {k: v for k, v in r.items() if not isinstance(v, tuple)}
            for metric in ("success", "survived"):
                flat[metric], flat[f"{metric}_low"], flat[f"{metric}_high"] = r[metric]
            w.writerow({k: round(v, 4) if isinstance(v, float) and math.isfinite(v) else v for k, v in flat.items()})


def _success(rows: list[dict[str, Any]], model: str, controller: str = "sliding_mode", hz: float = 100.0) -> str:
    """'a% of (a), b% of (b) and c% of random' for the rows of ``controller`` at ``hz`` on ``model``."""
    shares = {
        r["suite"]: f"{r['success'][0]:.0%}"
        for r in rows
        if (r["model"], r["controller"], r["control_hz"]) == (model, controller, hz)
    }
    return f"{shares['a']} of (a), {shares['b']} of (b) and {shares['random']} of the random family"


def _tire_share(slip: float) -> float:
    """The 1/10-scale car's tire force at combined slip ``slip`` over its peak (docs/model.md
    section 3: D sin(C atan(B s - E (B s - atan(B s)))), whose peak is D when C > 1)."""
    p = VehicleParams.tenth_scale()
    bs = p.tire_b * slip
    return math.sin(p.tire_c * math.atan(bs - p.tire_e * (bs - math.atan(bs))))


def _completed(course_rows: list[dict[str, Any]], course: str, hz: float) -> str:
    row = next(r for r in course_rows if r["suite"] == f"{course}, {hz:.0f} Hz")
    return f"{row['completed'][0]:.0%}"


def _steering(case: str, params: str, model: str) -> float:
    return drifting_equilibrium(*scaled_case(case, params), params_of(params), model=model).steering


def _wheel_ratio(params: VehicleParams) -> float:
    """An axle's wheel inertia over m r²: how heavy the wheels are for the car."""
    return params.wheel_inertia_rear / (params.mass * params.wheel_radius_rear**2)


def _spin_up(params: VehicleParams, torque_limit: float) -> float:
    """ms for the full torque to change the rear wheel's speed by its rolling speed at the paper
    case (a)'s speed at the car's scale, tire forces aside."""
    speed = scaled_case("a", params)[1]
    return 1000 * params.wheel_inertia_rear * speed / params.wheel_radius_rear / torque_limit


Rows = list[dict[str, Any]]


@dataclass(frozen=True)
class Results:
    """What the page shows: the rows of each run_* above."""

    closed_loop: Rows
    headroom: Rows
    four_wheel: Rows
    courses: Rows
    front_slip: Rows
    rear_spin: Rows
    ppo: Rows


def page(r: Results, episodes: int) -> str:
    k = Similarity.of(VehicleParams.tenth_scale())
    lam = SlidingModePolicy().lam
    tenth = sliding_stiffness(VehicleParams.tenth_scale(), TENTH_SCALE["torque_limit"], lam)
    paper = sliding_stiffness(VehicleParams.paper(), DriftConfig.torque_limit, lam)
    return f"""# Vehicles: the 1/10-scale drift car

Generated by `python -m training.vehicles`; the model and the scaling rules are in
[docs/model.md §16](model.md#16-the-110-scale-car).

## Parameters

Source: {SOURCE}. The car is a physical 1/10-scale platform of that work; "(ours)" marks the
fields the source does not give.

{parameter_table()}

## The task at its scale

`DriftCorneringTenthScale-v0` (`drift_env.registration.TENTH_SCALE`, built by
`drift_env.scaling.scaled_keywords`) changes these keywords of `DriftCornering-v0`; the factors
from the paper's car are {k.length:.4f} (length), {k.speed:.4f} (speed), {k.yaw_rate:.4f} (yaw
rate) and {k.torque:.3e} (torque).

{keyword_table()}

Its random families (targets and courses) keep only targets whose equilibrium has the front
tire's combined slip at most {TENTH_SCALE_FRONT_SLIP:g} (`max_front_slip`, docs/model.md §16), where its flat
tire gives {_tire_share(TENTH_SCALE_FRONT_SLIP):.1%} of its peak force and little more beyond: the paper's family
carried to this car puts many of its targets there, and the controllers below hold few of them. The torque LQR
(below) on {BIN_EPISODES} starts of the family without the bound, from seed {EVAL_SEED:,}, by the front
slip at the episode's target:

{bin_table(r.front_slip, "front slip")}

## Steady states

Every equilibrium of the paper's cases (a) and (b) at the small car's scale, beside the paper's
own (g = 10 m/s², Table II). "drifting" marks the one the env targets (`drifting_equilibrium`).
T_R divided by the torque factor puts both cars' rear torques on one scale.

{steady_state_table()}

## The four-wheel model's own steady states

The four-wheel plant (docs/model.md §15: a tire at each corner, lateral and longitudinal load
transfer, locked axles) has steady states of its own: at r = V/R, the steering and wheel speeds
where its chassis rates vanish, each carried by continuation from one of the single track's
(`steady_states(..., model="four_wheel")`). Its drifting equilibrium (`drifting_equilibrium(...,
model="four_wheel")`, the same rule as the single track's) beside the single track's, for the
paper's cases on both cars; slips are the axles' at their centre, loads the axles' sums.

{four_wheel_table()}

The axle loads agree: at a steady state the longitudinal transfer depends on the net force alone.
The steering and torques do not: the lateral transfer and the left-right slip difference move
them, by {math.degrees(abs(_steering("a", "paper", "four_wheel") - _steering("a", "paper", "base"))):.1f} deg of steering on the paper car's (a).

On the paper's car, the paper's controller designed on the four-wheel model's own equilibrium
and slip-input Jacobians (`SlidingModePolicy.for_env(gym.make("DriftCornering-v0",
model="four_wheel", ...))`, the env's default targets there) against the single track's targets
and controller on the same plant (`target_model="base"`, the model-mismatch suites of
docs/sweep.md), {episodes} episodes per suite from seed {EVAL_SEED:,}:

{closed_loop_table(r.four_wheel)}

The random family on the four-wheel model's own targets keeps only those whose rear wheels spin
at most {FOUR_WHEEL_REAR_SPIN:g} times their free-rolling speed (`max_rear_spin`, docs/model.md §15). Both
controllers on {BIN_EPISODES} starts of the family without the bound (seed {EVAL_SEED:,}), by the rear wheels'
spin at the episode's target (`Equilibrium.rear_spin`):

{bin_table(r.rear_spin, "rear spin")}

## The paper's controller on the 1/10-scale car

The sliding-mode controller of docs/model.md §9 with the paper's settings
(`SlidingModePolicy.for_env`: on each plant its own targets) at 100 Hz and 1 kHz, and the torque
LQR at the control rate (`TorqueLqrPolicy.for_env`, `drift_core::control::torque_lqr`: full-state
feedback of the torque-driven model's exact linearisation, discretised for the held torque, the
torque limit in its weights) at 100 Hz, on the scaled task:
{episodes} episodes per suite with a start distribution (the exact-start suites one), starts
from seed {EVAL_SEED:,}. Success and survival as in docs/model.md §11 with the scaled band,
each with a bootstrap interval over the starts; RMS errors over the last second of surviving
episodes.

{closed_loop_table(r.closed_loop)}

What the paper's design would need here: its LQR weights carried to the car by similarity (the
weights on V and r divided by the squares of the speed and yaw-rate factors, the rest kept), at
1 kHz, with the torque limit (the env's and the controller's) the scaled one times
{", ".join(f"{f:g}" for f in TORQUE_HEADROOM)}:

{closed_loop_table(r.headroom)}

Courses: the scheduled course controller (`CourseController`, its lateral gain scaled to the
car) on {episodes} random courses of `DriftCourseTenthScale-v0` (one direction per course) and
{episodes} starts of each of its figure-eights (`course="figure8"`, the paper car's at the
car's size, and `course="figure8_57"`, XCAR's), with training.courses' metrics and intervals
over the courses. Their transition ramps last the paper car's 2 s carried to this car's time
scale ({DEFAULT_TRANSITION_RAMP / k.yaw_rate:.2f} s, so an S-bend is as long in car lengths as on the paper's car):

{course_rollout.table(r.courses)}

## PPO on the 1/10-scale car

`load_ppo("{PPO_CONFIG}")`: PPO correcting the torque LQR by at most 0.1 of the torque limit
(`python -m training.train --config {PPO_CONFIG}`, training/configs.py). {_runs_sentence()}
Against the torque LQR on the same {episodes} starts per suite (seed {EVAL_SEED:,}), single-track plant at 100 Hz;
a config's row is the interquartile mean over its runs (the mean below four runs) with the
bootstrap interval over the runs, the controller's the mean with the interval over the starts;
RMS over the last second of the surviving episodes:

{ppo_table(r.ppo)}

## What the tables say

- On the paper's car the four-wheel plant is drivable once the task is posed on its own
  equilibria: the paper's controller designed on them succeeds on
  {_success(r.four_wheel, "four_wheel (four_wheel targets)")}, the torque LQR on
  {_success(r.four_wheel, "four_wheel (four_wheel targets)", "torque_lqr")} (its weights were chosen
  on the 1/10-scale car; from (a)'s start, at twice the target's sideslip, its linear feedback
  on this car's torques does not keep the drift), where the single track's
  targets and controller on the same plant succeed on {_success(r.four_wheel, "four_wheel (base targets)")}.
  On the random family that is with the rear-spin bound: beyond it both controllers miss most
  targets (the table by rear spin), slow ones (V below about 7.5 m/s) whose rear wheels turn
  ten to thousands of times their free-rolling speed, which the closed loop circles without
  settling.
- On the 1/10-scale car the torque LQR at the env's 100 Hz (`TorqueLqrPolicy.for_env`) succeeds on
  {_success(r.closed_loop, "base", "torque_lqr")} on the single-track plant and on
  {_success(r.closed_loop, "four_wheel", "torque_lqr")} on the four-wheel plant, where the paper's controller
  succeeds on {_success(r.closed_loop, "base")} and {_success(r.closed_loop, "four_wheel")}. It keeps the wheels'
  dynamics in its model, so it does not need wheels that follow a fast wheel-speed loop. On the
  four-wheel plant its misses are the family's largest sideslips, where the four-wheel
  equilibrium needs a countersteer near the 45 deg the targets allow.
- At the env's 100 Hz the controller does not carry over to the small car: it chatters
  between the torque limits (mean abs T near the limit of {TENTH_SCALE["torque_limit"]:.3f} N m)
  and keeps case (a) alive but off the speed band. Its sliding gain (lambda = {lam:g} 1/s) is ten
  times the control rate, and I_wR lambda / torque_limit, the share of the torque range it
  spends per rad/s of wheel-speed error, is {tenth:.2f} s/rad here against {paper:.2f} on the
  paper's car: each held torque overshoots the wheel speed it aims at.
- At 1 kHz the same controller succeeds on {_success(r.closed_loop, "base", hz=1000.0)} on the
  single-track plant, with a mean torque near the equilibrium's: at 100 Hz the loss is mostly
  the hold, not the model. On the paper's car it succeeds on every start of the random family
  (docs/results.md).
- The small car's wheels are heavy for its size: I_w / (m r²) is {_wheel_ratio(VehicleParams.tenth_scale()):.3f} per axle
  against {_wheel_ratio(VehicleParams.paper()):.4f} on the paper's car, and at the scaled torque limit a wheel
  takes about {_spin_up(VehicleParams.tenth_scale(), TENTH_SCALE["torque_limit"]):.0f} ms to change its speed by its rolling speed, against
  {_spin_up(VehicleParams.paper(), DriftConfig.torque_limit):.0f} ms on the paper's car: the slip-input LQR, which takes the slips as set at once, does not
  hold here. With its weights carried to the car and the wheel loop at 1 kHz it succeeds on
  {_success(r.headroom, "base, torque limit x1", "sliding_mode, similar weights", 1000.0)} at the car's torque limit,
  {_success(r.headroom, f"base, torque limit x{TORQUE_HEADROOM[1]:g}", "sliding_mode, similar weights", 1000.0)} at {TORQUE_HEADROOM[1]:g} times it and
  {_success(r.headroom, f"base, torque limit x{TORQUE_HEADROOM[2]:g}", "sliding_mode, similar weights", 1000.0)} at {TORQUE_HEADROOM[2]:g} times it: the design asks the
  wheels for more torque than this car has. So
  `SlidingModePolicy.for_env` keeps the paper's law, and this car's controller is the torque
  LQR (`torque_controller(env)` picks it).
- On courses the scheduled controller, with the paper's sliding-mode torques, completes
  {_completed(r.courses, "random", 100.0)} of the random courses at 100 Hz and {_completed(r.courses, "random", 1000.0)} at 1 kHz and
  {_completed(r.courses, "figure8", 100.0)} of the figure-eights: along a course the wheels follow a slowly changing target
  from a drift already under way, and the legs keep the front tire within its bound. It does not
  hold the drift in the band for most of the course, and XCAR's figure-eight at 57 deg it
  completes {_completed(r.courses, "figure8_57", 100.0)}: the torque LQR alone, scheduled the same way, loses the
  drift in the reversal (tried; a course law for this car is open).
{_ppo_sentence(r.ppo)}
"""


def _runs_sentence() -> str:
    folders = kept_runs()
    if not folders:
        return "No run is kept yet."
    seeds = [json.loads((f / "run.json").read_text())["seed"] for f in folders]
    chosen = json.loads((median_trial(folders) / "run.json").read_text())["seed"]
    return (
        f"{len(folders)} runs (seeds {', '.join(map(str, seeds))}) are kept in `results/vehicles/ppo/` "
        f"(`python -m training.vehicles --keep RUN_DIR`); the shipped one is seed {chosen}, the median "
        f"validation return (random targets from seed {VALIDATION_SEED:,}; `--ship`)."
    )


def _ppo_sentence(ppo_rows: list[dict[str, Any]]) -> str:
    ppo = {r["suite"]: r for r in ppo_rows if r["policy"].startswith("ppo")}
    if not ppo:
        return "- No PPO run is kept for this car."
    lqr = {r["suite"]: r for r in ppo_rows if r["policy"] == "torque_lqr"}
    shares = ", ".join(
        f"{ppo[s]['success'][0]:.0%} of ({s})" if s != "random" else f"{ppo[s]['success'][0]:.0%} of the random family"
        for s in PPO_SUITES
    )
    base = ", ".join(f"{lqr[s]['success'][0]:.0%}" for s in PPO_SUITES)
    errors = [("rms_dV", "dV", 4), ("rms_dbeta_deg", "dbeta", 3), ("rms_dr", "dr", 4)]
    rms = ", ".join(f"{label} {ppo['random'][m][0]:.{d}f}" for m, label, d in errors)
    rms_lqr = ", ".join(f"{lqr['random'][m][0]:.{d}f}" for m, _, d in errors)
    return (
        f"- PPO on top of the torque LQR succeeds on {shares} (IQM over {ppo['random']['runs']} runs), the "
        f"torque LQR alone on {base}. On the random family its final-second "
        f"RMS errors are {rms} against the controller's {rms_lqr} (m/s, deg, rad/s)."
    )


def main(argv: list[str] | None = None) -> list[dict[str, Any]]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=100, help="episodes per suite with a start distribution")
    parser.add_argument("--out", type=Path, default=OUT, help="folder of metrics.csv")
    parser.add_argument(
        "--keep", type=Path, nargs="+", metavar="RUN_DIR", help=f"keep these runs of --config {PPO_CONFIG} in {KEPT}"
    )
    parser.add_argument("--ship", action="store_true", help="ship the kept run with the median validation score")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be a positive int, got {args.episodes}")
    if args.keep or args.ship:
        for run_dir in args.keep or []:
            print(f"kept {keep_run(run_dir, args.episodes)}")
        if args.ship:
            chosen = median_trial(kept_runs())
            ship_policy(Path(json.loads((chosen / "run.json").read_text())["run_dir"]), PPO_CONFIG)
        return []
    started = time.time()
    results = Results(
        closed_loop=run(args.episodes),
        headroom=run_torque_headroom(args.episodes),
        four_wheel=run_four_wheel(args.episodes),
        courses=run_courses(args.episodes),
        front_slip=run_front_slip(),
        rear_spin=run_rear_spin(),
        ppo=run_ppo(args.episodes),
    )
    args.out.mkdir(parents=True, exist_ok=True)
    write_csv(results.closed_loop + results.headroom + results.four_wheel, args.out / "metrics.csv")
    text = page(results, args.episodes)
    if IN_SOURCE_TREE and args.out == OUT:
        PAGE.write_text(text)
        print(f"wrote {PAGE}")
    else:
        (args.out / "vehicles.md").write_text(text)
    print(f"wrote {args.out / 'metrics.csv'} in {time.time() - started:.0f} s")
    return results.closed_loop


if __name__ == "__main__":
    main()
