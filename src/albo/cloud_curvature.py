"""Principal curvature of a point cloud from osculating jets (docs/operator.md, "Point clouds").

At every point, in its frame (t1, t2, n) (:func:`albo.point_normals.tangent_frames`, n the
oriented normal), the height h of its k nearest neighbours over the tangent plane is fitted
by least squares with the quadric jet h = c₀ + c₁u + c₂v + c₃u² + c₄uv + c₅v² (Cazals &
Pouget 2005, degree 2; :func:`albo.point_jets.fit_jets`, all points at once).
The graph of the jet has first fundamental form I = [[1 + c₁², c₁c₂], [c₁c₂, 1 + c₂²]] and
second fundamental form II = [[2c₃, c₄], [c₄, 2c₅]]/√(1 + c₁² + c₂²) at the point; the
principal curvatures are the eigenvalues of I⁻¹II with the sign of albo's mesh estimator
(positive where the surface is convex with outward normals: a sphere of radius R gives 1/R),
in 1/length. ``dmin`` and ``dmax`` are the directions of the normal curvatures ``kmin`` and
``kmax``, as the normal-cycle estimate's (whose tensor has them swapped, docs/operator.md).
"""

from __future__ import annotations

import numpy as np

from albo.curvature import Curvature, half_angle, principal_curvature, symmetric_eigen_2x2
from albo.mesh import MeshLike, cached
from albo.point_jets import fit_jets
from albo.point_normals import tangent_frames
from albo.points import PointCloud

__all__ = ["JET_METHOD", "point_curvature", "shape_curvature"]

JET_METHOD = "jet"
"""``Curvature.method`` of the point-cloud estimate (values in 1/length)."""


def _jet(cloud: PointCloud) -> Curvature:
    frames = tangent_frames(cloud)
    fit = fit_jets(cloud, frames)
    solution, radius = fit.coefficients, fit.radius[:, None]
    c1, c2, c3, c4, c5 = (solution[:, i] for i in range(1, 6))
    first = np.stack([1 + c1 * c1, c1 * c2, 1 + c2 * c2], axis=1)
    scale = 1.0 / np.sqrt(1 + c1 * c1 + c2 * c2)
    second = np.stack([2 * c3 * scale, c4 * scale, 2 * c5 * scale], axis=1)
    # I⁻¹II via the Cholesky factor I = R Rᵀ: the symmetric R⁻¹ II R⁻ᵀ has the same eigenvalues
    r11 = np.sqrt(first[:, 0])
    r21 = first[:, 1] / r11
    r22 = np.sqrt(first[:, 2] - r21 * r21)
    a, b, d = second[:, 0], second[:, 1], second[:, 2]
    # W = R⁻¹ II R⁻ᵀ for the lower-triangular R = [[r11, 0], [r21, r22]]
    w11 = a / (r11 * r11)
    w12 = (b - r21 * a / r11) / (r11 * r22)
    w22 = (d - 2 * r21 * b / r11 + r21 * r21 * a / (r11 * r11)) / (r22 * r22)
    # height grows along +n where the surface bends towards n: convex (outward n) is II < 0
    low, high, cos2, sin2 = symmetric_eigen_2x2(-w11, -w12, -w22)
    cos1, sin1 = half_angle(cos2, sin2)  # eigenvector of `high` in W's coordinates
    # back to a tangent vector of the surface: direction R⁻ᵀ e, then (u, v) → t1, t2
    du = cos1 / r11 - sin1 * r21 / (r11 * r22)
    dv = sin1 / r22
    tangent_high = du[:, None] * (frames.t1 + c1[:, None] * frames.normals)
    tangent_high += dv[:, None] * (frames.t2 + c2[:, None] * frames.normals)
    # in the point's tangent plane (the jet's normal differs by the fitted slope only)
    tangent_high -= np.einsum("ij,ij->i", tangent_high, frames.normals)[:, None] * frames.normals
    tangent_high /= np.linalg.norm(tangent_high, axis=1)[:, None]
    curvature_scale = 1.0 / radius[:, 0]
    # (dmin, dmax, n) right-handed: dmin = dmax × n
    return Curvature(
        low * curvature_scale,
        high * curvature_scale,
        np.cross(tangent_high, frames.normals),
        tangent_high,
        frames.normals,
        JET_METHOD,
    )


def point_curvature(cloud: PointCloud) -> Curvature:
    """Principal curvatures and directions of every point from its osculating jet; cached.

    Parameters
    ----------
    cloud : PointCloud
        Checked cloud (:func:`albo.point_validation.check_points`).

    Returns
    -------
    Curvature
        ``kmin ≤ kmax`` (n,) in 1/length, their directions ``dmin``, ``dmax`` and the
        oriented ``normals`` (n, 3), ``method == "jet"``; of the smoothed points when
        ``cloud.smooth`` > 0 (:mod:`albo.point_smoothing`).
    """
    return cached(cloud.fitted_cloud, _jet)


def shape_curvature(
    shape: MeshLike | PointCloud,
    method: str = "normal_cycle",
    *,
    rings: int = 1,
    smoothing: int = 3,
) -> Curvature:
    """Principal curvature of a mesh (:func:`albo.principal_curvature`) or a point cloud.

    Parameters
    ----------
    shape : Mesh, (V, F) tuple, trimesh.Trimesh or PointCloud
        n vertices or points.
    method : str, default "normal_cycle"
        A mesh's estimator (see :func:`albo.principal_curvature`); a cloud's curvature is
        always the jet fit of :func:`point_curvature` (``"jet"``; the default is read as it).
    rings, smoothing : int
        As in :func:`albo.principal_curvature` (meshes only).

    Returns
    -------
    Curvature

    Raises
    ------
    ValueError
        For a cloud with a mesh-only method (``"reference"``).
    """
    if not isinstance(shape, PointCloud):
        return principal_curvature(shape, method=method, rings=rings, smoothing=smoothing)
    if method not in ("normal_cycle", JET_METHOD):  # normal_cycle: the default
        raise ValueError(
            f"curvature method {method!r} needs a mesh; a point cloud's curvature is "
            f"the jet fit ({JET_METHOD!r}, albo.point_curvature)"
        )
    return point_curvature(shape)
