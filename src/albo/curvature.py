"""Principal curvatures and directions of a triangle mesh.

Two vectorized estimators (``docs/operator.md``, "Principal curvature"):

``normal_cycle`` (default)
    Cohen-Steiner & Morvan (2003). Every interior edge e with unit direction ê,
    length |e| and signed dihedral angle β(e) (> 0 where the surface is convex
    with outward normals) carries the tensor β(e)·|e|·ê êᵀ. A vertex collects
    half of each incident edge's tensor; the tensor of the ``rings``-ring
    neighbourhood B of a vertex is the sum over B divided by the area of B
    (barycentric vertex areas). Curvatures are in 1/length.
``reference``
    The toolbox the ALB paper used (Peyré's ``compute_curvature``): edge tensor
    β(e)·(|e|/mean|e|)·ê êᵀ, vertex tensor = mean over incident interior edges,
    then ``smoothing`` passes of averaging over the closed 1-ring. Values are
    dimensionless and depend on the mesh resolution.

In both, the eigen-direction normal to the surface is dropped and the other two
eigenvalues are κ_min ≤ κ_max; **the directions are swapped**: the eigenvector
of κ_max is the direction of *minimal* curvature (the edges across which the
surface bends run orthogonal to the bending direction). The tensor is
restricted to the tangent plane of the area-weighted vertex normal before the
split, i.e. the dropped eigenvector is the vertex normal itself. Splitting the
full 3×3 tensor instead is ill-posed where a principal curvature vanishes
(cylinders, planes, flat regions): the tangent zero eigenvalue then repeats the
normal one, and the eigen-solver may return any mix of tangent and normal.

Boundary and non-manifold edges contribute nothing. A vertex with no incident
interior edge gets zero curvature and an orthonormal tangent frame built from
its normal, so no output is ever NaN.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from albo.atomic import atomic_open
from albo.mesh import (
    EdgeTopology,
    Immutable,
    Mesh,
    MeshLike,
    as_mesh,
    cached,
    cross_rows,
    read_only,
    row_norms,
)
from albo.options import resolve_options

__all__ = [
    "CURVATURE_METHODS",
    "Curvature",
    "CurvatureSettings",
    "eigen_in_plane",
    "half_angle",
    "load_curvature",
    "principal_curvature",
    "symmetric_eigen_2x2",
    "symmetric_outer",
    "tangent_frame",
    "vertex_frames",
]

CURVATURE_METHODS = ("normal_cycle", "reference")


@dataclass(frozen=True)
class CurvatureSettings:
    """How :func:`principal_curvature` estimates the curvature of a build, as one value.

    The ``curvature_settings=`` of :func:`albo.anisotropic_laplacian` and
    :func:`albo.kim_laplacian`, which also take the fields as the flat keywords
    ``curvature_method``, ``rings``, ``smoothing`` (either form, never one option in both:
    :mod:`albo.options`).

    Attributes
    ----------
    method : {"normal_cycle", "reference"}, default "normal_cycle"
    rings, smoothing : int, defaults 1 and 3
        As in :func:`principal_curvature`.
    """

    method: str = "normal_cycle"
    rings: int = 1
    smoothing: int = 3

    @classmethod
    def resolve(
        cls,
        given: CurvatureSettings | None,
        caller: str,
        *,
        curvature_method: str,
        rings: int,
        smoothing: int,
    ) -> CurvatureSettings:
        """The settings of a call: ``given``, or the flat keywords."""
        flat = {
            "curvature_method": ("method", curvature_method),
            "rings": ("rings", rings),
            "smoothing": ("smoothing", smoothing),
        }
        return resolve_options(cls, given, flat, caller=caller, keyword="curvature_settings")


# Symmetric 3×3 tensors are stored component-major: their 6 entries xx, yy, zz, xy, xz, yz
# as an array of shape (6, k).
_ARRAY_FIELDS = ("kmin", "kmax", "dmin", "dmax", "normals")


@dataclass(frozen=True, eq=False)
class Curvature(Immutable):
    """Principal curvatures and directions per vertex.

    Attributes
    ----------
    kmin, kmax : ndarray, shape (n,)
        Principal curvatures, ``kmin <= kmax``. In 1/length for ``normal_cycle``,
        dimensionless for ``reference``.
    dmin, dmax : ndarray, shape (n, 3)
        Unit principal directions of ``kmin`` and ``kmax``, orthogonal to each
        other and to ``normals``.
    normals : ndarray, shape (n, 3)
        The area-weighted unit vertex normals (the z axis where undefined), completing
        the right-handed frame ``(dmin, dmax, normals)``.
    method : str
        The estimator that produced the values.
    """

    kmin: np.ndarray
    kmax: np.ndarray
    dmin: np.ndarray
    dmax: np.ndarray
    normals: np.ndarray
    method: str = "normal_cycle"

    def __post_init__(self) -> None:
        # read-only float copies: per-face quantities derived from a Curvature are cached
        for name in _ARRAY_FIELDS:
            object.__setattr__(self, name, read_only(np.array(getattr(self, name), dtype=float)))
        n = len(self.kmin)
        if self.kmax.shape != (n,) or any(
            getattr(self, name).shape != (n, 3) for name in ("dmin", "dmax", "normals")
        ):
            raise ValueError(
                "Curvature needs kmin, kmax of shape (n,) and dmin, dmax, normals (n, 3)"
            )

    @property
    def n(self) -> int:
        """Number of vertices."""
        return len(self.kmin)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The fields as named arrays (``kmin``, ..., ``curvature_method``) for ``np.savez``."""
        arrays = {name: getattr(self, name) for name in _ARRAY_FIELDS}
        arrays["curvature_method"] = np.array(self.method)
        return arrays

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> Curvature:
        """Inverse of :meth:`to_arrays` (e.g. an opened ``.npz`` file)."""
        kmin, kmax, dmin, dmax, normals = (arrays[name] for name in _ARRAY_FIELDS)
        return cls(kmin, kmax, dmin, dmax, normals, str(arrays["curvature_method"]))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the curvature to an ``.npz`` file; read it with :func:`load_curvature`."""
        with atomic_open(path, "wb") as handle:
            np.savez_compressed(handle, allow_pickle=False, **self.to_arrays())

    def scaled(self, factor: float) -> Curvature:
        """Return the curvature with both values multiplied by ``factor`` (directions kept)."""
        return Curvature(
            self.kmin * factor, self.kmax * factor, self.dmin, self.dmax, self.normals, self.method
        )


def load_curvature(path: str | os.PathLike[str]) -> Curvature:
    """Read a :class:`Curvature` written by :meth:`Curvature.save` or ``albo curvature``.

    Parameters
    ----------
    path : str or path-like
        ``.npz`` file with ``kmin, kmax`` (n,), ``dmin, dmax, normals`` (n, 3).

    Returns
    -------
    Curvature
    """
    with np.load(path, allow_pickle=False) as data:
        return Curvature.from_arrays(data)


def _edge_vectors(mesh: Mesh, edges: EdgeTopology) -> np.ndarray:
    """Vectors head − tail of the interior edges, shape (k, 3) (``np.take``: fast gathers)."""
    return np.take(mesh.vertices, edges.head, axis=0) - np.take(mesh.vertices, edges.tail, axis=0)


def _signed_dihedral(
    mesh: Mesh, edges: EdgeTopology, vectors: np.ndarray, lengths: np.ndarray
) -> np.ndarray:
    """Signed dihedral angle β per interior edge, shape (k,), > 0 on convex edges.

    ``vectors`` (k, 3) are head − tail, ``lengths`` their norms. A face traversing
    the edge in the same direction as ``face_a`` is inconsistently oriented; its
    normal is flipped.
    """
    normal_a = np.take(mesh.face_normals, edges.face_a, axis=0)
    normal_b = np.take(mesh.face_normals, edges.face_b, axis=0)
    np.negative(normal_b, out=normal_b, where=edges.b_same_direction[:, None])
    sine = np.einsum("ij,ij->i", cross_rows(normal_a, normal_b), vectors)
    safe = np.where(lengths > 0, lengths, 1.0)
    return np.arctan2(sine / safe, np.einsum("ij,ij->i", normal_a, normal_b))


def symmetric_outer(vectors: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``weights · v vᵀ`` as 6 symmetric entries (xx, yy, zz, xy, xz, yz), shape (6, k).

    Parameters
    ----------
    vectors : ndarray, shape (k, 3)
    weights : ndarray, shape (k,)
    """
    x, y, z = vectors.T
    wx, wy = weights * x, weights * y
    out = np.empty((6, len(weights)))
    np.multiply(wx, x, out=out[0])
    np.multiply(wy, y, out=out[1])
    np.multiply(weights, z, out=out[2])
    out[2] *= z
    np.multiply(wx, y, out=out[3])
    np.multiply(wx, z, out=out[4])
    np.multiply(wy, z, out=out[5])
    return out


