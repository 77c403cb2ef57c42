"""Hierarchical subspace iteration for the smallest eigenpairs of S φ = λ M φ.

Nasikun & Hildebrandt, "The Hierarchical Subspace Iteration Method for Laplace–Beltrami
Eigenproblems" (ACM TOG 2022): the pencil is restricted to nested coarse spaces
(:mod:`albo.hierarchy`), the m smallest eigenpairs of the coarsest are computed densely,
and on every finer level the prolongated eigenvectors start a subspace iteration with the
shift-inverted operator T = (S − σM)⁻¹M (one sparse Cholesky factor per level,
:func:`albo.linalg.factorize`): each iteration applies a Chebyshev filter in T of degree
≤ :data:`FILTER_DEGREE` to the block and takes a Rayleigh–Ritz step. The subspace holds
m ≈ 1.5k vectors, so the filter damps everything above the m-th pair while the k wanted
ones grow, and a cluster of equal eigenvalues is never cut by the wanted range; a pair
whose relative residual (in the sense of :class:`albo.spectrum.Spectrum`) is at most
:data:`albo.lanczos.ACCEPT_FRACTION`·tol is locked and no longer filtered. The component
indicators are deflated on every level. :func:`hierarchical_eigenvectors` returns the
vectors and a per-level record; :func:`albo.spectrum.eigen` finalizes and checks them like
any other solver's. ``benchmarks/README.md`` ("Hierarchical subspace iteration") has the
measurements.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from albo.hierarchy import Level, build_hierarchy
from albo.lanczos import ACCEPT_FRACTION
from albo.linalg import MassProduct, Solve, factorize, mass_product, relative_residuals

__all__ = [
    "CHUNK_COLUMNS",
    "CLUSTER_GAP",
    "FILTER_COLUMNS",
    "FILTER_DEGREE",
    "FILTER_GAIN",
    "LEVEL_TOL",
    "MAX_ITERATIONS",
    "RANK_RTOL",
    "ROTATION_ROWS",
    "SUBSPACE_FACTOR",
    "hierarchical_eigenvectors",
    "subspace_size",
]

#: The subspace carries ceil(SUBSPACE_FACTOR · k) vectors (at least k + 8) ...
SUBSPACE_FACTOR = 1.5
#: ... and more while the (m+1)-th coarse eigenvalue is within this relative gap of the
#: k-th (a cluster straddling the wanted range is kept whole).
CLUSTER_GAP = 0.05
#: Relative residual the wanted pairs reach on the intermediate levels (their vectors only
#: start the next finer level's iteration).
LEVEL_TOL = 1e-3
#: Applications of (S − σM)⁻¹M per iteration (the degree of its Chebyshev filter).
FILTER_DEGREE = 3
#: Largest amplification T_d of the lowest unlocked pair against the cutoff.
FILTER_GAIN = 1e8
#: Directions of a block whose Gram eigenvalue is below this fraction of the largest are
#: dropped before a Rayleigh–Ritz step (numerically dependent).
RANK_RTOL = 1e-13
#: Columns per chunk of the Gram products and projections, and of the filter's solves
#: (each of its five temporaries is that wide); rows per chunk of a rotation.
CHUNK_COLUMNS = 32
FILTER_COLUMNS = 16
ROTATION_ROWS = 2048
#: Iterations per level before the current pairs are returned unconverged.
MAX_ITERATIONS = 60


def subspace_size(k: int, n: int) -> int:
    """The starting subspace size m for k wanted pairs on an n-row problem."""
    return min(n, max(k + 8, int(np.ceil(SUBSPACE_FACTOR * k))))


def _widened(values: np.ndarray, wanted: int, columns: int, limit: int) -> int:
    """``columns``, grown while the next value is within :data:`CLUSTER_GAP` of the wanted-th.

    ``values`` ascending (the coarsest level's, null pairs excluded); at most ``limit``
    and at most ``len(values)``.
    """
    reference = values[wanted - 1]
    beyond = np.flatnonzero(values[columns:] > reference + CLUSTER_GAP * abs(reference))
    grown = columns + (int(beyond[0]) if beyond.size else len(values) - columns)
    return min(grown, limit, len(values))


def _m_project_out(
    block: np.ndarray, bases: tuple[np.ndarray, ...], times_mass: MassProduct
) -> None:
    """Make ``block`` (n, c) M-orthogonal to ``bases`` (each (n, j), M-orthonormal) in place.

    Two passes of block classical Gram-Schmidt, :data:`CHUNK_COLUMNS` columns at a time
    (the bases are mutually M-orthogonal, so one pass treats them together).
    """
    bases = tuple(basis for basis in bases if basis.shape[1])
    if not bases:
        return
    for start in range(0, block.shape[1], CHUNK_COLUMNS):
        chunk = block[:, start : start + CHUNK_COLUMNS]
        for _ in range(2):
            weighted = times_mass(chunk)
            for basis in bases:
                chunk -= basis @ (basis.T @ weighted)


def _gram(left: np.ndarray, product: Solve, right: np.ndarray) -> np.ndarray:
    """leftᵀ · product(right) (c, c), :data:`CHUNK_COLUMNS` columns of ``right`` at a time."""
    gram = np.empty((left.shape[1], right.shape[1]))
    for start in range(0, right.shape[1], CHUNK_COLUMNS):
        columns = slice(start, start + CHUNK_COLUMNS)
        gram[:, columns] = left.T @ product(right[:, columns])
    return gram


def _rayleigh_ritz(
    stiffness: sp.csr_matrix, times_mass: MassProduct, block: np.ndarray
) -> np.ndarray:
    """Rayleigh–Ritz on span(block) in place: Ritz values (c′,) ascending.

    The M-orthonormal Ritz vectors overwrite ``block[:, :c′]`` (F-ordered (n, c)), row
    chunk by row chunk, so no (n, c) temporary is made. The small pencil (column-scaled
    to unit M-norm) is solved by LAPACK's generalized solver, or, when a filtered block is
    too close to dependent for its Cholesky factorization, through the eigen-decomposition
    of its Gram matrix without the directions below :data:`RANK_RTOL` of the largest
    (then c′ < c, and the columns from c′ on are left as they were).
    """
    gram_m = _gram(block, times_mass, block)
    gram_s = _gram(block, lambda columns: stiffness @ columns, block)
    scale = 1.0 / np.sqrt(np.diag(gram_m))
    gram_m = scale[:, None] * (0.5 * (gram_m + gram_m.T)) * scale
    gram_s = scale[:, None] * (0.5 * (gram_s + gram_s.T)) * scale
    try:
        values, rotation = scipy.linalg.eigh(gram_s, gram_m, check_finite=False)
    except np.linalg.LinAlgError:
        spread, directions = scipy.linalg.eigh(gram_m, check_finite=False)
        kept = spread > RANK_RTOL * spread[-1]
        whitening = directions[:, kept] / np.sqrt(spread[kept])
        projected = whitening.T @ gram_s @ whitening
        values, rotation = scipy.linalg.eigh(0.5 * (projected + projected.T), check_finite=False)
        rotation = whitening @ rotation
    rotation = scale[:, None] * rotation
    for start in range(0, block.shape[0], ROTATION_ROWS):
        rows = slice(start, start + ROTATION_ROWS)
        block[rows, : len(values)] = block[rows] @ rotation
    return values


def _filter_degree(top: float) -> int:
    """The filter degree: :data:`FILTER_DEGREE`, lowered while T_d(top) > :data:`FILTER_GAIN`.

    ``top`` is the lowest unlocked Ritz value's position on the filter's scale (the
    cutoff at 1); T_d(top) is how much the filter amplifies that pair against the
    cutoff, and a trace of it in another column grows by as much: capping the gain keeps
    the filtered block well enough conditioned for its Rayleigh–Ritz step.
    """
    degree = FILTER_DEGREE
    while degree > 1 and np.cosh(degree * np.arccosh(max(top, 1.0))) > FILTER_GAIN:
        degree -= 1
    return degree


def _chebyshev_filter(operator: Solve, block: np.ndarray, cutoff: float, degree: int) -> None:
    """``block`` ← p(T)·block in place, p the Chebyshev polynomial of the given degree.

    T = (S − σM)⁻¹M (``operator``) has θ = 1/(λ − σ) in (0, 1/(λ₁ − σ)]; p is bounded by 1
    on the unwanted θ ∈ [0, ``cutoff``] and grows fastest above it (three-term
    recurrence, one application of T per degree). The columns are independent, so
    they are filtered :data:`FILTER_COLUMNS` at a time (temporaries of that width only).
    """
    half = 0.5 * cutoff
    for start in range(0, block.shape[1], FILTER_COLUMNS):
        columns = slice(start, start + FILTER_COLUMNS)
        previous = np.array(block[:, columns], order="F")
        current = (operator(previous) - half * previous) / half
        for _ in range(degree - 1):
            following = operator(current)
            following -= half * current
            following *= 2.0 / half
            following -= previous
            previous, current = current, following
        block[:, columns] = current


class _Timer:
    """Wall seconds per phase of one level (``seconds[name]``)."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def add(self, name: str, since: float) -> float:
        now = time.perf_counter()
        self.seconds[name] = self.seconds.get(name, 0.0) + now - since
        return now


def _iterate(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    start: np.ndarray,
    wanted: int,
    *,
    sigma: float,
    solve: Solve,
    tol: float,
    null: np.ndarray,
    timer: _Timer,
) -> tuple[np.ndarray, int, int]:
    """Filtered subspace iteration with locking from ``start`` (n, m) for ``wanted`` pairs.

    Every iteration filters the unlocked Ritz vectors (:func:`_chebyshev_filter`, the
    cutoff at the largest current Ritz value), M-orthogonalizes them against ``null`` and
    the locked ones, and takes a Rayleigh–Ritz step; the leading pairs whose relative
    residual is at most :data:`albo.lanczos.ACCEPT_FRACTION`·tol are locked.

    Returns the Ritz vectors (n, m) (ascending, M-orthonormal and M-orthogonal to ``null``;
    fewer than m if a Rayleigh–Ritz step found the block dependent), the number of
    iterations and the number of solved columns.
    """
    times_mass = mass_product(mass)
    clock = time.perf_counter()
    vectors = start
    _m_project_out(vectors, (null,), times_mass)
    values = _rayleigh_ritz(stiffness, times_mass, vectors)
    clock = timer.add("rayleigh_ritz", clock)
    locked, iterations, solved = 0, 0, 0
    while locked < wanted and iterations < MAX_ITERATIONS:
        active = vectors[:, locked : locked + len(values)]

        def shift_inverted(columns: np.ndarray) -> np.ndarray:
            return solve(times_mass(columns))

        cutoff = 1.0 / (values[-1] - sigma)
        degree = _filter_degree(2.0 * (values[-1] - sigma) / (values[0] - sigma) - 1.0)
        _chebyshev_filter(shift_inverted, active, cutoff, degree)
        solved += active.shape[1] * degree
        iterations += 1
        clock = timer.add("solves", clock)
        _m_project_out(active, (null, vectors[:, :locked]), times_mass)
        values = _rayleigh_ritz(stiffness, times_mass, active)
        clock = timer.add("rayleigh_ritz", clock)
        if len(values) < wanted - locked:
            raise ValueError(
                "the hierarchical subspace iteration lost rank (its filtered block became "
                "numerically dependent); use solver='block'"
            )
        residuals = _residuals(
            stiffness, times_mass, vectors[:, locked:wanted], values[: wanted - locked], sigma
        )
        clock = timer.add("residuals", clock)
        passed = residuals <= ACCEPT_FRACTION * tol
        newly = len(passed) if passed.all() else int(np.argmin(passed))
        locked += newly
        values = values[newly:]
    return vectors[:, : locked + len(values)], iterations, solved


def _prolonged(prolongation: sp.csr_matrix, vectors: np.ndarray) -> np.ndarray:
    """P · vectors as a fresh F-ordered (n_fine, c) array, :data:`CHUNK_COLUMNS` at a time."""
    out = np.empty((prolongation.shape[0], vectors.shape[1]), order="F")
    for start in range(0, vectors.shape[1], CHUNK_COLUMNS):
        columns = slice(start, start + CHUNK_COLUMNS)
        out[:, columns] = prolongation @ vectors[:, columns]
    return out


def _level_nulls(levels: list[Level], null: np.ndarray) -> list[np.ndarray]:
    """The null vectors (n_l, z) of every level, finest (``null``, M-orthonormal) first.

    A prolongation column never spans two connected components and the rows sum to 1,
    so the coarse indicator of a component (its aggregates) prolongates to the fine
    indicator and is a null vector of the Galerkin S; it is M_l-normalized. They are
    deflated on every level: a null vector's θ = 1/|σ| is so far above the others that
    the Chebyshev filter would amplify its rounding traces in every column by ≈ 1e15.
    """
    nulls = [null]
    for fine, coarse in zip(levels[:-1], levels[1:], strict=True):
        assert fine.prolongation is not None  # only the coarsest level has none
        indicators = (fine.prolongation.T @ nulls[-1] > 0).astype(np.float64)
        norms = np.sqrt(np.einsum("ij,ij->j", indicators, coarse.mass @ indicators))
        nulls.append(np.asfortranarray(indicators / norms))
    return nulls


def _residuals(
    stiffness: sp.csr_matrix,
    times_mass: MassProduct,
    vectors: np.ndarray,
    values: np.ndarray,
    sigma: float,
) -> np.ndarray:
    """Relative residuals (c,) of the pairs (values, vectors (n, c)), in column chunks."""
    residuals = np.empty(len(values))
    for start in range(0, len(values), CHUNK_COLUMNS):
        columns = slice(start, start + CHUNK_COLUMNS)
        block = np.ascontiguousarray(vectors[:, columns])
        residuals[columns] = relative_residuals(
            stiffness @ block, times_mass(block), values[columns], sigma
        )
    return residuals


def hierarchical_eigenvectors(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    k: int,
    *,
    sigma: float,
    tol: float,
    factorization: str,
    null: np.ndarray | None = None,
) -> tuple[np.ndarray, str, list[dict[str, Any]]]:
    """Eigenvectors of the k smallest eigenvalues by hierarchical subspace iteration.

    Parameters
    ----------
    stiffness, mass : scipy.sparse.csr_matrix, shape (n, n)
        S (symmetric positive semi-definite) and M (symmetric positive definite).
    k : int
        Number of eigenpairs.
    sigma : float
        The shift σ < 0 of the shift-inverted iterations (units of λ).
    tol : float
        Largest acceptable relative residual of a returned pair (the finest level's target;
        intermediate levels stop at :data:`LEVEL_TOL`).
    factorization : str
        Passed to :func:`albo.linalg.factorize`, on every level but the coarsest.
    null : numpy.ndarray, shape (n, z), optional
        Known M-orthonormal null vectors of S (z < k; the component indicators). They
        are kept out of every level's subspace (the partition of unity of the
        prolongations gives each level its own, :func:`_level_nulls`) and returned as
        the first z vectors.

    Returns
    -------
    vectors : numpy.ndarray, shape (n, k)
        The null vectors (if given), then the Ritz vectors in ascending order,
        M-orthonormal to rounding.
    backend : str
        The factorization of the finest level.
    levels : list of dict
        Per level, finest first (JSON-serializable, for ``Spectrum.params["levels"]``):
        ``size`` (rows), ``columns`` (subspace size), ``iterations`` and
        ``solved_columns`` (0 on the coarsest, which is solved densely), and ``seconds``,
        the wall time by phase: ``build`` (coarsening to this level and its Galerkin
        projection), ``dense`` (the coarsest's LAPACK solve), ``factorization``,
        ``solves`` (the filters), ``rayleigh_ritz`` (orthogonalization and rotation) and
        ``residuals``.
    """
    n = stiffness.shape[0]
    z = 0 if null is None else null.shape[1]
    wanted = k - z
    columns = subspace_size(wanted, n - z)
    levels = build_hierarchy(stiffness, mass, keep=z + columns)
    nulls = _level_nulls(levels, np.zeros((n, 0)) if null is None else null)
    timers = [_Timer() for _ in levels]
    for level, timer in zip(levels, timers, strict=True):
        timer.seconds["build"] = level.build_seconds
    clock = time.perf_counter()
    coarsest = levels[-1]
    values, vectors = scipy.linalg.eigh(
        coarsest.stiffness.toarray(),
        coarsest.mass.toarray(),
        subset_by_index=[0, min(coarsest.size, z + 2 * columns) - 1],
    )
    columns = _widened(values[z:], wanted, columns, coarsest.size - z)
    vectors = vectors[:, z : z + columns]
    timers[-1].add("dense", clock)
    records: list[dict[str, Any]] = [
        {"size": coarsest.size, "columns": columns, "iterations": 0, "solved_columns": 0}
    ]
    backend = "lapack"
    for index in range(len(levels) - 2, -1, -1):
        clock = time.perf_counter()
        level = levels[index]
        vectors = _prolonged(level.prolongation, vectors)
        solve, backend = factorize(level.stiffness - sigma * level.mass, factorization)
        timers[index].add("factorization", clock)
        vectors, iterations, solved = _iterate(
            level.stiffness,
            level.mass,
            vectors,
            wanted,
            sigma=sigma,
            solve=solve,
            tol=tol if index == 0 else LEVEL_TOL,
            null=nulls[index],
            timer=timers[index],
        )
        records.append(
            {
                "size": level.size,
                "columns": vectors.shape[1],
                "iterations": iterations,
                "solved_columns": solved,
            }
        )
    records.reverse()
    for record, timer in zip(records, timers, strict=True):
        record["seconds"] = {name: round(value, 4) for name, value in timer.seconds.items()}
    result = np.empty((n, k), order="F")
    result[:, :z] = nulls[0]
    result[:, z:] = vectors[:, :wanted]
    return result, backend, records
