"""Thick-restart block Lanczos for the smallest eigenpairs of S φ = λ M φ.

The iteration runs on the shift-inverted operator (S − σM)⁻¹M with one sparse Cholesky
factor (:func:`albo.linalg.factorize`), known null vectors deflated and the basis kept
semi-orthogonal by partial re-orthogonalization; :func:`block_lanczos` returns the Ritz
vectors, which :func:`albo.spectrum.eigen` then finalizes and checks. ``docs/design.md`` describes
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
    "EPSILON",
    "KRYLOV_RTOL",
    "MAX_BLOCK_SIZE",
    "MAX_RESTARTS",
    "NOISE",
    "OMEGA_TOL",
    "PAIRS_PER_WIDTH_STEP",
    "RANK_RTOL",
    "ROTATION_ROWS",
    "START_SEED",
    "block_lanczos",
    "block_width",
    "in_working_units",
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
#: Partial re-orthogonalization: a block is orthogonalized against the whole basis when an
#: estimated M-inner product with an earlier column exceeds OMEGA_TOL = √ε
#: (semi-orthogonality); the rounding a step adds to every estimate is NOISE·ε (after the
#: two local passes, the new block's inner products with the last two blocks are a few ε).
EPSILON = float(np.finfo(np.float64).eps)
OMEGA_TOL = float(np.sqrt(EPSILON))
NOISE = 4.0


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


def in_working_units(vectors: np.ndarray, weights: np.ndarray | None) -> np.ndarray:
    """Vectors (n, c) of the original pencil in the units of :func:`working_pencil` (y = Wφ)."""
    return vectors if weights is None else np.asfortranarray(weights[:, None] * vectors)


def _project_out(remainder: np.ndarray, times_mass: MassProduct, part: np.ndarray) -> np.ndarray:
    """Classical Gram-Schmidt in place: ``remainder -= part @ h`` with h = partᵀM·remainder.

    ``remainder`` (n, b) must be Fortran-ordered; ``part`` (n, j) M-orthonormal. Returns h (j, b).
    """
    if not part.shape[1]:
        return np.zeros((0, remainder.shape[1]))
    projection = (times_mass(remainder).T @ part).T
    blas.dgemm(-1.0, part, projection, 1.0, remainder, overwrite_c=True)
    return projection


def _normalize(
    remainder: np.ndarray,
    times_mass: MassProduct,
    against: tuple[np.ndarray, ...],
    rng: np.random.Generator,
    scale: float,
    gram: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Split ``remainder`` (n, b) as ``q @ r``, q M-orthonormal (fresh directions for lost rank).

    An eigen-decomposition of the Gram matrix (given, or computed) detects lost rank
    (eigenvalues ≤ :data:`RANK_RTOL`·``scale``); a Cholesky re-orthonormalization follows:
    skipping it leaves ‖QᵀMQ − I‖ at a few ε instead of one, which the zero eigenvalue's
    residual amplifies by λ_max/|σ| (KIDS 0001: 4e-9 → 1.3e-8). Directions lost to rank
    deficiency are replaced by fresh random directions M-orthogonal to the M-orthonormal
    blocks ``against`` (each (n, j)), with zero coupling (rows of r are zero).
    """
    n, width = remainder.shape
    if gram is None:
        gram = remainder.T @ times_mass(remainder)
    spread, directions = scipy.linalg.eigh(0.5 * (gram + gram.T))
    kept = spread > RANK_RTOL * scale
    q = blas.dgemm(1.0, remainder, directions[:, kept] / np.sqrt(spread[kept]))
    r = np.sqrt(spread[kept])[:, None] * directions[:, kept].T
    if not np.all(kept):
        fresh = rng.standard_normal((n, width - q.shape[1]))
        span = np.hstack([*against, q])
        for _ in range(2):
            fresh -= span @ (span.T @ times_mass(fresh))
        q = np.hstack([q, fresh])
        r = np.vstack([r, np.zeros((width - r.shape[0], width))])
    gram = q.T @ times_mass(q)
    lower = scipy.linalg.cholesky(0.5 * (gram + gram.T), lower=True)
    q = blas.dtrsm(1.0, lower, q, side=1, lower=1, trans_a=1, overwrite_b=True)
    return q, lower.T @ r


def _squared_scale(block: np.ndarray, times_mass: MassProduct) -> float:
    """The largest squared M-norm of a column of ``block`` (the reference for lost rank)."""
    return float(np.einsum("ij,ij->j", block, times_mass(block)).max())


