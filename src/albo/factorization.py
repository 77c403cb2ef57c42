"""Sparse symmetric positive definite factorizations: the backends and their order.

Every shift-invert eigensolve and implicit heat step factorizes one sparse SPD
matrix (S − σM with σ < 0, or M + hS with h > 0) once and solves with it many
times. Three backends can do it, tried in this order by ``backend="auto"``:

``"cholmod"``
    CHOLMOD's simplicial LDLᵀ through scikit-sparse (the ``fast`` extra; it
    builds against the system package ``libsuitesparse-dev``).
``"cholespy"``
    CHOLMOD's supernodal LLᵀ with METIS ordering, from cholespy's
    self-contained wheels (a core dependency: no system package needed).
``"superlu"``
    SciPy's SuperLU in symmetric mode without pivoting, on the matrix first
    permuted by reverse Cuthill–McKee and then ordered by SuperLU's minimum
    degree on AᵀA + A. Minimum degree alone can be pathologically slow on the
    regular vertex orders of subdivided meshes (a 163,842-vertex icosphere in
    trimesh's order did not finish in 150 s); after the bandwidth-reducing
    permutation it factorizes that matrix in about the time CHOLMOD takes
    (``benchmarks/README.md``, "Factorization backends").

:func:`describe_backend` says which backend runs and how to get a faster one.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import reverse_cuthill_mckee

__all__ = [
    "BACKENDS",
    "Backend",
    "NOT_POSITIVE_DEFINITE",
    "Factorization",
    "NotPositiveDefiniteError",
    "available_backends",
    "describe_backend",
    "factor_spd",
    "resolve_backend",
]

Backend = Literal["cholmod", "cholespy", "superlu"]
#: Every backend, in the order ``backend="auto"`` tries them.
BACKENDS: tuple[Backend, ...] = ("cholmod", "cholespy", "superlu")
#: The Python module each backend needs.
_MODULES = {"cholmod": "sksparse.cholmod", "cholespy": "cholespy", "superlu": "scipy.sparse"}
#: How to install each backend.
_INSTALL = {
    "cholmod": "apt-get install libsuitesparse-dev && pip install 'albo[fast]'",
    "cholespy": "pip install cholespy",
    "superlu": "pip install scipy",
}


#: The message of :class:`NotPositiveDefiniteError`.
NOT_POSITIVE_DEFINITE = (
    "the matrix to factorize (S − σM or M + tS) is not positive definite: the stiffness "
    "matrix is not positive semi-definite or the mass matrix is not positive definite"
)


class NotPositiveDefiniteError(ValueError):
    """The matrix handed to :func:`factor_spd` is not symmetric positive definite."""


@dataclass(frozen=True)
class Factorization:
    """One factorization of a sparse SPD matrix A.

    Attributes
    ----------
    solve : callable
        ``solve(b)`` for b of shape (n,) or (n, c) returns A⁻¹b, same shape, float64.
    backend : {"cholmod", "cholespy", "superlu"}
        The backend that factorized A.
    """

    solve: Callable[[np.ndarray], np.ndarray]
    backend: Backend


def _installed(backend: Backend) -> bool:
    # Importing (not only finding) the module also catches a broken install,
    # e.g. scikit-sparse built against a SuiteSparse that is gone.
    try:
        importlib.import_module(_MODULES[backend])
    except ImportError:
        return False
    return True


def available_backends() -> tuple[Backend, ...]:
    """The backends this installation has, in the order ``"auto"`` tries them.

    Returns
    -------
    tuple of str
        A subsequence of :data:`BACKENDS`; always ends with ``"superlu"``.
    """
    return tuple(backend for backend in BACKENDS if _installed(backend))


def resolve_backend(backend: str = "auto") -> Backend:
    """The backend that ``factor_spd(..., backend=backend)`` will use.

    Parameters
    ----------
    backend : {"auto", "cholmod", "cholespy", "superlu"}, default "auto"
        ``"auto"`` is the first of :data:`BACKENDS` that is installed.

    Returns
    -------
    str
        One of :data:`BACKENDS`.

    Raises
    ------
    ValueError
        If ``backend`` is unknown or not installed (the message says how to install it).
    """
    if backend == "auto":
        return available_backends()[0]
    if backend not in BACKENDS:
        raise ValueError(
            f"unknown factorization backend {backend!r}; choose 'auto' or one of "
            + ", ".join(repr(name) for name in BACKENDS)
        )
    if not _installed(backend):
        raise ValueError(f"the {backend!r} backend is not installed: {_INSTALL[backend]}")
    return backend


def describe_backend(backend: Backend) -> str:
    """One line naming ``backend`` and, when a faster one exists, how to get it.

    Parameters
    ----------
    backend : {"cholmod", "cholespy", "superlu"}

    Returns
    -------
    str
        E.g. ``"sparse Cholesky: SciPy SuperLU (slower; for CHOLMOD: pip install cholespy)"``.
    """
    names = {
        "cholmod": "CHOLMOD (scikit-sparse)",
        "cholespy": "CHOLMOD (cholespy)",
        "superlu": "SciPy SuperLU",
    }
    line = f"sparse factorization: {names[backend]}"
    if backend == "superlu":
        line += f" (slower; for CHOLMOD: {_INSTALL['cholespy']})"
    return line


def _not_positive_definite() -> NotPositiveDefiniteError:
    return NotPositiveDefiniteError(NOT_POSITIVE_DEFINITE)


def _cholmod(matrix: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    from sksparse.cholmod import CholmodNotPositiveDefiniteError, cholesky

    try:
        factor = cholesky(matrix, mode="simplicial")
    except CholmodNotPositiveDefiniteError:
        raise _not_positive_definite() from None
    if not np.all(factor.D() > 0):
        raise _not_positive_definite()
    return factor.solve_A


def _cholespy(matrix: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    import cholespy

    try:
        solver = cholespy.CholeskySolverD(
            matrix.shape[0],
            np.ascontiguousarray(matrix.indptr, dtype=np.int32),
            np.ascontiguousarray(matrix.indices, dtype=np.int32),
            np.ascontiguousarray(matrix.data, dtype=np.float64),
            cholespy.MatrixType.CSC,
        )
    except ValueError:  # "Matrix is not positive definite!"
        raise _not_positive_definite() from None

    def solve(b: np.ndarray) -> np.ndarray:
        rhs = np.ascontiguousarray(b, dtype=np.float64)
        out = np.empty_like(rhs)
        solver.solve(rhs, out)
        return out

    return solve


def _superlu(matrix: sp.csc_matrix) -> Callable[[np.ndarray], np.ndarray]:
    order = reverse_cuthill_mckee(matrix, symmetric_mode=True)
    permuted = sp.csc_matrix(matrix[order][:, order])
    try:
        lu = sla.splu(
            permuted,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
    except RuntimeError:  # SuperLU: "Factor is exactly singular"
        raise _not_positive_definite() from None
    if np.any(lu.U.diagonal() <= 0):
        raise _not_positive_definite()

    def solve(b: np.ndarray) -> np.ndarray:
        rhs = np.asarray(b, dtype=np.float64)
        out = np.empty_like(rhs)
        out[order] = lu.solve(rhs[order])
        return out

    return solve


_FACTORS = {"cholmod": _cholmod, "cholespy": _cholespy, "superlu": _superlu}


def factor_spd(matrix: sp.spmatrix, *, backend: str = "auto") -> Factorization:
    """Factorize a sparse symmetric positive definite matrix once.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (n, n)
        Symmetric positive definite; only its values are used, never reordered
        in the result (``solve`` takes and returns vectors in the input order).
    backend : {"auto", "cholmod", "cholespy", "superlu"}, default "auto"
        See the module docstring; ``"auto"`` takes the first one installed.

    Returns
    -------
    Factorization
        ``solve`` and the backend's name.

    Raises
    ------
    NotPositiveDefiniteError
        If the matrix is not positive definite (a ``ValueError``).
    ValueError
        If ``backend`` is unknown or not installed.
    """
    name = resolve_backend(backend)
    return Factorization(solve=_FACTORS[name](sp.csc_matrix(matrix)), backend=name)