def _endpoint_sum(
    edges: EdgeTopology, values: np.ndarray, n: int, out: np.ndarray | None = None
) -> np.ndarray:
    """Per-vertex sum of per-interior-edge values (c, k) over incident edges, (c, n).

    Each row is the tail sum plus the head sum (two bincounts), written into ``out``
    (c, n) when given.
    """
    if out is None:
        out = np.empty((len(values), n))
    for row, component in zip(out, values, strict=True):
        row[:] = np.bincount(edges.tail, weights=component, minlength=n)
        row += np.bincount(edges.head, weights=component, minlength=n)
    return out


def _upper_adjacency(edges: EdgeTopology, n: int) -> sp.csr_matrix:
    """0/1 CSR matrix with a 1 at (low, high) of every edge, built without sorting."""
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(edges.low, minlength=n), out=indptr[1:])
    return sp.csr_matrix((np.ones(len(edges.low)), edges.high, indptr), shape=(n, n))


def _closed_ring_sum(edges: EdgeTopology, values: np.ndarray) -> np.ndarray:
    """Σ over the closed 1-ring (the vertex and its neighbours) of per-vertex values (c, n)."""
    upper = _upper_adjacency(edges, values.shape[1])
    rows = np.ascontiguousarray(values.T)  # (n, c): sparse-dense products want C order
    return values + (upper @ rows + upper.T @ rows).T


