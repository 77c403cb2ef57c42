"""Spectrum slicing: the k smallest eigenpairs as independent shift-invert slices.

The index range [0, k) is cut into ``s`` consecutive ranges, one per slice. Slice 0
is the ordinary shift-invert block Lanczos run around the negative shift σ (S − σM
positive definite), for the lowest indices. Every other slice gets its own shift τ
inside the spectrum, near the eigenvalue estimated for the middle of its range, and
its own LDLᵀ factorization of S − τM, which is indefinite. By Sylvester's law of
inertia the number of negative pivots of that factorization is exactly ν(τ), the
number of eigenvalues below τ, so the slice knows the global index of every
eigenvalue it finds: the ``ν(τ) − lo`` nearest below τ and the ``hi − ν(τ)``
nearest above τ are the indices [lo, hi) (:func:`albo.lanczos.window_lanczos`).

Neighbouring slices overlap by :data:`OVERLAP` indices on each side of their common
boundary. The overlapping eigenvalues must agree (an eigenvalue that one slice
missed shifts its indices and shows up as a mismatch), and the boundary is moved to
the widest relative gap inside the overlap, so that a cluster of (near-)multiple
eigenvalues is taken whole from one slice. Each orthogonalization basis holds about
k/s vectors instead of k, so the re-orthogonalization and Rayleigh-Ritz work, which
grows as (basis size)², falls; the slices share no data and run on separate cores
(forked processes writing into one shared buffer, see :func:`run_slices`). Every slice
needs almost as many block solves as one run for all k pairs would, so slicing pays only
from a few hundred pairs (:data:`AUTO_MIN_PAIRS`; benchmarks/README.md, "Spectrum
slicing").
The output is the same, bit for bit, whatever the number of processes and whichever
slice finishes first: every slice is computed by the same code from the same inputs,
and the merge reads them in index order.
"""

from __future__ import annotations

import mmap
import multiprocessing
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from albo.lanczos import block_lanczos, window_lanczos, working_pencil
from albo.threads import usable_cpus

__all__ = [
    "AUTO_MIN_PAIRS",
    "MATCH_RTOL",
    "OVERLAP",
    "SHIFT_MOVES",
    "SLICING_FACTORIZATIONS",
    "SPLIT_RTOL",
    "SliceResult",
    "SlicingError",
    "can_fork",
    "edge_values",
    "inertia_factor",
    "merge_slices",
    "plan_ranges",
    "run_slices",
    "shared_buffer",
    "slice_plan",
    "slice_shift",
    "solve_sliced",
    "solve_window",
    "weyl_estimate",
]

#: Indices computed by both neighbouring slices on each side of their boundary.
OVERLAP = 4
#: The overlapping eigenvalues of two slices must agree to this fraction of the larger.
MATCH_RTOL = 1e-8
#: The boundary is moved to a gap of at least this relative width (λ_{i+1} − λ_i)/λ_{i+1}
#: so that no (near-)multiple eigenvalue is split between two slices.
SPLIT_RTOL = 1e-6
#: ``slices="auto"`` uses two slices on two processes from this many pairs when two CPUs
#: are usable (else one slice: two in turn took 13 % less CPU but 15 % more wall time at
#: michael0 k = 300 on the loaded machine; benchmarks/README.md, "Spectrum slicing").
AUTO_MIN_PAIRS = 250
#: The ``factorization`` values slicing runs with: interior slices need CHOLMOD's LDLᵀ.
SLICING_FACTORIZATIONS = ("auto", "cholmod")

#: How many times a slice's shift is moved when its inertia puts it outside its range.
SHIFT_MOVES = 3


class SlicingError(RuntimeError):
    """The slices do not fit together (a slice missed an eigenvalue, or no gap to split at)."""


