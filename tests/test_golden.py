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
from albo.factorization import available_backends  # noqa: E402

RECORDED = json.loads(record_golden.GOLDEN.read_text())
MISMATCH = record_golden.environment_mismatch(RECORDED)


FACTORIZATION_INSTALLED = record_golden.FACTORIZATION in available_backends()


@pytest.mark.parametrize("shape", record_golden.SHAPES)
@pytest.mark.parametrize("spectra", [False, True], ids=["operators", "spectra"])
def test_bit_identical_to_the_recording(shape: str, spectra: bool) -> None:
    if MISMATCH:
        pytest.skip(MISMATCH)
    if spectra and not FACTORIZATION_INSTALLED:
        pytest.skip("the spectra were recorded with CHOLMOD (scikit-sparse), not installed here")
    computed = record_golden.fingerprints(shape, spectra=spectra)
    recorded = RECORDED[shape]
    if not spectra:
        recorded = {name: value for name, value in recorded.items() if name in computed}
    assert sorted(computed) == sorted(recorded)
    changed = [name for name in recorded if computed[name] != recorded[name]]
    assert not changed, f"{shape}: differs from the recording in {changed}"
