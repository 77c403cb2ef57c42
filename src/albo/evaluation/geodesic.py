"""Geodesic error of dense correspondences (Kim, Lipman, Funkhouser 2011).

A correspondence Y → X gives, for a vertex i of Y, a matched vertex p(i) of X; the ground
truth gives the true vertex t(i). The error of i is the geodesic distance on X between
p(i) and t(i), divided by √area(X), so that it does not change when both shapes are
scaled. Distances come from potpourri3d's heat method (Crane et al. 2013, on its
intrinsic Delaunay "robust" Laplacian; boundaries get its default boundary condition):
one heat solve per distinct true vertex, all with one prefactored solver. Evaluating
every vertex of a large shape would take one solve per vertex (≈ 0.06 s each on 52,565
vertices), so errors are evaluated, as is usual in the field, on a sample: by default
the vertices of Y whose truths are :data:`DEFAULT_SAMPLES` farthest-point samples of X.
Several maps of the same pair share the solves.

The mesh X must be connected: between components the geodesic distance is infinite, and
the heat method would return a finite, meaningless value, so a mesh with several
components is refused (evaluate each component on its own).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from albo.evaluation.protocols import HIT_FRACTIONS_REPORTED, hit_ratio
from albo.matching import Correspondence, check_labels, farthest_point_sampling
from albo.mesh import Mesh, MeshLike, as_mesh

__all__ = [
    "DEFAULT_SAMPLES",
    "ERROR_THRESHOLDS",
    "correspondence_summary",
    "error_curve",
    "geodesic_distances",
    "geodesic_errors",
]

DEFAULT_SAMPLES = 1000
"""Target vertices evaluated by default (farthest point samples among those with a truth)."""

ERROR_THRESHOLDS = np.linspace(0.0, 0.25, 101)
"""Default error thresholds of the cumulative curve (units √area), 0 to 0.25 as in the
functional-map literature."""


def _solver(mesh: Mesh):
    try:
        import potpourri3d
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "geodesic errors need potpourri3d (an albo dependency): pip install 'potpourri3d>=1.0'"
        ) from exc
    if mesh.n_components != 1:
        raise ValueError(
            f"geodesic errors need a connected shape; {mesh.name or 'the mesh'} has "
            f"{mesh.n_components} components (evaluate each component on its own)"
        )
    return potpourri3d.MeshHeatMethodDistanceSolver(mesh.vertices, mesh.faces)


def geodesic_distances(mesh: MeshLike, sources: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Heat-method geodesic distances between vertex pairs (sources[j], targets[..., j]).

    Parameters
    ----------
    mesh : Mesh-like
        A connected triangle mesh.
    sources : array_like of int, shape (s,)
        Source vertices.
    targets : array_like of int, shape (s,) or (m, s)
        One target per source, or m targets per source (several maps).

    Returns
    -------
    ndarray, shape of ``targets``
        Distances in the mesh's length unit; 0 where target == source.
    """
    mesh = as_mesh(mesh)
    sources = np.asarray(sources, dtype=np.int64).ravel()
    targets = np.asarray(targets, dtype=np.int64)
    if targets.shape[-1] != len(sources):
        raise ValueError(f"need targets of shape (..., {len(sources)}), got {targets.shape}")
    for name, values in (("sources", sources), ("targets", targets)):
        if values.size and (values.min() < 0 or values.max() >= mesh.n_vertices):
            raise ValueError(f"{name} must be vertices in [0, {mesh.n_vertices})")
    distances = np.zeros(targets.shape)
    if not len(sources):
        return distances
    solver = _solver(mesh)
    flat = targets.reshape(-1, len(sources))
    out = distances.reshape(-1, len(sources))
    unique, inverse = np.unique(sources, return_inverse=True)
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(unique) + 1))
    for position, source in enumerate(unique):  # one heat solve per distinct source
        columns = order[bounds[position] : bounds[position + 1]]
        field = solver.compute_distance(int(source))
        out[:, columns] = field[flat[:, columns]]
    distances[targets == sources] = 0.0
    return np.maximum(distances, 0.0)


