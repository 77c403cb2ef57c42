"""Truth-free quality of a point map: how much it tears the target's edges apart.

A correct dense map between two surfaces is continuous: the two ends of an edge of Y land
close to each other on X. A map that is wrong on part of the shape (a limb matched to the
wrong limb, a region flipped) tears the edges along the border of that part, and a map
that is wrong everywhere tears edges everywhere. :func:`map_stretch` measures this without
any ground truth; :func:`albo.matching.match_fmap` reports it, and ``albo match`` uses it to
choose between the LB and ALB maps of a pair (docs/matching.md).

A map can also fail by collapsing: many vertices of Y sent to a few vertices of X carry
Y's edges onto very short (or zero) lengths, so the stretch alone would call a constant
map perfect. :func:`map_coverage`, the share of X's area the map reaches, exposes that;
:func:`map_quality` flags both failures.

A map can be continuous and still wrong: the mirror image of the right map (left and
right swapped on a bilaterally symmetric shape) tears nothing. It reverses the
orientation, which :func:`map_orientation` measures (on SHREC'16 partial shapes it
separates the failed partial maps from the good ones, ``docs/matching.md``).
"""

from __future__ import annotations

import numpy as np

from albo.mesh import MeshLike, as_mesh, cross_rows

__all__ = [
    "COLLAPSED_COVERAGE",
    "DOUBTFUL_STRETCH",
    "MIRRORED_AGREEMENT",
    "map_coverage",
    "map_orientation",
    "map_quality",
    "map_stretch",
]

DOUBTFUL_STRETCH = 1.5
"""Stretch above which a map is flagged as doubtful (measurements in docs/matching.md)."""

COLLAPSED_COVERAGE = 0.25
"""Coverage below which a map between two complete shapes is flagged as collapsed.

The lowest coverage measured on a map of a shared pair was 0.43 (TOSCA non-isometric
with 5 landmarks, docs/matching.md); below a quarter of X's area, three quarters of
the source are matched by no vertex of Y.
"""


MIRRORED_AGREEMENT = 0.5
"""Orientation agreement (:func:`map_orientation`) below which a map reads as a mirror image,
wholly or on part of the shape: on SHREC'16 partial maps, 60 of the 66 below it had an error
above 0.1 √area, 8 of the 100 at or above it (docs/matching.md)."""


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


def map_orientation(p2p: np.ndarray, x: MeshLike, y: MeshLike) -> float:
    """Mean sign of the agreement between Y's faces carried onto X and X's orientation.

    A face (a, b, c) of Y is carried to the triangle (p(a), p(b), p(c)) of X's vertices;
    the sign of ⟨its normal (right-hand rule), the sum of X's vertex normals at its three
    corners⟩ is +1 where the map keeps the orientation and −1 where it is a mirror image.
    Both meshes must be consistently oriented (``albo.io.load_repaired``). Faces whose
    corners do not land on three distinct vertices are left out. The arguments are
    those of :func:`map_stretch`.

    Returns
    -------
    float
        In [−1, 1]: near 1 for an orientation-preserving map, near −1 for a mirrored one,
        near 0 for a map that is mirrored on part of Y; 0 when no face of Y keeps three
        distinct corners (a collapsed map gives no evidence).
    """
    x, y = as_mesh(x), as_mesh(y)
    p2p = np.asarray(p2p, dtype=np.int64)
    if p2p.shape != (y.n_vertices,):
        raise ValueError(f"p2p must have one entry per vertex of Y ({y.n_vertices}), got "
                         f"shape {p2p.shape}")  # fmt: skip
    corners = p2p[y.faces]
    distinct = (
        (corners[:, 0] != corners[:, 1])
        & (corners[:, 1] != corners[:, 2])
        & (corners[:, 0] != corners[:, 2])
    )
    if not distinct.any():
        return 0.0
    corners = corners[distinct]
    points = x.vertices[corners]
    carried = cross_rows(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    reference = x.vertex_normals[corners].sum(axis=1)
    return float(np.mean(np.sign(np.einsum("ij,ij->i", carried, reference))))


def map_quality(p2p: np.ndarray, x: MeshLike, y: MeshLike) -> dict[str, float | bool]:
    """The truth-free criteria of a map between two complete shapes.

    The arguments are those of :func:`map_stretch`.

    Returns
    -------
    dict
        ``stretch`` (:func:`map_stretch`), ``coverage`` (:func:`map_coverage`) and
        ``doubtful``: True when the stretch is above :data:`DOUBTFUL_STRETCH` (the map
        tears Y apart) or the coverage below :data:`COLLAPSED_COVERAGE` (it collapses).
    """
    stretch, coverage = map_stretch(p2p, x, y), map_coverage(p2p, x)
    doubtful = stretch > DOUBTFUL_STRETCH or coverage < COLLAPSED_COVERAGE
    return {"stretch": stretch, "coverage": coverage, "doubtful": bool(doubtful)}