@dataclass(frozen=True)
class SliceResult:
    """Where one slice's eigenpairs are, and the eigenvalues at its edges.

    Attributes
    ----------
    lo, hi : int
        Global index range [lo, hi) of the slice's pairs (0 = the smallest eigenvalue).
    column : int
        Column of the shared output buffer that holds the pair of index ``lo``; the
        pairs follow in index order.
    first, last : numpy.ndarray, shape (2 * OVERLAP,)
        Rayleigh quotients (units of λ) of the first and last ``2 * OVERLAP`` pairs.
    """

    lo: int
    hi: int
    column: int
    first: np.ndarray
    last: np.ndarray


def weyl_estimate(mass: sp.spmatrix, index: np.ndarray | float) -> np.ndarray:
    """Weyl's law for a surface: λ_i ≈ 4π i / area (units 1/length²).

    Parameters
    ----------
    mass : scipy.sparse matrix, shape (n, n)
        M; its total 1ᵀM1 is the area.
    index : array_like
        Eigenvalue indices (0 = the smallest).

    Returns
    -------
    numpy.ndarray
        The estimates, same shape as ``index``. Only used to place the shifts: a
        wrong estimate costs time (the slice's shift is moved, see
        :func:`solve_window`), never correctness, since the inertia gives the indices.
    """
    return 4.0 * np.pi * np.asarray(index, dtype=np.float64) / float(mass.sum())


