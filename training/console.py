"""The console commands' entry points (``[project.scripts]``). Each checks, before importing
its module, that the extras it needs are installed, and otherwise exits naming the extra to
install, instead of dying later on a bare ModuleNotFoundError."""

from __future__ import annotations

import importlib
import importlib.util
import sys
from collections.abc import Callable
from typing import Any

EXTRAS = {
    "train": ("stable_baselines3", "torch", "tensorboard", "tqdm", "rich"),
    "sweep": ("ray", "rliable", "pandas"),
}
"""The modules of each extra of pyproject.toml that the commands import."""


def missing_extras(extras: tuple[str, ...]) -> list[tuple[str, str]]:
    """(extra, module) for each module of ``extras`` that is not installed."""
    return [(extra, module) for extra in extras for module in EXTRAS[extra] if importlib.util.find_spec(module) is None]


def _command(name: str, target: str, extras: tuple[str, ...]) -> Callable[[], Any]:
    module, function = target.split(":")

    def run() -> Any:
        missing = missing_extras(extras)
        if missing:
            names = ", ".join(sorted({m for _, m in missing}))
            wanted = ",".join(dict.fromkeys(extra for extra, _ in missing))
            sys.exit(f"{name} needs {names}: pip install 'drift-env[{wanted}]'")
        return getattr(importlib.import_module(module), function)()

    run.__name__ = run.__qualname__ = name.replace("-", "_")
    run.__doc__ = f"``{name}``: {target}, with the extras {extras or 'none'}."
    return run


evaluate = _command("drift-evaluate", "training.evaluate:cli", ())
train = _command("drift-train", "training.train:cli", ("train",))
sweep = _command("drift-sweep", "training.sweep:cli", ("train", "sweep"))
reproduce_paper = _command("drift-reproduce-paper", "training.reproduce_paper:main", ())
bench = _command("drift-bench", "benchmarks.run:main", ("train",))
