"""Writes a run's best model as a plain array file (``drift_env.array_policy``) that acts
without PyTorch and loads without unpickling.

    python -m training.export runs/nominal-0-20260101-120000   # writes <run>/policy.npz
    python -m training.export --shipped                        # drift_env/policies/ppo_<variant>.npz

``training.train`` does this at the end of every run. This reads the run's
``best_model.zip`` and ``vecnormalize.pkl`` with stable-baselines3 and pickle: run it on
folders you trust (your own runs).
"""

from __future__ import annotations

import argparse
import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np

from drift_env.array_policy import ArrayPolicy
from drift_env.baselines import POLICY_DIR, POLICY_FILE, SHIPPED_VARIANTS


def array_policy(model: Any, normalization: Any | None, config: dict[str, Any]) -> ArrayPolicy:
    """The actor of SB3 PPO ``model`` (an ``MlpPolicy`` with separate or shared layers) with the
    observation statistics of ``normalization`` (a ``VecNormalize``; None: raw observations)."""
    import torch

    policy = model.policy
    if policy.squash_output or not isinstance(policy.action_net, torch.nn.Linear):
        raise ValueError("only unsquashed Gaussian MlpPolicy actors export")
    layers = list(policy.mlp_extractor.policy_net)
    linear = [m for m in layers if isinstance(m, torch.nn.Linear)]
    activations = {type(m).__name__.lower() for m in layers if not isinstance(m, torch.nn.Linear)}
    if len(activations) > 1 or len(layers) != 2 * len(linear):
        raise ValueError(f"the actor must alternate Linear layers and one activation, got {layers}")
    activation = activations.pop() if activations else "tanh"

    def arrays(m: torch.nn.Linear) -> tuple[np.ndarray, np.ndarray]:
        return m.weight.detach().double().numpy().copy(), m.bias.detach().double().numpy().copy()

    width = model.observation_space.shape[0]
    if normalization is None or not normalization.norm_obs:
        mean, var, epsilon, clip = np.zeros(width), np.ones(width), 0.0, np.inf
    else:
        rms = normalization.obs_rms
        mean, var, epsilon, clip = rms.mean, rms.var, normalization.epsilon, normalization.clip_obs
    return ArrayPolicy(
        [arrays(m) for m in linear], arrays(policy.action_net), mean, var, epsilon, clip, activation, config
    )


def export_files(model_path: Path, vecnormalize_path: Path, config_path: Path, out: Path) -> Path:
    """Writes ``out`` from a model zip, its ``VecNormalize`` file (if it exists) and its config."""
    from stable_baselines3 import PPO

    model = PPO.load(str(model_path), device="cpu")
    normalization = None
    if vecnormalize_path.exists():
        with open(vecnormalize_path, "rb") as f:
            normalization = pickle.load(f)
    config = json.loads(config_path.read_text()) if config_path.exists() else {}
    array_policy(model, normalization, config).save(out)
    return out


def export_run(run_dir: Path) -> Path:
    """Writes ``run_dir/policy.npz`` from its best model, normalisation and config."""
    return export_files(
        run_dir / "best_model.zip", run_dir / "vecnormalize.pkl", run_dir / "config.json", run_dir / POLICY_FILE
    )


def export_shipped(variant: str) -> Path:
    """Writes ``drift_env/policies/ppo_<variant>.npz`` from the shipped zip and its files."""
    stem = POLICY_DIR / f"ppo_{variant}"
    return export_files(
        stem.with_suffix(".zip"),
        POLICY_DIR / f"{stem.name}_vecnormalize.pkl",
        POLICY_DIR / f"{stem.name}_config.json",
        stem.with_suffix(".npz"),
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dirs", type=Path, nargs="*", help="run folders of training.train (trusted)")
    parser.add_argument("--shipped", action="store_true", help="(re)write every shipped policy's .npz")
    args = parser.parse_args(argv)
    if not args.run_dirs and not args.shipped:
        parser.error("name run folders, or --shipped")
    for run_dir in args.run_dirs:
        if not (run_dir / "best_model.zip").is_file():
            parser.error(f"{run_dir} has no best_model.zip")
    written = [export_run(d) for d in args.run_dirs]
    if args.shipped:
        written += [export_shipped(v) for v in SHIPPED_VARIANTS]
    for path in written:
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
