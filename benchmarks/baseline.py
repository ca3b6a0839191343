"""An earlier commit of the project, built and timed beside this build in the same run.

``compare()`` builds ``BASELINE_COMMIT`` once: its source from git, its extension by maturin in
release mode (in ``target/bench-baseline/<commit>/cargo``), its package installed into
``target/bench-baseline/<commit>/site``, which later runs reuse. It then times the workloads of
``benchmarks/workloads.py`` on both builds, alternating one process of each per repeat so that
the machine's load drifts over both alike. The ratio of a workload is the median over repeats
of this build's rate over the baseline's in the same pair.
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE_COMMIT = "1734220af6503ab3f0e8911fc434d21ed5fc39ed"
"""main before the SIMD lanes, the target pool and the pose quadrature (one scalar integrator)."""
WORKER = Path(__file__).resolve().parent / "workloads.py"


def baseline_site(commit: str = BASELINE_COMMIT) -> Path:
    """The folder holding ``commit``'s installed ``drift_env`` (built on the first call)."""
    folder = ROOT / "target" / "bench-baseline" / commit[:12]
    site = folder / "site"
    if (site / "drift_env").is_dir():
        return site
    print(f"building commit {commit[:12]} for the comparison (once, about a minute) ...", flush=True)
    archive = subprocess.run(["git", "archive", "--format=tar", commit], cwd=ROOT, capture_output=True, check=True)
    maturin = shutil.which("maturin") or str(Path(sys.executable).parent / "maturin")
    with tempfile.TemporaryDirectory() as tmp:
        source, wheels = Path(tmp) / "source", Path(tmp) / "wheels"
        source.mkdir()
        subprocess.run(["tar", "-x", "-C", str(source)], input=archive.stdout, check=True)
        # The commit's own target folder. git archive dates every file at the commit's time, so
        # in a folder shared with a later commit's build, cargo would take that build as fresh.
        env = {**os.environ, "CARGO_TARGET_DIR": str(folder / "cargo")}
        subprocess.run([maturin, "build", "--release", "--quiet", "-o", str(wheels)], cwd=source, env=env, check=True)
        (wheel,) = wheels.glob("*.whl")
        partial = site.with_name("site.partial")
        shutil.rmtree(partial, ignore_errors=True)
        subprocess.run(
            [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(partial), str(wheel)],
            check=True,
        )
        partial.rename(site)  # only a complete install counts as built
    return site


def rates(site: Path | None, scale: float, keys: list[str]) -> dict[str, float]:
    """One repeat of each workload in a fresh process, on the build in ``site`` (None: this one)."""
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = str(site)
    done = subprocess.run([sys.executable, str(WORKER), str(scale), *keys], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        build = site or "this build"
        raise RuntimeError(f"the workloads failed on {build}:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(keys: list[str], scale: float, repeats: int) -> dict[str, tuple[float, float, float]]:
    """{key: (baseline's median rate, this build's median rate, median ratio of the pairs)}."""
    site = baseline_site()
    before: dict[str, list[float]] = {k: [] for k in keys}
    now: dict[str, list[float]] = {k: [] for k in keys}
    for _ in range(repeats):
        for k, rate in rates(site, scale, keys).items():
            before[k].append(rate)
        for k, rate in rates(None, scale, keys).items():
            now[k].append(rate)
    return {
        k: (
            statistics.median(before[k]),
            statistics.median(now[k]),
            statistics.median(b / a for a, b in zip(before[k], now[k], strict=True)),
        )
        for k in keys
    }
