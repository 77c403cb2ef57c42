"""Generalized eigenpairs S φ = λ M φ of a Laplace-Beltrami operator.

:func:`eigen` returns the ``k`` smallest eigenpairs of an
:class:`albo.operators.Operator` as a :class:`Spectrum`: eigenvalues ascending,
eigenvectors M-orthonormal (ΦᵀMΦ = I), each pair with its relative residual.

Method (SPEC §6): shift-invert around a small negative shift σ, chosen relative
to the operator's own eigenvalue scale so that meshes in any unit behave alike.
S − σM is then symmetric positive definite and is factorized **once** with a
sparse Cholesky factorization (CHOLMOD through scikit-sparse when the ``fast``
extra is installed, SciPy's SuperLU in symmetric mode otherwise). The factor
drives a thick-restart block Lanczos iteration (default; ARPACK and dense LAPACK
are alternatives, see ``solver`` in :func:`eigen`), whose output is then
M-orthonormalized (Rayleigh-Ritz if needed), sign-normalized and checked.
``benchmarks/README.md`` compares it with SciPy's and LaPy's eigsh.
"""

from __future__ import annotations

import json
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.linalg.blas as blas
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import connected_components
from threadpoolctl import threadpool_limits

from albo.factorization import factor_spd
from albo.mesh import MeshLike, as_mesh, read_only
from albo.operators import OperatorLike, as_operator

__all__ = ["Spectrum", "SpectrumWarning", "eigen", "factorize", "shift_for"]

#: Eigenvalues at most this fraction of max(|σ|, largest |λ| returned) count as zero.
ZERO_RTOL = 1e-8
#: A zero pair is not reported above ``tol`` while its residual is within this factor of
#: the floor: the residual that the exact null vector (the M-normalized indicator of its
#: component) has in floating point. The floor is ≈ ε·λ_max/|σ| and grows with the mesh
#: (6e-10 at 50k vertices, 1.8e-9 at 164k), so that a fine mesh would otherwise always warn.
ZERO_FLOOR_FACTOR = 4.0
#: The floor is used only when S annihilates the indicators to this relative level
#: (a Laplacian: S·1 = 0); for other pencils the zero pairs are held to ``tol``.
NULL_VECTOR_RTOL = 1e-6
#: σ = −SHIFT_FRACTION · (mean diagonal of S) / (1ᵀM1): a small fraction of λ₁'s scale.
SHIFT_FRACTION = 1e-2
#: Below this many active vertices (or when k is a large part of them) solve densely.
DENSE_LIMIT = 500
#: Tolerance on ‖ΦᵀMΦ − I‖_max above which the basis is re-orthonormalized.
ORTHONORMALITY_TOL = 1e-12
#: Block Lanczos: block width (smallest, pairs per 4 extra columns, largest; see
#: :func:`_block_width`), growth of the basis beyond the kept Ritz vectors (as a
#: fraction of their number), restart limit, seed of the fixed start block, and the
#: squared relative norm below which a new Krylov direction counts as lost rank.
BLOCK_SIZE = 6
PAIRS_PER_WIDTH_STEP = 75
MAX_BLOCK_SIZE = 16
BASIS_GROWTH = 0.75
MAX_RESTARTS = 100
START_SEED = 20140906
RANK_RTOL = 1e-28
#: Block Lanczos convergence: the Krylov-residual pre-test is KRYLOV_RTOL · tol, and every
#: pair's relative residual (estimated from the Lanczos relation) must be ≤ ACCEPT_FRACTION · tol.
KRYLOV_RTOL = 1e-2
ACCEPT_FRACTION = 0.5
#: BLAS threads while a solver runs and its output is checked: the iteration's hundreds
#: of small BLAS calls (b = 6 columns) each wait on a barrier of all BLAS threads, which
#: on a loaded machine costs far more than a second thread gains (michael0, k = 100:
#: 6–44 s with 2 threads vs 3 s with 1, see benchmarks/README.md); small dense LAPACK
#: problems (the "dense" solver) gain nothing from threads either.
SOLVER_BLAS_THREADS = 1
#: Rows per chunk when the basis is rotated onto Ritz vectors in place at a restart
#: (and when ΦᵀMΦ is summed); columns per chunk when the returned pairs are checked.
ROTATION_ROWS = 2048
CHECK_COLUMNS = 16

Solve = Callable[[np.ndarray], np.ndarray]


class SpectrumWarning(UserWarning):
    """A spectrum that is usable but deserves attention (components, residuals)."""


