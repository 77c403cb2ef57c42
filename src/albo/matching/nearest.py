"""Point sampling and descriptor matching between a null shape and a deformed shape.

Correspondences follow the SHREC'10 convention used everywhere in albo: ``truth`` has one
entry per vertex of the deformed shape Y, ``truth[i]`` is the 0-based vertex of the null
shape X that vertex i corresponds to, and −1 means "no correspondent".

Descriptor distances (``metric``):

``"l2"``
    Euclidean distance between the raw descriptor rows.
``"log-l2"``
    Euclidean distance between the logarithms of the rows. HKS values span several orders of
    magnitude across diffusion times (small t: large values, large t: values near 1/area), so
    raw L2 is dominated by the few smallest times; the log puts all times on an equal footing
    and is the usual choice in the HKS literature. Needs strictly positive descriptors (HKS,
    scaled HKS, WKS); this is the metric albo's HKS experiments use.
``"l1"``
    Manhattan (cityblock) distance between the raw rows.

Distances are computed by row blocks (one matrix product per block for L2,
:func:`scipy.spatial.distance.cdist` for L1) so that memory stays bounded by about
``chunk_size`` floats whatever the shape sizes; comparisons within the rounding error of the
fast L2 expansion are redone from exact differences, so near-ties (e.g. symmetric points)
are decided correctly.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from scipy.spatial.distance import cdist

from albo.mesh import MeshLike, as_mesh

__all__ = [
    "DEFAULT_CHUNK",
    "METRICS",
    "check_truth",
    "correspondence_ranks",
    "farthest_point_sampling",
    "match_descriptors",
]

METRICS = ("l2", "log-l2", "l1")
"""Descriptor distances understood by :func:`correspondence_ranks` and :func:`match_descriptors`."""

DEFAULT_CHUNK = 1 << 22
"""Default number of distance-matrix entries held in memory at once (≈ 32 MB of float64)."""

DOUBLE_BOUND = 2.0 * float(np.finfo(np.float64).eps)
"""Relative rounding bound, per descriptor dimension, of D computed in float64."""

SINGLE_BOUND = 8.0 * float(np.finfo(np.float32).eps)
"""The same for D computed in float32 from centred rows: rounding the rows to float32, the
product, the two sums and the thresholds err by at most about (d + 11)·ε₃₂/2 relative to
‖q‖² + ‖t‖², and (d + 3)·8ε₃₂ is more than five times that for every d."""

SINGLE_NEAR_SHARE = 1e-3
"""Largest share of entries within the error of a float32 D for which the ranks use it."""


def farthest_point_sampling(
    mesh: MeshLike, n: int, seed: int = 0, *, first: int | None = None
) -> np.ndarray:
    """Euclidean farthest point sampling of the vertices of a mesh.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The shape to sample; only vertices referenced by a face are candidates.
    n : int
        Number of samples, 1 ≤ n ≤ number of referenced vertices.
    seed : int, optional
        Seeds the choice of the first sample (a uniformly random referenced vertex), which
        makes the whole sampling deterministic.
    first : int, optional
        The first sample (a referenced vertex) instead of a random one; ``seed`` is then
        unused.

    Returns
    -------
    ndarray of int64, shape (n,)
        Distinct vertex indices in the order they were picked: each one is the vertex
        farthest (Euclidean distance in 3D) from all previously picked ones.

    """
    mesh = as_mesh(mesh)
    candidates = np.unique(mesh.faces)
    if not 1 <= n <= len(candidates):
        raise ValueError(
            f"farthest_point_sampling: n must be in [1, {len(candidates)}] "
            f"(referenced vertices of the mesh), got {n}"
        )
    coordinates = np.ascontiguousarray(mesh.vertices[candidates].T)  # (3, c): fast row ops
    picked = np.empty(n, dtype=np.int64)
    if first is None:
        picked[0] = np.random.default_rng(seed).integers(len(candidates))
    else:
        position = np.searchsorted(candidates, first)
        if position == len(candidates) or candidates[position] != first:
            raise ValueError(f"farthest_point_sampling: first={first} is not a vertex of a face")
        picked[0] = position
    squared_distance = np.full(len(candidates), np.inf)
    new_distance, term = np.empty(len(candidates)), np.empty(len(candidates))
    for k in range(n):
        if k:
            picked[k] = int(np.argmax(squared_distance))
        new_distance.fill(0.0)
        for axis in coordinates:  # in-place arithmetic: no (c, 3) temporaries per step
            np.subtract(axis, axis[picked[k]], out=term)
            np.multiply(term, term, out=term)
            new_distance += term
        np.minimum(squared_distance, new_distance, out=squared_distance)
    return candidates[picked]


def _descriptor_matrix(descriptors: np.ndarray, metric: str, what: str) -> np.ndarray:
    """Validate a descriptor array (n, d) and apply the metric's feature transform."""
    if metric not in METRICS:
        raise ValueError(f"unknown descriptor metric {metric!r}; choose one of {METRICS}")
    values = np.asarray(descriptors, dtype=np.float64)
    if values.ndim == 1:
        values = values[:, None]
    if values.ndim != 2 or len(values) == 0:
        raise ValueError(f"{what} must have shape (n, d) with n ≥ 1, got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} holds {np.count_nonzero(~np.isfinite(values))} NaN/Inf value(s)")
    if metric == "log-l2":
        if np.any(values <= 0):
            raise ValueError(
                f"metric 'log-l2' needs strictly positive descriptors; {what} has "
                f"{np.count_nonzero(values <= 0)} value(s) ≤ 0 (use metric='l2')"
            )
        values = np.log(values)
    return values


