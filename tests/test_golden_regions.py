"""Region outputs bit-identical to the ones recorded before the redesign (issue 13, must-hold 1)."""

from __future__ import annotations

import json

import pytest

from albo.factorization import available_backends
from golden_regions import FACTORIZATION, GOLDEN, SHAPES, fingerprints
from record_golden import environment_mismatch


@pytest.mark.skipif(
    FACTORIZATION not in available_backends(),
    reason="the spectrum was recorded with CHOLMOD (scikit-sparse), not installed here",
)
@pytest.mark.parametrize("name", SHAPES)
def test_regions_bit_identical_to_recorded(name):
    recording = json.loads(GOLDEN.read_text())
    mismatch = environment_mismatch(recording)
    if mismatch:
        pytest.skip(mismatch)
    recorded = recording[name]
    now = fingerprints(name)
    # The spectrum first: if it moved, the region digests cannot be compared.
    assert now["spectrum"] == recorded["spectrum"], "the detectors' input spectrum changed"
    for key in ("mser_vertex", "mser_edge", "consensus"):
        assert now[key] == recorded[key], f"{name} {key} differs from the recorded output"