@dataclass(frozen=True, eq=False)
class Spectrum:
    """The k smallest eigenpairs of S φ = λ M φ.

    Attributes
    ----------
    values : numpy.ndarray, shape (k,)
        Eigenvalues λ, ascending, in units of 1 / length² (for the cotangent
        operator on a mesh measured in metres: m⁻²).
    vectors : numpy.ndarray, shape (n, k)
        Eigenvectors as columns, M-orthonormal: ``vectors.T @ M @ vectors = I``.
        With Dirichlet boundary conditions they are exactly zero on the boundary.
    residuals : numpy.ndarray, shape (k,)
        Relative residual of every pair,
        ‖Sφ − λMφ‖₂ / (‖Sφ‖₂ + (|λ| + |σ|)‖Mφ‖₂) (dimensionless); the |σ| term
        only matters for (near-)zero eigenvalues, where it keeps the ratio finite.
    params : dict
        JSON-serializable record of what produced the spectrum: the operator's
        params under ``"operator"``, and ``k``, ``sigma``, ``boundary``,
        ``solver``, ``factorization``, ``tol``, ``n_components``, ``n_zero``,
        ``zero_residual_floor`` (the residual of the exact null vectors in floating
        point, see :data:`ZERO_FLOOR_FACTOR`).
    """

    values: np.ndarray
    vectors: np.ndarray
    residuals: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # read-only float copies: the caller's arrays stay writeable and cannot alter this
        values, vectors, residuals = (
            read_only(np.array(array, dtype=np.float64, ndmin=1))
            for array in (self.values, self.vectors, self.residuals)
        )
        values, residuals = values.reshape(-1), residuals.reshape(-1)
        if vectors.ndim != 2 or vectors.shape[1] != len(values):
            raise ValueError(
                f"vectors must have shape (n, {len(values)}) to match {len(values)} values, "
                f"got {vectors.shape}"
            )
        if len(residuals) != len(values):
            raise ValueError(f"need one residual per eigenvalue, got {len(residuals)}")
        if np.any(np.diff(values) < 0):
            raise ValueError("eigenvalues must be sorted ascending")
        for name, array in (("values", values), ("vectors", vectors), ("residuals", residuals)):
            if not np.all(np.isfinite(array)):
                raise ValueError(f"spectrum {name} contain NaN or infinite entries")
            object.__setattr__(self, name, array)
        object.__setattr__(self, "params", dict(self.params))

    @property
    def k(self) -> int:
        """Number of eigenpairs."""
        return len(self.values)

    @property
    def n(self) -> int:
        """Number of vertices (rows of ``vectors``)."""
        return self.vectors.shape[0]

    @property
    def zero_mask(self) -> np.ndarray:
        """Boolean mask (k,) of the eigenvalues that are numerically zero.

        ``params["n_zero"]`` (set by :func:`eigen`, which knows the shift) is used
        when present; otherwise λ ≤ 1e-8 · max|λ| counts as zero.
        """
        if "n_zero" in self.params:
            return read_only(np.arange(self.k) < int(self.params["n_zero"]))
        return read_only(self.values <= ZERO_RTOL * np.abs(self.values).max())

    def head(self, k: int) -> Spectrum:
        """The first ``k`` eigenpairs as a new :class:`Spectrum`."""
        if not 1 <= k <= self.k:
            raise ValueError(f"k must be in [1, {self.k}], got {k}")
        params = dict(self.params, k=k)
        if "n_zero" in params:
            params["n_zero"] = min(int(params["n_zero"]), k)
        return Spectrum(self.values[:k], self.vectors[:, :k], self.residuals[:k], params)

    def save(self, path: str | os.PathLike) -> None:
        """Write the spectrum to an ``.npz`` file (keys values, vectors, residuals, params).

        ``params`` is stored as JSON text; read the file back with :meth:`load`.
        """
        with open(path, "wb") as handle:
            np.savez(
                handle,
                values=self.values,
                vectors=self.vectors,
                residuals=self.residuals,
                params=np.array(json.dumps(self.params)),
            )

    @classmethod
    def load(cls, path: str | os.PathLike) -> Spectrum:
        """Read a spectrum written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as data:
            missing = {"values", "vectors", "residuals", "params"} - set(data.files)
            if missing:
                raise ValueError(f"{path} is not an albo spectrum file: missing {sorted(missing)}")
            return cls(
                data["values"],
                data["vectors"],
                data["residuals"],
                json.loads(str(data["params"])),
            )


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


#: ``factorization`` values of :func:`eigen` and :func:`factorize` → backend of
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
        If the matrix is not positive definite, or the backend is unknown or not
        installed.
    """
    if factorization not in FACTORIZATIONS:
        raise ValueError(
            "factorization must be one of "
            + ", ".join(repr(name) for name in FACTORIZATIONS)
            + f", got {factorization!r}"
        )
    factor = factor_spd(matrix, backend=FACTORIZATIONS[factorization])
    return factor.solve, factor.backend


def _start_vector(n: int) -> np.ndarray:
    """Fixed pseudo-random start vector (never the constant: it is an eigenvector)."""
    return np.random.default_rng(START_SEED).standard_normal(n)


MassProduct = Callable[[np.ndarray], np.ndarray]


def _lumped_diagonal(mass: sp.csr_matrix) -> np.ndarray | None:
    """M's diagonal (n,) when M is diagonal (lumped masses), else None."""
    diagonal = mass.diagonal()
    return diagonal if mass.nnz == np.count_nonzero(diagonal) else None


def _mass_product(mass: sp.csr_matrix) -> MassProduct:
    """X ↦ MX, elementwise when M is diagonal (lumped masses)."""
    diagonal = _lumped_diagonal(mass)
    if diagonal is None:
        return lambda block: mass @ block
    return lambda block: diagonal[:, None] * block


def _unit(block: np.ndarray) -> np.ndarray:
    """The identity as a :data:`MassProduct` (the mass of a symmetrically scaled pencil)."""
    return block


