"""The package's PEP 517 build backend: maturin's, except that it does not fetch a Rust
toolchain unasked.

With no ``cargo`` on PATH, maturin's backend silently downloads a temporary Rust toolchain
(several hundred MB) before it builds. This one stops with a message instead, unless
``DRIFT_ENV_FETCH_RUST=1`` (then maturin fetches it) or ``MATURIN_NO_INSTALL_RUST`` (then
maturin reports the missing toolchain itself) is set.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from typing import Any

import maturin

NO_CARGO = (
    "drift-env compiles its physics core from Rust source and found no `cargo` on PATH. "
    "Install Rust (rustup, or your system's rust and cargo packages) and retry, "
    "or set DRIFT_ENV_FETCH_RUST=1 to let maturin download a temporary toolchain (several hundred MB)."
)


def _require_cargo() -> None:
    if shutil.which("cargo") or os.environ.get("DRIFT_ENV_FETCH_RUST") or os.environ.get("MATURIN_NO_INSTALL_RUST"):
        return
    raise RuntimeError(NO_CARGO)


def _guarded(hook: Callable[..., Any]) -> Callable[..., Any]:
    def run(*args: Any, **kwargs: Any) -> Any:
        _require_cargo()
        return hook(*args, **kwargs)

    run.__name__ = hook.__name__
    run.__doc__ = hook.__doc__
    return run


HOOKS = (
    "build_wheel",
    "build_sdist",
    "build_editable",
    "get_requires_for_build_wheel",
    "get_requires_for_build_sdist",
    "get_requires_for_build_editable",
    "prepare_metadata_for_build_wheel",
    "prepare_metadata_for_build_editable",
)
for _name in HOOKS:
    if hasattr(maturin, _name):
        globals()[_name] = _guarded(getattr(maturin, _name))
