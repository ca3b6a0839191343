"""Where the generated pages live and how their generated blocks are replaced."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


RESULTS_PAGE = ROOT / "docs" / "results.md"


SWEEP = ROOT / "results" / "sweep"  # the sweep behind docs/sweep.md (python -m training.sweep)


SWEEP_PAGE = ROOT / "docs" / "sweep.md"


README = ROOT / "README.md"


# docs/results.md, docs/sweep.md and the README's table are rewritten only in a source checkout,
# not from an installed package.
IN_SOURCE_TREE = (ROOT / "Cargo.toml").exists()


# The markers of the generated block of a page (the README's headline table, docs/courses.md).
RESULTS_BEGIN, RESULTS_END = "<!-- results:begin -->", "<!-- results:end -->"


def write_results_block(page: Path, body: str) -> None:
    """Replaces the text between ``page``'s results markers with ``body``."""
    text = page.read_text()
    i, j = text.find(RESULTS_BEGIN), text.find(RESULTS_END)
    if i < 0 or j < i:
        raise RuntimeError(f"{page} has no {RESULTS_BEGIN} ... {RESULTS_END} block")
    page.write_text(text[:i] + f"{RESULTS_BEGIN}\n{body}\n{RESULTS_END}" + text[j + len(RESULTS_END) :])
