"""Behaviour unchanged: operators, spectra and descriptors are bit-identical to the recording.

``tests/data/golden.json`` was written by ``tests/record_golden.py`` on the code before
the redesign of issue 13; re-record it only when a change is meant to alter the numbers.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
import record_golden  # noqa: E402

RECORDED = json.loads(record_golden.GOLDEN.read_text())


@pytest.mark.parametrize("shape", record_golden.SHAPES)
def test_bit_identical_to_the_recording(shape: str) -> None:
    computed = record_golden.fingerprints(shape)
    recorded = RECORDED[shape]
    assert sorted(computed) == sorted(recorded)
    changed = [name for name in recorded if computed[name] != recorded[name]]
    assert not changed, f"{shape}: differs from the recording in {changed}"
