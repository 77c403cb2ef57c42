"""Truth-free quality of a point map: how much it tears the target's edges apart.

A correct dense map between two surfaces is continuous: the two ends of an edge of Y land
close to each other on X. A map that is wrong on part of the shape (a limb matched to the
wrong limb, a region flipped) tears the edges along the border of that part, and a map
that is wrong everywhere tears edges everywhere. :func:`map_stretch` measures this without
any ground truth; :func:`albo.matching.match_fmap` reports it, and ``albo match`` uses it to
choose between the LB and ALB maps of a pair (docs/matching.md).
"""

from __future__ import annotations

import numpy as np

from albo.mesh import MeshLike, as_mesh

__all__ = ["DOUBTFUL_STRETCH", "map_coverage", "map_stretch"]

DOUBTFUL_STRETCH = 1.5
"""Stretch above which a map is flagged as doubtful (measurements in docs/matching.md)."""


def map_stretch(p2p: np.ndarray, x: MeshLike, y: MeshLike) -> float:
    """Mean length on X of Y's edges carried by the map, over their own length.

    Both shapes are first brought to unit area, so that the value does not depend on
    their units: for an edge (i, j) of Y the ratio is
    ‖X̂[p(i)] − X̂[p(j)]‖ / ‖Ŷ[i] − Ŷ[j]‖ (hats: unit area). A continuous, near-isometric
    map gives about 1 (less where several vertices of Y land on one of X); edges torn
    apart by a wrong part give ratios of tens.

    Parameters
    ----------
    p2p : ndarray of int, shape (n_y,)
        Vertex of X for every vertex of Y.
    x, y : Mesh-like
        Source and target.

    Returns
    -------
    float
        The mean ratio over Y's edges (dimensionless).
    """
    x, y = as_mesh(x), as_mesh(y)
    p2p = np.asarray(p2p, dtype=np.int64)
    edges = y.edges
    own = np.linalg.norm(y.vertices[edges[:, 0]] - y.vertices[edges[:, 1]], axis=1)
    carried = np.linalg.norm(x.vertices[p2p[edges[:, 0]]] - x.vertices[p2p[edges[:, 1]]], axis=1)
    ratio = (carried / np.sqrt(x.area)) / np.maximum(own / np.sqrt(y.area), 1e-300)
    return float(np.mean(ratio[own > 0]))


def map_coverage(p2p: np.ndarray, x: MeshLike) -> float:
    """Share of X's area (lumped vertex areas) whose vertices some vertex of Y maps to."""
    x = as_mesh(x)
    hit = np.zeros(x.n_vertices, dtype=bool)
    hit[np.asarray(p2p, dtype=np.int64)] = True
    return float(x.vertex_areas[hit].sum() / x.vertex_areas.sum())
