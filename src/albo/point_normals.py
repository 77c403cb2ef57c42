"""Oriented normals and tangent frames of a point cloud (docs/operator.md, "Point clouds").

The normal of a point is the direction of least variance of its k nearest neighbours
(principal component analysis). Its sign is made consistent over the cloud as in Hoppe
et al. (1992): a minimum spanning tree of the graph of each point's
:data:`ORIENTATION_NEIGHBORS` nearest neighbours weighted by 1 − |nᵢ·nⱼ|, so that signs are
carried across nearly parallel normals first, and each point takes the sign that agrees with
its parent in the tree. Two changes to Hoppe's weights keep a wrong normal from flipping a
whole region: the few nearest neighbours only (the k-th neighbour may sit across a thin part,
where antiparallel normals look parallel to 1 − |nᵢ·nⱼ|), and each weight raised by the
normals' unreliability cᵢ + cⱼ, c = (smallest / middle variance of the neighbourhood), 0 on a
plane, 1 where the neighbourhood has no plane, so that the tree runs through well-defined
normals and reaches the doubtful ones last; each tree starts at its most planar point. (On
FAUST_r tr_reg_080, 082, 085 read as points this cut the normals flipped against the mesh's
from 755, 1313, 777 to 552, 520, 514 of 5,000.) The products of the flips along the tree paths are
computed by pointer doubling (log₂ n vectorized passes). Each tree then points outward:
its normals are flipped when most of them point towards the tree's centroid (a closed
surface, star-shaped enough). Normals stored with the cloud decide the sign instead, point
by point.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components, minimum_spanning_tree

from albo.curvature import tangent_frame
from albo.mesh import cached, row_norms

if TYPE_CHECKING:  # annotations only: albo.points calls down into this module
    from albo.points import PointCloud

__all__ = [
    "ORIENTATION_NEIGHBORS",
    "TangentFrames",
    "knn_components",
    "neighbourhood_variances",
    "oriented_normals",
    "pca_normals",
    "tangent_frames",
]

# edge weight floor: exactly parallel normals still give an edge of the tree
_PARALLEL_WEIGHT = 1e-12
ORIENTATION_NEIGHBORS = 8
"""Nearest neighbours per point in the graph the normal orientation propagates over."""


class TangentFrames(NamedTuple):
    """An orthonormal right-handed frame (t1, t2, n) per point, each (n, 3)."""

    t1: np.ndarray
    t2: np.ndarray
    normals: np.ndarray


class _Spread(NamedTuple):
    variances: np.ndarray  # (n, 3) ascending: of each neighbourhood (itself included)
    least: np.ndarray  # (n, 3) unit direction of the smallest variance


def _principal_axes(cloud: PointCloud) -> _Spread:
    neighbours = cloud.neighbourhoods.indices
    patch = cloud.points[np.concatenate([np.arange(cloud.n_points)[:, None], neighbours], 1)]
    patch = patch - patch.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", patch, patch)
    variances, vectors = np.linalg.eigh(covariance)
    return _Spread(np.maximum(variances, 0.0), vectors[:, :, 0])


def neighbourhood_variances(cloud: PointCloud) -> np.ndarray:
    """Variances of every neighbourhood (itself included) along its principal axes, (n, 3).

    Ascending per row, in length²·(k + 1); cached (the normals are the axes of the first).
    """
    return cached(cloud, _principal_axes).variances


def pca_normals(cloud: PointCloud) -> np.ndarray:
    """Unit direction of least variance of each neighbourhood (itself included), (n, 3).

    Unoriented (the sign is the eigensolver's); of the cloud's own points (not smoothed).
    """
    return cached(cloud, _principal_axes).least


def _knn_graph(cloud: PointCloud, weights: np.ndarray) -> sp.csr_matrix:
    """The symmetric graph of the first ``weights.shape[1]`` neighbours, one weight per pair."""
    n, k = weights.shape
    rows = np.repeat(np.arange(n), k)
    columns = cloud.neighbourhoods.indices[:, :k].ravel()
    graph = sp.csr_matrix((weights.ravel(), (rows, columns)), (n, n))
    return graph.maximum(graph.T).tocsr()


def knn_components(cloud: PointCloud) -> tuple[int, np.ndarray]:
    """Connected components of the symmetric k-NN graph: (count, labels (n,))."""
    graph = _knn_graph(cloud, np.ones(cloud.neighbourhoods.indices.shape))
    count, labels = connected_components(graph, directed=False)
    return int(count), labels


def _path_signs(parent: np.ndarray, flips: np.ndarray) -> np.ndarray:
    """Product of ``flips`` (±1) along the path from every node to its root (parent −1)."""
    sign = flips.copy()
    pointer = parent.copy()
    while True:
        active = pointer >= 0
        if not active.any():
            return sign
        sign[active] *= sign[pointer[active]]
        pointer[active] = pointer[pointer[active]]


def _oriented(cloud: PointCloud) -> np.ndarray:
    normals = pca_normals(cloud)
    if cloud.normals is not None:
        agree = np.einsum("ij,ij->i", normals, cloud.normals)
        return normals * np.where(agree < 0, -1.0, 1.0)[:, None]
    neighbours = cloud.neighbourhoods.indices[:, :ORIENTATION_NEIGHBORS]
    alignment = np.abs(np.einsum("ni,nki->nk", normals, normals[neighbours]))
    variances = neighbourhood_variances(cloud)
    doubt = variances[:, 0] / np.maximum(variances[:, 1], np.finfo(float).tiny)
    weights = 1.0 - alignment + _PARALLEL_WEIGHT + doubt[:, None] + doubt[neighbours]
    tree = minimum_spanning_tree(_knn_graph(cloud, weights))
    tree = tree.maximum(tree.T).tocsr()
    count, labels = connected_components(tree, directed=False)
    by_doubt = np.lexsort((doubt, labels))  # per component, most planar first
    roots = by_doubt[np.searchsorted(labels[by_doubt], np.arange(count))]
    parent = np.full(cloud.n_points, -1, dtype=np.int64)
    for root in roots:  # one breadth-first search per component (a handful at most)
        order, predecessors = breadth_first_order(tree, int(root), directed=False)
        parent[order[1:]] = predecessors[order[1:]]
    flips = np.ones(cloud.n_points)
    child = parent >= 0
    dots = np.einsum("ij,ij->i", normals[child], normals[parent[child]])
    flips[child] = np.where(dots < 0, -1.0, 1.0)
    normals = normals * _path_signs(parent, flips)[:, None]
    # each component outward: most normals point away from its centroid
    centroids = (
        np.stack(
            [np.bincount(labels, weights=cloud.points[:, i], minlength=count) for i in range(3)], 1
        )
        / np.bincount(labels, minlength=count)[:, None]
    )
    outward = np.einsum("ij,ij->i", cloud.points - centroids[labels], normals)
    votes = np.bincount(labels, weights=np.sign(outward), minlength=count)
    return normals * np.where(votes < 0, -1.0, 1.0)[labels][:, None]


def oriented_normals(cloud: PointCloud) -> np.ndarray:
    """Unit normals of the cloud with a consistent sign, shape (n, 3), cached on it.

    Parameters
    ----------
    cloud : PointCloud

    Returns
    -------
    ndarray, shape (n, 3)
        PCA normals of the k-NN neighbourhoods oriented over the minimum spanning tree of
        the k-NN graph (module notes), or by the cloud's own normals when it has them;
        of the smoothed points when ``cloud.smooth`` > 0 (:mod:`albo.point_smoothing`).
    """
    return cached(cloud.fitted_cloud, _oriented)


def _frames(cloud: PointCloud) -> TangentFrames:
    normals = oriented_normals(cloud)
    normals = normals / row_norms(normals)[:, None]
    t1, t2 = tangent_frame(normals)
    return TangentFrames(t1, t2, normals)


def tangent_frames(cloud: PointCloud) -> TangentFrames:
    """The orthonormal frame (t1, t2, n) of every point, n the oriented normal; cached."""
    return cached(cloud.fitted_cloud, _frames)
