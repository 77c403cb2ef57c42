"""Thick-restart block Lanczos for the smallest eigenpairs of S φ = λ M φ.

The iteration runs on the shift-inverted operator (S − σM)⁻¹M with one sparse Cholesky
factor (:func:`albo.linalg.factorize`); :func:`block_lanczos` returns the Ritz vectors,
which :func:`albo.spectrum.eigen` then finalizes and checks. ``docs/design.md`` describes
where it sits; ``benchmarks/README.md`` holds the measurements behind the block widths.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.linalg.blas as blas
import scipy.sparse as sp

from albo.linalg import (
    MassProduct,
    Solve,
    column_norms,
    factorize,
    lumped_diagonal,
    mass_product,
    zero_count,
)

__all__ = [
    "ACCEPT_FRACTION",
    "BASIS_GROWTH",
    "BLOCK_SIZE",
    "KRYLOV_RTOL",
    "MAX_BLOCK_SIZE",
    "MAX_RESTARTS",
    "PAIRS_PER_WIDTH_STEP",
    "RANK_RTOL",
    "ROTATION_ROWS",
    "START_SEED",
    "block_lanczos",
    "block_width",
    "window_lanczos",
    "working_pencil",
]

#: Block Lanczos: block width (smallest, pairs per 4 extra columns, largest; see
#: :func:`block_width`), growth of the basis beyond the kept Ritz vectors (as a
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
#: Rows per chunk when the basis is rotated onto Ritz vectors in place at a restart.
ROTATION_ROWS = 2048


def _unit(block: np.ndarray) -> np.ndarray:
    """The identity as a :data:`MassProduct` (the mass of a symmetrically scaled pencil)."""
    return block


def working_pencil(
    shifted: sp.csr_matrix, mass: sp.csr_matrix
) -> tuple[sp.csr_matrix, MassProduct, np.ndarray | None]:
    """The pencil (A, B) the block Lanczos iteration runs on, and its row weights w.

    With a diagonal M = W², A = W⁻¹(S − σM)W⁻¹ and B = I: the eigenvectors are
    y = Wφ, every inner product is Euclidean and no mass product is ever taken
    (the iteration would otherwise multiply by M six times per block). Otherwise
    A = S − σM, B = M and w is None. In original units, (S − σM)φ = W·Ay and
    Mφ = W·By for φ = W⁻¹y.
    """
    diagonal = lumped_diagonal(mass)
    if diagonal is None:
        return shifted, mass_product(mass), None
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


def block_width(k: int) -> int:
    """Block width for ``k`` pairs: 6 up to k = 112, then 4·round(k/75), at most 16.

    A wider block needs more solved columns in all, but each block solve and each
    re-orthogonalization pass reads the factor and the basis once for all its columns,
    and the basis grows with k (the widths were chosen from the timings in
    benchmarks/README.md, "Solver notes moved from the code"). Multiples of 4 because
    CHOLMOD's simplicial solves take right-hand sides 4 at a time (10 columns cost as
    much as 12).
    """
    return min(MAX_BLOCK_SIZE, max(BLOCK_SIZE, 4 * round(k / PAIRS_PER_WIDTH_STEP)))


def block_lanczos(
    shifted: sp.csr_matrix,
    mass: sp.csr_matrix,
    k: int,
    *,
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
    scaled pencil of :func:`working_pencil`, where M is the identity.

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
    factorization : {"auto", "cholmod", "scipy"}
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
    working, times_mass, weights = working_pencil(shifted, mass)
    solve, backend = factorize(working, factorization)
    storage, theta = _thick_restart(
        working, times_mass, weights, solve, sigma, below=0, above=k, tol=tol
    )
    n = mass.shape[0]
    # The Ritz vectors are basis[:, :k], the head of ``storage``: shrinking it in place
    # (a realloc) needs neither a copy nor fresh memory, whose first touch can cost more
    # than the copy itself. While any view of ``storage`` is alive, resize refuses, and
    # the columns are copied.
    try:
        storage.resize(n * k)
    except ValueError:
        storage = np.array(storage[: n * k])
    vectors = storage.reshape((n, k), order="F")
    _refine_null_vectors(vectors, zero_count(sigma + 1.0 / theta[:k], sigma), solve, times_mass)
    if weights is not None:
        vectors /= weights[:, None]
    return vectors, backend


def window_lanczos(
    working: sp.csr_matrix,
    times_mass: MassProduct,
    weights: np.ndarray | None,
    solve: Solve,
    tau: float,
    *,
    below: int,
    above: int,
    tol: float,
    out: np.ndarray,
) -> np.ndarray:
    """The ``below`` eigenpairs just under a shift τ inside the spectrum and ``above`` over it.

    The iteration of :func:`block_lanczos` on (A − τB)⁻¹B for an indefinite A − τB
    (``working``, with its pencil from :func:`working_pencil` and a factor from
    :func:`albo.slicing.inertia_factor`): θ = 1/(λ − τ) is negative below τ, so the
    wanted Ritz values are the ``above`` largest and the ``below`` smallest θ, and each
    side keeps its share of the extra Ritz vectors at a restart.

    Parameters
    ----------
    working : scipy.sparse.csr_matrix, shape (n, n)
        The shifted matrix of the working pencil.
    times_mass : callable
        X ↦ BX for the working pencil's B.
    weights : numpy.ndarray, shape (n,), or None
        Row weights of the working pencil (None: it is the original pencil).
    solve : callable
        X ↦ (A − τB)⁻¹X.
    tau : float
        The shift (units of λ).
    below, above : int
        Numbers of wanted eigenpairs below and above τ.
    tol : float
        Largest acceptable relative residual of a returned pair.
    out : numpy.ndarray, shape (n, below + above)
        Receives the eigenvectors in original units, ascending, M-orthonormal to rounding.

    Returns
    -------
    numpy.ndarray, shape (below + above,)
        The Ritz values λ = τ + 1/θ, ascending.
    """
    storage, theta = _thick_restart(
        working, times_mass, weights, solve, tau, below=below, above=above, tol=tol
    )
    values = tau + 1.0 / theta
    ascending = np.argsort(values, kind="stable")
    n = working.shape[0]
    basis = storage.reshape((n, storage.size // n), order="F")
    np.take(basis, ascending, axis=1, out=out)
    if weights is not None:
        out /= weights[:, None]
    return values[ascending]


def _thick_restart(
    working: sp.csr_matrix,
    times_mass: MassProduct,
    weights: np.ndarray | None,
    solve: Solve,
    shift: float,
    *,
    below: int,
    above: int,
    tol: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The iteration of :func:`block_lanczos` and :func:`window_lanczos`.

    Returns the flat F-ordered (n, columns) basis buffer whose first
    ``below + above`` columns are the wanted Ritz vectors (the ``above`` largest θ,
    largest first, then the ``below`` smallest, smallest first), in working units,
    and their θ (below + above,).
    """
    n = working.shape[0]
    k = below + above
    width = block_width(k)

    def in_original_units(block: np.ndarray) -> np.ndarray:
        return block if weights is None else weights[:, None] * block

    def mass_norms(vectors: np.ndarray) -> np.ndarray:
        """‖Mφ‖₂ of every column of the (working) vectors, in original units."""
        if weights is None:
            return column_norms(times_mass(vectors))
        return np.sqrt(np.einsum("ij,ij,i->j", vectors, vectors, weights**2))

    extra_below = 2 * width if not above else round(2 * width * below / k)
    kept_below, kept_above = below + extra_below, above + 2 * width - extra_below
    if above:
        kept_above += -(kept_below + kept_above) % width
    else:
        kept_below += -(kept_below + kept_above) % width
    keep = kept_below + kept_above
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
    # Kept Ritz vectors: the kept_above largest θ, largest first, then the kept_below
    # smallest, smallest first; the wanted ones lead each group.
    wanted = np.r_[:above, kept_above : kept_above + below]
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
        ascending, vectors = scipy.linalg.eigh(0.5 * (projected + projected.T))
        theta, ritz = ascending[::-1], vectors[:, ::-1]
        if kept_below:
            theta = np.concatenate([theta[:kept_above], ascending[:kept_below]])
            ritz = np.hstack([ritz[:, :kept_above], vectors[:, :kept_below]])
        tail = coupling @ ritz[size - width : size]
        magnitude = np.abs(theta[wanted])
        krylov = np.linalg.norm(tail[:, wanted], axis=0)
        _rotate_in_place(basis, size, ritz[:, :keep])
        if np.all(krylov <= KRYLOV_RTOL * tol * magnitude):
            residuals = _ritz_residuals(
                in_original_units(working @ basis[:, size : size + width]),
                tail[:, wanted],
                magnitude,
                shift + 1.0 / theta[wanted],
                mass_norms(basis[:, wanted]),
                shift,
            )
            if np.all(residuals <= ACCEPT_FRACTION * tol):
                break
        basis[:, keep : keep + width] = basis[:, size : size + width]
        projected[:] = 0.0
        projected[np.arange(keep), np.arange(keep)] = theta[:keep]
        projected[keep : keep + width, :keep] = tail[:, :keep]
        projected[:keep, keep : keep + width] = tail[:, :keep].T
        filled, recent = keep + width, 0
    if below:  # the wanted columns first: the below group follows the extra above ones
        basis[:, above:k] = basis[:, kept_above : kept_above + below]
    return storage, theta[wanted]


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
