"""Training one PPO run (stable-baselines3, CPU) into a run folder: the library behind
``python -m training.train`` and the sweep's trials. A run folder holds ``config.json``,
``versions.json``, ``command.txt``, TensorBoard logs, the periodic evaluations with the best
model and its normalisation, the final model, the learning curve, ``time_to_result.csv``
(each evaluation's model against the controller), ``throughput.json`` and ``policy.npz``;
until the run completes, ``checkpoint/`` holds its state after the last evaluation, from which
the same call continues."""

from __future__ import annotations

import contextlib
import json
import math
import shlex
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from training.configs import TrainConfig
from training.export import export_run
from training.pages import ROOT
from training.records import TIME_TO_RESULT, read_time_to_result, ship_policy, write_time_to_result
from training.rollout import (
    NOMINAL_SUITES,
    VALIDATION_SEED,
    Suite,
    compare_with_controller,
    episode_metrics,
    run_batch,
    suites,
)

RECORDED_PACKAGES = ("drift-env", "numpy", "torch", "gymnasium", "stable-baselines3")


def cpu() -> dict[str, str | None]:
    """The CPU as it shapes a run's floating point: its model, and the vector instructions
    PyTorch's kernels chose on it (the same commit and packages on another CPU need not train
    the same policy bit for bit)."""
    import platform

    import torch

    model = None
    with contextlib.suppress(OSError):
        lines = Path("/proc/cpuinfo").read_text().splitlines()
        model = next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), None)
    return {"model": model or platform.processor() or None, "torch_capability": torch.backends.cpu.get_cpu_capability()}


def versions() -> dict[str, object]:
    """What a rerun needs to match: the git commit (and whether the tree had changes), Python,
    the packages that shape the result, and the CPU."""
    import importlib.metadata
    import platform
    import subprocess

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=True)
        except (OSError, subprocess.CalledProcessError):
            return None
        return done.stdout.strip()

    status = git("status", "--porcelain")
    return {
        "git_commit": git("rev-parse", "HEAD"),
        "git_uncommitted_changes": None if status is None else bool(status),
        "python": platform.python_version(),
        "packages": {name: importlib.metadata.version(name) for name in RECORDED_PACKAGES},
        "cpu": cpu(),
    }


def learning_curve(run_dir: Path) -> list[tuple[int, float, float]]:
    data = np.load(run_dir / "evaluations.npz")
    return [(int(t), float(r.mean()), float(r.std())) for t, r in zip(data["timesteps"], data["results"], strict=True)]