def _descriptor_pair(
    first: np.ndarray, second: np.ndarray, metric: str, first_name: str, second_name: str
) -> tuple[np.ndarray, np.ndarray]:
    """Validate two descriptor arrays of the same dimension d (see :func:`_descriptor_matrix`)."""
    a = _descriptor_matrix(first, metric, first_name)
    b = _descriptor_matrix(second, metric, second_name)
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"descriptor dimensions differ: {first_name} has {a.shape[1]}, "
            f"{second_name} has {b.shape[1]}"
        )
    return a, b


def _distance_blocks(
    query: np.ndarray,
    target: np.ndarray,
    metric: str,
    chunk_size: int,
    bound: float = DOUBLE_BOUND,
) -> Iterator[tuple[slice, np.ndarray, np.ndarray]]:
    """Yield ``(rows, D, tolerance)`` for row blocks of the query.

    D holds the distances from ``query[rows]`` to every target row: squared Euclidean
    distances for the L2 metrics, computed as ‖q‖² + ‖t‖² − 2 q·t with one matrix product
    (it ranks like the Euclidean distance and is several times faster than ``cdist``), in
    the precision of the rows, and cityblock distances from
    :func:`scipy.spatial.distance.cdist` for L1. ``tolerance`` (one value per row, 0 for
    L1) bounds the error of D: ``bound`` · (d + 3) · (‖q‖² + max ‖t‖²); entries that close
    to a reference value must be recomputed with :func:`_exact_distances` before comparing.
    """
    rows_per_block = max(1, chunk_size // len(target))
    squared_target = _squared_norms(target)
    largest_target = squared_target.max()
    for start in range(0, len(query), rows_per_block):
        rows = slice(start, min(start + rows_per_block, len(query)))
        block = query[rows]
        if metric == "l1":
            yield rows, cdist(block, target, metric="cityblock"), np.zeros(len(block))
            continue
        squared_query = _squared_norms(block)
        distance = block @ target.T
        distance *= -2.0
        distance += squared_query[:, None].astype(distance.dtype)
        distance += squared_target[None, :].astype(distance.dtype)
        np.maximum(distance, 0.0, out=distance)
        yield rows, distance, bound * (block.shape[1] + 3) * (squared_query + largest_target)


def _squared_norms(rows: np.ndarray) -> np.ndarray:
    """Squared norm of every row, summed in float64."""
    if rows.dtype == np.float64:
        return np.einsum("ij,ij->i", rows, rows)
    return np.einsum("ij,ij->i", rows, rows, dtype=np.float64)


def _single_precision_rows(
    query: np.ndarray, target: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Both row sets minus the target's mean, as float32; None if float32 cannot hold them.

    Distances do not change under a common translation, and centring shrinks the norms
    that scale the rounding error of the expansion. Rows whose centred entries reach
    beyond 2⁻⁴⁰ … 2⁴⁰ in magnitude (squares that would underflow or overflow a float32
    sum) stay in float64.
    """
    mean = target.mean(axis=0)
    query, target = query - mean, target - mean
    largest = max(np.abs(query).max(), np.abs(target).max())
    if not 2.0**-40 <= largest <= 2.0**40:
        return None
    return query.astype(np.float32), target.astype(np.float32)


def _ranking_rows(
    query: np.ndarray, target: np.ndarray, best: np.ndarray, metric: str
) -> tuple[np.ndarray, np.ndarray, float]:
    """The rows D is computed from for the ranks, and the bound of its error.

    Float32 rows (:func:`_single_precision_rows`) halve the time of the matrix product and
    of every pass over D, but widen the band of entries that must be recomputed exactly. On
    up to 32 query rows, the share of targets within the float32 tolerance of their best
    true distance ``best`` decides: at most :data:`SINGLE_NEAR_SHARE`, float32 (e.g.
    log-HKS); else the float64 rows (e.g. raw HKS, whose norms dwarf the distances).
    """
    centred = None if metric == "l1" else _single_precision_rows(query, target)
    if centred is None:
        return query, target, DOUBLE_BOUND
    probe = np.flatnonzero(np.isfinite(best))[:32]
    if probe.size == 0:
        return query, target, DOUBLE_BOUND
    single_query, single_target = centred
    tolerance = (
        SINGLE_BOUND
        * (query.shape[1] + 3)
        * (_squared_norms(single_query[probe]) + _squared_norms(single_target).max())
    )
    _, distance, _ = next(_distance_blocks(query[probe], target, metric, probe.size * len(target)))
    near = np.abs(distance - best[probe, None]) <= tolerance[:, None]
    if near.mean() > SINGLE_NEAR_SHARE:
        return query, target, DOUBLE_BOUND
    return single_query, single_target, SINGLE_BOUND


def _exact_distances(a: np.ndarray, b: np.ndarray, metric: str) -> np.ndarray:
    """Row-wise distances between a[k] and b[k] from the differences, in the units of D."""
    difference = a - b
    if metric == "l1":
        return np.abs(difference).sum(axis=1)
    return np.einsum("ij,ij->i", difference, difference)


def correspondence_ranks(
    desc_null: np.ndarray,
    desc_deformed: np.ndarray,
    samples: np.ndarray,
    truth: np.ndarray,
    metric: str = "l2",
    chunk_size: int = DEFAULT_CHUNK,
) -> np.ndarray:
    """Rank of the true correspondent of each sampled null point among all deformed points.

    For a sample x of the null shape X, all n_Y points of the deformed shape Y are sorted by
    descriptor distance to ``desc_null[x]``. The true correspondents of x are
    T(x) = {i : truth[i] == x}; the rank of x is 1 + the number of points of Y outside T(x)
    whose distance is ≤ the smallest distance over T(x) (comparisons closer than the
    rounding of the fast L2 expansion are redone from exact differences). So rank 1 means
    that the best true
    correspondent is the nearest point in descriptor space; ties with wrong points count
    against the sample (a constant descriptor never scores a hit by luck). When several Y
    points map to x (re-sampled shapes), the best of them counts.

    Parameters
    ----------
    desc_null : array_like, shape (n_X, d)
        Descriptor of every null-shape vertex.
    desc_deformed : array_like, shape (n_Y, d)
        Descriptor of every deformed-shape vertex (same d, same scale).
    samples : array_like of int, shape (s,)
        Null-shape vertices to evaluate, e.g. from :func:`farthest_point_sampling`.
    truth : array_like of int, shape (n_Y,)
        Ground truth Y → X (0-based null vertex per deformed vertex, −1 = none).
    metric : {"l2", "log-l2", "l1"}, optional
        Descriptor distance (see the module docstring).
    chunk_size : int, optional
        Maximum number of distance entries computed at once.

    Returns
    -------
    ndarray of float64, shape (s,)
        Ranks in 1..n_Y, or ``inf`` for a sample that no deformed vertex maps to (it can never
        be hit, e.g. a null vertex inside a removed hole).

    """
    null, deformed = _descriptor_pair(
        desc_null, desc_deformed, metric, "desc_null", "desc_deformed"
    )
    truth = check_truth(truth, len(deformed), len(null))
    samples = np.asarray(samples, dtype=np.int64).ravel()
    if samples.size and (samples.min() < 0 or samples.max() >= len(null)):
        raise ValueError(f"samples must be null-shape vertices in [0, {len(null) - 1}]")
    query = null[samples]
    all_true_rows, all_true_cols = _true_pairs(truth, samples)
    best = np.full(len(samples), np.inf)
    exact = _exact_distances(query[all_true_rows], deformed[all_true_cols], metric)
    np.minimum.at(best, all_true_rows, exact)
    rows_d, target_d, bound = _ranking_rows(query, deformed, best, metric)
    ranks = np.empty(len(samples))
    for rows, distance, tolerance in _distance_blocks(rows_d, target_d, metric, chunk_size, bound):
        block, block_best = query[rows], best[rows]
        first, last = np.searchsorted(all_true_rows, [rows.start, rows.stop])
        true_row, true_col = all_true_rows[first:last] - rows.start, all_true_cols[first:last]
        # below: clearly closer than the best true correspondent (the true ones taken out
        # again); between below and above: within the error of D, decided again from
        # exact differences; above: clearly farther
        below = (block_best - tolerance).astype(distance.dtype)[:, None]
        above = (block_best + tolerance).astype(distance.dtype)[:, None]
        sure = np.count_nonzero(distance < below, axis=1)
        sure -= np.bincount(
            true_row, weights=distance[true_row, true_col] < below[true_row, 0],
            minlength=len(block),
        ).astype(sure.dtype)  # fmt: skip
        near = distance >= below
        near &= distance <= above
        near_row, near_col = np.nonzero(near)
        wrong = truth[near_col] != samples[rows][near_row]
        tied_or_closer = _count_not_farther(
            block, deformed, near_row[wrong], near_col[wrong], block_best, metric, chunk_size
        )
        ranks[rows] = np.where(np.isfinite(block_best), 1.0 + sure + tied_or_closer, np.inf)
    return ranks


def _count_not_farther(
    block: np.ndarray,
    target: np.ndarray,
    rows: np.ndarray,
    cols: np.ndarray,
    best: np.ndarray,
    metric: str,
    chunk_size: int,
) -> np.ndarray:
    """Per block row r, how many pairs (r, c) of ``rows``/``cols`` have an exact distance ≤ best[r].

    The exact distances are computed ``chunk_size // d`` pairs at a time, so memory stays
    bounded however many pairs fall within the error of D.
    """
    count = np.zeros(len(block))
    step = max(1, chunk_size // max(1, block.shape[1]))
    for start in range(0, len(rows), step):
        r, c = rows[start : start + step], cols[start : start + step]
        exact = _exact_distances(block[r], target[c], metric)
        count += np.bincount(r, weights=exact <= best[r], minlength=len(block))
    return count


def _true_pairs(truth: np.ndarray, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every (r, i) with ``truth[i] == samples[r]``, by r then i (what ``np.nonzero`` gives)."""
    order = np.argsort(truth, kind="stable")
    first = np.searchsorted(truth[order], samples, side="left")
    counts = np.searchsorted(truth[order], samples, side="right") - first
    rows = np.repeat(np.arange(len(samples)), counts)
    offsets = np.arange(len(rows)) - np.repeat(np.cumsum(counts) - counts, counts)
    return rows, order[np.repeat(first, counts) + offsets]


def match_descriptors(
    desc_query: np.ndarray,
    desc_target: np.ndarray,
    metric: str = "l2",
    chunk_size: int = DEFAULT_CHUNK,
) -> np.ndarray:
    """Nearest neighbour in descriptor space of every query point among the target points.

    Parameters
    ----------
    desc_query : array_like, shape (n_a, d)
        Descriptors of the points to match.
    desc_target : array_like, shape (n_b, d)
        Descriptors of the candidate points.
    metric : {"l2", "log-l2", "l1"}, optional
        Descriptor distance (see the module docstring).
    chunk_size : int, optional
        Maximum number of distance entries computed at once.

    Returns
    -------
    ndarray of int64, shape (n_a,)
        Index of the nearest target row (the first one on ties).

    """
    query, target = _descriptor_pair(desc_query, desc_target, metric, "desc_query", "desc_target")
    nearest = np.empty(len(query), dtype=np.int64)
    for rows, distance, _ in _distance_blocks(query, target, metric, chunk_size):
        nearest[rows] = np.argmin(distance, axis=1)
    return nearest


def check_truth(
    truth: np.ndarray, n_deformed: int | None = None, n_null: int | None = None
) -> np.ndarray:
    """Validate a Y → X correspondence array.

    Parameters
    ----------
    truth : array_like of int, shape (n_Y,)
        0-based null vertex of every deformed vertex, −1 for "no correspondent".
    n_deformed : int, optional
        Expected length n_Y (not checked when omitted).
    n_null : int, optional
        Number of null vertices n_X; the truth must be < n_X.

    Returns
    -------
    ndarray of int64, shape (n_Y,)

    """
    values = np.asarray(truth)
    if values.ndim != 1 or (n_deformed is not None and len(values) != n_deformed):
        expected = "" if n_deformed is None else f" ({n_deformed})"
        raise ValueError(
            f"the truth must have one entry per deformed vertex{expected}, got shape {values.shape}"
        )
    if values.size and not np.issubdtype(values.dtype, np.integer):
        raise ValueError(f"the truth must be integer vertex indices, got dtype {values.dtype}")
    values = values.astype(np.int64)
    if values.size and values.min() < -1:
        raise ValueError(f"the truth must be ≥ −1 (−1 = no correspondent), found {values.min()}")
    if n_null is not None and values.size and values.max() >= n_null:
        raise ValueError(
            f"the truth refers to null vertex {values.max()} but the null shape has "
            f"{n_null} vertices"
        )
    return values
