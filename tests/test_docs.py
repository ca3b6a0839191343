"""The code in the docs runs as written."""

from __future__ import annotations

import re
import warnings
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


@pytest.mark.slow
def test_the_readme_example_runs_with_one_torch_thread_and_a_progress_bar(capsys):
    import torch

    (block,) = python_blocks(DOCS.parent / "README.md")[:1]
    assert "learn(100_000, progress_bar=True)" in block
    from tqdm import TqdmExperimentalWarning

    threads = torch.get_num_threads()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TqdmExperimentalWarning)  # SB3's bar is tqdm.rich
            exec(compile(block.replace("100_000", "512"), "README.md", "exec"), {})  # a short budget
        assert torch.get_num_threads() == 1
    finally:
        torch.set_num_threads(threads)