def slice_plan(
    slices: int | str, k: int, *, zero_pairs: int, factorization: str
) -> tuple[int, int]:
    """How many slices, on how many processes, for k pairs.

    Parameters
    ----------
    slices : int or "auto"
        Requested number of slices. "auto": 2 when k ≥ :data:`AUTO_MIN_PAIRS` and two
        CPUs are usable, else 1 (so ``OMP_NUM_THREADS=1`` runs exactly the one-slice
        solver; the pairs of 1 and 2 slices agree to rounding, not bit for bit).
    k : int
        Number of pairs.
    zero_pairs : int
        Expected number of zero eigenvalues (free connected components): they must all
        fall in the lowest slice, which alone refines null vectors.
    factorization : str
        The requested factorization; "scipy" (SuperLU) means one slice.

    Returns
    -------
    slices, processes : int
        At most as many slices as :func:`plan_ranges` allows for k (1 if the lowest
        slice could not hold the zero pairs), and at most as many processes as
        slices and usable CPUs (:func:`albo.threads.usable_cpus`, which honours
        ``OMP_NUM_THREADS``; 1 where fork is not available, see :func:`can_fork`).

    Raises
    ------
    ValueError
        If ``slices`` is neither "auto" nor a positive integer, or more than one slice
        is asked for without CHOLMOD (scikit-sparse) or with another ``factorization``
        than "auto" or "cholmod".
    """
    cpus = usable_cpus()
    if slices == "auto":
        try:
            import sksparse.cholmod  # noqa: F401
        except ImportError:
            return 1, 1
        wanted = 2 if k >= AUTO_MIN_PAIRS and cpus >= 2 and can_fork() else 1
        if factorization not in SLICING_FACTORIZATIONS:
            wanted = 1
    elif isinstance(slices, bool) or not isinstance(slices, int | np.integer) or slices < 1:
        raise ValueError(f"slices must be 'auto' or a positive integer, got {slices!r}")
    else:
        wanted = int(slices)
        if wanted > 1 and factorization not in SLICING_FACTORIZATIONS:
            raise ValueError("slices > 1 needs CHOLMOD; use factorization='auto' or 'cholmod'")
    wanted = max(1, min(wanted, k // (4 * OVERLAP)))
    if wanted > 1 and zero_pairs >= round(k / wanted) - OVERLAP:
        wanted = 1
    return wanted, min(wanted, cpus) if can_fork() else 1


def plan_ranges(k: int, slices: int) -> list[tuple[int, int]]:
    """Index ranges [lo, hi) of ``slices`` slices covering [0, k), with the overlaps.

    The boundaries are at round(j k / s); every range but the first starts
    :data:`OVERLAP` below its boundary and every range but the last ends
    :data:`OVERLAP` above the next one.
    """
    if slices < 1 or k < slices * 4 * OVERLAP:
        raise ValueError(
            f"cannot cut k = {k} pairs into {slices} slices: each slice needs at least "
            f"{4 * OVERLAP} pairs"
        )
    bounds = [round(j * k / slices) for j in range(slices + 1)]
    return [
        (
            max(0, bounds[j] - OVERLAP) if j else 0,
            bounds[j + 1] + (OVERLAP if j < slices - 1 else 0),
        )
        for j in range(slices)
    ]


def merge_slices(results: list[SliceResult], k: int) -> list[tuple[int, int]]:
    """Which columns of the shared buffer hold the k merged pairs, in index order.

    Parameters
    ----------
    results : list of SliceResult
        The slices in index order; neighbours overlap (``results[j].hi > results[j+1].lo``).
    k : int
        Number of pairs.

    Returns
    -------
    list of (int, int)
        (first column, number of columns) runs whose concatenation is the pairs 0 … k−1.

    Raises
    ------
    SlicingError
        If two neighbours' overlapping eigenvalues differ by more than
        :data:`MATCH_RTOL` (one of them missed an eigenvalue), or their overlap has
        no gap of relative width :data:`SPLIT_RTOL` to split at.
    """
    runs = []
    start = 0  # first global index not yet taken
    for left, right in zip(results[:-1], results[1:], strict=True):
        if left.hi - right.lo != 2 * OVERLAP:
            raise ValueError(f"slices must overlap by {2 * OVERLAP} indices")
        ours, theirs = left.last, right.first
        scale = max(float(np.abs(ours).max()), float(np.abs(theirs).max()))
        mismatch = float(np.abs(ours - theirs).max())
        if mismatch > MATCH_RTOL * scale:
            raise SlicingError(
                f"slices [{left.lo}, {left.hi}) and [{right.lo}, {right.hi}) disagree on their "
                f"overlap by {mismatch / scale:.1e} relative: one of them missed an eigenvalue"
            )
        middle = 0.5 * (ours + theirs)
        gaps = np.diff(middle) / np.abs(middle[1:])
        widest = int(np.argmax(gaps))
        if not gaps[widest] >= SPLIT_RTOL:
            raise SlicingError(
                f"no gap of relative width {SPLIT_RTOL:g} among the eigenvalues "
                f"{right.lo}…{left.hi - 1} to split slices at"
            )
        split = right.lo + widest + 1  # indices below come from ``left``
        runs.append((left.column + start - left.lo, split - start))
        start = split
    last = results[-1]
    runs.append((last.column + start - last.lo, k - start))
    return runs


def shared_buffer(n: int, columns: int) -> np.ndarray:
    """A zero-filled (n, columns) Fortran-ordered float64 array in memory shared with forks."""
    size = max(1, n * columns * 8)
    memory = mmap.mmap(-1, size, flags=mmap.MAP_SHARED | mmap.MAP_ANONYMOUS)
    return np.frombuffer(memory, dtype=np.float64, count=n * columns).reshape(
        (n, columns), order="F"
    )


def can_fork() -> bool:
    """Whether slices may run in forked processes (Linux: fork is cheap and copy-on-write)."""
    return sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods()


def inertia_factor(matrix: sp.spmatrix) -> tuple[Callable[[np.ndarray], np.ndarray], int]:
    """LDLᵀ factorization of a symmetric, possibly indefinite matrix, and its inertia.

    Parameters
    ----------
    matrix : scipy.sparse matrix, shape (n, n)
        Symmetric and non-singular (S − τM with τ not an eigenvalue).

    Returns
    -------
    solve : callable
        ``solve(b)`` for b of shape (n,) or (n, c) returns A⁻¹b.
    negative : int
        Number of negative pivots of D, which by Sylvester's law of inertia is the
        number of negative eigenvalues of A (for A = S − τM: eigenvalues of the
        pencil below τ).

    Raises
    ------
    SlicingError
        If scikit-sparse is missing or a pivot is zero (τ is an eigenvalue to rounding).
    """
    try:
        from sksparse.cholmod import cholesky
    except ImportError as exc:
        raise SlicingError(
            "spectrum slicing needs scikit-sparse: pip install 'albo[fast]'"
        ) from exc
    factor = cholesky(sp.csc_matrix(matrix), mode="simplicial")
    pivots = factor.D()
    if not np.all(np.isfinite(pivots)) or np.any(pivots == 0):
        raise SlicingError("the slice's shift is an eigenvalue to rounding (zero LDLᵀ pivot)")
    return factor.solve_A, int(np.count_nonzero(pivots < 0))


def run_slices(tasks: list[Callable[[], SliceResult]], workers: int) -> list[SliceResult]:
    """Run ``tasks`` on ``workers`` processes (this one and forks); results in task order.

    Process p runs tasks p, p + workers, …, in that order; this process is p = 0. The
    tasks write their eigenvectors into memory shared with the forks (see
    :func:`shared_buffer`) and return only the small :class:`SliceResult`. An exception
    in a fork is raised here after every process has ended.
    """
    workers = max(1, min(workers, len(tasks)))
    if workers == 1 or not can_fork():
        return [task() for task in tasks]
    context = multiprocessing.get_context("fork")
    children = []
    for worker in range(1, workers):
        receiver, sender = context.Pipe(duplex=False)
        mine = list(range(worker, len(tasks), workers))
        process = context.Process(target=_child, args=(sender, [tasks[i] for i in mine]))
        process.start()
        sender.close()
        children.append((process, receiver, mine))
    results: dict[int, SliceResult] = {}
    failure: BaseException | None = None
    try:
        for index in range(0, len(tasks), workers):
            results[index] = tasks[index]()
    except BaseException as exc:
        failure = exc
    for process, receiver, mine in children:
        try:
            outcome = receiver.recv()
        except EOFError:
            outcome = SlicingError(f"a slice process ended with exit code {process.exitcode}")
        process.join()
        if isinstance(outcome, BaseException):
            failure = failure or outcome
        else:
            results.update(zip(mine, outcome, strict=True))
    if failure is not None:
        raise failure
    return [results[index] for index in range(len(tasks))]


def _child(sender: Any, tasks: list[Callable[[], SliceResult]]) -> None:
    """Body of a forked slice process: run the tasks, send their results (or the error)."""
    try:
        outcome: Any = [task() for task in tasks]
    except BaseException as exc:
        outcome = exc
    sender.send(outcome)
    sender.close()


def slice_shift(mass: sp.spmatrix, lo: int, hi: int) -> float:
    """First shift of the slice of indices [lo, hi): Weyl's estimate of its middle eigenvalue."""
    return float(weyl_estimate(mass, 0.5 * (lo + hi)))


def solve_window(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    lo: int,
    hi: int,
    tol: float,
    out: np.ndarray,
) -> np.ndarray:
    """Eigenpairs of global indices [lo, hi) (lo > 0) around an interior shift.

    The shift starts at :func:`slice_shift`; while the inertia ν(τ) puts it outside
    [lo, hi], it is moved along the line through the origin and (τ, ν(τ))
    (Weyl's law is linear in the index), at most :data:`SHIFT_MOVES` times. Then the
    ν(τ) − lo pairs below τ and hi − ν(τ) above are computed (when τ is still
    outside the range, more on one side, and the extra ones are dropped).

    Parameters
    ----------
    stiffness, mass : scipy.sparse.csr_matrix, shape (n, n)
        S and M.
    lo, hi : int
        Global index range.
    tol : float
        Largest acceptable relative residual.
    out : numpy.ndarray, shape (n, hi - lo)
        Receives the eigenvectors, ascending.

    Returns
    -------
    numpy.ndarray, shape (hi - lo,)
        The eigenvalues (Ritz values), ascending.
    """
    tau = slice_shift(mass, lo, hi)
    for move in range(SHIFT_MOVES + 1):
        working, times_mass, weights = working_pencil(sp.csr_matrix(stiffness - tau * mass), mass)
        solve, below_tau = inertia_factor(working)
        if lo <= below_tau <= hi or move == SHIFT_MOVES:
            break
        tau *= 0.5 * (lo + hi) / max(below_tau, 0.5)
    below, above = max(0, below_tau - lo), max(0, hi - below_tau)
    if below + above == hi - lo:
        return window_lanczos(
            working, times_mass, weights, solve, tau, below=below, above=above, tol=tol, out=out
        )
    wide = np.empty((out.shape[0], below + above), order="F")
    values = window_lanczos(
        working, times_mass, weights, solve, tau, below=below, above=above, tol=tol, out=wide
    )
    first = max(0, lo - below_tau)  # pairs below lo computed because τ lies above hi ...
    out[:] = wide[:, first : first + hi - lo]  # ... or below lo
    return values[first : first + hi - lo]


def edge_values(
    stiffness: sp.csr_matrix, mass: sp.csr_matrix, vectors: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh quotients of the first and of the last 2·OVERLAP columns of ``vectors``."""
    width = 2 * OVERLAP

    def quotients(block: np.ndarray) -> np.ndarray:
        block = np.ascontiguousarray(block)
        return np.einsum("ij,ij->j", block, stiffness @ block) / np.einsum(
            "ij,ij->j", block, mass @ block
        )

    return quotients(vectors[:, :width]), quotients(vectors[:, -width:])


def solve_sliced(
    stiffness: sp.csr_matrix,
    mass: sp.csr_matrix,
    k: int,
    sigma: float,
    tol: float,
    factorization: str,
    *,
    slices: int,
    workers: int,
    null: np.ndarray | None = None,
) -> tuple[np.ndarray, str]:
    """The k smallest eigenvectors of S φ = λ M φ by ``slices`` slices on ``workers`` processes.

    Parameters
    ----------
    stiffness, mass : scipy.sparse.csr_matrix, shape (n, n)
        S (symmetric positive semi-definite) and M (symmetric positive definite).
    k : int
        Number of pairs.
    sigma : float
        The negative shift of the lowest slice (units of λ).
    tol : float
        Largest acceptable relative residual of a returned pair.
    factorization : str
        Factorization of the lowest slice, passed to :func:`albo.linalg.factorize`.
    slices, workers : int
        Number of slices, and of processes that compute them (this one included).
    null : numpy.ndarray, shape (n, z), optional
        Known null vectors, deflated in the lowest slice (see :func:`block_lanczos`).

    Returns
    -------
    vectors : numpy.ndarray, shape (n, k)
        Eigenvectors in index order (not yet Rayleigh-Ritz'ed across slices), in
        memory shared with no other live process.
    backend : str
        The lowest slice's factorization.

    Raises
    ------
    SlicingError
        If the slices do not fit together (see :func:`merge_slices`).
    """
    n = stiffness.shape[0]
    ranges = plan_ranges(k, slices)
    columns = np.cumsum([0] + [hi - lo for lo, hi in ranges])
    buffer = shared_buffer(n, int(columns[-1]))
    backend: list[str] = []

    def task(j: int) -> Callable[[], SliceResult]:
        lo, hi = ranges[j]
        out = buffer[:, columns[j] : columns[j + 1]]

        def run() -> SliceResult:
            if j == 0:
                vectors, name = block_lanczos(
                    stiffness - sigma * mass,
                    mass,
                    hi,
                    sigma=sigma,
                    tol=tol,
                    factorization=factorization,
                    null=null,
                )
                out[:] = vectors
                backend.append(name)
            else:
                solve_window(stiffness, mass, lo, hi, tol, out)
            first, last = edge_values(stiffness, mass, out)
            return SliceResult(lo, hi, int(columns[j]), first, last)

        return run

    results = run_slices([task(j) for j in range(slices)], workers)
    position = 0
    for start, count in merge_slices(results, k):
        buffer[:, position : position + count] = buffer[:, start : start + count]
        position += count
    return buffer[:, :k], backend[0]
