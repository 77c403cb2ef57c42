"""Sparse linear algebra shared by the spectrum and diffusion: factorization and the shift.

:func:`factorize` factorizes a sparse symmetric positive definite matrix once (CHOLMOD
through scikit-sparse when the ``fast`` extra is installed, SciPy's SuperLU in symmetric
mode otherwise) and returns its solve; :func:`shift_for` chooses the shift σ < 0 of the
shift-invert eigensolvers relative to the operator's own eigenvalue scale, so that meshes
in any unit behave alike. The small products with a (possibly lumped) mass matrix live
here too, for the solvers in :mod:`albo.lanczos` and :mod:`albo.spectrum`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla

__all__ = [
    "NOT_POSITIVE_DEFINITE",
    "SHIFT_FRACTION",
    "ZERO_RTOL",
    "MassProduct",
    "Solve",
    "column_norms",
    "factorize",
    "lumped_diagonal",
    "mass_product",
    "shift_for",
    "zero_count",
]

#: Eigenvalues at most this fraction of max(|σ|, largest |λ| returned) count as zero.
ZERO_RTOL = 1e-8

#: σ = −SHIFT_FRACTION · (mean diagonal of S) / (1ᵀM1): a small fraction of λ₁'s scale.
SHIFT_FRACTION = 1e-2

NOT_POSITIVE_DEFINITE = (
    "the matrix to factorize (S − σM or M + tS) is not positive definite: the stiffness "
    "matrix is not positive semi-definite or the mass matrix is not positive definite"
)

Solve = Callable[[np.ndarray], np.ndarray]
MassProduct = Callable[[np.ndarray], np.ndarray]


def shift_for(stiffness: sp.spmatrix, mass: sp.spmatrix) -> float:
    """Default shift σ < 0 for the pencil (S, M), scaled like its eigenvalues.

    Parameters
    ----------
    stiffness, mass : scipy.sparse matrix, shape (n, n)
        S and M.

    Returns
    -------
    float
        σ = −0.01 · mean(diag S) / (1ᵀM1). mean(diag S)/area is a few times
        λ₁ of a compact shape and scales exactly like the eigenvalues when the
        mesh is rescaled, so σ stays a small fraction of λ₁ at any unit.
    """
    total_mass = float(mass.sum())
    scale = float(stiffness.diagonal().mean()) / total_mass
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(
            "cannot choose a shift: the stiffness diagonal or the total mass is not positive "
            f"(mean diag S = {stiffness.diagonal().mean():.3g}, 1ᵀM1 = {total_mass:.3g})"
        )
    return -SHIFT_FRACTION * scale


def _cholmod() -> Any:
    try:
        from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky
    except ImportError:
        return None
    return cholesky, CholmodNotPositiveDefiniteError


def factorize(matrix: sp.spmatrix, factorization: str = "auto") -> tuple[Solve, str]:
    """Factorize a sparse symmetric positive definite matrix once.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite (S − σM with σ < 0, or M + hS with h > 0).
    factorization : {"auto", "cholmod", "scipy"}, default "auto"
        CHOLMOD simplicial LDLᵀ (scikit-sparse, the ``fast`` extra) when
        available, else SciPy's SuperLU with a symmetric ordering and no pivoting.

    Returns
    -------
    solve : callable
        ``solve(b)`` for b of shape (n,) or (n, c) returns A⁻¹b of the same shape.
    backend : str
        "cholmod" or "superlu".

    Raises
    ------
    ValueError
        If the matrix is not positive definite.
    """
    matrix = sp.csc_matrix(matrix)
    if factorization not in {"auto", "cholmod", "scipy"}:
        raise ValueError(
            f"factorization must be 'auto', 'cholmod' or 'scipy', got {factorization!r}"
        )
    cholmod = _cholmod() if factorization != "scipy" else None
    if factorization == "cholmod" and cholmod is None:
        raise ValueError("factorization='cholmod' needs scikit-sparse: pip install 'albo[fast]'")
    if cholmod is not None:
        cholesky, not_positive_definite = cholmod
        try:
            factor = cholesky(matrix, mode="simplicial")
            positive = bool(np.all(factor.D() > 0))
        except not_positive_definite:
            positive = False
        if not positive:
            raise ValueError(NOT_POSITIVE_DEFINITE)
        return factor.solve_A, "cholmod"
    try:
        lu = sla.splu(
            matrix,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise ValueError(NOT_POSITIVE_DEFINITE) from exc
    if np.any(lu.U.diagonal() <= 0):
        raise ValueError(NOT_POSITIVE_DEFINITE)
    return lu.solve, "superlu"


def lumped_diagonal(mass: sp.csr_matrix) -> np.ndarray | None:
    """M's diagonal (n,) when M is diagonal (lumped masses), else None."""
    diagonal = mass.diagonal()
    return diagonal if mass.nnz == np.count_nonzero(diagonal) else None


def mass_product(mass: sp.csr_matrix) -> MassProduct:
    """X ↦ MX, elementwise when M is diagonal (lumped masses)."""
    diagonal = lumped_diagonal(mass)
    if diagonal is None:
        return lambda block: mass @ block
    return lambda block: diagonal[:, None] * block


def column_norms(block: np.ndarray) -> np.ndarray:
    """Euclidean norm of every column of ``block`` without an (n, k) temporary."""
    return np.sqrt(np.einsum("ij,ij->j", block, block))


def zero_count(values: np.ndarray, sigma: float) -> int:
    """How many of the ascending eigenvalues count as zero (see :data:`ZERO_RTOL`)."""
    return int(np.count_nonzero(values <= ZERO_RTOL * max(abs(sigma), np.abs(values).max())))
