"""The env's outputs for fixed seeds and actions are bit-identical to a recording.

The recording (``tests/data/reference_trajectories.npz``, made by
``tests/data/record_reference.py``) was taken before the env's configuration, task and batch
code were restructured; refactoring must not change a single bit of what users and the shipped
policies see.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).with_name("data")))
import record_reference


@pytest.fixture(scope="module")
def recording():
    with np.load(record_reference.RECORDING) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("case", sorted(record_reference.CASES))
def test_outputs_match_the_recording_bit_for_bit(case, recording):
    now = record_reference.CASES[case]()
    recorded = {k.split("/", 1)[1]: v for k, v in recording.items() if k.startswith(case + "/")}
    assert sorted(now) == sorted(recorded)
    for key, value in recorded.items():
        np.testing.assert_array_equal(now[key], value, err_msg=f"{case}/{key}", strict=True)


def test_recording_covers_resets(recording):
    ended = sum(int(v.sum()) for k, v in recording.items() if k.endswith(("/terminated", "/truncated", "/done")))
    assert ended >= 20
