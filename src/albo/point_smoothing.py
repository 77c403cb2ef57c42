"""Jet smoothing of a point cloud: points moved onto their local fitted surface (docs/operator.md).

One pass: every point's k nearest neighbours (itself excluded) are fitted by the quadric jet
of :func:`albo.point_curvature.fit_jets` in the frame of the point's PCA normal, and the
point is moved along that normal to the jet's height above it, c₀ (the projection onto the
jet, to first order in its slope). This is the smoothing of point-set processing that the
curvature fit already computes (Cazals & Pouget 2005: the osculating jet), applied to
positions: noise along the normal is averaged over k points while tangential positions stay,
so the sampling is unchanged. Passes repeat on the moved points (their neighbourhoods found
again). A point on a clean smooth surface moves by O(h³ κ') (its neighbours' jet passes through
it up to the cubic terms), so clean clouds are left nearly as they are.

:attr:`albo.PointCloud.smooth` sets the number of passes; the normals, their orientation,
the jet curvature and the fans of the local triangulation are then those of the smoothed
points (:attr:`albo.PointCloud.fitted_cloud`), the operator's vertices the given points.
"""

from __future__ import annotations

import numpy as np

from albo.curvature import tangent_frame
from albo.mesh import cached
from albo.point_curvature import fit_jets
from albo.point_normals import TangentFrames, pca_normals
from albo.points import PointCloud

__all__ = ["jet_smoothed", "smoothed_cloud"]


def jet_smoothed(cloud: PointCloud, passes: int) -> np.ndarray:
    """The cloud's points after ``passes`` passes of jet smoothing (module notes).

    Parameters
    ----------
    cloud : PointCloud
        n points with k = ``cloud.neighbors`` (more than k distinct points).
    passes : int
        Number of passes (0: the points as given).

    Returns
    -------
    ndarray, shape (n, 3)
        The moved points, in the order of ``cloud.points`` (length units).
    """
    points = np.array(cloud.points)
    for _ in range(passes):
        current = PointCloud(points, neighbors=cloud.neighbors)
        normals = pca_normals(current)
        t1, t2 = tangent_frame(normals)
        fit = fit_jets(current, TangentFrames(t1, t2, normals))
        points = points + (fit.coefficients[:, 0] * fit.radius)[:, None] * normals
    return points


def _smoothed(cloud: PointCloud) -> PointCloud:
    points = jet_smoothed(cloud, cloud.smooth)
    return PointCloud(points, cloud.normals, cloud.neighbors, cloud.name)


def smoothed_cloud(cloud: PointCloud) -> PointCloud:
    """The cloud of ``cloud.smooth`` passes of jet smoothing (normals, k, name kept); cached."""
    return cached(cloud, _smoothed)
