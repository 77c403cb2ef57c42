"""Jet smoothing of a point cloud: points moved onto their local fitted surface (docs/operator.md).

One pass: every point's k nearest neighbours (itself excluded) are fitted by the quadric jet
of :func:`albo.point_jets.fit_jets` in the frame of the point's (unoriented) PCA normal, and
the point is moved along that normal to the jet's height above it, c₀ (its projection onto
the jet to first order in the jet's slope). This is the jet smoothing of point-set
processing, applied with the fit the curvature already makes (Cazals & Pouget 2005): noise
along the normal is averaged over k points, tangential positions stay. On a clean smooth
surface a point moves by a small fraction of the spacing (tested: under 1 % on an ellipsoid
over two passes).

:attr:`albo.PointCloud.smooth` sets the number of passes (the passes are run by
:attr:`albo.PointCloud.fitted_cloud`); the normals, their orientation, the jet curvature and
the fans of the local triangulation are then those of the smoothed points, the operator's
vertices the given points. What it does to matching: benchmarks/README.md, "Point clouds".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from albo.curvature import tangent_frame
from albo.point_jets import fit_jets
from albo.point_normals import TangentFrames, pca_normals

if TYPE_CHECKING:  # annotations only: albo.points calls up into this module
    from albo.points import PointCloud

__all__ = ["jet_offsets"]


def jet_offsets(cloud: PointCloud) -> np.ndarray:
    """How far one pass of jet smoothing moves every point (module notes), (n, 3).

    Parameters
    ----------
    cloud : PointCloud
        n points with k = ``cloud.neighbors`` (more than k distinct points).

    Returns
    -------
    ndarray, shape (n, 3)
        The displacement of each point along its PCA normal onto its neighbours' jet
        (length units), in the order of ``cloud.points``.
    """
    normals = pca_normals(cloud)
    t1, t2 = tangent_frame(normals)
    fit = fit_jets(cloud, TangentFrames(t1, t2, normals))
    return (fit.coefficients[:, 0] * fit.radius)[:, None] * normals
