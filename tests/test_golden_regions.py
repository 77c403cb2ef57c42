"""Region outputs bit-identical to the ones recorded before the redesign (issue 13, must-hold 1)."""

from __future__ import annotations

import json

import pytest

from golden_regions import GOLDEN, SHAPES, fingerprints


@pytest.mark.parametrize("name", SHAPES)
def test_regions_bit_identical_to_recorded(name):
    recorded = json.loads(GOLDEN.read_text())[name]
    now = fingerprints(name)
    # The spectrum first: if it moved, the region digests cannot be compared.
    assert now["spectrum"] == recorded["spectrum"], "the detectors' input spectrum changed"
    for key in ("mser_vertex", "mser_edge", "consensus"):
        assert now[key] == recorded[key], f"{name} {key} differs from the recorded output"
