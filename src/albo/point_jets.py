"""The osculating quadric jets of a point cloud's neighbourhoods (docs/operator.md, "Point clouds").

At every point, in a frame (t1, t2, n) of it, the height h of its k nearest neighbours over
the tangent plane is fitted by least squares with the quadric jet
h = c₀ + c₁u + c₂v + c₃u² + c₄uv + c₅v² (Cazals & Pouget 2005, degree 2), for all points at
once: the 6 × 6 normal equations are solved as one batched system, in coordinates divided by
the neighbourhood's radius (its k-th neighbour's distance) for conditioning. The curvature
(:mod:`albo.cloud_curvature`) reads c₁ … c₅, the smoothing (:mod:`albo.point_smoothing`) c₀.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from albo.point_normals import TangentFrames

if TYPE_CHECKING:  # annotations only: albo.points calls up into the smoothing that uses this
    from albo.points import PointCloud

__all__ = ["JetFit", "fit_jets"]


class JetFit(NamedTuple):
    """The quadric jet of every point: ``coefficients`` (n, 6), ``radius`` (n,) (length)."""

    coefficients: np.ndarray
    radius: np.ndarray


def fit_jets(cloud: PointCloud, frames: TangentFrames) -> JetFit:
    """Least-squares quadric jets of every point's k neighbours in its frame (module notes).

    Parameters
    ----------
    cloud : PointCloud
        n points and their neighbourhoods.
    frames : TangentFrames
        A frame (t1, t2, n) per point, each (n, 3); the sign of n only sets the sign of
        the heights (and so of c₀ … c₅).

    Returns
    -------
    JetFit
        ``coefficients`` (n, 6) c₀ … c₅ in coordinates divided by ``radius`` (n,), the
        distance of each point's k-th neighbour (length units).
    """
    neighbours = cloud.neighbourhoods.indices
    radius = cloud.neighbourhoods.distances[:, -1:]
    offsets = cloud.points[neighbours] - cloud.points[:, None, :]
    u = np.einsum("nki,ni->nk", offsets, frames.t1) / radius
    v = np.einsum("nki,ni->nk", offsets, frames.t2) / radius
    h = np.einsum("nki,ni->nk", offsets, frames.normals) / radius
    design = np.stack([np.ones_like(u), u, v, u * u, u * v, v * v], axis=2)  # (n, k, 6)
    normal_matrix = np.einsum("nki,nkj->nij", design, design)
    right = np.einsum("nki,nk->ni", design, h)
    return JetFit(_solve_batched(normal_matrix, right), radius[:, 0])


def _solve_batched(matrices: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Solve (n, 6, 6) symmetric PSD systems, least-norm where one is singular, (n, 6)."""
    trace = np.trace(matrices, axis1=1, axis2=2)
    regular = matrices + (1e-12 * trace)[:, None, None] * np.eye(matrices.shape[1])
    return np.linalg.solve(regular, right[:, :, None])[:, :, 0]