def geodesic_errors(
    mesh_x: MeshLike,
    truth: np.ndarray,
    maps: np.ndarray | Sequence[np.ndarray],
    *,
    samples: int | np.ndarray | None = DEFAULT_SAMPLES,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Normalized geodesic errors of one or several point maps Y → X.

    Parameters
    ----------
    mesh_x : Mesh-like
        The source X, where matched and true points live (connected).
    truth : array_like of int, shape (n_y,)
        Ground truth: true vertex of X for every vertex of Y, −1 for none.
    maps : array_like of int, shape (n_y,) or (m, n_y)
        Matched vertex of X for every vertex of Y, for one or m maps.
    samples : int, array of int or None, default 1000
        Vertices of Y evaluated: a number of farthest-point samples of X (Euclidean), each
        giving the first vertex of Y whose truth it is (samples that are nobody's truth are
        skipped; every vertex with a truth when there are fewer), explicit vertices of Y,
        or None for every vertex with a truth.
    seed : int, default 0
        Seeds the farthest point sampling.

    Returns
    -------
    errors : ndarray, shape (s,) or (m, s)
        d_X(p(i), t(i)) / √area(X) for each evaluated vertex i (dimensionless).
    evaluated : ndarray of int64, shape (s,)
        The vertices of Y evaluated.
    """
    mesh_x = as_mesh(mesh_x)
    matched = np.asarray(maps)
    single = matched.ndim == 1
    matched = np.atleast_2d(matched)
    if not np.issubdtype(matched.dtype, np.integer):
        raise ValueError(f"point maps must hold integer vertex indices, got {matched.dtype}")
    truth = check_labels(truth, matched.shape[1], mesh_x.n_vertices)
    known = np.flatnonzero(truth >= 0)
    if not len(known):
        raise ValueError("the ground truth gives no vertex a correspondent")
    if samples is None:
        evaluated = known
    elif np.ndim(samples) == 0:
        count = int(samples)
        if count < 1:
            raise ValueError(f"samples must be ≥ 1, got {samples}")
        evaluated = known
        if count < len(known):
            # spread over X, where the errors are measured: the first vertex of Y whose
            # truth is each farthest-point sample of X (samples without one are skipped)
            picked = farthest_point_sampling(mesh_x, min(count, mesh_x.n_vertices), seed)
            first = np.full(mesh_x.n_vertices, -1)
            first[truth[known[::-1]]] = known[::-1]
            evaluated = np.sort(first[picked][first[picked] >= 0])
    else:
        evaluated = np.asarray(samples, dtype=np.int64).ravel()
        if evaluated.size and (evaluated.min() < 0 or evaluated.max() >= len(truth)):
            raise ValueError(f"samples must be vertices of Y in [0, {len(truth)})")
        if np.any(truth[evaluated] < 0):
            raise ValueError("some sampled vertices of Y have no ground-truth correspondent")
    distances = geodesic_distances(mesh_x, truth[evaluated], matched[:, evaluated])
    errors = distances / np.sqrt(mesh_x.area)
    return (errors[0] if single else errors), evaluated


def error_curve(errors: np.ndarray, thresholds: np.ndarray = ERROR_THRESHOLDS) -> np.ndarray:
    """Cumulative error curve: share of errors ≤ each threshold.

    Parameters
    ----------
    errors : array_like, shape (s,) or (m, s)
        Normalized geodesic errors.
    thresholds : array_like, shape (t,), default :data:`ERROR_THRESHOLDS`

    Returns
    -------
    ndarray, shape (t,) or (m, t)
        Fractions in [0, 1], non-decreasing in the threshold.
    """
    errors = np.asarray(errors, dtype=np.float64)
    thresholds = np.asarray(thresholds, dtype=np.float64).ravel()
    if errors.shape[-1] == 0 or not np.all(np.isfinite(errors)):
        raise ValueError("error_curve needs at least one finite error")
    ordered = np.sort(errors, axis=-1)
    rows = ordered.reshape(-1, ordered.shape[-1])
    ranks = np.stack([np.searchsorted(row, thresholds, side="right") for row in rows])
    return (ranks / errors.shape[-1]).reshape(*errors.shape[:-1], len(thresholds))


def correspondence_summary(
    mesh_x: MeshLike,
    correspondence: Correspondence,
    truth: np.ndarray,
    *,
    samples: int | np.ndarray | None = DEFAULT_SAMPLES,
    thresholds: np.ndarray = ERROR_THRESHOLDS,
) -> tuple[dict[str, float], np.ndarray]:
    """What ``albo match --truth`` reports for a correspondence Y → X.

    Parameters
    ----------
    mesh_x : Mesh-like
        The source X (connected, for the geodesic error).
    correspondence : Correspondence
        From :func:`albo.matching.match_nearest` or :func:`albo.matching.match_fmap`.
    truth : array_like of int, shape (n_y,)
        Ground truth Y → X, −1 for none.
    samples : int, array or None, default 1000
        Vertices of Y for the geodesic error (:func:`geodesic_errors`).
    thresholds : ndarray, shape (t,)
        Abscissae of the returned error curve (units √area).

    Returns
    -------
    summary : dict
        ``exact_share`` (share of vertices with a truth matched exactly),
        ``mean_euclidean_error`` (over all of them, / √area(X)), ``mean_geodesic_error``
        (on the samples, / √area(X)) and, for descriptor matching, the hit ratios at
        :data:`albo.evaluation.protocols.HIT_FRACTIONS_REPORTED` of the ranks (paper
        Fig. 7, 1000 farthest-point samples of X), keys ``hit_ratio_<p>%``.
    curve : ndarray, shape (t,)
        Cumulative geodesic error curve (:func:`error_curve`).
    """
    mesh_x = as_mesh(mesh_x)
    matches = correspondence.p2p
    truth = check_labels(truth, len(matches), mesh_x.n_vertices)
    known = truth >= 0
    if not np.any(known):
        raise ValueError("the ground truth gives no vertex a correspondent")
    summary: dict[str, float] = {}
    if correspondence.metric is not None:
        hit_samples = farthest_point_sampling(mesh_x, min(1000, mesh_x.n_vertices))
        hits = hit_ratio(
            correspondence.desc_x, correspondence.desc_y, hit_samples, truth,
            np.array(HIT_FRACTIONS_REPORTED), correspondence.metric,
        )  # fmt: skip
        for fraction, hit in zip(HIT_FRACTIONS_REPORTED, hits, strict=True):
            summary[f"hit_ratio_{100 * fraction:g}%"] = float(hit)
    positions = mesh_x.vertices
    euclidean = np.linalg.norm(positions[matches[known]] - positions[truth[known]], axis=1)
    summary["exact_share"] = float(np.mean(matches[known] == truth[known]))
    summary["mean_euclidean_error"] = float(euclidean.mean() / np.sqrt(mesh_x.area))
    errors, _ = geodesic_errors(mesh_x, truth, matches, samples=samples)
    summary["mean_geodesic_error"] = float(errors.mean())
    return summary, error_curve(errors, thresholds)
