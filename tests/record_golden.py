"""Record the golden fingerprints that ``tests/test_golden.py`` compares against.

Run it only on purpose, when a change is meant to alter the numbers::

    PYTHONPATH=src python tests/record_golden.py

It writes ``tests/data/golden.json``: for the bundled wolf0 and horse0, the SHA-256 of
the bytes (with dtype and shape) of the curvature, the stiffness and mass matrices of
the three operator kinds (canonical CSR), the first 30 eigenpairs of the LB and ALB
operators and the HKS, WKS, SI-HKS and GPS computed from them, and under ``environment``
the versions of the libraries whose arithmetic the bits depend on: bit identity is a claim
about one code change in one environment, so the tests compare only under the versions
that made the recording (:func:`environment`) and skip, naming both, under others.
"""

from __future__ import annotations

import hashlib
import json
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

import albo
from albo import datasets

GOLDEN = Path(__file__).parent / "data" / "golden.json"
SHAPES = ("wolf", "horse")
K = 30
#: The spectra were recorded with CHOLMOD through scikit-sparse; another backend
#: (cholespy, SuperLU) gives the same pairs to rounding, not the same bits.
FACTORIZATION = "cholmod"


#: The libraries whose arithmetic the recorded bits depend on (numpy's includes its BLAS).
LIBRARIES = ("numpy", "scipy", "scikit-sparse", "scikit-learn")


def environment() -> dict[str, str]:
    """The installed version of each of :data:`LIBRARIES` ("absent" when not installed)."""
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = "absent"
    return versions


def environment_mismatch(recorded: dict[str, Any]) -> str | None:
    """Why a recording cannot be compared bit for bit here, or None when it can."""
    now = environment()
    then = recorded.get("environment", {})
    if then == now:
        return None
    return (
        f"the fingerprints were recorded under {then or 'unrecorded versions'}, this "
        f"environment has {now}; re-record them on the code before a change "
        "(tests/record_golden.py, tests/golden_regions.py --force)"
    )


def fingerprint(array: np.ndarray) -> dict[str, Any]:
    """dtype, shape and SHA-256 of the C-ordered bytes of ``array``."""
    array = np.ascontiguousarray(array)
    return {
        "dtype": str(array.dtype),
        "shape": list(array.shape),
        "sha256": hashlib.sha256(array.tobytes()).hexdigest(),
    }


def matrix_fingerprints(name: str, matrix: sp.spmatrix) -> dict[str, Any]:
    """Fingerprints of ``.data``, ``.indices``, ``.indptr`` of the canonical CSR form."""
    csr = sp.csr_matrix(matrix, copy=True)
    csr.sum_duplicates()
    csr.sort_indices()
    return {
        f"{name}.{part}": fingerprint(getattr(csr, part)) for part in ("data", "indices", "indptr")
    }


def fingerprints(shape: str, spectra: bool = True) -> dict[str, Any]:
    """Every fingerprint of one bundled shape (without the spectral ones if not ``spectra``)."""
    mesh = datasets.sample(shape)
    out: dict[str, Any] = {}
    curvature = albo.principal_curvature(mesh)
    for field in ("kmin", "kmax", "dmin", "dmax", "normals"):
        out[f"curvature.{field}"] = fingerprint(getattr(curvature, field))
    operators = {
        "lb": albo.laplacian(mesh),
        "alb": albo.anisotropic_laplacian(mesh, alpha=10.0),
        "kim": albo.kim_laplacian(mesh, alpha=10.0),
    }
    for kind, op in operators.items():
        out.update(matrix_fingerprints(f"{kind}.stiffness", op.stiffness))
        out.update(matrix_fingerprints(f"{kind}.mass", op.mass))
    for kind in ("lb", "alb") if spectra else ():
        spectrum = albo.eigen(operators[kind], k=K, factorization=FACTORIZATION)
        out[f"{kind}.eigen.values"] = fingerprint(spectrum.values)
        out[f"{kind}.eigen.vectors"] = fingerprint(spectrum.vectors)
        out[f"{kind}.hks"] = fingerprint(albo.hks(spectrum))
        out[f"{kind}.wks"] = fingerprint(albo.wks(spectrum))
        out[f"{kind}.sihks"] = fingerprint(albo.sihks(spectrum))
        out[f"{kind}.gps"] = fingerprint(albo.gps(spectrum))
    return out


def record() -> dict[str, Any]:
    """The fingerprints of every shape, keyed by shape name, and the ``environment``."""
    return {"environment": environment(), **{shape: fingerprints(shape) for shape in SHAPES}}


if __name__ == "__main__":
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(record(), indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
