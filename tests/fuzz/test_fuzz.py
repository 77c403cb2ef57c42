"""The fuzz slice of ``make test`` (issue 21, item 18): 300 seeded hostile cases in process,
and a few through the real ``albo`` command; ``make fuzz`` runs 10,000."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fuzz_run import FAILURES, run_cases  # noqa: E402

SEED = 21
SLICE = 300


def test_the_fuzz_slice_has_no_traceback_nan_or_partial_file():
    counts, failures = run_cases(SEED, range(SLICE))
    assert sum(counts.values()) == SLICE
    assert not failures, "\n".join(
        f"{f['index']} {f['outcome']}: {f['case']} {f['argv']}\n{f['stderr']}" for f in failures
    )
    assert counts["refused"] and counts["ok"] + counts["warned"], counts
    assert not set(counts) & set(FAILURES)


@pytest.mark.parametrize("index", [0, 1])
def test_fuzz_cases_through_the_real_command(index):
    counts, failures = run_cases(SEED, [SLICE + index], real_command=True)
    assert not failures, failures
