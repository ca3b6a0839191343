"""The benchmark's worker process: it times every compared workload on the build it imports."""

from __future__ import annotations

import pytest

from benchmarks.baseline import rates
from benchmarks.workloads import COMPARED


def test_the_worker_times_every_compared_workload_on_this_build():
    got = rates(None, 0.02, list(COMPARED))
    assert set(got) == set(COMPARED)
    assert all(rate > 0 for rate in got.values())


def test_a_failing_worker_names_the_build_and_its_error():
    with pytest.raises(RuntimeError, match=r"failed on this build(.|\n)*KeyError"):
        rates(None, 0.02, ["no_such_workload"])