def plot_learning_curve(rows: list[tuple[int, float, float]], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t, mean, std = (np.array(c) for c in zip(*rows, strict=True))
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(t, mean, marker="o", label="evaluation return (mean over episodes)")
    ax.fill_between(t, mean - std, mean + std, alpha=0.2, label="+- 1 std")
    ax.axhline(500, color="grey", ls=":", label="maximum (500 steps x 1)")
    ax.set_xlabel("environment steps")
    ax.set_ylabel("episode return")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


CHECKPOINT = "checkpoint"  # the run folder's subfolder an interrupted run continues from


def train(
    config: TrainConfig,
    out: Path,
    ship: bool = False,
    progress_bar: bool = True,
    run_dir: Path | None = None,
    command: str | None = None,
) -> Path:
    """Trains one run into ``out/<name>-<seed>-<time>/``, or into ``run_dir`` exactly. A run
    keeps a checkpoint after every evaluation (model, normalisation, evaluations so far), so a
    ``run_dir`` that holds an unfinished run of the same config continues from its last
    evaluation (the continued run is not bit-identical to an uninterrupted one: the envs start
    afresh). A ``run_dir`` holding a completed run, or an unfinished one of another config, is
    refused."""
    import torch

    torch.set_num_threads(config.torch_threads)
    run_dir, resuming = open_run_folder(config, out, run_dir, command)
    raw_env, env, model = build_model(config, run_dir, resuming)
    comparison = TimeToResult(config, run_dir, env, model)
    evaluations = evaluation_callback(config, run_dir, env, model, comparison)
    resumed_from = restore_evaluations(evaluations, model, run_dir) if resuming else 0
    comparison.start(resumed_from)
    start = time.perf_counter()
    model.learn(
        total_timesteps=config.total_timesteps - resumed_from,
        callback=evaluations,
        progress_bar=progress_bar,
        reset_num_timesteps=not resuming,
    )
    wall = time.perf_counter() - start
    if not (run_dir / "evaluations.npz").exists():
        # The budget ended before the first scheduled evaluation: the callback evaluates the
        # final model once now, as it would have (returns, successes, best model and its
        # normalisation), so that every run folder has its evaluation and its best model.
        evaluations.eval_freq = 1
        evaluations.on_step()
    env.close()
    evaluations.eval_env.close()
    steps = model.num_timesteps - resumed_from
    throughput = {
        "timesteps": int(model.num_timesteps),
        "resumed_from_timesteps": resumed_from,
        "wall_seconds": wall,
        "env_steps_per_second": steps / wall,
        "env_step_seconds": raw_env.step_seconds,
        "env_share_of_wall_time": raw_env.step_seconds / wall,
    }
    finish_run(config, run_dir, env, model, throughput)
    print(f"run folder: {run_dir}")
    print(
        f"training throughput: {throughput['env_steps_per_second']:.0f} env steps/s; "
        f"env share of wall time {100 * throughput['env_share_of_wall_time']:.1f} %"
    )
    print(f"best evaluation return {evaluations.best_mean_reward:.1f}")
    if ship:
        ship_policy(run_dir, config.name)
    return run_dir


def open_run_folder(config: TrainConfig, out: Path, run_dir: Path | None, command: str | None) -> tuple[Path, bool]:
    """The run's folder and whether it continues an unfinished run there; a new run's records
    (config, versions, the command that reruns it) are written."""
    if run_dir is None:
        run_dir = out / f"{config.name}-{config.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
        run_dir.mkdir(parents=True, exist_ok=False)
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
    resuming = (run_dir / CHECKPOINT / "model.zip").exists()
    if not resuming and (run_dir / "throughput.json").exists():
        raise FileExistsError(f"{run_dir} holds a completed run; pick another folder")
    recorded = json.loads(json.dumps(config.to_dict()))
    if resuming:
        if json.loads((run_dir / "config.json").read_text()) != recorded:
            raise ValueError(f"{run_dir} holds an unfinished run of another config; pick another folder")
        return run_dir, True
    (run_dir / "config.json").write_text(json.dumps(recorded, indent=2))
    (run_dir / "versions.json").write_text(json.dumps(versions(), indent=2))
    if command is None:
        # "python", not sys.executable: the record says what to run, not where this machine keeps it.
        command = " ".join(shlex.quote(a) for a in ["python", "-m", "training.train", *sys.argv[1:]])
    (run_dir / "command.txt").write_text(command + "\n")
    return run_dir, False


def _acting(config: TrainConfig, venv: Any) -> Any:
    """The env the agent acts on: the envs themselves, or corrections of the controller."""
    from drift_env.sb3 import ResidualOnController

    return ResidualOnController(venv, config.residual_scale) if config.residual_scale else venv


def build_model(config: TrainConfig, run_dir: Path, resuming: bool) -> tuple[Any, Any, Any]:
    """(the batched envs, the normalised env PPO learns on, the PPO model): new, or the
    checkpoint's when ``resuming``."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from drift_env.sb3 import DriftVecEnv

    raw_env = DriftVecEnv(n_envs=config.n_envs, seed=config.seed, **config.env_kwargs)
    monitored = VecMonitor(_acting(config, raw_env), str(run_dir / "monitor"))
    ppo = config.ppo
    if resuming:
        checkpoint = run_dir / CHECKPOINT
        env = VecNormalize.load(str(checkpoint / "vecnormalize.pkl"), monitored)
        model = PPO.load(checkpoint / "model.zip", env=env, device="cpu", tensorboard_log=str(run_dir / "tb"))
        return raw_env, env, model
    env = VecNormalize(monitored, norm_obs=True, norm_reward=config.normalize_reward, gamma=ppo.gamma)
    model = PPO(
        "MlpPolicy",
        env,
        n_steps=ppo.n_steps,
        batch_size=ppo.batch_size,
        n_epochs=ppo.n_epochs,
        learning_rate=ppo.learning_rate,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
        clip_range=ppo.clip_range,
        ent_coef=ppo.ent_coef,
        max_grad_norm=ppo.max_grad_norm,
        policy_kwargs={"net_arch": list(ppo.net_arch), "log_std_init": ppo.log_std_init},
        tensorboard_log=str(run_dir / "tb"),
        seed=config.seed,
        device="cpu",
        verbose=0,
    )
    return raw_env, env, model


def evaluation_callback(config: TrainConfig, run_dir: Path, env: Any, model: Any, comparison: TimeToResult) -> Any:
    """The periodic evaluation (on envs of its own seeds): after each, the ``comparison`` with the
    controller and the checkpoint a continued run starts from; the best model with its
    normalisation is kept by the config's ``best_model`` rule."""
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from drift_env.sb3 import DriftVecEnv

    checkpoint = run_dir / CHECKPOINT
    by_return = config.best_model == "return"

    class SaveNormalisation(BaseCallback):
        """Called on each new best evaluation: keeps the normalisation of best_model.zip."""

        def _on_step(self) -> bool:
            env.save(str(run_dir / "vecnormalize.pkl"))
            return True

    class SaveCheckpoint(BaseCallback):
        """Called after each evaluation: what a continued run needs, each file replaced whole."""

        def _on_step(self) -> bool:
            evaluations = self.parent
            assert isinstance(evaluations, EvalCallback)  # the callback_after_eval of one
            if comparison.record(evaluations.evaluations_timesteps[-1]) and not by_return:
                model.save(run_dir / "best_model")
                env.save(str(run_dir / "vecnormalize.pkl"))
            checkpoint.mkdir(exist_ok=True)
            np.savez(
                checkpoint / "evaluations.tmp.npz",
                timesteps=np.array(evaluations.evaluations_timesteps),
                results=np.array(evaluations.evaluations_results),
                ep_lengths=np.array(evaluations.evaluations_length),
                successes=np.array(evaluations.evaluations_successes),
                best_mean_reward=np.array(evaluations.best_mean_reward),
            )
            env.save(str(checkpoint / "vecnormalize.tmp.pkl"))
            model.save(checkpoint / "model.tmp.zip")
            for name in ("evaluations.npz", "vecnormalize.pkl", "model.zip"):
                stem, suffix = name.split(".")
                (checkpoint / f"{stem}.tmp.{suffix}").replace(checkpoint / name)
            return True

    eval_env = VecNormalize(
        VecMonitor(_acting(config, DriftVecEnv(n_envs=8, seed=10_000 + config.seed, **config.env_kwargs))),
        norm_obs=True,
        norm_reward=False,
        training=False,
    )
    return EvalCallback(
        eval_env,
        n_eval_episodes=config.eval_episodes,
        eval_freq=max(1, config.eval_every_timesteps // config.n_envs),
        best_model_save_path=str(run_dir) if by_return else None,
        log_path=str(run_dir),
        deterministic=True,
        verbose=0,
        callback_on_new_best=SaveNormalisation() if by_return else None,
        callback_after_eval=SaveCheckpoint(),
    )


def compared_suites(config: TrainConfig) -> list[Suite]:
    """The suites each evaluation compares the model with the controller on: the nominal ones
    of the paper's car, for a run on its single drifts (none for courses or another car)."""
    if not config.compares_with_controller:
        return []
    return [s for s in suites() if s.name in NOMINAL_SUITES]


class TimeToResult:
    """After each evaluation: the current model against the sliding-mode controller on the
    validation starts of ``compared_suites``, per start (``compare_with_controller``), one row
    per suite in the run's time_to_result.csv with the env steps and the training's wall time
    so far (this comparison's own time left out), from which a page reads when the run first
    beat the controller."""

    def __init__(self, config: TrainConfig, run_dir: Path, env: Any, model: Any) -> None:
        self.config, self.path, self.env, self.model = config, run_dir / TIME_TO_RESULT, env, model
        self.suites = compared_suites(config)
        self.controller: dict[str, dict[str, np.ndarray]] = {}
        self.rows: list[dict[str, Any]] = []
        self.wall_before = self.started = self.own = 0.0
        self.best = (-math.inf, -math.inf, -math.inf)  # comparison_score of the best evaluation so far

    def start(self, resumed_from: int) -> None:
        """The clock starts; a continued run keeps the rows up to its checkpoint."""
        if resumed_from and self.path.exists():
            self.rows = [row for row in read_time_to_result(self.path) if int(row["timesteps"]) <= resumed_from]
            self.wall_before = max((float(row["wall_seconds"]) for row in self.rows), default=0.0)
            for steps in dict.fromkeys(int(row["timesteps"]) for row in self.rows):
                score = comparison_score([row for row in self.rows if int(row["timesteps"]) == steps])
                self.best = max(self.best, score)
        self.started = time.perf_counter()

    def record(self, timesteps: int) -> bool:
        """Compares the model of this moment with the controller; True if it compares best so far."""
        if not self.suites:
            return False
        from drift_env.baselines import PPOPolicy, SlidingModePolicy, as_trained

        began = time.perf_counter()
        wall = self.wall_before + began - self.started - self.own
        rms = self.env.obs_rms
        current = PPOPolicy(self.model, rms.mean, rms.var, self.env.clip_obs, self.env.epsilon)
        policy = as_trained(current, self.config.to_dict())
        n = self.config.comparison_episodes
        for suite in self.suites:
            if suite.name not in self.controller:
                self.controller[suite.name] = episode_metrics(
                    run_batch(SlidingModePolicy(), suite.env_kwargs, n, VALIDATION_SEED)
                )
            learned = episode_metrics(run_batch(policy, suite.env_kwargs, n, VALIDATION_SEED))
            means, base, beats = compare_with_controller(learned, self.controller[suite.name], nominal=True)
            self.rows.append(
                {
                    "timesteps": timesteps,
                    "wall_seconds": f"{wall:.1f}",
                    "suite": suite.name,
                    "episodes": n,
                    **{k: f"{v:.6g}" for k, v in means.items()},
                    **{f"controller_{k}": f"{v:.6g}" for k, v in base.items()},
                    "beats": int(beats),
                }
            )
        write_time_to_result(self.path, self.rows)
        self.own += time.perf_counter() - began
        score = comparison_score(self.rows[-len(self.suites) :])
        improved, self.best = score > self.best, max(self.best, score)
        return improved


def comparison_score(rows: list[dict[str, Any]]) -> tuple[float, float, float]:
    """How one evaluation compares with the controller, for ``best_model="comparison"`` (larger
    is better): the suites it beats, then its success margin summed over the suites, then its
    RMS dV and dbeta as fractions of the controller's (over the starts both survived), summed
    and negated; a suite without such starts counts as twice the controller's."""
    beaten = sum(int(row["beats"]) for row in rows)
    success = sum(float(row["success"]) - float(row["controller_success"]) for row in rows)
    ratios = [
        float(row[key]) / float(row[f"controller_{key}"]) if math.isfinite(float(row[key])) else 2.0
        for row in rows
        for key in ("rms_dV", "rms_dbeta_deg")
    ]
    return float(beaten), success, -sum(ratios)


def restore_evaluations(evaluations: Any, model: Any, run_dir: Path) -> int:
    """Puts the checkpoint's evaluations back into the callback; returns the steps already
    taken. The checkpoint is taken right after an evaluation, so the continued run's evaluation
    schedule (counted from its own first step) stays on the original one."""
    saved = np.load(run_dir / CHECKPOINT / "evaluations.npz")
    evaluations.evaluations_timesteps = [int(t) for t in saved["timesteps"]]
    evaluations.evaluations_results = [list(r) for r in saved["results"]]
    evaluations.evaluations_length = [list(n) for n in saved["ep_lengths"]]
    evaluations.evaluations_successes = [list(x) for x in saved["successes"]]
    evaluations.best_mean_reward = float(saved["best_mean_reward"])
    resumed_from = int(model.num_timesteps)
    print(f"continuing {run_dir} from its checkpoint at {resumed_from} steps")
    return resumed_from


def finish_run(config: TrainConfig, run_dir: Path, env: Any, model: Any, throughput: dict[str, Any]) -> None:
    """A completed run's files: the final model and normalisation, the throughput, the learning
    curve, the best model as arrays; the checkpoint goes."""
    model.save(run_dir / "final_model")
    env.save(str(run_dir / "vecnormalize_final.pkl"))
    if not (run_dir / "vecnormalize.pkl").exists():
        env.save(str(run_dir / "vecnormalize.pkl"))
    (run_dir / "throughput.json").write_text(json.dumps(throughput, indent=2))
    rows = learning_curve(run_dir)
    with open(run_dir / "learning_curve.csv", "w") as f:
        f.write("timesteps,mean_return,std_return\n")
        f.writelines(f"{t},{m:.3f},{s:.3f}\n" for t, m, s in rows)
    plot_learning_curve(rows, run_dir / "learning_curve.png", f"PPO learning curve ({config.name}, seed {config.seed})")
    export_run(run_dir)  # policy.npz: the best model as arrays (acts without PyTorch, loads without pickle)
    shutil.rmtree(run_dir / CHECKPOINT, ignore_errors=True)  # the run is complete: final_model.zip is its end