def _working_pencil(
    shifted: sp.csr_matrix, mass: sp.csr_matrix
) -> tuple[sp.csr_matrix, MassProduct, np.ndarray | None]:
    """The pencil (A, B) the block Lanczos iteration runs on, and its row weights w.

    With a diagonal M = W², A = W⁻¹(S − σM)W⁻¹ and B = I: the eigenvectors are
    y = Wφ, every inner product is Euclidean and no mass product is ever taken
    (the iteration would otherwise multiply by M six times per block). Otherwise
    A = S − σM, B = M and w is None. In original units, (S − σM)φ = W·Ay and
    Mφ = W·By for φ = W⁻¹y.
    """
    diagonal = _lumped_diagonal(mass)
    if diagonal is None:
        return shifted, _mass_product(mass), None
    weights = np.sqrt(diagonal)
    scaled = sp.csr_matrix(shifted, copy=True)
    rows = np.repeat(np.arange(scaled.shape[0]), np.diff(scaled.indptr))
    scaled.data /= weights[rows] * weights[scaled.indices]
    return scaled, _unit, weights


def _m_orthonormalize(
    block: np.ndarray,
    times_mass: MassProduct,
    basis: np.ndarray,
    rng: np.random.Generator,
    recent: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split ``block`` (n, b) as ``basis @ h + q @ r``, q M-orthonormal and M-orthogonal to basis.

    Block classical Gram-Schmidt against the M-orthonormal ``basis`` (n, j):
    with ``recent`` > 0, first against its last ``recent`` columns (the
    three-term block Lanczos recurrence), then one full pass; otherwise two
    full passes ("twice is enough"). Then an eigen-decomposition of the
    block's Gram matrix (which detects lost rank) and a Cholesky
    re-orthonormalization: skipping the second normalization leaves ‖QᵀMQ − I‖
    at a few ε instead of one, which the zero eigenvalue's residual amplifies by
    λ_max/|σ| (KIDS 0001: 4e-9 → 1.3e-8). Directions lost to rank deficiency are
    replaced by fresh random directions with zero coupling (rows of r are zero).
    ``block`` is overwritten when it is Fortran-ordered.
    """
    n, width = block.shape
    j = basis.shape[1]
    coefficients = np.zeros((j, width))
    remainder = np.asfortranarray(block)
    mass_remainder = times_mass(remainder)
    scale = float(np.einsum("ij,ij->j", remainder, mass_remainder).max())
    for index, start in enumerate((j - recent, 0) if recent else (0, 0)):
        part = basis[:, start:]
        if index:
            mass_remainder = times_mass(remainder)
        projection = (mass_remainder.T @ part).T
        remainder = blas.dgemm(-1.0, part, projection, 1.0, remainder, overwrite_c=True)
        coefficients[start:] += projection
    gram = remainder.T @ times_mass(remainder)
    spread, directions = scipy.linalg.eigh(0.5 * (gram + gram.T))
    kept = spread > RANK_RTOL * scale
    q = blas.dgemm(1.0, remainder, directions[:, kept] / np.sqrt(spread[kept]))
    r = np.sqrt(spread[kept])[:, None] * directions[:, kept].T
    if not np.all(kept):
        fresh = rng.standard_normal((n, width - q.shape[1]))
        span = np.hstack([basis, q])
        for _ in range(2):
            fresh -= span @ (span.T @ times_mass(fresh))
        q = np.hstack([q, fresh])
        r = np.vstack([r, np.zeros((width - r.shape[0], width))])
    gram = q.T @ times_mass(q)
    lower = scipy.linalg.cholesky(0.5 * (gram + gram.T), lower=True)
    q = blas.dtrsm(1.0, lower, q, side=1, lower=1, trans_a=1, overwrite_b=True)
    return coefficients, q, lower.T @ r


def _rotate_in_place(basis: np.ndarray, size: int, rotation: np.ndarray) -> None:
    """Overwrite ``basis[:, :c]`` by ``basis[:, :size] @ rotation`` (rotation: (size, c)).

    Row chunk by row chunk (each chunk is read in full before it is written), so
    the product needs no (n, keep) temporary and each chunk stays in cache.
    """
    columns = rotation.shape[1]
    for start in range(0, basis.shape[0], ROTATION_ROWS):
        rows = slice(start, start + ROTATION_ROWS)
        basis[rows, :columns] = basis[rows, :size] @ rotation


def _block_width(k: int) -> int:
    """Block width for ``k`` pairs: 6 up to k = 112, then 4·round(k/75), at most 16.

    A wider block needs more solved columns in all, but each block solve and each
    re-orthogonalization pass reads the factor and the basis once for all its columns,
    and the basis grows with k: michael0 (CPU s, BLAS 1 thread, single runs) k = 100:
    b = 6 3.7, 8 3.6, 12 4.6; k = 200: 6 8.7, 8 6.7, 12 6.4; k = 300: 6 14.5, 8 11.9,
    10 11.9, 12 10.6, 16 10.3, 24 14.9. Multiples of 4 because CHOLMOD's simplicial solves take
    right-hand sides 4 at a time (10 columns cost as much as 12).
    """
    return min(MAX_BLOCK_SIZE, max(BLOCK_SIZE, 4 * round(k / PAIRS_PER_WIDTH_STEP)))


def _solve_block_lanczos(
    shifted: sp.csr_matrix,
    mass: sp.csr_matrix,
    k: int,
    sigma: float,
    tol: float,
    factorization: str,
) -> tuple[np.ndarray, str]:
    """Thick-restart block Lanczos on the shift-inverted operator (S − σM)⁻¹M.

    The operator is self-adjoint in the M-inner product, so an M-orthonormal
    block Krylov basis V gives the projected matrix T = VᵀM(S − σM)⁻¹MV.
    Each expansion is one block solve with the Cholesky factor, the block
    three-term recurrence and one full BLAS-3 re-orthogonalization pass; when
    the basis is full, the ``keep`` Ritz vectors of largest Ritz value θ
    (smallest λ = σ + 1/θ) are kept with the next Krylov block (Krylov-Schur
    restart; the first block after a restart couples to all of them and is
    orthogonalized twice in full). Blocks find multiple eigenvalues
    (symmetric shapes) that single-vector Lanczos can miss, and BLAS-3 passes
    read the basis once per block instead of once per vector.

    Convergence, at a full basis: a cheap pre-test on the Krylov residual
    ‖(S − σM)⁻¹My − θy‖_M ≤ :data:`KRYLOV_RTOL`·tol·θ, then the relative
    residual of every pair in the sense of :class:`Spectrum` must be at most
    :data:`ACCEPT_FRACTION`·tol. From the Lanczos relation
    (S − σM)⁻¹MV = VT + Q·C (Q the next block, C its coupling),
    Sy − λMy = −(S − σM)Qt/θ for a Ritz pair (θ, y = Vs), t = Cs, so the
    residual norm needs only (S − σM)Q (n, b), not S applied to the k Ritz
    vectors; the Krylov pre-test alone is not enough at small k, where
    (S − σM) amplifies the residual direction far more than λ does.

    With lumped (diagonal) masses the iteration runs on the symmetrically
    scaled pencil of :func:`_working_pencil`, where M is the identity.

    Parameters
    ----------
    shifted : scipy.sparse.csr_matrix, shape (n, n)
        S − σM, symmetric positive definite.
    mass : scipy.sparse.csr_matrix, shape (n, n)
        M.
    k : int
        Number of eigenpairs.
    sigma : float
        The shift σ < 0 (units of λ).
    tol : float
        Largest acceptable relative residual of a returned pair.
    factorization : str
        Passed to :func:`factorize`.

    Returns
    -------
    vectors : numpy.ndarray, shape (n, k)
        Ritz vectors of the eigenvalues λ = σ + 1/θ in ascending order, M-orthonormal
        to rounding. After :data:`MAX_RESTARTS` restarts without convergence, the
        current (unconverged) pairs.
    backend : str
        The factorization used ("cholmod" or "superlu").
    """
    n = mass.shape[0]
    width = _block_width(k)
    working, times_mass, weights = _working_pencil(shifted, mass)
    solve, backend = factorize(working, factorization)

    def in_original_units(block: np.ndarray) -> np.ndarray:
        return block if weights is None else weights[:, None] * block

    def mass_norms(vectors: np.ndarray) -> np.ndarray:
        """‖Mφ‖₂ of every column of the (working) vectors, in original units."""
        if weights is None:
            return _column_norms(times_mass(vectors))
        return np.sqrt(np.einsum("ij,ij,i->j", vectors, vectors, weights**2))

    keep = width * int(np.ceil((k + 2 * width) / width))
    size = keep + width * max(2, int(np.ceil(BASIS_GROWTH * keep / width)))
    if size + width > n:
        raise ValueError(f"block Lanczos needs more than {size + width} vertices, got {n}")
    rng = np.random.default_rng(START_SEED)
    storage = np.empty(n * (size + width))
    basis = storage.reshape((n, size + width), order="F")
    projected = np.zeros((size, size))
    _, basis[:, :width], _ = _m_orthonormalize(
        rng.standard_normal((n, width)), times_mass, basis[:, :0], rng
    )
    filled, recent = width, 0
    for _ in range(MAX_RESTARTS):
        while True:
            current = slice(filled - width, filled)
            expanded = solve(times_mass(basis[:, current]))
            coefficients, basis[:, filled : filled + width], coupling = _m_orthonormalize(
                expanded, times_mass, basis[:, :filled], rng, recent
            )
            projected[:filled, current] = coefficients
            recent = min(filled, 2 * width)
            if filled == size:
                break
            projected[filled : filled + width, current] = coupling
            filled += width
        theta, ritz = scipy.linalg.eigh(0.5 * (projected + projected.T))
        theta, ritz = theta[::-1], ritz[:, ::-1]
        tail = coupling @ ritz[size - width : size]
        krylov = np.linalg.norm(tail[:, :k], axis=0)
        _rotate_in_place(basis, size, ritz[:, :keep])
        if np.all(krylov <= KRYLOV_RTOL * tol * np.abs(theta[:k])):
            values = sigma + 1.0 / theta[:k]
            residuals = _ritz_residuals(
                in_original_units(working @ basis[:, size : size + width]),
                tail[:, :k],
                theta[:k],
                values,
                mass_norms(basis[:, :k]),
                sigma,
            )
            if np.all(residuals <= ACCEPT_FRACTION * tol):
                break
        basis[:, keep : keep + width] = basis[:, size : size + width]
        projected[:] = 0.0
        projected[np.arange(keep), np.arange(keep)] = theta[:keep]
        projected[keep : keep + width, :keep] = tail[:, :keep]
        projected[:keep, keep : keep + width] = tail[:, :keep].T
        filled, recent = keep + width, 0
    # The Ritz vectors are basis[:, :k], the head of ``storage``: shrinking it in place
    # (a realloc) needs neither a copy nor fresh memory, whose first touch is what an
    # (n, k) result costs most on some machines (michael0, k = 100, on a virtual
    # machine here: ≈ 0.15 s, against 0.01 s for a copy within touched memory). While
    # any view of ``storage`` is alive, resize refuses, and the columns are copied.
    del basis
    try:
        storage.resize(n * k)
    except ValueError:
        storage = np.array(storage[: n * k])
    vectors = storage.reshape((n, k), order="F")
    _refine_null_vectors(vectors, _zero_count(sigma + 1.0 / theta[:k], sigma), solve, times_mass)
    if weights is not None:
        vectors /= weights[:, None]
    return vectors, backend


def _zero_count(values: np.ndarray, sigma: float) -> int:
    """How many of the ascending eigenvalues count as zero (see :data:`ZERO_RTOL`)."""
    return int(np.count_nonzero(values <= ZERO_RTOL * max(abs(sigma), np.abs(values).max())))


def _refine_null_vectors(
    vectors: np.ndarray, zero: int, solve: Solve, times_mass: MassProduct
) -> None:
    """One inverse-iteration step, in place, for the Ritz vectors of zero eigenvalues.

    A zero pair's relative residual is measured against |σ|‖Mφ‖, so an ε-sized trace of a
    high eigenvector in φ (rounding in the basis) shows up multiplied by λ_max/|σ|
    (KIDS 0001: 1e-8 with a few ε of non-orthogonality). One solve with the factor damps
    every trace of eigenvalue λ by |σ|/(λ − σ), bringing the residual to its
    floating-point floor, for a few milliseconds; the null block is then M-orthonormalized
    again. The ``zero`` null vectors are the leading columns (largest θ).
    """
    if zero == 0:
        return
    refined = np.asfortranarray(solve(times_mass(vectors[:, :zero])))
    gram = refined.T @ times_mass(refined)
    lower = scipy.linalg.cholesky(0.5 * (gram + gram.T), lower=True)
    vectors[:, :zero] = blas.dtrsm(1.0, lower, refined, side=1, lower=1, trans_a=1)


def _ritz_residuals(
    shifted_next: np.ndarray,
    tail: np.ndarray,
    theta: np.ndarray,
    values: np.ndarray,
    mass_norms: np.ndarray,
    sigma: float,
) -> np.ndarray:
    """Upper estimate of the relative residuals of Ritz pairs from the Lanczos relation.

    Parameters
    ----------
    shifted_next : numpy.ndarray, shape (n, b)
        (S − σM)Q for the next Krylov block Q.
    tail : numpy.ndarray, shape (b, k)
        Coupling of every Ritz vector to Q (t = Cs).
    theta, values : numpy.ndarray, shape (k,)
        Ritz values θ of the shift-inverted operator and λ = σ + 1/θ.
    mass_norms : numpy.ndarray, shape (k,)
        ‖My‖₂ of every Ritz vector y (M-normalized).
    sigma : float
        The shift σ.

    Returns
    -------
    numpy.ndarray, shape (k,)
        ‖r‖ / ((2|λ| + |σ|)‖My‖ − ‖r‖) with ‖r‖ = ‖(S − σM)Qt‖/θ: an upper bound of
        ‖Sy − λMy‖ / (‖Sy‖ + (|λ| + |σ|)‖My‖), since ‖Sy‖ ≥ |λ|‖My‖ − ‖r‖
        (infinite when the bound is void).
    """
    gram = shifted_next.T @ shifted_next
    numerator = np.sqrt(np.maximum(np.einsum("ji,jl,li->i", tail, gram, tail), 0.0)) / theta
    denominator = (2.0 * np.abs(values) + abs(sigma)) * mass_norms - numerator
    positive = np.maximum(denominator, np.finfo(np.float64).tiny)
    return np.where(denominator > 0, numerator / positive, np.inf)


def _solve_arpack(
    stiffness: sp.csr_matrix, mass: sp.csr_matrix, k: int, sigma: float, solve: Solve, tol: float
) -> np.ndarray:
    """Eigenvectors (n, k) by shift-invert implicitly restarted Lanczos (ARPACK) on the factor."""
    n = stiffness.shape[0]
    inverse = sla.LinearOperator((n, n), matvec=solve, matmat=solve, dtype=np.float64)
    _, vectors = sla.eigsh(
        stiffness,
        k=k,
        M=mass,
        sigma=sigma,
        OPinv=inverse,
        mode="normal",
        v0=_start_vector(n),
        ncv=min(n, int(1.5 * k) + 1),
        tol=tol,
    )
    return vectors


def _solve_dense(stiffness: sp.csr_matrix, mass: sp.csr_matrix, k: int) -> np.ndarray:
    """Eigenvectors (n, k) from LAPACK's generalized symmetric solver (small problems)."""
    return scipy.linalg.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1])[1]