def _ring_sum(edges: EdgeTopology, values: np.ndarray, rings: int) -> np.ndarray:
    """Σ over the closed ``rings``-ring of per-vertex values (c, n), each vertex once."""
    if rings == 1:
        return _closed_ring_sum(edges, values)
    n = values.shape[1]
    upper = _upper_adjacency(edges, n)
    closed = (upper + upper.T + sp.identity(n, format="csr")).astype(bool)
    reach = closed
    for _ in range(rings - 1):
        reach = (reach @ closed).astype(bool)
    return (reach.astype(np.float64) @ values.T).T


def _interior_edge_geometry(
    mesh: Mesh, edges: EdgeTopology
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vectors (k, 3), lengths (k,) and signed dihedral angles β (k,) of the interior edges."""
    vectors = _edge_vectors(mesh, edges)
    lengths = row_norms(vectors)
    return vectors, lengths, _signed_dihedral(mesh, edges, vectors, lengths)


def _normal_cycle_tensors(mesh: Mesh, edges: EdgeTopology, rings: int) -> np.ndarray:
    vectors, lengths, beta = _interior_edge_geometry(mesh, edges)
    # β |e| ê êᵀ = (β / |e|) e eᵀ; a vertex takes half of each incident edge's tensor
    weights = np.divide(beta, lengths, out=np.zeros_like(beta), where=lengths > 0)
    n = mesh.n_vertices
    # the 6 tensor entries and the vertex areas, ring-summed in one pass
    per_vertex = np.empty((7, n))
    _endpoint_sum(edges, symmetric_outer(vectors, 0.5 * weights), n, out=per_vertex[:6])
    per_vertex[6] = mesh.vertex_areas
    summed = _ring_sum(edges, per_vertex, rings)
    tensors, area = summed[:6], summed[6:]
    return np.divide(tensors, area, out=np.zeros_like(tensors), where=area > 0)


def _reference_tensors(mesh: Mesh, edges: EdgeTopology, smoothing: int) -> np.ndarray:
    vectors, lengths, beta = _interior_edge_geometry(mesh, edges)
    mean_length = lengths.mean() if len(lengths) else 1.0
    # β (|e| / mean|e|) ê êᵀ = β / (|e| · mean|e|) e eᵀ, averaged over incident edges
    weights = np.divide(beta, lengths * mean_length, out=np.zeros_like(beta), where=lengths > 0)
    n = mesh.n_vertices
    summed = _endpoint_sum(edges, symmetric_outer(vectors, weights), n)
    degree = _endpoint_sum(edges, np.ones((1, len(lengths))), n)
    tensors = np.divide(summed, degree, out=np.zeros_like(summed), where=degree > 0)
    ring_size = _closed_ring_sum(edges, np.ones((1, n)))
    for _ in range(smoothing):
        tensors = _closed_ring_sum(edges, tensors) / ring_size
    return tensors


def tangent_frame(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """An orthonormal tangent pair ``(t1, t2)`` with ``t1 × t2 = normal``, each (n, 3).

    Parameters
    ----------
    normals : ndarray, shape (n, 3)
        Unit normals; zero rows are replaced by the z axis.

    Returns
    -------
    t1, t2 : ndarray, shape (n, 3)
    """
    length = row_norms(normals)[:, None]
    unit = np.where(length > 0, normals / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    helper = np.zeros_like(unit)
    magnitude = np.abs(unit)
    smallest = np.where(
        magnitude[:, 0] <= np.minimum(magnitude[:, 1], magnitude[:, 2]),
        0,
        np.where(magnitude[:, 1] <= magnitude[:, 2], 1, 2),
    )
    helper[np.arange(len(unit)), smallest] = 1.0
    t1 = cross_rows(unit, helper)
    t1 /= row_norms(t1)[:, None]
    return t1, cross_rows(unit, t1)


def eigen_in_plane(
    tensors6: np.ndarray, u: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eigen-decomposition of symmetric tensors T restricted to the planes of frames (u, v).

    Parameters
    ----------
    tensors6 : ndarray, shape (6, k)
        Entries xx, yy, zz, xy, xz, yz of T.
    u, v : ndarray, shape (k, 3)
        Orthonormal in-plane frames.

    Returns
    -------
    low, high, cos2, sin2 : ndarray, shape (k,)
        As :func:`symmetric_eigen_2x2` of [[uᵀTu, uᵀTv], [uᵀTv, vᵀTv]]: the angles are
        those of the eigenvector of ``high`` in the frame.
    """
    xx, yy, zz, xy, xz, yz = tensors6
    rows = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))

    def applied(w: np.ndarray) -> list[np.ndarray]:  # T w, component by component
        out = []
        for row in rows:
            component = row[0] * w[:, 0]
            component += row[1] * w[:, 1]
            component += row[2] * w[:, 2]
            out.append(component)
        return out

    def dot(w: np.ndarray, tw: list[np.ndarray]) -> np.ndarray:
        total = w[:, 0] * tw[0]
        total += w[:, 1] * tw[1]
        total += w[:, 2] * tw[2]
        return total

    tu = applied(u)
    return symmetric_eigen_2x2(dot(u, tu), dot(v, tu), dot(v, applied(v)))


