"""The point cloud albo computes on when there are no faces (issue 20; docs/operator.md).

A :class:`PointCloud` is an immutable (n, 3) array of points, optionally with normals, and
the number of nearest neighbours every local computation uses (the local triangulations of
:mod:`albo.local_triangulation`, the curvature fits of :mod:`albo.cloud_curvature`). Its
derived data (the k-nearest-neighbour table, the local triangulation) is cached on it with
the one cache of :mod:`albo.mesh`. Point order is never changed: correspondences are
point indices. Checking a cloud (duplicates, NaN, too few points, ...) lives in
:mod:`albo.point_validation`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from albo.mesh import Immutable, Mesh, MeshError, cached, derived, read_only

__all__ = ["DEFAULT_NEIGHBORS", "Neighbourhoods", "PointCloud"]

DEFAULT_NEIGHBORS = 30
"""Nearest neighbours per point, robust-laplacian's default (Sharp & Crane 2020)."""


class Neighbourhoods(NamedTuple):
    """The k nearest neighbours of every point, itself excluded.

    Attributes
    ----------
    indices : ndarray of int64, shape (n, k)
        Neighbour indices, nearest first.
    distances : ndarray of float64, shape (n, k)
        Their distances (length units), ascending per row.
    """

    indices: np.ndarray
    distances: np.ndarray


@dataclass(frozen=True, eq=False)
class PointCloud(Immutable):
    """An immutable point cloud.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Positions, converted to float64 (length units).
    normals : array_like, shape (n, 3), optional
        Normals read with the points; only their orientation is used (to orient the
        estimated normals, :func:`albo.cloud_curvature.oriented_normals`).
    neighbors : int, default 30
        k, the nearest neighbours of every local triangulation and curvature fit.
    smooth : int, default 0
        Passes of jet smoothing (:mod:`albo.point_smoothing`) before the normals, their
        orientation, the curvature and the local triangles are estimated: each pass moves
        every point onto the quadric jet fitted to its k neighbours. The operators stay on
        the given points (the triangles and curvature of the smoothed ones, the positions of
        these). 0: estimate on the points as given.
    name : str, optional
        A label for reports (usually the file stem).

    Notes
    -----
    Construction checks shapes only; :func:`albo.point_validation.validate_points` lists
    what else is wrong. Arrays are stored read-only (copies of the inputs).
    """

    points: np.ndarray
    normals: np.ndarray | None = None
    neighbors: int = DEFAULT_NEIGHBORS
    name: str = field(default="", compare=False)
    smooth: int = 0

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=np.float64, copy=True)
        if points.ndim != 2 or points.shape[1] != 3:
            raise MeshError(
                f"points must have shape (n, 3), got {points.shape}; pass one row of x, y, z "
                "per point"
            )
        object.__setattr__(self, "points", read_only(points))
        if self.normals is not None:
            normals = np.array(self.normals, dtype=np.float64, copy=True)
            if normals.shape != points.shape:
                raise MeshError(
                    f"normals must have the shape of the points {points.shape}, got {normals.shape}"
                )
            object.__setattr__(self, "normals", read_only(normals))
        if isinstance(self.neighbors, bool) or int(self.neighbors) != self.neighbors:
            raise MeshError(f"neighbors must be a whole number, got {self.neighbors!r}")
        if self.neighbors < 3:
            raise MeshError(
                f"neighbors must be at least 3 (a triangle needs two neighbours and a "
                f"third to close a fan), got {self.neighbors}"
            )
        object.__setattr__(self, "neighbors", int(self.neighbors))
        if isinstance(self.smooth, bool) or int(self.smooth) != self.smooth or self.smooth < 0:
            raise MeshError(
                f"smooth must be a whole number of passes ≥ 0, got {self.smooth!r}; "
                "0 estimates on the points as given"
            )
        object.__setattr__(self, "smooth", int(self.smooth))

    @property
    def n_points(self) -> int:
        """Number of points n."""
        return len(self.points)

    @property
    def n_vertices(self) -> int:
        """Number of points n, under the name downstream code reads on a mesh."""
        return len(self.points)

    @property
    def vertices(self) -> np.ndarray:
        """The points (n, 3), under the name downstream code reads on a mesh."""
        return self.points

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        passes = f", smooth={self.smooth}" if self.smooth else ""
        return f"PointCloud({label}n_points={self.n_points}, neighbors={self.neighbors}{passes})"

    def with_neighbors(self, neighbors: int) -> PointCloud:
        """The same points (and normals, smoothing) with another k (caches not shared)."""
        return PointCloud(self.points, self.normals, neighbors, self.name, self.smooth)

    @property
    def fitted_cloud(self) -> PointCloud:
        """The cloud the normals, curvature and local fans are estimated on; cached.

        Itself when ``smooth`` is 0, else its points after ``smooth`` passes of jet
        smoothing (:func:`albo.point_smoothing.jet_offsets`, neighbourhoods found again
        after each pass), in the same order, with its normals, k and name.
        """
        return self if self.smooth == 0 else cached(self, _smoothed)

    @property
    def surface_mesh(self) -> Mesh:
        """The points (in order) with the triangles of their local triangulations; cached.

        What :func:`albo.as_mesh` returns for a cloud, so that mesh-reading code downstream
        (regions, matching) works on it: see :mod:`albo.local_triangulation`.
        """
        from albo.local_triangulation import local_triangulation  # the layer above

        return local_triangulation(self).mesh

    @derived
    def neighbourhoods(self) -> Neighbourhoods:
        """The ``neighbors`` nearest neighbours of every point (k-d tree), itself excluded.

        Needs more than ``neighbors`` distinct points (checked by
        :func:`albo.point_validation.check_points`): with duplicates the point itself may
        not come first, so it is removed by index, not by position.
        """
        k = self.neighbors
        if self.n_points <= k:
            raise MeshError(
                f"the cloud has {self.n_points} points but each needs {k} neighbours; "
                f"pass neighbors ≤ {max(self.n_points - 1, 0)} (--neighbors) or more points"
            )
        distances, indices = cKDTree(self.points).query(self.points, k + 1)
        own = indices == np.arange(self.n_points)[:, None]
        # drop the point itself; a row where it is not among the k+1 drops its farthest
        own[~own.any(axis=1), k] = True
        keep = ~own
        return Neighbourhoods(
            indices[keep].reshape(-1, k).astype(np.int64), distances[keep].reshape(-1, k)
        )


def _smoothed(cloud: PointCloud) -> PointCloud:
    from albo.point_smoothing import jet_offsets  # the layer above

    current = PointCloud(cloud.points, neighbors=cloud.neighbors)
    for _ in range(cloud.smooth):  # a handful of passes, each vectorized over the points
        current = PointCloud(current.points + jet_offsets(current), neighbors=cloud.neighbors)
    return PointCloud(current.points, cloud.normals, cloud.neighbors, cloud.name)
