"""Fingerprints of the region detectors' outputs on the bundled wolf0 and horse0.

``python tests/golden_regions.py`` records them in ``tests/data/golden_regions.json``;
``tests/test_golden_regions.py`` recomputes them and compares bit for bit, so a refactoring
of :mod:`albo.regions` that changes any output bit fails. The spectrum the detectors read
is fingerprinted too, so a failure says whether the regions or their input changed. The
library versions are recorded beside them (``record_golden.environment``).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import albo
from albo.regions import consensus_segmentation, diffusion_mser

sys.path.insert(0, str(Path(__file__).parent))
from record_golden import environment  # noqa: E402

__all__ = ["FACTORIZATION", "GOLDEN", "K", "SHAPES", "fingerprints"]

GOLDEN = Path(__file__).parent / "data" / "golden_regions.json"
SHAPES = ("wolf", "horse")
K = 30
"""Eigenpairs of the default ALB operator the detectors read."""
FACTORIZATION = "cholmod"
"""The backend the spectrum was recorded with (another one agrees to rounding only)."""


def _digest(*arrays: np.ndarray) -> str:
    """SHA-256 over the dtype, shape and bytes of each array, in order."""
    sha = hashlib.sha256()
    for array in arrays:
        array = np.ascontiguousarray(array)
        sha.update(f"{array.dtype.str}{array.shape}".encode())
        sha.update(array.tobytes())
    return sha.hexdigest()


def _ragged(regions: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenated int64 vertex indices and offsets (r + 1,) of a list of regions."""
    lengths = np.array([len(r) for r in regions], dtype=np.int64)
    flat = np.concatenate(regions).astype(np.int64) if regions else np.zeros(0, np.int64)
    return flat, np.concatenate([[0], np.cumsum(lengths)])


def _region_lists(result: object) -> list[np.ndarray]:
    """The vertex index arrays of a detector result, whatever the result type calls them."""
    return list(result.regions if hasattr(result, "regions") else result.vertices)


def fingerprints(name: str) -> dict[str, str]:
    """SHA-256 of the spectrum and of every detector's output on sample ``name``.

    Parameters
    ----------
    name : {"wolf", "horse"}
        Bundled sample shape.

    Returns
    -------
    dict
        ``spectrum``, ``mser_vertex``, ``mser_edge``, ``consensus`` → hex digest.
    """
    mesh = albo.datasets.sample(name)
    op = albo.anisotropic_laplacian(mesh)
    spectrum = albo.eigen(op, k=K, factorization=FACTORIZATION)
    out = {"spectrum": _digest(spectrum.values, spectrum.vectors)}
    for weighting in ("vertex", "edge"):
        result = diffusion_mser(spectrum, mesh, weighting=weighting, areas=op.mass)
        out[f"mser_{weighting}"] = _digest(
            *_ragged(_region_lists(result)),
            np.asarray(result.level, dtype=np.float64),
            np.asarray(result.area_fraction, dtype=np.float64),
            np.asarray(result.variation, dtype=np.float64),
            np.asarray(result.polarity, dtype="<U3"),
        )
    segmentation = consensus_segmentation(spectrum, mesh, n_runs=10, areas=op.mass)
    out["consensus"] = _digest(
        np.asarray(segmentation.labels, dtype=np.int64),
        *_ragged(_region_lists(segmentation)),
        np.asarray(segmentation.objective, dtype=np.float64),
    )
    return out


if __name__ == "__main__":
    if GOLDEN.exists() and "--force" not in sys.argv:
        sys.exit(f"{GOLDEN} exists; it records the outputs before a change (pass --force)")
    recording = {"environment": environment(), **{n: fingerprints(n) for n in SHAPES}}
    GOLDEN.write_text(json.dumps(recording, indent=2) + "\n")
    print(f"wrote {GOLDEN}")
