"""Generalized eigenpairs S φ = λ M φ of a Laplace-Beltrami operator.

:func:`eigen` returns the ``k`` smallest eigenpairs of an
:class:`albo.operators.Operator` as a :class:`Spectrum`: eigenvalues ascending,
eigenvectors M-orthonormal (ΦᵀMΦ = I), each pair with its relative residual.

Method (``docs/design.md``, Core): shift-invert around a small negative shift σ, chosen relative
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
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from scipy.sparse.csgraph import connected_components
from threadpoolctl import threadpool_limits

from albo import linalg
from albo.atomic import atomic_open
from albo.lanczos import START_SEED, block_lanczos
from albo.linalg import (
    ZERO_RTOL,
    Solve,
    column_norms,
    lumped_diagonal,
    mass_product,
    relative_residuals,
    shift_for,
    zero_count,
)
from albo.memory import check_memory, dense_eigen_bytes
from albo.mesh import Immutable, MeshLike, as_mesh, read_only
from albo.operators import OperatorLike, as_operator
from albo.slicing import SlicingError, slice_plan, solve_sliced
from albo.subspace import hierarchical_eigenvectors

__all__ = [
    "CHECK_COLUMNS",
    "DENSE_LIMIT",
    "GRAM_ROWS",
    "NULL_VECTOR_RTOL",
    "ORTHONORMALITY_TOL",
    "SOLVERS",
    "SOLVER_BLAS_THREADS",
    "ZERO_FLOOR_FACTOR",
    "ZERO_RTOL",
    "Spectrum",
    "SpectrumWarning",
    "eigen",
    "shift_for",
]

#: A zero pair is not reported above ``tol`` while its residual is within this factor of
#: the floor: the residual that the exact null vector (the M-normalized indicator of its
#: component) has in floating point. The floor is ≈ ε·λ_max/|σ| and grows with the mesh
#: (6e-10 at 50k vertices, 1.8e-9 at 164k), so that a fine mesh would otherwise always warn.
ZERO_FLOOR_FACTOR = 4.0
#: The floor is used only when S annihilates the indicators to this relative level
#: (a Laplacian: S·1 = 0); for other pencils the zero pairs are held to ``tol``.
NULL_VECTOR_RTOL = 1e-6
#: Below this many active vertices (or when k is a large part of them) solve densely.
DENSE_LIMIT = 500
#: Tolerance on ‖ΦᵀMΦ − I‖_max above which the basis is re-orthonormalized.
ORTHONORMALITY_TOL = 1e-12
#: BLAS threads while a solver runs and its output is checked: the iteration's hundreds
#: of small BLAS calls (b = 6 columns) each wait on a barrier of all BLAS threads, which
#: on a loaded machine costs far more than a second thread gains (measurements in
#: benchmarks/README.md, "Solver notes moved from the code"); small dense LAPACK
#: problems (the "dense" solver) gain nothing from threads either.
SOLVER_BLAS_THREADS = 1
#: The ``solver`` values of :func:`eigen`.
SOLVERS = ("auto", "block", "hierarchical", "arpack", "dense")
#: Rows per chunk when ΦᵀMΦ is summed; columns per chunk when the returned pairs are checked.
GRAM_ROWS = 2048
CHECK_COLUMNS = 16


class SpectrumWarning(UserWarning):
    """A spectrum that is usable but deserves attention (components, residuals)."""


@dataclass(frozen=True, eq=False)
class Spectrum(Immutable):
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
        ``solver``, ``factorization``, ``slices`` (how many slices were used),
        ``tol``, ``n_components``, ``n_zero``, ``n_expected_zero`` (zero pairs the
        connected components call for), ``n_unconverged`` (pairs whose residual is
        above their limit, reported by a :class:`SpectrumWarning`; :meth:`head`
        recounts it),
        ``zero_residual_floor`` (the residual of the exact null vectors in floating
        point, see :data:`ZERO_FLOOR_FACTOR`).
    """

    values: np.ndarray
    vectors: np.ndarray
    residuals: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        values, vectors, residuals = (
            _frozen(array) for array in (self.values, self.vectors, self.residuals)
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
        if {"tol", "n_zero", "n_expected_zero", "zero_residual_floor"} <= params.keys():
            params["n_expected_zero"] = min(int(params["n_expected_zero"]), k)
            limits = _pair_limits(
                k,
                params["tol"],
                params["n_zero"],
                params["n_expected_zero"],
                params["zero_residual_floor"],
            )
            params["n_unconverged"] = int(np.count_nonzero(self.residuals[:k] > limits))
        return Spectrum(self.values[:k], self.vectors[:, :k], self.residuals[:k], params)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the spectrum to an ``.npz`` file (keys values, vectors, residuals, params).

        ``params`` is stored as JSON text; read the file back with :meth:`load`.
        """
        with atomic_open(path, "wb") as handle:
            np.savez(
                handle,
                values=self.values,
                vectors=self.vectors,
                residuals=self.residuals,
                params=np.array(json.dumps(self.params)),
            )

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Spectrum:
        """Read a spectrum written by :meth:`save`.

        Raises
        ------
        FileNotFoundError
            If there is no such file.
        ValueError
            If the file is not an ``.npz`` archive with the keys :meth:`save` writes.
        """
        try:
            archive = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise
        except (OSError, ValueError, zipfile.BadZipFile) as exc:
            raise ValueError(
                f"{path} is not an albo spectrum file (an .npz written by Spectrum.save or "
                f"albo spectrum; {type(exc).__name__})"
            ) from None
        if not isinstance(archive, np.lib.npyio.NpzFile):
            raise ValueError(f"{path} is a single .npy array, not an albo spectrum file (.npz)")
        with archive as data:
            missing = {"values", "vectors", "residuals", "params"} - set(data.files)
            if missing:
                batch = os.path.isfile(os.path.splitext(os.fspath(path))[0] + ".json")
                hint = " (a batch result? read it with albo.batch.load_result)" if batch else ""
                raise ValueError(
                    f"{path} is not an albo spectrum file: missing {sorted(missing)}{hint}"
                )
            return cls(
                data["values"],
                data["vectors"],
                data["residuals"],
                json.loads(str(data["params"])),
            )


def _frozen(value: Any) -> np.ndarray:
    """``value`` as read-only float64: shared when it already is read-only, else copied.

    A writeable array is copied, never frozen, so the caller's array stays as it was;
    an eigensolver's (n, k) vectors, already read-only, are not copied again.
    """
    array = np.asarray(value, dtype=np.float64)
    return array if not array.flags.writeable else read_only(np.array(array))


def _start_vector(n: int) -> np.ndarray:
    """Fixed pseudo-random start vector (never the constant: it is an eigenvector)."""
    return np.random.default_rng(START_SEED).standard_normal(n)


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
    tol: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M-orthonormalize, take Rayleigh quotients, sort, fix signs and measure residuals.

    If ‖ΦᵀMΦ − I‖_max exceeds :data:`ORTHONORMALITY_TOL`, Φ is M-orthonormalized
    (Cholesky); if a relative residual then exceeds ``tol`` (the columns were mixed by
    the size of the deviation), a Rayleigh-Ritz step on span(Φ) follows. Eigenvalues
    are returned as the Rayleigh quotients φᵀSφ, and each vector's largest-magnitude
    entry is made positive (on a tie between +a and −a, +a stays). Residuals are
    ‖Sφ − λMφ‖ / (‖Sφ‖ + (|λ| + |σ|)‖Mφ‖) per column. ``vectors`` (n, k) is
    overwritten; the products with S and M are taken :data:`CHECK_COLUMNS`
    columns at a time, so no (n, k) temporary is made.
    """
    gram = _mass_gram(vectors, mass)
    if np.abs(gram - np.eye(len(gram))).max() > ORTHONORMALITY_TOL:
        upper = scipy.linalg.cholesky(0.5 * (gram + gram.T))
        vectors = scipy.linalg.solve_triangular(upper, vectors.T, trans="T").T
        values, residuals = _rayleigh(stiffness, mass, vectors, sigma)
        if residuals.max() > tol:
            projected = vectors.T @ (stiffness @ vectors)
            vectors = vectors @ scipy.linalg.eigh(0.5 * (projected + projected.T))[1]
            values, residuals = _rayleigh(stiffness, mass, vectors, sigma)
    else:
        values, residuals = _rayleigh(stiffness, mass, vectors, sigma)
    order = np.argsort(values, kind="stable")
    if np.any(order != np.arange(len(values))):
        values, vectors, residuals = values[order], vectors[:, order], residuals[order]
    vectors *= np.where(vectors.max(axis=0) >= -vectors.min(axis=0), 1.0, -1.0)
    return values, vectors, residuals


def _refine(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    vectors: np.ndarray,
    sigma: float,
    factorization: str,
) -> np.ndarray:
    """One subspace-iteration step: the Ritz vectors (n, k) of span((S − σM)⁻¹MΦ).

    Run when some pair fails its residual check. Near a sliver or needle triangle
    (a near-zero angle: cotangent weights of 1e5 or more beside a vertex of almost no
    mass) the solvers determine an eigenvector only in the M-norm, so an error of
    1e-12 at that vertex, invisible to the eigenvalue, is multiplied by the huge
    entries of S in the residual ‖Sφ − λMφ‖. After one solve with S − σM the
    residual is (λ − σ)M(φ − φ'): weighted by the mass, as the pencil measures it.
    """
    solve, _ = linalg.factorize(stiffness - sigma * mass, factorization)
    image = np.asarray(solve(np.ascontiguousarray(mass @ vectors)))
    gram = image.T @ (mass @ image)
    projected = image.T @ (stiffness @ image)
    _, ritz = scipy.linalg.eigh(0.5 * (projected + projected.T), 0.5 * (gram + gram.T))
    return image @ ritz


def _rayleigh(
    stiffness: sp.csr_matrix, mass: sp.csr_matrix, vectors: np.ndarray, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh quotients φᵀSφ (k,) and relative residuals (k,) of M-normalized columns."""
    times_mass = mass_product(mass)
    k = vectors.shape[1]
    values, residuals = np.empty((2, k))
    for start in range(0, k, CHECK_COLUMNS):
        columns = slice(start, start + CHECK_COLUMNS)
        block = np.ascontiguousarray(vectors[:, columns])
        s_block, m_block = stiffness @ block, times_mass(block)
        values[columns] = np.einsum("ij,ij->j", block, s_block)
        residuals[columns] = relative_residuals(s_block, m_block, values[columns], sigma)
    return values, residuals


def _mass_gram(vectors: np.ndarray, mass: sp.csr_matrix) -> np.ndarray:
    """ΦᵀMΦ (k, k); with a diagonal M in row chunks, without an (n, k) temporary."""
    diagonal = lumped_diagonal(mass)
    if diagonal is None:
        return vectors.T @ (mass @ vectors)
    gram = np.zeros((vectors.shape[1], vectors.shape[1]))
    for start in range(0, vectors.shape[0], GRAM_ROWS):
        rows = slice(start, start + GRAM_ROWS)
        gram += (diagonal[rows, None] * vectors[rows]).T @ vectors[rows]
    return gram


def _boundary_vertices(
    n: int, mesh: MeshLike | None, boundary_vertices: np.ndarray | None
) -> np.ndarray:
    """Sorted unique boundary vertex indices for Dirichlet conditions."""
    if boundary_vertices is None:
        if mesh is None:
            raise ValueError(
                "boundary='dirichlet' needs the boundary: pass mesh=... (boundary edges are "
                "taken from it) or boundary_vertices=... (vertex indices)"
            )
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
            "degenerate vertices); repair the mesh (albo.load_repaired)"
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
    slices: int | str = "auto",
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
    solver : {"auto", "block", "hierarchical", "arpack", "dense"}, default "auto"
        "block": thick-restart block Lanczos on (S − σM)⁻¹M with block solves
        and BLAS-3 re-orthogonalization (the default, see
        ``benchmarks/README.md``); "hierarchical": hierarchical subspace
        iteration (Nasikun & Hildebrandt 2022, :mod:`albo.subspace`: a dense
        solve on a coarse Galerkin level, then Chebyshev-filtered shift-invert
        subspace iterations level by level; ``params["levels"]`` records each
        level's size, iterations and seconds by phase); "arpack": SciPy's
        ``eigsh`` with the Cholesky factor as ``OPinv`` and 1.5k + 1 Lanczos
        vectors; "dense": LAPACK on dense matrices. "auto" picks "dense" when
        there are at most 500 free vertices or fewer than 4k, else "block":
        the hierarchical solver was slower than block Lanczos on every mesh and
        k measured (``benchmarks/README.md``, "Hierarchical subspace
        iteration"), so "auto" never picks it.
    factorization : {"auto", "cholmod", "scipy"}, default "auto"
        Sparse factorization of S − σM: CHOLMOD if scikit-sparse is installed,
        else SciPy SuperLU in symmetric mode.
    slices : int or "auto", default "auto"
        With the block solver: cut the index range into this many slices, each a
        shift-invert run around its own shift, on up to that many processes
        (:mod:`albo.slicing`); needs CHOLMOD. "auto": see
        :func:`albo.slicing.slice_plan`. The pairs are the same to rounding for any
        number of slices, and bit for bit for any number of processes.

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
    if solver not in SOLVERS:
        raise ValueError(
            "solver must be one of "
            + ", ".join(repr(name) for name in SOLVERS)
            + f", got {solver!r}"
        )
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
    dense_by_default = solver == "auto" and 4 * k < len(active)
    if solver == "auto":
        solver = "dense" if len(active) <= max(DENSE_LIMIT, 4 * k) else "block"
    count, workers = slice_plan(
        slices, k, zero_pairs=len(free_components), factorization=factorization
    )
    null, floor = _null_space(s_active, m_active, labels[active], free_components, sigma)
    deflated = null if null is not None and null.shape[1] < k else None

    def lanczos() -> tuple[np.ndarray, str]:
        return block_lanczos(
            s_active - sigma * m_active,
            m_active,
            k,
            sigma=sigma,
            tol=tol,
            factorization=factorization,
            null=deflated,
        )

    backend, levels = "lapack", None
    reduced: np.ndarray | None
    with threadpool_limits(limits=SOLVER_BLAS_THREADS, user_api="blas"):
        if solver == "dense":
            check_memory(
                dense_eigen_bytes(len(active), k),
                what=f"a dense eigensolve of {len(active):,} vertices",
                advice="use solver='block' (albo … --solver block) or a smaller mesh",
            )
            reduced = _solve_dense(s_active, m_active, k)
        elif solver == "hierarchical":
            reduced, backend, levels = hierarchical_eigenvectors(
                s_active,
                m_active,
                k,
                sigma=sigma,
                tol=tol,
                factorization=factorization,
                null=deflated,
            )
        elif solver == "arpack":
            solve, backend = linalg.factorize(s_active - sigma * m_active, factorization)
            reduced = _solve_arpack(s_active, m_active, k, sigma, solve, 1e-2 * tol)
        else:
            reduced = None
            if count > 1:
                try:
                    reduced, backend = solve_sliced(
                        s_active,
                        m_active,
                        k,
                        sigma,
                        tol,
                        factorization,
                        slices=count,
                        workers=workers,
                        null=deflated,
                    )
                except SlicingError:  # slices that do not fit together: one slice instead
                    count = 1
            if reduced is None:
                reduced, backend = lanczos()
        values, reduced, residuals = _finalize(s_active, m_active, reduced, sigma, tol)
        expected_zero = min(len(free_components), k)
        limits = _pair_limits(k, tol, zero_count(values, sigma), expected_zero, floor)
        if np.any(residuals > limits):
            # LAPACK's generalized solver factors M, which a sliver makes near-singular:
            # the small mesh is solved like a large one instead
            if solver == "dense" and dense_by_default:
                solver, (reduced, backend) = "block", lanczos()
            refined = _refine(s_active, m_active, reduced, sigma, factorization)
            values, reduced, residuals = _finalize(s_active, m_active, refined, sigma, tol)
    if len(active) == n:
        vectors = reduced
    else:
        vectors = np.zeros((n, k))
        vectors[active] = reduced
    read_only(vectors)  # the Spectrum shares it
    n_zero = zero_count(values, sigma)
    n_unconverged = _check(values, residuals, tol, n_zero, labels, free_components, boundary, floor)
    params = {
        "operator": operator_params,
        "k": k,
        "sigma": sigma,
        "boundary": boundary,
        "solver": solver,
        "factorization": backend,
        "slices": count if solver == "block" else 1,
        "tol": tol,
        "n_components": int(n_components),
        "n_zero": n_zero,
        "n_unconverged": n_unconverged,
        "n_expected_zero": min(len(free_components), k),
        "zero_residual_floor": floor,
        "n_boundary_vertices": int(n - len(active)),
    }
    if levels is not None:
        params["levels"] = levels
    return Spectrum(values, vectors, residuals, params)


def _null_space(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    labels: np.ndarray,
    components: np.ndarray,
    sigma: float,
) -> tuple[np.ndarray | None, float]:
    """The exact null vectors (n, c) and their residual floor, or (None, 0.0).

    The candidates are the M-normalized indicators of the ``components`` (labels (n,) of
    the free vertices; mutually M-orthogonal, their supports are disjoint). Their
    residual ‖Sv‖ / (‖Sv‖ + |σ|‖Mv‖) is what rounding leaves of S·v = 0; the largest one
    is the floor a computed zero pair is held to (:data:`ZERO_FLOOR_FACTOR`), and the
    block solver deflates the indicators. (None, 0.0) when there are no free components
    or some indicator is not a null vector to :data:`NULL_VECTOR_RTOL` (S does not
    annihilate constants).
    """
    if components.size == 0:
        return None, 0.0
    indicators = np.asfortranarray((labels[:, None] == components[None, :]).astype(np.float64))
    indicators /= np.sqrt(np.einsum("ij,ij->j", indicators, mass @ indicators))
    s_norms = column_norms(stiffness @ indicators)
    floors = s_norms / (s_norms + abs(sigma) * column_norms(mass @ indicators))
    if floors.max() > NULL_VECTOR_RTOL:
        return None, 0.0
    return indicators, float(floors.max())


def _check(
    values: np.ndarray,
    residuals: np.ndarray,
    tol: float,
    n_zero: int,
    labels: np.ndarray,
    free_components: np.ndarray,
    boundary: str,
    floor: float,
) -> int:
    """Warn about several components, unexpected zero eigenvalues and large residuals.

    The zero pairs (when their number is the expected one) are held to
    max(tol, :data:`ZERO_FLOOR_FACTOR` · ``floor``), see :func:`_null_space`.
    Returns the number of pairs above their limit (``params["n_unconverged"]``).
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
    bad = np.flatnonzero(
        residuals > _pair_limits(len(residuals), tol, n_zero, expected_zero, floor)
    )
    if bad.size:
        worst = int(bad[residuals[bad].argmax()])
        warnings.warn(
            f"{bad.size} eigenpair(s) have a relative residual above tol={tol:.1e} "
            f"(worst {residuals[worst]:.2e} at index {worst})",
            SpectrumWarning,
            stacklevel=3,
        )
    return int(bad.size)


def _pair_limits(k: int, tol: float, n_zero: int, expected_zero: int, floor: float) -> np.ndarray:
    """The residual each of k pairs is held to (k,).

    ``tol``, and for the zero pairs, when their number is the expected one,
    max(tol, :data:`ZERO_FLOOR_FACTOR` · ``floor``).
    """
    limits = np.full(k, tol)
    if n_zero == expected_zero:
        limits[:n_zero] = max(tol, ZERO_FLOOR_FACTOR * floor)
    return limits
