"""The code in the docs runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.DOTALL)


@pytest.mark.parametrize("page", ["python-api.md", "courses.md"])
def test_examples_run(page):
    blocks = python_blocks(DOCS / page)
    assert blocks
    namespace: dict = {}
    for block in blocks:  # one namespace: later blocks use earlier names, as a reader would
        exec(compile(block, f"{page}", "exec"), namespace)
