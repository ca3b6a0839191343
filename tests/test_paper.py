"""The committed paper page and tables are what `python -m training.reproduce_paper` writes."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from training import reproduce_paper

DOCS = Path(__file__).resolve().parents[1] / "docs" / "paper"
TABLES = ["README.md", "table_closed_loop.md", "table_closed_loop.csv", "table_open_loop.md", "table_open_loop.csv"]


@pytest.mark.slow
def test_paper_tables_regenerate_byte_for_byte(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", ["reproduce_paper", "--out", str(tmp_path)])
    reproduce_paper.main()
    for name in TABLES:
        assert (tmp_path / name).read_bytes() == (DOCS / name).read_bytes(), name
