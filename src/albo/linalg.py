"""Sparse linear algebra shared by the spectrum and diffusion: factorization and the shift.

:func:`factorize` factorizes a sparse symmetric positive definite matrix once with the
first backend of :mod:`albo.factorization` that is installed (CHOLMOD through
scikit-sparse, CHOLMOD through cholespy, SciPy's SuperLU) and returns its solve;
:func:`shift_for` chooses the shift σ < 0 of the shift-invert eigensolvers relative to
the operator's own eigenvalue scale, so that meshes in any unit behave alike. The small
products with a (possibly lumped) mass matrix live here too, for the solvers in
:mod:`albo.lanczos` and :mod:`albo.spectrum`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.sparse as sp

from albo.factorization import NOT_POSITIVE_DEFINITE, factor_spd

__all__ = [
    "FACTORIZATIONS",
    "NOT_POSITIVE_DEFINITE",
    "SHIFT_FRACTION",
    "ZERO_RTOL",
    "MassProduct",
    "Solve",
    "column_norms",
    "factorize",
    "lumped_diagonal",
    "mass_product",
    "relative_residuals",
    "shift_for",
    "zero_count",
]

#: Eigenvalues at most this fraction of max(|σ|, largest |λ| returned) count as zero.
ZERO_RTOL = 1e-8

#: σ = −SHIFT_FRACTION · (mean diagonal of S) / (1ᵀM1): a small fraction of λ₁'s scale.
SHIFT_FRACTION = 1e-2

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


#: ``factorization`` values of :func:`factorize` → backend of
#: :func:`albo.factorization.factor_spd` ("scipy" is SciPy's SuperLU).
FACTORIZATIONS = {
    "auto": "auto",
    "cholmod": "cholmod",
    "cholespy": "cholespy",
    "scipy": "superlu",
    "superlu": "superlu",
}


def factorize(matrix: sp.spmatrix, factorization: str = "auto") -> tuple[Solve, str]:
    """Factorize a sparse symmetric positive definite matrix once.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite (S − σM with σ < 0, or M + hS with h > 0).
    factorization : {"auto", "cholmod", "cholespy", "scipy", "superlu"}, default "auto"
        The backend (:mod:`albo.factorization`): CHOLMOD through scikit-sparse
        (the ``fast`` extra), CHOLMOD through cholespy's wheels, or SciPy's
        SuperLU ("scipy" and "superlu" are one backend); "auto" takes the first
        one installed in that order.

    Returns
    -------
    solve : callable
        ``solve(b)`` for b of shape (n,) or (n, c) returns A⁻¹b of the same shape.
    backend : str
        "cholmod", "cholespy" or "superlu".

    Raises
    ------
    ValueError
        If the matrix is not positive definite
        (:class:`albo.factorization.NotPositiveDefiniteError`), or the backend is
        unknown or not installed.
    """
    if factorization not in FACTORIZATIONS:
        raise ValueError(
            "factorization must be one of "
            + ", ".join(repr(name) for name in FACTORIZATIONS)
            + f", got {factorization!r}"
        )
    factor = factor_spd(matrix, backend=FACTORIZATIONS[factorization])
    return factor.solve, factor.backend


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


def relative_residuals(
    s_block: np.ndarray, m_block: np.ndarray, values: np.ndarray, sigma: float
) -> np.ndarray:
    """Relative residuals ‖Sφ − λMφ‖ / (‖Sφ‖ + (|λ| + |σ|)‖Mφ‖) of c pairs (c,).

    ``s_block`` and ``m_block`` (n, c) are Sφ and Mφ (``s_block`` is overwritten by the
    residual vectors), ``values`` (c,) the eigenvalues; the measure of
    :class:`albo.spectrum.Spectrum`.
    """
    s_norms, m_norms = column_norms(s_block), column_norms(m_block)
    s_block -= m_block * values
    return column_norms(s_block) / (s_norms + (np.abs(values) + abs(sigma)) * m_norms)


def zero_count(values: np.ndarray, sigma: float) -> int:
    """How many of the ascending eigenvalues count as zero (see :data:`ZERO_RTOL`)."""
    return int(np.count_nonzero(values <= ZERO_RTOL * max(abs(sigma), np.abs(values).max())))