def _finalize(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    vectors: np.ndarray,
    sigma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M-orthonormalize, take Rayleigh quotients, sort, fix signs and measure residuals.

    If ‖ΦᵀMΦ − I‖_max exceeds :data:`ORTHONORMALITY_TOL`, a Rayleigh-Ritz step
    on span(Φ) restores M-orthonormality. Eigenvalues are returned as the
    Rayleigh quotients φᵀSφ, and each vector's largest-magnitude entry is made
    positive (on a tie between +a and −a, +a stays). Residuals are
    ‖Sφ − λMφ‖ / (‖Sφ‖ + (|λ| + |σ|)‖Mφ‖) per column. ``vectors`` (n, k) is
    overwritten; the products with S and M are taken :data:`CHECK_COLUMNS`
    columns at a time, so no (n, k) temporary is made.
    """
    times_mass = _mass_product(mass)
    gram = _mass_gram(vectors, mass)
    if np.abs(gram - np.eye(len(gram))).max() > ORTHONORMALITY_TOL:
        upper = scipy.linalg.cholesky(0.5 * (gram + gram.T))
        vectors = scipy.linalg.solve_triangular(upper, vectors.T, trans="T").T
        projected = vectors.T @ (stiffness @ vectors)
        vectors = vectors @ scipy.linalg.eigh(0.5 * (projected + projected.T))[1]
    k = vectors.shape[1]
    values, s_norms, m_norms, r_norms = np.empty((4, k))
    for start in range(0, k, CHECK_COLUMNS):
        columns = slice(start, start + CHECK_COLUMNS)
        block = np.ascontiguousarray(vectors[:, columns])
        s_block, m_block = stiffness @ block, times_mass(block)
        values[columns] = np.einsum("ij,ij->j", block, s_block)
        s_norms[columns], m_norms[columns] = _column_norms(s_block), _column_norms(m_block)
        m_block *= values[columns]
        s_block -= m_block
        r_norms[columns] = _column_norms(s_block)
    order = np.argsort(values, kind="stable")
    if np.any(order != np.arange(k)):
        values, vectors = values[order], vectors[:, order]
        s_norms, m_norms, r_norms = s_norms[order], m_norms[order], r_norms[order]
    vectors *= np.where(vectors.max(axis=0) >= -vectors.min(axis=0), 1.0, -1.0)
    return values, vectors, r_norms / (s_norms + (np.abs(values) + abs(sigma)) * m_norms)


def _mass_gram(vectors: np.ndarray, mass: sp.csr_matrix) -> np.ndarray:
    """ΦᵀMΦ (k, k); with a diagonal M in row chunks, without an (n, k) temporary."""
    diagonal = _lumped_diagonal(mass)
    if diagonal is None:
        return vectors.T @ (mass @ vectors)
    gram = np.zeros((vectors.shape[1], vectors.shape[1]))
    for start in range(0, vectors.shape[0], ROTATION_ROWS):
        rows = slice(start, start + ROTATION_ROWS)
        gram += (diagonal[rows, None] * vectors[rows]).T @ vectors[rows]
    return gram


def _column_norms(block: np.ndarray) -> np.ndarray:
    """Euclidean norm of every column of ``block`` without an (n, k) temporary."""
    return np.sqrt(np.einsum("ij,ij->j", block, block))


def _boundary_vertices(
    n: int, mesh: MeshLike | None, boundary_vertices: np.ndarray | None
) -> np.ndarray:
    """Sorted unique boundary vertex indices for Dirichlet conditions."""
    if boundary_vertices is None and mesh is None:
        raise ValueError(
            "boundary='dirichlet' needs the boundary: pass mesh=... (boundary edges are "
            "taken from it) or boundary_vertices=... (vertex indices)"
        )
    if boundary_vertices is None:
        mesh = as_mesh(mesh)
        if mesh.n_vertices != n:
            raise ValueError(f"mesh has {mesh.n_vertices} vertices but the operator has {n}")
        boundary_vertices = mesh.boundary_edges.reshape(-1)
    indices = np.unique(np.asarray(boundary_vertices).reshape(-1))
    if indices.size and not np.issubdtype(indices.dtype, np.integer):
        raise ValueError("boundary_vertices must be integer vertex indices")
    if indices.size and (indices[0] < 0 or indices[-1] >= n):
        raise ValueError(f"boundary_vertices must lie in [0, {n - 1}]")
    if indices.size == 0:
        raise ValueError(
            "boundary='dirichlet' but the mesh has no boundary vertex; use boundary='neumann'"
        )
    return indices.astype(np.int64)


def _components(stiffness: sp.csr_matrix) -> tuple[int, np.ndarray]:
    """Connected components of the graph of S's non-zero off-diagonal entries."""
    pattern = sp.csr_matrix(stiffness, copy=True)
    pattern.eliminate_zeros()
    return connected_components(pattern, directed=False)


def _describe_components(labels: np.ndarray, which: np.ndarray) -> str:
    sizes = np.bincount(labels)
    first = np.unique(labels, return_index=True)[1]
    return "; ".join(f"component {c}: {sizes[c]} vertices (e.g. vertex {first[c]})" for c in which)


def _operator_matrices(op: OperatorLike) -> tuple[sp.csr_matrix, sp.csr_matrix, dict[str, Any]]:
    operator = as_operator(op)
    stiffness, mass, params = operator.stiffness, operator.mass, dict(operator.params)
    stiffness, mass = (
        sp.csr_matrix(stiffness, dtype=np.float64),
        sp.csr_matrix(mass, dtype=np.float64),
    )
    n = stiffness.shape[0]
    if stiffness.shape != (n, n) or mass.shape != (n, n):
        raise ValueError(
            f"S and M must be square and equal-sized, got {stiffness.shape}, {mass.shape}"
        )
    for name, matrix in (("stiffness", stiffness), ("mass", mass)):
        if not np.all(np.isfinite(matrix.data)):
            raise ValueError(f"the {name} matrix has NaN or infinite entries")
    if np.any(mass.diagonal() <= 0):
        bad = int(np.count_nonzero(mass.diagonal() <= 0))
        raise ValueError(
            f"the mass matrix has {bad} non-positive diagonal entries (isolated or "
            "degenerate vertices); repair the mesh (albo.load_mesh(..., repair=True))"
        )
    return stiffness, mass, params


def eigen(
    op: OperatorLike,
    k: int = 100,
    *,
    sigma: float | None = None,
    boundary: str = "neumann",
    mesh: MeshLike | None = None,
    boundary_vertices: np.ndarray | None = None,
    tol: float = 1e-8,
    solver: str = "auto",
    factorization: str = "auto",
) -> Spectrum:
    """The ``k`` smallest eigenpairs of S φ = λ M φ.

    Parameters
    ----------
    op : Operator or tuple (S, M)
        The operator: ``op.stiffness`` S (n, n) symmetric PSD, ``op.mass`` M (n, n) SPD.
    k : int, default 100
        Number of eigenpairs (1 ≤ k ≤ number of free vertices).
    sigma : float, optional
        Shift (units of λ, 1/length²), must be < 0. Default :func:`shift_for`:
        −1 % of the operator's eigenvalue scale.
    boundary : {"neumann", "dirichlet"}, default "neumann"
        Natural (Neumann) boundary conditions, or φ = 0 on boundary vertices.
    mesh : Mesh-like, optional
        With ``boundary="dirichlet"``: the mesh whose boundary edges give the
        boundary vertices (the operator does not store its mesh).
    boundary_vertices : array_like of int, optional
        With ``boundary="dirichlet"``: the boundary vertex indices (instead of ``mesh``).
    tol : float, default 1e-8
        Largest acceptable relative residual (see :class:`Spectrum`); a
        :class:`SpectrumWarning` is issued for pairs above it.
    solver : {"auto", "block", "arpack", "dense"}, default "auto"
        "block": thick-restart block Lanczos on (S − σM)⁻¹M with block solves
        and BLAS-3 re-orthogonalization (the default, see
        ``benchmarks/README.md``); "arpack": SciPy's ``eigsh`` with the
        Cholesky factor as ``OPinv`` and 1.5k + 1 Lanczos vectors;
        "dense": LAPACK on dense matrices ("auto" picks it when there are
        at most 500 free vertices or fewer than 4k).
    factorization : {"auto", "cholmod", "cholespy", "scipy", "superlu"}, default "auto"
        Sparse factorization of S − σM (:func:`factorize`): the first of CHOLMOD
        through scikit-sparse, CHOLMOD through cholespy, SciPy SuperLU that is
        installed; ``params["factorization"]`` names the one used.

    Returns
    -------
    Spectrum
        values (k,) ascending, vectors (n, k) M-orthonormal, residuals (k,), params.

    Warns
    -----
    SpectrumWarning
        If the operator has several connected components (one zero eigenvalue
        each; the message names them), if the number of zero eigenvalues found
        differs from the number of components, or if a residual exceeds ``tol``
        (for a zero pair: exceeds both ``tol`` and :data:`ZERO_FLOOR_FACTOR` times
        what the exact null vector reaches in floating point).

    Notes
    -----
    Deterministic: the Krylov start vector is fixed, and each eigenvector's
    largest-magnitude entry is made positive. Eigenvectors of multiple
    eigenvalues span the right space but their basis is arbitrary.

    BLAS runs on :data:`SOLVER_BLAS_THREADS` (1) thread inside this call (through
    threadpoolctl; the caller's setting is restored on return): the solvers make
    hundreds of small BLAS calls, for which extra threads cost more than they gain.
    """
    stiffness, mass, operator_params = _operator_matrices(op)
    n = stiffness.shape[0]
    if boundary not in {"neumann", "dirichlet"}:
        raise ValueError(f"boundary must be 'neumann' or 'dirichlet', got {boundary!r}")
    if solver not in {"auto", "block", "arpack", "dense"}:
        raise ValueError(f"solver must be 'auto', 'block', 'arpack' or 'dense', got {solver!r}")
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    n_components, labels = _components(stiffness)
    free = np.ones(n, dtype=bool)
    if boundary == "dirichlet":
        free[_boundary_vertices(n, mesh, boundary_vertices)] = False
    free_components = np.setdiff1d(np.arange(n_components), labels[~free])
    active = np.flatnonzero(free)
    if isinstance(k, bool) or int(k) != k or not 1 <= k <= len(active):
        raise ValueError(f"k must be an integer in [1, {len(active)}] (free vertices), got {k}")
    k = int(k)
    if len(active) == n:
        s_active, m_active = stiffness, mass
    else:
        s_active, m_active = stiffness[active][:, active], mass[active][:, active]
    sigma = shift_for(stiffness, mass) if sigma is None else float(sigma)
    if not sigma < 0:
        raise ValueError(f"sigma must be negative (S − σM must be positive definite), got {sigma}")
    if solver == "auto":
        solver = "dense" if len(active) <= max(DENSE_LIMIT, 4 * k) else "block"
    backend = "lapack"
    with threadpool_limits(limits=SOLVER_BLAS_THREADS, user_api="blas"):
        if solver == "dense":
            reduced = _solve_dense(s_active, m_active, k)
        else:
            shifted = s_active - sigma * m_active
            if solver == "block":
                reduced, backend = _solve_block_lanczos(
                    shifted, m_active, k, sigma, tol, factorization
                )
            else:
                solve, backend = factorize(shifted, factorization)
                reduced = _solve_arpack(s_active, m_active, k, sigma, solve, 1e-2 * tol)
        values, reduced, residuals = _finalize(s_active, m_active, reduced, sigma)
    if len(active) == n:
        vectors = reduced
    else:
        vectors = np.zeros((n, k))
        vectors[active] = reduced
    n_zero = _zero_count(values, sigma)
    floor = _null_vector_floor(s_active, m_active, labels[active], free_components, sigma)
    _check(values, residuals, tol, n_zero, labels, free_components, boundary, floor)
    params = {
        "operator": operator_params,
        "k": k,
        "sigma": sigma,
        "boundary": boundary,
        "solver": solver,
        "factorization": backend,
        "tol": tol,
        "n_components": int(n_components),
        "n_zero": n_zero,
        "zero_residual_floor": floor,
        "n_boundary_vertices": int(n - len(active)),
    }
    return Spectrum(values, vectors, residuals, params)


def _null_vector_floor(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    labels: np.ndarray,
    components: np.ndarray,
    sigma: float,
) -> float:
    """Largest relative residual of the exact null vectors in floating point (0 if none).

    The null vectors are the M-normalized indicators of the ``components`` (labels (n,)
    of the free vertices); their residual ‖Sv‖ / (‖Sv‖ + |σ|‖Mv‖) is what rounding leaves
    of S·v = 0. Returns 0 when some indicator is not a null vector to
    :data:`NULL_VECTOR_RTOL` (S does not annihilate constants).
    """
    if components.size == 0:
        return 0.0
    indicators = (labels[:, None] == components[None, :]).astype(np.float64)
    indicators /= np.sqrt(np.einsum("ij,ij->j", indicators, mass @ indicators))
    s_norms = _column_norms(stiffness @ indicators)
    floors = s_norms / (s_norms + abs(sigma) * _column_norms(mass @ indicators))
    return float(floors.max()) if floors.max() <= NULL_VECTOR_RTOL else 0.0


def _check(
    values: np.ndarray,
    residuals: np.ndarray,
    tol: float,
    n_zero: int,
    labels: np.ndarray,
    free_components: np.ndarray,
    boundary: str,
    floor: float,
) -> None:
    """Warn about several components, unexpected zero eigenvalues and large residuals.

    The zero pairs (when their number is the expected one) are held to
    max(tol, :data:`ZERO_FLOOR_FACTOR` · ``floor``), see :func:`_null_vector_floor`.
    """
    expected_zero = min(len(free_components), len(values))
    if len(free_components) > 1:
        warnings.warn(
            f"the operator has {len(free_components)} connected components without "
            f"{'boundary' if boundary == 'dirichlet' else 'coupling'}, hence "
            f"{len(free_components)} zero eigenvalues: "
            f"{_describe_components(labels, free_components)}",
            SpectrumWarning,
            stacklevel=3,
        )
    if n_zero != expected_zero:
        warnings.warn(
            f"found {n_zero} zero eigenvalue(s) where {expected_zero} were expected from the "
            f"connected components (smallest eigenvalues: {values[:3]}); check that S·1 = 0 "
            "and that S is positive semi-definite",
            SpectrumWarning,
            stacklevel=3,
        )
    limits = np.full(len(residuals), tol)
    if n_zero == expected_zero:
        limits[:n_zero] = max(tol, ZERO_FLOOR_FACTOR * floor)
    bad = np.flatnonzero(residuals > limits)
    if bad.size:
        worst = int(bad[residuals[bad].argmax()])
        warnings.warn(
            f"{bad.size} eigenpair(s) have a relative residual above tol={tol:.1e} "
            f"(worst {residuals[worst]:.2e} at index {worst})",
            SpectrumWarning,
            stacklevel=3,
        )
