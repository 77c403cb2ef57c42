"""Local Delaunay triangulations of a point cloud (Sharp & Crane 2020, §5; docs/operator.md).

For every point c: its k nearest neighbours are projected onto the tangent plane of c, and
the triangles of the planar Delaunay triangulation of that neighbourhood that touch c are
kept. A neighbour whose offset from c rises above that plane by more than 30°
(:data:`STEEP_SINE`) is left out first, except the :data:`ALWAYS_IN_FAN` nearest: it lies
around a bend that the plane does not follow (the far side of a limb) or on another part
of the surface (the other side of a thin gap), and its projection, nearer to c than the
points beside it, would put triangles across (docs/operator.md, "Point clouds", says what
it changes).

The fans are found without building the triangulation: by inversion about c
(q = p/|p|²), a circle through c becomes a line and its inside the half-plane away from c,
so (c, pᵢ, pⱼ) has an empty circumcircle exactly when qᵢqⱼ is an edge of the convex hull
of {qₗ} ∪ {c} not incident to c. The hull is found for all points at once: the qₗ sorted by
angle about c form a polygon star-shaped from c (closed, or open at an angular gap ≥ π
when c is on the boundary of its neighbourhood); every vertex with a non-convex turn lies
in the triangle of c and its two polygon neighbours, so all of them are dropped together,
and the passes repeat until the polygon is convex (a handful of vectorized passes over the
(n, k) table; no Python loop over points).

Every triangle appears in the triangulations of up to three of its corners. The union is
kept once per distinct triangle with weight (number of local triangulations holding it)/3:
the FEM matrices built on it are those of the soup of all local triangles (each copy a
sheet of the tufted cover) divided by 3, as in Sharp & Crane's construction. Unlike
robust-laplacian, the triangles stay extrinsic (no intrinsic Delaunay flips, no
mollification), so that the anisotropy tensor of each triangle lives in its own plane.
Instead of mollifying, slivers are dropped: triangles that are well shaped in the tangent
plane but nearly collinear in space (area below :data:`SLIVER_RATIO` × their longest edge²;
three points across a thin part, or a noisy neighbourhood) would carry cotangent weights
of 10⁴ and more and ruin the conditioning of S (on the bundled horse0's 19,248 vertices
read as points, 37 of 46,547 triangles, with cotangents up to 10¹⁴ and an eigensolver that
no longer converged).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from albo.mesh import Mesh, cached
from albo.point_normals import tangent_frames

if TYPE_CHECKING:  # annotations only: albo.points calls down into this module
    from albo.points import PointCloud

__all__ = [
    "ALWAYS_IN_FAN",
    "SLIVER_RATIO",
    "STEEP_SINE",
    "LocalTriangulation",
    "local_triangulation",
]

SLIVER_RATIO = 1e-4
"""A local triangle is dropped when its area is below this fraction of its longest edge²."""
STEEP_SINE = 0.5
"""A neighbour whose offset rises above the point's tangent plane by more than arcsin of this
(30°) is left out of the point's fan (module notes)."""
ALWAYS_IN_FAN = 3
"""The nearest neighbours kept in every fan however steep (so that no point is left without
triangles)."""


class LocalTriangulation(NamedTuple):
    """The union of the local triangulations of a cloud.

    Attributes
    ----------
    mesh : Mesh
        The cloud's points as vertices (same order) and each distinct local triangle once,
        oriented counter-clockwise about the sum of its corners' oriented normals (a
        non-manifold triangle soup).
    weights : ndarray, shape (m,)
        (number of local triangulations holding the triangle)/3, in {1/3, 2/3, 1}.
    open_fans : int
        Points whose neighbourhood lies on one side of them (an angular gap ≥ π): cloud
        boundary, or too few neighbours on one side.
    slivers : int
        Distinct triangles dropped as slivers (module notes).
    """

    mesh: Mesh
    weights: np.ndarray
    open_fans: int
    slivers: int