def _m_orthonormalize(
    block: np.ndarray,
    times_mass: MassProduct,
    basis: np.ndarray,
    rng: np.random.Generator,
    locked: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Split ``block`` (n, b) as ``basis @ h + q @ r``, q M-orthonormal and M-orthogonal to basis.

    Two full passes of block classical Gram-Schmidt against the M-orthonormal ``basis``
    (n, j) ("twice is enough"), then :func:`_normalize` (fresh directions also
    M-orthogonal to ``locked``). ``block`` is overwritten when it is Fortran-ordered.
    """
    remainder = np.asfortranarray(block)
    scale = _squared_scale(remainder, times_mass)
    coefficients = _project_out(remainder, times_mass, basis)
    coefficients += _project_out(remainder, times_mass, basis)
    q, r = _normalize(remainder, times_mass, (locked, basis), rng, scale)
    return coefficients, q, r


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
    null: np.ndarray | None = None,
) -> tuple[np.ndarray, str]:
    """Thick-restart block Lanczos on the shift-inverted operator (S − σM)⁻¹M.

    The operator is self-adjoint in the M-inner product, so an M-orthonormal
    block Krylov basis V gives the projected matrix T = VᵀM(S − σM)⁻¹MV.
    Each expansion is one block solve with the Cholesky factor and the block
    three-term recurrence (two local Gram-Schmidt passes); a full BLAS-3
    re-orthogonalization pass against the whole basis runs only when the
    ω-recurrence of :class:`_Semiorthogonality` says the basis would lose
    semi-orthogonality (partial re-orthogonalization, Simon 1984). Known null
    vectors (``null``) are deflated: their θ = 1/|σ| is by far the largest, and
    the basis would lose orthogonality against them first. When the basis is full,
    the ``keep`` Ritz vectors of largest Ritz value θ (smallest λ = σ + 1/θ) are
    kept with the next Krylov block (Krylov-Schur restart; the first block after a
    restart couples to all of them and is orthogonalized twice in full). Blocks
    find multiple eigenvalues (symmetric shapes) that single-vector Lanczos can
    miss, and BLAS-3 passes read the basis once per block instead of once per
    vector.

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
    null : numpy.ndarray, shape (n, z), optional
        Known M-orthonormal null vectors of S (z < k; the indicators of the connected
        components). They are deflated: every Krylov block is kept M-orthogonal to them,
        and they are returned as the first z vectors. Their θ = 1/|σ| is far above the
        others', so without deflation a basis loses orthogonality against them fastest;
        deflated, the largest θ is 1/(λ₁ − σ).

    Returns
    -------
    vectors : numpy.ndarray, shape (n, k)
        The null vectors (if given), then Ritz vectors of the eigenvalues λ = σ + 1/θ in
        ascending order, M-orthonormal to rounding. After :data:`MAX_RESTARTS` restarts
        without convergence, the current (unconverged) pairs.
    backend : str
        The factorization used ("cholmod" or "superlu").
    """
    working, times_mass, weights = working_pencil(shifted, mass)
    solve, backend = factorize(working, factorization)
    n = mass.shape[0]
    z = 0 if null is None else null.shape[1]
    locked = np.zeros((n, 0)) if null is None else in_working_units(null, weights)
    storage, theta = _thick_restart(
        working, times_mass, weights, solve, sigma, below=0, above=k - z, tol=tol, locked=locked
    )
    if z:
        vectors = np.empty((n, k), order="F")
        vectors[:, :z] = null
        vectors[:, z:] = storage[: n * (k - z)].reshape((n, k - z), order="F")
        if weights is not None:
            vectors[:, z:] /= weights[:, None]
        return vectors, backend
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
        working,
        times_mass,
        weights,
        solve,
        tau,
        below=below,
        above=above,
        tol=tol,
        locked=np.zeros((working.shape[0], 0)),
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
    locked: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The iteration of :func:`block_lanczos` and :func:`window_lanczos`.

    ``locked`` (n, z) are B-orthonormal eigenvectors of the working pencil kept out of
    the Krylov space (deflated): the start block and every solved block are
    B-orthogonalized against them.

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
    start = np.asfortranarray(rng.standard_normal((n, width)))
    _project_out(start, times_mass, locked)
    _, basis[:, :width], _ = _m_orthonormalize(start, times_mass, basis[:, :0], rng, locked)
    # Kept Ritz vectors: the kept_above largest θ, largest first, then the kept_below
    # smallest, smallest first; the wanted ones lead each group.
    wanted = np.r_[:above, kept_above : kept_above + below]
    filled, recent = width, 0
    orthogonality = _Semiorthogonality(size + width, locked)
    for _ in range(MAX_RESTARTS):
        while True:
            current = slice(filled - width, filled)
            expanded = np.asfortranarray(solve(times_mass(basis[:, current])))
            _project_out(expanded, times_mass, locked)
            coefficients, basis[:, filled : filled + width], coupling = orthogonality.extend(
                expanded, times_mass, basis, projected, filled, recent, rng, final=filled == size
            )
            projected[:filled, current] = coefficients
            recent = 2 * width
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


class _Semiorthogonality:
    """Partial re-orthogonalization of the block Lanczos basis (Simon 1984, block form).

    ``omega[i, c]`` estimates the M-inner product of basis column i with a later column c
    (column blocks are written when their block is made; a block's diagonal is I). From
    the Lanczos relation Op·V = V·P (P the projected matrix as built, column by column),
    the M-inner products of a new block N (with N·R = Op·Q − V_L·h, V_L the last two blocks
    of the three-term recurrence, Q the current block) with the earlier columns satisfy
    ``V_iᵀM N R = P[:, i]ᵀ Ω[:, Q] − Ω[i, L] h`` up to rounding, which is added as
    :data:`NOISE`·ε to every estimate (two local passes leave N's inner products with
    V_L at that level). When an estimate exceeds :data:`OMEGA_TOL` (semi-orthogonality),
    N and Q are orthogonalized against the earlier basis together, in one pass that
    reads it once: Q's inner products feed the next estimate, and in shift-invert mode
    they grow ≈ 100× per block. As in Simon's scheme, Q is corrected after Op·Q was
    taken and the coefficients of that pass are not entered in P (both are of the
    order of the estimate). The last block of a cycle, which starts the next cycle, is
    always orthogonalized in full.
    """

    def __init__(self, columns: int, locked: np.ndarray) -> None:
        self.locked = locked
        self.omega = np.zeros((columns, columns))
        self.full_passes = 0

    def extend(
        self,
        expanded: np.ndarray,
        times_mass: MassProduct,
        basis: np.ndarray,
        projected: np.ndarray,
        filled: int,
        recent: int,
        rng: np.random.Generator,
        *,
        final: bool,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The next block of the basis from ``expanded`` = Op·(current block).

        Returns the coefficients (filled, b) entered in column Q of P, the new block
        (n, b) and its coupling R (b, b).
        """
        width = expanded.shape[1]
        new = slice(filled, filled + width)
        self.omega[new, new] = np.eye(width)
        if not recent:
            coefficients, q, r = _m_orthonormalize(
                expanded, times_mass, basis[:, :filled], rng, self.locked
            )
            self._orthogonal(filled, new)
            return coefficients, q, r
        remainder = np.asfortranarray(expanded)
        scale = _squared_scale(remainder, times_mass)
        coefficients = np.zeros((filled, width))
        local = filled - recent
        for _ in range(2):
            coefficients[local:] += _project_out(remainder, times_mass, basis[:, local:filled])
        gram = remainder.T @ times_mass(remainder)
        if final or self._estimate(projected, filled, recent, coefficients, gram):
            start = filled - width
            both = np.asfortranarray(np.hstack([basis[:, start:filled], remainder]))
            _project_out(both, times_mass, basis[:, :start])
            basis[:, start:filled], remainder = both[:, :width], both[:, width:]
            self._orthogonal(start, slice(start, filled))
            self._orthogonal(filled, new)
            self.full_passes += 1
            gram = None
        q, r = _normalize(remainder, times_mass, (self.locked, basis[:, :filled]), rng, scale, gram)
        return coefficients, q, r

    def _orthogonal(self, filled: int, new: slice) -> None:
        self.omega[:filled, new] = EPSILON

    def _estimate(
        self,
        projected: np.ndarray,
        filled: int,
        recent: int,
        coefficients: np.ndarray,
        gram: np.ndarray,
    ) -> bool:
        """Write the estimates of the new block's column and say whether they exceed OMEGA_TOL."""
        width = gram.shape[0]
        current, local = slice(filled - width, filled), filled - recent
        new = slice(filled, filled + width)
        try:
            upper = scipy.linalg.cholesky(0.5 * (gram + gram.T))
        except np.linalg.LinAlgError:
            return True
        noise = NOISE * EPSILON
        self.omega[local:filled, new] = noise
        if not local:
            return False
        inner = projected[:filled, :local].T @ self.omega[:filled, current]
        inner -= self.omega[:local, local:filled] @ coefficients[local:]
        estimate = scipy.linalg.solve_triangular(upper, inner.T, trans="T").T
        estimate += np.where(estimate < 0, -noise, noise)
        self.omega[:local, new] = estimate
        return bool(np.abs(estimate).max() > OMEGA_TOL)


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
