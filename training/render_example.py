"""Write an example frame of DriftCornering-v0 (case (b), sliding-mode control, after 1.5 s).

python -m training.render_example [--out docs/frame.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from PIL import Image

from drift_env.baselines import SlidingModePolicy
from drift_env.envs import DriftCorneringEnv


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=Path("docs/frame.png"))
    args = parser.parse_args()
    env = DriftCorneringEnv(scenario="b", start_noise=0, render_mode="rgb_array")
    policy = SlidingModePolicy()
    obs, _ = env.reset(seed=0)
    for _ in range(150):
        obs, *_ = env.step(policy.predict(obs)[0])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(env.render()).save(args.out)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
