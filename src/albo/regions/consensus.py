"""Consensus segmentation (Rodolà, Rota Bulò & Cremers 2014), as the ALB paper uses it.

Pipeline (the ALB paper, Sec. 3.1):

1. ``n_runs`` k-means clusterings (scikit-learn, one initialisation each, distinct seeds
   derived from ``seed``) of the Global Point Signature embedding ``phi_i / sqrt(lambda_i)``,
   ``i = 1..dims``, of the vertices (unweighted, as in the paper).
2. Vertices with identical rows of run labels are merged into *super-vertices* with summed
   (normalised) area weights ``w``; the *co-association* ``C[i, j]`` is the fraction of runs
   in which super-vertices i and j share a cluster.
3. The ℓ2 probabilistic pairwise consensus: minimise
   ``f(Y) = sum_ij w_i w_j (y_i . y_j - C[i, j])^2`` over column-stochastic ``Y`` (k × n_u)
   by pairwise coordinate descent. Each iteration takes the column s with the largest gap
   between its worst label (highest gradient among labels with positive mass) and its best
   label (lowest gradient), and moves mass from worst to best by the step that minimises f
   exactly along that move (a quartic in the step), capped by the mass available; the
   iteration stops when every gap is ``<= tol``. The linearised step ``min(gap / den,
   Y[u-, s])`` is this step with the quartic self-pair term (s, s) left out; keeping it
   makes every step a guaranteed decrease.
4. Each vertex takes the label of largest membership; regions are the connected
   components of every label on the mesh, those below ``min_area`` of the area dropped.

The start is deterministic: k prototypes spread by farthest-point sampling in ``1 - C``,
each column initially proportional to its co-association with them. The gradient
``G = 4 (Y W Y^T Y - Y W C) W`` (W = diag(w)) is maintained incrementally: one iteration
changes one column, which changes ``Y W Y^T`` by a rank-2 term, so updating G is one
(k, 3) @ (3, n_u) product, O(k n_u).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from albo.descriptors import gps
from albo.mesh import MeshLike, as_mesh
from albo.regions.inputs import AreasLike, vertex_areas
from albo.regions.regionset import RegionSet
from albo.spectrum import Spectrum

MAX_SUPER_VERTICES = 15000
"""Largest number of super-vertices (the co-association is a dense n_u x n_u array)."""

__all__ = [
    "MAX_SUPER_VERTICES",
    "ConsensusResult",
    "consensus_from_labelings",
    "consensus_objective",
    "consensus_segmentation",
    "label_regions",
]


@dataclass(frozen=True, eq=False)
class ConsensusResult:
    """Output of the pairwise consensus solver on a set of labelings.

    Attributes
    ----------
    labels : ndarray, shape (n,), int64
        Consensus label of every element, numbered 0, 1, ... in order of first occurrence.
    membership : ndarray, shape (k, n_u)
        Column-stochastic soft assignment ``Y`` of the super-vertices.
    super_vertex : ndarray, shape (n,), int64
        Super-vertex of every element; super-vertices are numbered in order of their first
        element, so the numbering does not depend on how the input labels are numbered.
    weights : ndarray, shape (n_u,)
        Super-vertex weights, summing to 1.
    coassociation : ndarray, shape (n_u, n_u)
        Fraction of labelings in which two super-vertices share a label.
    objective : ndarray, shape (T + 1,)
        ``f(Y)`` before the first and after every iteration.
    converged : bool
        Whether the largest gap fell to ``tol`` (a RuntimeWarning says why if not).
    """

    labels: np.ndarray
    membership: np.ndarray
    super_vertex: np.ndarray
    weights: np.ndarray
    coassociation: np.ndarray
    objective: np.ndarray
    converged: bool


def consensus_objective(
    membership: np.ndarray, coassociation: np.ndarray, weights: np.ndarray
) -> float:
    """Consensus objective ``sum_ij w_i w_j (y_i . y_j - C[i, j])^2``.

    Parameters
    ----------
    membership : ndarray, shape (k, n_u)
        Column-stochastic soft assignment Y.
    coassociation : ndarray, shape (n_u, n_u)
        Target co-association C.
    weights : ndarray, shape (n_u,)
        Element weights w.

    Returns
    -------
    float
    """
    residual = membership.T @ membership - coassociation
    return float(weights @ (residual**2) @ weights)


def _super_vertices(label_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge identical label rows: (super-vertex per element (n,), representative rows (n_u,))."""
    _, first, inverse = np.unique(label_matrix, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    return rank[inverse], np.sort(first)


def _coassociation(rows: np.ndarray) -> np.ndarray:
    """Co-association of label rows (n_u, m): ``C[i, j]`` = fraction of columns where equal."""
    n_u, n_runs = rows.shape
    # One-hot indicator blocks of all runs side by side (B, n_u x total labels): C = B B^T / m.
    compact = [np.unique(rows[:, r], return_inverse=True)[1].reshape(-1) for r in range(n_runs)]
    offsets = np.cumsum([0] + [int(c.max()) + 1 for c in compact])
    columns = np.stack(compact, axis=1) + offsets[:-1]
    indicator = sp.csr_matrix(
        (np.ones(n_u * n_runs), (np.repeat(np.arange(n_u), n_runs), columns.reshape(-1))),
        shape=(n_u, int(offsets[-1])),
    )
    return (indicator @ indicator.T).toarray() / n_runs


def _initial_membership(coassociation: np.ndarray, weights: np.ndarray, k: int) -> np.ndarray:
    """Deterministic start (k, n_u): soft assignment to k prototypes spread by co-association.

    The first prototype is the heaviest super-vertex, each next one the farthest (in
    ``1 - C``) from those chosen; column j starts proportional to ``C[prototypes, j]``.
    """
    prototypes = [int(np.argmax(weights))]
    distance = 1.0 - coassociation[prototypes[0]]
    for _ in range(1, k):
        prototypes.append(int(np.argmax(distance)))
        distance = np.minimum(distance, 1.0 - coassociation[prototypes[-1]])
    membership = coassociation[prototypes] + 1e-3
    return membership / membership.sum(axis=0)


def _real_cubic_roots(a: float, b: float, c: float, d: float) -> list[float]:
    """Real roots of ``a x^3 + b x^2 + c x + d`` (a > 0), closed form plus two Newton polishes."""
    shift = b / (3.0 * a)
    p = (3.0 * a * c - b * b) / (3.0 * a * a)
    q = (2.0 * b**3 - 9.0 * a * b * c + 27.0 * a * a * d) / (27.0 * a**3)
    discriminant = (q / 2.0) ** 2 + (p / 3.0) ** 3
    if discriminant >= 0.0:
        root = math.sqrt(discriminant)
        roots = [math.cbrt(-q / 2.0 + root) + math.cbrt(-q / 2.0 - root)]
    else:
        radius = 2.0 * math.sqrt(-p / 3.0)
        angle = math.acos(max(-1.0, min(1.0, 3.0 * q / (p * radius)))) / 3.0
        roots = [radius * math.cos(angle - 2.0 * math.pi * i / 3.0) for i in range(3)]
    polished = []
    for x in roots:
        x -= shift
        for _ in range(2):
            slope = (3.0 * a * x + 2.0 * b) * x + c
            if slope != 0.0:
                x -= (((a * x + b) * x + c) * x + d) / slope
        polished.append(x)
    return polished


def _best_step(c1: float, c2: float, c3: float, c4: float, largest: float) -> tuple[float, float]:
    """Minimiser over ``[0, largest]`` of ``c1 d + c2 d^2 + c3 d^3 + c4 d^4`` (c4 > 0) and value.

    Candidates are the cap and the stationary points inside the interval; the change of
    the objective is evaluated exactly at each.
    """
    candidates = [largest]
    candidates += [
        x for x in _real_cubic_roots(4.0 * c4, 3.0 * c3, 2.0 * c2, c1) if 0 < x < largest
    ]
    best_step, best_change = 0.0, 0.0
    for x in candidates:
        change = x * (c1 + x * (c2 + x * (c3 + x * c4)))
        if change < best_change:
            best_step, best_change = x, change
    return best_step, best_change


def _pairwise_descent(
    membership: np.ndarray,
    coassociation: np.ndarray,
    weights: np.ndarray,
    tol: float,
    max_iter: int,
) -> tuple[np.ndarray, np.ndarray, str]:
    """Projected pairwise coordinate descent on f(Y).

    Returns Y, the objective trace and why it stopped: ``"converged"`` (every gap ``<=
    tol``), ``"max_iter"`` or ``"stalled"`` (a gap above ``tol`` but no step that lowers
    the objective in floating point).
    """
    Y = membership.copy()
    w = weights
    k = Y.shape[0]
    weighted_coassociation = coassociation * w  # C W: row s is (c_sj w_j)_j
    gram = (Y * w) @ Y.T  # Y W Y^T, (k, k)
    G = 4.0 * (gram @ Y - Y @ weighted_coassociation.T) * w
    objective = [consensus_objective(Y, coassociation, w)]
    stop = "max_iter"
    directions = np.empty((k, 3))
    factors = np.empty((3, Y.shape[1]))
    for _ in range(max_iter):
        # Reductions over the k labels of every column (along axis 0: elementwise and fast).
        movable = np.where(Y > 0.0, G, -np.inf)
        gaps = movable.max(axis=0) - G.min(axis=0)
        s = int(np.argmax(gaps))
        gap = float(gaps[s])
        if gap <= tol:
            stop = "converged"
            break
        up, down = int(np.argmin(G[:, s])), int(np.argmax(movable[:, s]))
        w_s = float(w[s])
        y = Y[:, s].copy()
        c = coassociation[s]
        # Objective along y_s + step (e_up - e_down): the pairs (s, j != s) contribute a
        # quadratic, the pair (s, s) a quartic.
        spread = Y[up] - Y[down]  # y_j . (e_up - e_down)
        p = y[up] - y[down]
        q = y @ y - c[s]
        second = w @ spread**2 - w_s * p * p
        step, change = _best_step(
            -gap,
            2.0 * w_s * second + w_s**2 * (4.0 * p * p + 4.0 * q),
            8.0 * w_s**2 * p,
            4.0 * w_s**2,
            float(y[down]),
        )
        if step == 0.0:
            stop = "stalled"
            break
        y_new = y.copy()
        y_new[up] += step
        y_new[down] = 0.0 if step == y[down] else y[down] - step
        # Columns j != s of G change by 4 w_s w_j [(y_new.y_j) y_new - (y.y_j) y - step c_sj d]:
        # one (k, 3) @ (3, n_u) product.
        factors[0] = y_new @ Y
        factors[1] = -(y @ Y)
        factors[2] = -step * c
        factors *= (4.0 * w_s) * w
        directions[:, 0], directions[:, 1] = y_new, y
        directions[:, 2] = 0.0
        directions[up, 2], directions[down, 2] = 1.0, -1.0
        G += directions @ factors
        gram += w_s * (np.outer(y_new, y_new) - np.outer(y, y))
        Y[:, s] = y_new
        G[:, s] = 4.0 * w_s * (gram @ y_new - Y @ weighted_coassociation[s])
        objective.append(objective[-1] + change)
    return Y, np.asarray(objective), stop


def consensus_from_labelings(
    label_matrix: np.ndarray,
    weights: np.ndarray | None = None,
    n_clusters: int = 10,
    tol: float = 1e-7,
    max_iter: int | None = None,
) -> ConsensusResult:
    """ℓ2 probabilistic pairwise consensus of several labelings of the same elements.

    Parameters
    ----------
    label_matrix : array_like, shape (n, m)
        Column r is the r-th labeling (any integer labels) of the n elements.
    weights : array_like, shape (n,), optional
        Positive element weights (e.g. vertex areas); default uniform. Normalised to sum 1.
    n_clusters : int, default 10
        Number k of consensus labels (rows of Y); fewer may end up used.
    tol : float, default 1e-7
        Stop when the largest gradient gap of any column is at most ``tol``.
    max_iter : int, optional
        Iteration cap; default ``200 * n_u``. A warning is issued if it is reached.

    Returns
    -------
    ConsensusResult
        Does not depend on how each labeling numbers its labels, nor on the order of the
        labelings.
    """
    label_matrix = np.asarray(label_matrix)
    if label_matrix.ndim != 2 or label_matrix.shape[0] == 0 or label_matrix.shape[1] == 0:
        raise ValueError(
            f"label_matrix must have shape (n, m) with n, m >= 1, got {label_matrix.shape}"
        )
    if not np.issubdtype(label_matrix.dtype, np.integer):
        raise ValueError("label_matrix must hold integer labels")
    n = label_matrix.shape[0]
    if weights is None:
        weights = np.ones(n)
    weights = np.asarray(weights, dtype=np.float64)
    if weights.shape != (n,) or not np.all(np.isfinite(weights)) or np.any(weights <= 0):
        raise ValueError(f"weights must be {n} finite positive numbers")
    if n_clusters < 1:
        raise ValueError(f"n_clusters must be at least 1, got {n_clusters}")
    super_vertex, representatives = _super_vertices(label_matrix)
    if len(representatives) > MAX_SUPER_VERTICES:
        raise ValueError(
            f"the labelings define {len(representatives)} super-vertices (more than "
            f"{MAX_SUPER_VERTICES}); their dense co-association would need "
            f"{len(representatives) ** 2 * 8 / 1e9:.1f} GB: use fewer runs or clusters"
        )
    super_weights = np.bincount(super_vertex, weights=weights)
    super_weights = super_weights / super_weights.sum()
    coassociation = _coassociation(label_matrix[representatives])
    k = min(n_clusters, len(representatives))
    if max_iter is None:
        max_iter = 200 * len(representatives)
    start = _initial_membership(coassociation, super_weights, k)
    membership, objective, stop = _pairwise_descent(
        start, coassociation, super_weights, tol, max_iter
    )
    if stop != "converged":
        reason = (
            f"after {max_iter} iterations; raise max_iter"
            if stop == "max_iter"
            else f"at iteration {len(objective) - 1}: no step lowers the objective in "
            "floating point; raise tol"
        )
        warnings.warn(
            f"consensus solver stopped before every gap reached {tol} {reason}",
            RuntimeWarning,
            stacklevel=2,
        )
    raw = np.argmax(membership, axis=0)[super_vertex]
    _, first, inverse = np.unique(raw, return_index=True, return_inverse=True)
    rank = np.empty(len(first), dtype=np.int64)
    rank[np.argsort(first)] = np.arange(len(first))
    return ConsensusResult(
        labels=rank[inverse.reshape(-1)],
        membership=membership,
        super_vertex=super_vertex,
        weights=super_weights,
        coassociation=coassociation,
        objective=objective,
        converged=stop == "converged",
    )


def label_regions(
    mesh: MeshLike, labels: np.ndarray, *, areas: np.ndarray, min_area: float
) -> list[np.ndarray]:
    """Connected components of every label on the mesh graph, small ones dropped.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The mesh (n vertices).
    labels : ndarray, shape (n,)
        Integer label per vertex.
    areas : ndarray, shape (n,)
        Vertex areas.
    min_area : float
        Smallest kept component, as a fraction of the total area.

    Returns
    -------
    list of ndarray
        Sorted vertex indices of each kept component, in order of first vertex.
    """
    mesh = as_mesh(mesh)
    edges = mesh.edges
    same = labels[edges[:, 0]] == labels[edges[:, 1]]
    n = mesh.n_vertices
    graph = sp.coo_matrix(
        (np.ones(int(same.sum())), (edges[same, 0], edges[same, 1])), shape=(n, n)
    )
    _, component = connected_components(graph, directed=False)
    component_area = np.bincount(component, weights=areas)
    kept = np.flatnonzero(component_area >= min_area * areas.sum())
    order = np.argsort(component, kind="stable")
    boundaries = np.searchsorted(component[order], np.arange(len(component_area) + 1))
    return [order[boundaries[c] : boundaries[c + 1]] for c in kept]


def consensus_segmentation(
    spectrum: Spectrum,
    mesh: MeshLike,
    *,
    n_runs: int = 20,
    n_clusters: int = 10,
    dims: int = 10,
    seed: int = 0,
    min_area: float = 0.01,
    weights: Literal["area", "uniform"] = "area",
    areas: AreasLike = None,
    tol: float = 1e-7,
    max_iter: int | None = None,
) -> RegionSet:
    """Consensus segmentation of a shape from the GPS embedding of an operator's eigenpairs.

    Parameters
    ----------
    spectrum : Spectrum
        Eigenpairs of any operator on ``mesh`` (:func:`albo.eigen`); needs at least
        ``dims`` non-zero eigenvalues. The embedding is :func:`albo.gps`.
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The shape (n vertices); gives the graph for the connected regions and, unless
        ``areas`` is given, the vertex areas (barycentric).
    n_runs : int, default 20
        Number m of k-means segmentations.
    n_clusters : int, default 10
        Clusters per k-means run and consensus labels k.
    dims : int, default 10
        GPS dimensions d (eigenpairs after the constant one).
    seed : int, default 0
        Seeds the k-means runs (distinct seeds derived with ``numpy.random.SeedSequence``).
    min_area : float, default 0.01
        Regions covering less than this fraction of the area are dropped.
    weights : {"area", "uniform"}
        Weights of the vertices in the consensus (summed into the super-vertex weights w):
        vertex areas or uniform. The k-means runs themselves are unweighted.
    areas : sparse matrix (n, n) or array_like (n,), optional
        Vertex areas, or a lumped mass whose diagonal gives them (e.g. ``Operator.mass``;
        a Spectrum does not carry it). Default ``mesh.vertex_areas``.
    tol, max_iter
        Consensus solver stopping rule, see :func:`consensus_from_labelings`.

    Returns
    -------
    RegionSet
        The regions (connected components of the consensus labels, each covering at least
        ``min_area`` of the surface, sorted vertex indices, in order of first vertex), with
        the extras ``labels`` (n,), the consensus label per vertex (0, 1, ... in order of
        first vertex), and ``objective`` (T + 1,), the solver's non-increasing objective.
    """
    from sklearn.cluster import KMeans
    from threadpoolctl import threadpool_limits

    mesh = as_mesh(mesh)
    if weights not in ("area", "uniform"):
        raise ValueError(f"weights must be 'area' or 'uniform', got {weights!r}")
    if n_runs < 1 or dims < 1:
        raise ValueError(f"n_runs and dims must be at least 1, got {n_runs}, {dims}")
    if not 0.0 <= min_area < 1.0:
        raise ValueError(f"min_area must be in [0, 1), got {min_area}")
    areas = vertex_areas(mesh, areas)
    embedding = np.ascontiguousarray(gps(spectrum, dims))
    if embedding.shape[0] != mesh.n_vertices:
        raise ValueError(
            f"spectrum has {embedding.shape[0]} rows but the mesh has {mesh.n_vertices} vertices"
        )
    vertex_weights = areas if weights == "area" else np.ones(mesh.n_vertices)
    seeds = np.random.SeedSequence(seed).generate_state(n_runs)

    def cluster(run_seed: int) -> np.ndarray:
        model = KMeans(n_clusters=n_clusters, n_init=1, random_state=run_seed)
        return model.fit(embedding).labels_

    # One OpenMP thread per run: for (n, 10) data, thread start-up and contention inside
    # a run cost more than they save (and OpenMP limits do not carry into worker threads).
    with threadpool_limits(limits=1):
        label_matrix = np.stack([cluster(int(s)) for s in seeds], axis=1)
    result = consensus_from_labelings(
        label_matrix, vertex_weights, n_clusters=n_clusters, tol=tol, max_iter=max_iter
    )
    return RegionSet(
        tuple(label_regions(mesh, result.labels, areas=areas, min_area=min_area)),
        extras={"labels": result.labels, "objective": result.objective},
        detector="consensus",
        params={
            "n_runs": n_runs,
            "n_clusters": n_clusters,
            "dims": dims,
            "seed": seed,
            "min_area": min_area,
            "weights": weights,
            "tol": tol,
            "n_super_vertices": len(result.weights),
            "converged": result.converged,
        },
    )