def _next_alive(alive: np.ndarray) -> np.ndarray:
    """Column of the next alive entry after each column, cyclically, (n, k)."""
    k = alive.shape[1]
    columns = np.where(alive, np.arange(k), np.iinfo(np.int64).max // 4)
    doubled = np.concatenate([columns, columns + k], axis=1)
    following = np.minimum.accumulate(doubled[:, ::-1], axis=1)[:, ::-1]
    return following[:, 1 : k + 1] % k


def _previous_alive(alive: np.ndarray) -> np.ndarray:
    """Column of the previous alive entry before each column, cyclically, (n, k)."""
    k = alive.shape[1]
    columns = np.where(alive, np.arange(k), -(np.iinfo(np.int64).max // 4))
    doubled = np.concatenate([columns - k, columns], axis=1)
    return np.maximum.accumulate(doubled, axis=1)[:, k - 1 : 2 * k - 1] % k


def _in_plane(cloud: PointCloud, heights: np.ndarray) -> np.ndarray:
    """Neighbours within :data:`STEEP_SINE` of the tangent plane, and the nearest always, (n, k)."""
    flat = np.abs(heights) <= STEEP_SINE * cloud.neighbourhoods.distances
    flat[:, :ALWAYS_IN_FAN] = True
    return flat


def _fans(cloud: PointCloud) -> tuple[np.ndarray, int]:
    """The triangles (centre, a, b) of every local Delaunay fan, (t, 3), and the open fans."""
    frames = tangent_frames(cloud)
    neighbours = cloud.neighbourhoods.indices
    n, k = neighbours.shape
    offsets = cloud.points[neighbours] - cloud.points[:, None, :]
    x = np.einsum("nki,ni->nk", offsets, frames.t1)
    y = np.einsum("nki,ni->nk", offsets, frames.t2)
    used = _in_plane(cloud, np.einsum("nki,ni->nk", offsets, frames.normals))
    rows, columns = np.arange(n)[:, None], np.arange(k)
    count = used.sum(axis=1)
    # the used neighbours first, by angle; count[i] columns of row i are the polygon
    angle = np.where(used, np.arctan2(y, x), np.inf)
    order = np.argsort(angle, axis=1)
    angle = angle[rows, order]
    in_polygon = columns < count[:, None]
    angle = np.where(in_polygon, angle, angle[:, :1] + 2 * np.pi)
    gaps = np.diff(np.concatenate([angle, angle[:, :1] + 2 * np.pi], axis=1), axis=1)
    widest = np.argmax(gaps, axis=1)
    is_open = gaps[np.arange(n), widest] >= np.pi
    # an open polygon starts after its gap, so that its two ends are its first and last column
    start = np.where(is_open, (widest + 1) % count, 0)
    turned = np.where(
        in_polygon, np.mod(angle - angle[np.arange(n), start][:, None], 2 * np.pi), np.inf
    )
    order = order[rows, np.argsort(turned, axis=1)]
    last = count - 1
    squared = x * x + y * y
    qx, qy = (x / squared)[rows, order], (y / squared)[rows, order]
    ordered = neighbours[rows, order]
    alive = in_polygon.copy()
    active = np.arange(n)  # rows whose polygon may still have a non-convex vertex
    for _ in range(k):  # each pass drops at least one vertex of every non-convex polygon
        rows_alive = alive[active]
        local = np.arange(len(active))[:, None]
        x, y = qx[active], qy[active]
        before, after = _previous_alive(rows_alive), _next_alive(rows_alive)
        ux, uy = x[local, before], y[local, before]
        wx, wy = x[local, after], y[local, after]
        turn = (x - ux) * (wy - y) - (y - uy) * (wx - x)
        dropped = rows_alive & (turn <= 0)
        ends = np.flatnonzero(is_open[active])
        dropped[ends, 0] = False
        dropped[ends, last[active[ends]]] = False
        changed = dropped.any(axis=1)
        active = active[changed]
        if not len(active):
            break
        alive[active] &= ~dropped[changed]
    after = _next_alive(alive)
    first = alive.copy()
    gap = np.flatnonzero(is_open)
    first[gap, last[gap]] = False  # the gap of an open fan is no triangle
    centre, column = np.nonzero(first)
    triangles = np.stack(
        [centre, ordered[centre, column], ordered[centre, after[centre, column]]], axis=1
    )
    return triangles, int(np.count_nonzero(is_open))


def _triangulation(cloud: PointCloud) -> LocalTriangulation:
    # the fans of the smoothed points (PointCloud.smooth), the triangles on the given ones
    triangles, open_fans = _fans(cloud.fitted_cloud)
    n = cloud.n_points
    corners = np.sort(triangles, axis=1)
    keys = (corners[:, 0] * n + corners[:, 1]) * n + corners[:, 2]
    _, first, counts = np.unique(keys, return_index=True, return_counts=True)
    order = np.sort(first)  # distinct triangles in the order they were produced
    counts = counts[np.argsort(first)]
    triangles = triangles[order]
    corners = cloud.points[triangles]
    edges = corners[:, [1, 2, 0]] - corners[:, [2, 0, 1]]
    longest = np.einsum("fei,fei->fe", edges, edges).max(axis=1)
    doubled_area = np.linalg.norm(np.cross(edges[:, 0], edges[:, 1]), axis=1)
    kept = doubled_area > 2 * SLIVER_RATIO * longest
    # wound about the sum of the corners' oriented normals (a majority of the three)
    corner_normals = tangent_frames(cloud).normals[triangles].sum(axis=1)
    facing = np.einsum("fi,fi->f", np.cross(edges[:, 2], -edges[:, 1]), corner_normals)
    triangles[facing < 0] = triangles[facing < 0][:, [0, 2, 1]]
    mesh = Mesh(cloud.points, triangles[kept], name=cloud.name)
    slivers = int(np.count_nonzero(~kept))
    return LocalTriangulation(mesh, counts[kept] / 3.0, open_fans, slivers)


def local_triangulation(cloud: PointCloud) -> LocalTriangulation:
    """The union of the cloud's local Delaunay triangulations (module notes), cached on it.

    Parameters
    ----------
    cloud : PointCloud
        Checked cloud (distinct points, more than ``cloud.neighbors`` of them).

    Returns
    -------
    LocalTriangulation
        ``mesh`` (n vertices, m distinct triangles), ``weights`` (m,), ``open_fans``.
    """
    return cached(cloud, _triangulation)
