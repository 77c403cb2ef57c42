"""Nested coarse spaces of a sparse pencil (S, M) for the hierarchical eigensolver.

A level is coarsened by graph aggregation on the sparsity pattern of S, so the hierarchy
needs no mesh and serves every albo operator (and any sparse pencil with a local
pattern): a distance-2 maximal independent set of the pattern graph (Luby's randomized
rounds, vectorized) gives the seeds, every vertex joins its nearest seed (multi-source
breadth-first distance), and the indicator prolongation of those aggregates is smoothed
once over the pattern's neighbours, weight :data:`NEIGHBOUR_WEIGHT` against the vertex's
own 1, rows then normalized (smoothed aggregation). Every row of the prolongation
P is non-negative and sums to 1 (a partition of unity), so P reproduces constants
exactly and the null space of a Laplacian survives on every level. The coarse pencil is
the Galerkin projection (PᵀSP, PᵀMP). Nasikun & Hildebrandt (ACM TOG 2022, "The
Hierarchical Subspace Iteration Method for Laplace–Beltrami Eigenproblems") build their
nested spaces the same way in spirit, from farthest-point samples with partition-of-unity
weights; ``docs/design.md`` (Core) places the module.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

__all__ = [
    "NEIGHBOUR_WEIGHT",
    "COARSEST_SIZE",
    "HIERARCHY_SEED",
    "SPARSE_DEGREE",
    "Level",
    "build_hierarchy",
    "coarsen",
]

#: Coarsening stops once a level has at most this many rows (the dense solve's size),
#: or fewer than twice the rows the caller asks to keep.
COARSEST_SIZE = 600
#: Rows with at most this many pattern entries on average are coarsened by a distance-2
#: independent set, denser ones by a distance-1 set (see :func:`_independent_seeds`).
SPARSE_DEGREE = 10
#: Weight of a neighbour's aggregate against the vertex's own (1) in the smoothed
#: prolongation, before the rows are normalized: below 1, so that two aggregates with the
#: same neighbourhood (single vertices on a dense coarse pattern) keep distinct columns.
NEIGHBOUR_WEIGHT = 0.5
#: Seed of the random priorities of the independent-set rounds (the hierarchy is fixed).
HIERARCHY_SEED = 20220427


@dataclass(frozen=True, eq=False)
class Level:
    """One level of the hierarchy: its pencil and the prolongation from the next coarser.

    Attributes
    ----------
    stiffness, mass : scipy.sparse.csr_matrix, shape (n_l, n_l)
        S_l and M_l (the finest level's are the input pencil).
    prolongation : scipy.sparse.csr_matrix, shape (n_l, n_{l+1}), or None
        P_l, non-negative rows summing to 1; None on the coarsest level.
    build_seconds : float
        Wall time of coarsening the finer level to this one and projecting it (0 on the
        finest).
    """

    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    prolongation: sp.csr_matrix | None
    build_seconds: float = 0.0

    @property
    def size(self) -> int:
        """Number of rows n_l."""
        return self.stiffness.shape[0]


def _pattern(matrix: sp.csr_matrix) -> sp.csr_matrix:
    """The symmetric 0/1 pattern of ``matrix`` with its diagonal (float64 CSR)."""
    pattern = sp.csr_matrix(abs(matrix) + abs(matrix).T + sp.identity(matrix.shape[0]))
    pattern.data[:] = 1.0
    return pattern


def _independent_seeds(pattern: sp.csr_matrix, rng: np.random.Generator) -> np.ndarray:
    """A maximal set of vertices pairwise more than ``reach`` edges apart (sorted indices).

    ``reach`` is 2 on a mesh-like pattern (at most :data:`SPARSE_DEGREE` entries per row:
    about one seed per 8–10 vertices of a triangle mesh) and 1 on the wider pattern of a
    Galerkin-projected level. Luby's rounds on the ``reach``-th power of the pattern graph:
    each undecided vertex draws a priority, joins the set when it beats every undecided
    vertex within reach, and its neighbourhood leaves the competition; each round is a few
    sparse products.
    """
    n = pattern.shape[0]
    reachable = pattern if pattern.nnz > SPARSE_DEGREE * n else sp.csr_matrix(pattern @ pattern)
    reachable.data[:] = 1.0
    seeds = np.zeros(n, dtype=bool)
    undecided = np.ones(n, dtype=bool)
    rows = np.repeat(np.arange(n), np.diff(reachable.indptr))
    while undecided.any():
        priority = np.where(undecided, rng.random(n) + 1.0, 0.0)
        neighbour_best = np.zeros(n)
        others = reachable.indices != rows
        np.maximum.at(neighbour_best, rows[others], priority[reachable.indices[others]])
        chosen = undecided & (priority > neighbour_best)
        seeds |= chosen
        undecided &= ~((reachable @ chosen.astype(np.float64)) > 0)
    return np.flatnonzero(seeds)


def coarsen(
    stiffness: sp.csr_matrix, rng: np.random.Generator, *, at_least: int = 0
) -> sp.csr_matrix:
    """The prolongation P (n, n_c) of one coarsening step of the pattern of ``stiffness``.

    Seeds from :func:`_independent_seeds`, topped up with random other vertices to
    ``at_least`` (so that the last step lands on the coarsest size instead of below it);
    every vertex is assigned to its nearest seed in edges (ties as scipy's multi-source
    search breaks them; the set is maximal, so every connected component holds a seed and
    no aggregate spans two components). Row i of P is then the vertex's own aggregate
    (weight 1) plus :data:`NEIGHBOUR_WEIGHT` times each neighbour's, normalized to sum 1:
    non-negative, a partition of unity.
    """
    pattern = _pattern(stiffness)
    seeds = _independent_seeds(pattern, rng)
    if len(seeds) < at_least:
        others = np.setdiff1d(np.arange(pattern.shape[0]), seeds)
        count = min(at_least, pattern.shape[0]) - len(seeds)
        extra = rng.choice(others, size=count, replace=False)
        seeds = np.sort(np.concatenate([seeds, extra]))
    graph = sp.csr_matrix(pattern - sp.identity(pattern.shape[0]))
    graph.eliminate_zeros()
    _, _, nearest = dijkstra(
        graph, indices=seeds, unweighted=True, min_only=True, return_predecessors=True
    )
    aggregate = np.searchsorted(seeds, nearest)
    n = stiffness.shape[0]
    indicator = sp.csr_matrix((np.ones(n), (np.arange(n), aggregate)), shape=(n, len(seeds)))
    smoothed = sp.csr_matrix(indicator + NEIGHBOUR_WEIGHT * (graph @ indicator))
    smoothed = sp.csr_matrix(sp.diags(1.0 / np.asarray(smoothed.sum(axis=1)).ravel()) @ smoothed)
    smoothed.sort_indices()
    return smoothed


def _galerkin(matrix: sp.csr_matrix, prolongation: sp.csr_matrix) -> sp.csr_matrix:
    """PᵀAP (n_c, n_c), symmetrized against rounding."""
    coarse = sp.csr_matrix(prolongation.T @ (matrix @ prolongation))
    return sp.csr_matrix(0.5 * (coarse + coarse.T))


def build_hierarchy(stiffness: sp.csr_matrix, mass: sp.csr_matrix, *, keep: int) -> list[Level]:
    """Levels from the finest (the given pencil) to the coarsest, Galerkin-projected.

    Parameters
    ----------
    stiffness, mass : scipy.sparse.csr_matrix, shape (n, n)
        The finest pencil.
    keep : int
        Columns the eigensolver carries (its subspace size m): coarsening stops at
        max(:data:`COARSEST_SIZE`, 2·keep) rows (the last step tops its seeds up to
        that size), or before a step that would not halve the level.

    Returns
    -------
    list of Level
        ``levels[0]`` is the input pencil, ``levels[-1]`` the coarsest (prolongation None);
        ``levels[l].prolongation`` maps level l + 1 to level l.
    """
    rng = np.random.default_rng(HIERARCHY_SEED)
    floor = max(COARSEST_SIZE, 2 * keep)
    pencils = [(sp.csr_matrix(stiffness), sp.csr_matrix(mass), 0.0)]
    prolongations: list[sp.csr_matrix] = []
    while pencils[-1][0].shape[0] > floor:
        clock = time.perf_counter()
        fine_s, fine_m, _ = pencils[-1]
        prolongation = coarsen(fine_s, rng, at_least=floor)
        if 2 * prolongation.shape[1] > fine_s.shape[0]:  # less than halved: not worth a level
            break
        coarse_s, coarse_m = _galerkin(fine_s, prolongation), _galerkin(fine_m, prolongation)
        pencils.append((coarse_s, coarse_m, time.perf_counter() - clock))
        prolongations.append(prolongation)
    return [
        Level(s, m, prolongations[index] if index < len(prolongations) else None, seconds)
        for index, (s, m, seconds) in enumerate(pencils)
    ]
