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
import contextlib
import json
import shlex
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from training.configs import CONFIGS, TrainConfig
from training.export import export_run
from training.records import ship_policy

ROOT = Path(__file__).resolve().parent.parent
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
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from drift_env.sb3 import DriftVecEnv, ResidualOnController

    torch.set_num_threads(config.torch_threads)
    if run_dir is None:
        run_dir = out / f"{config.name}-{config.seed}-{time.strftime('%Y%m%d-%H%M%S')}"
        run_dir.mkdir(parents=True, exist_ok=False)
    else:
        run_dir.mkdir(parents=True, exist_ok=True)
    folder: Path = run_dir  # the run's folder, for the callbacks below
    checkpoint = run_dir / CHECKPOINT
    resuming = (checkpoint / "model.zip").exists()
    if not resuming and (run_dir / "throughput.json").exists():
        raise FileExistsError(f"{run_dir} holds a completed run; pick another folder")
    recorded = json.loads(json.dumps(config.to_dict()))
    if resuming:
        if json.loads((run_dir / "config.json").read_text()) != recorded:
            raise ValueError(f"{run_dir} holds an unfinished run of another config; pick another folder")
    else:
        (run_dir / "config.json").write_text(json.dumps(recorded, indent=2))
        (run_dir / "versions.json").write_text(json.dumps(versions(), indent=2))
        if command is None:
            # "python", not sys.executable: the record says what to run, not where this machine keeps it.
            command = " ".join(shlex.quote(a) for a in ["python", "-m", "training.train", *sys.argv[1:]])
        (run_dir / "command.txt").write_text(command + "\n")

    def acting(venv: DriftVecEnv):
        """The env the agent acts on: the envs themselves, or corrections of the controller."""
        return ResidualOnController(venv, config.residual_scale) if config.residual_scale else venv

    raw_env = DriftVecEnv(n_envs=config.n_envs, seed=config.seed, **config.env_kwargs)
    monitored = VecMonitor(acting(raw_env), str(run_dir / "monitor"))
    ppo = config.ppo
    if resuming:
        env = VecNormalize.load(str(checkpoint / "vecnormalize.pkl"), monitored)
        model = PPO.load(checkpoint / "model.zip", env=env, device="cpu", tensorboard_log=str(run_dir / "tb"))
    else:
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
    eval_env = VecNormalize(
        VecMonitor(acting(DriftVecEnv(n_envs=8, seed=10_000 + config.seed, **config.env_kwargs))),
        norm_obs=True,
        norm_reward=False,
        training=False,
    )

    class SaveNormalisation(BaseCallback):
        """Called on each new best evaluation: keeps the normalisation of best_model.zip."""

        def _on_step(self) -> bool:
            env.save(str(folder / "vecnormalize.pkl"))
            return True

    class SaveCheckpoint(BaseCallback):
        """Called after each evaluation: what a continued run needs, each file replaced whole."""

        def _on_step(self) -> bool:
            checkpoint.mkdir(exist_ok=True)
            evaluations = self.parent
            assert isinstance(evaluations, EvalCallback)  # the callback_after_eval of one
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

    eval_callback = EvalCallback(
        eval_env,
        n_eval_episodes=config.eval_episodes,
        eval_freq=max(1, config.eval_every_timesteps // config.n_envs),
        best_model_save_path=str(run_dir),
        log_path=str(run_dir),
        deterministic=True,
        verbose=0,
        callback_on_new_best=SaveNormalisation(),
        callback_after_eval=SaveCheckpoint(),
    )
    resumed_from = 0
    if resuming:
        # The checkpoint is taken right after an evaluation, so the continued run's evaluation
        # schedule (counted from its own first step) stays on the original one.
        saved = np.load(checkpoint / "evaluations.npz")
        eval_callback.evaluations_timesteps = [int(t) for t in saved["timesteps"]]
        eval_callback.evaluations_results = [list(r) for r in saved["results"]]
        eval_callback.evaluations_length = [list(n) for n in saved["ep_lengths"]]
        eval_callback.evaluations_successes = [list(x) for x in saved["successes"]]
        eval_callback.best_mean_reward = float(saved["best_mean_reward"])
        resumed_from = int(model.num_timesteps)
        print(f"continuing {run_dir} from its checkpoint at {resumed_from} steps")

    start = time.perf_counter()
    model.learn(
        total_timesteps=config.total_timesteps - resumed_from,
        callback=eval_callback,
        progress_bar=progress_bar,
        reset_num_timesteps=not resuming,
    )
    wall = time.perf_counter() - start
    if not (run_dir / "evaluations.npz").exists():
        # The budget ended before the first scheduled evaluation: the callback evaluates the
        # final model once now, as it would have (returns, successes, best model and its
        # normalisation), so that every run folder has its evaluation and its best model.
        eval_callback.eval_freq = 1
        eval_callback.on_step()
    env.close()
    eval_env.close()
    model.save(run_dir / "final_model")
    env.save(str(run_dir / "vecnormalize_final.pkl"))
    if not (run_dir / "vecnormalize.pkl").exists():
        env.save(str(run_dir / "vecnormalize.pkl"))

    steps = model.num_timesteps - resumed_from
    throughput = {
        "timesteps": int(model.num_timesteps),
        "resumed_from_timesteps": resumed_from,
        "wall_seconds": wall,
        "env_steps_per_second": steps / wall,
        "env_step_seconds": raw_env.step_seconds,
        "env_share_of_wall_time": raw_env.step_seconds / wall,
    }
    (run_dir / "throughput.json").write_text(json.dumps(throughput, indent=2))
    rows = learning_curve(run_dir)
    with open(run_dir / "learning_curve.csv", "w") as f:
        f.write("timesteps,mean_return,std_return\n")
        f.writelines(f"{t},{m:.3f},{s:.3f}\n" for t, m, s in rows)
    plot_learning_curve(rows, run_dir / "learning_curve.png", f"PPO learning curve ({config.name}, seed {config.seed})")
    export_run(run_dir)  # policy.npz: the best model as arrays (acts without PyTorch, loads without pickle)
    shutil.rmtree(checkpoint, ignore_errors=True)  # the run is complete: final_model.zip is its end
    print(f"run folder: {run_dir}")
    print(
        f"training throughput: {throughput['env_steps_per_second']:.0f} env steps/s; "
        f"env share of wall time {100 * throughput['env_share_of_wall_time']:.1f} %"
    )
    print(f"best evaluation return {eval_callback.best_mean_reward:.1f}")
    if ship:
        ship_policy(run_dir, config.name)
    return run_dir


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
