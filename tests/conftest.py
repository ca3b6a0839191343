"""What every test shares."""

from __future__ import annotations

from collections.abc import Iterator

import pytest


@pytest.fixture(autouse=True, scope="session")
def sb3_logs_under_pytests_temporary_folder(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """SB3's default logger makes an SB3-<date> folder in the system's temporary directory
    whenever a model learns without a log folder; the tests' models, and those of the processes
    they start, make theirs here instead."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SB3_LOGDIR", str(tmp_path_factory.mktemp("sb3-log")))
        yield