def symmetric_eigen_2x2(
    p11: np.ndarray, p12: np.ndarray, p22: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form eigen-decomposition of symmetric 2×2 matrices [[p11, p12], [p12, p22]].

    Parameters
    ----------
    p11, p12, p22 : ndarray, shape (k,)

    Returns
    -------
    low, high : ndarray, shape (k,)
        Eigenvalues, ``low <= high``.
    cos2, sin2 : ndarray, shape (k,)
        cos 2φ and sin 2φ, where (cos φ, sin φ) is the unit eigenvector of
        ``high`` ((1, 0) when the matrix is a multiple of the identity).
    """
    half_trace = 0.5 * (p11 + p22)
    half_diff = 0.5 * (p11 - p22)
    radius = np.hypot(half_diff, p12)
    distinct = radius > 0
    safe = np.where(distinct, radius, 1.0)
    cos2 = np.where(distinct, half_diff / safe, 1.0)
    sin2 = np.where(distinct, p12 / safe, 0.0)
    return half_trace - radius, half_trace + radius, cos2, sin2


def half_angle(cos2: np.ndarray, sin2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos φ, sin φ) with φ ∈ (−π/2, π/2] from cos 2φ and sin 2φ, without trigonometry.

    The larger of the two comes from a square root, the other from sin 2φ = 2 sin φ cos φ,
    which keeps full precision near φ = ±π/2.
    """
    near_zero = cos2 >= 0  # |φ| <= π/4: cos φ >= 1/√2
    large = np.sqrt(0.5 * (1.0 + np.abs(cos2)))
    other = sin2 / (2.0 * large)
    sign = np.where(sin2 < 0, -1.0, 1.0)
    cos = np.where(near_zero, large, np.abs(other))
    sin = np.where(near_zero, other, sign * large)
    return cos, sin


def vertex_frames(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """:func:`tangent_frame` of the mesh's vertex normals, each (n, 3); cached on the mesh."""
    return cached(mesh, _vertex_frames)


def _vertex_frames(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    return tangent_frame(mesh.vertex_normals)


def _split(
    tensors6: np.ndarray,
    frames: tuple[np.ndarray, np.ndarray],
    has_interior_edge: np.ndarray,
    method: str,
) -> Curvature:
    """Split symmetric tensors (6, n) into principal curvatures in the tangent ``frames``."""
    t1, t2 = frames
    kmin, kmax, cos2, sin2 = eigen_in_plane(tensors6, t1, t2)
    kmin[~has_interior_edge] = 0.0
    kmax[~has_interior_edge] = 0.0
    # swapped directions: the eigenvector of the larger value is the minimal direction
    cos, sin = half_angle(cos2, sin2)
    dmin = cos[:, None] * t1 + sin[:, None] * t2
    normals = cross_rows(t1, t2)
    return Curvature(kmin, kmax, dmin, cross_rows(normals, dmin), normals, method)


def principal_curvature(
    mesh: MeshLike, method: str = "normal_cycle", *, rings: int = 1, smoothing: int = 3
) -> Curvature:
    """Principal curvatures and directions at every vertex.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Triangle mesh with n vertices (a point cloud: :func:`albo.shape_curvature`).
    method : {"normal_cycle", "reference"}
        ``normal_cycle`` (Cohen-Steiner & Morvan 2003, values in 1/length) or the
        ``reference`` toolbox estimator of the ALB paper (dimensionless,
        resolution dependent). See the module docstring.
    rings : int, default 1
        ``normal_cycle`` only: size of the k-ring neighbourhood the edge tensors
        are integrated over (larger = smoother).
    smoothing : int, default 3
        ``reference`` only: number of 1-ring averaging passes of the vertex
        tensors (the ALB authors' code used 10).

    Returns
    -------
    Curvature
        ``kmin, kmax`` (n,), ``dmin, dmax, normals`` (n, 3) orthonormal frames.

    Raises
    ------
    ValueError
        For an unknown method or a negative ``rings``/``smoothing``.

    Notes
    -----
    The result is cached on the mesh (per method, rings and smoothing), so that the
    operators built on one mesh estimate its curvature once.
    """
    # a point cloud (recognised by its property, as in as_mesh: albo.points is a layer above)
    if isinstance(getattr(type(mesh), "surface_mesh", None), property):
        raise TypeError(
            "principal_curvature takes a mesh; a point cloud's curvature is the jet fit of "
            "albo.point_curvature(cloud) (albo.shape_curvature takes either)"
        )
    mesh = as_mesh(mesh)
    if method not in CURVATURE_METHODS:
        raise ValueError(f"unknown curvature method {method!r}; choose one of {CURVATURE_METHODS}")
    if int(rings) < 1:
        raise ValueError(f"rings must be >= 1, got {rings}")
    if int(smoothing) < 0:
        raise ValueError(f"smoothing must be >= 0, got {smoothing}")
    return cached(mesh, _estimate, method, int(rings), int(smoothing))


def _estimate(mesh: Mesh, method: str, rings: int, smoothing: int) -> Curvature:
    edges = mesh.edge_topology
    if method == "normal_cycle":
        tensors = _normal_cycle_tensors(mesh, edges, int(rings))
    else:
        tensors = _reference_tensors(mesh, edges, int(smoothing))
    has_interior_edge = np.zeros(mesh.n_vertices, dtype=bool)
    has_interior_edge[edges.tail] = True
    has_interior_edge[edges.head] = True
    return _split(tensors, vertex_frames(mesh), has_interior_edge, method)
