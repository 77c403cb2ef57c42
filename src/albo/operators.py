"""Finite-element Laplace-Beltrami operators: stiffness S and mass M (paper §2.3).

Linear hat functions, tensor D_f constant per face. With e_a the edge vector
opposite corner a (e_0 = x_2 − x_1, e_1 = x_0 − x_2, e_2 = x_1 − x_0) and
r_a = n_f × e_a (so ∇Φ_a = r_a / 2A_f), the local stiffness is

    K_f[a, b] = r_aᵀ D_f r_b / (4 A_f),

which for D_f = I − n nᵀ is the cotangent formula (K_f[a, b] = −cot θ_c / 2).
Only the three off-diagonal entries per face are computed; each is written at
(a, b) and (b, a), so S is symmetric bit for bit, and the diagonal is minus the
off-diagonal row sum, which equals the FEM diagonal because Σ_b r_b = 0.
Zero-area faces contribute nothing (to S and M).

The operator is L = −M⁻¹S; eigenpairs solve S φ = λ M φ.
"""

from __future__ import annotations

import inspect
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, NamedTuple, Protocol, TypeAlias, overload

import numpy as np
import scipy.sparse as sp

from albo.atomic import atomic_open
from albo.cloud_curvature import shape_curvature
from albo.curvature import (
    Curvature,
    CurvatureSettings,
    principal_curvature,
    vertex_frames,
)
from albo.local_triangulation import local_triangulation
from albo.mesh import (
    Immutable,
    Mesh,
    MeshLike,
    as_mesh,
    cached,
    derived,
    read_only,
    sort_with_order,
)
from albo.point_validation import check_points
from albo.points import PointCloud
from albo.tensor import (
    Anisotropy,
    FaceTensors,
    PsiLike,
    face_basis,
    face_tensors,
    resolve_curvature_scale,
)
from albo.threads import run_both

__all__ = [
    "MASS_TYPES",
    "OPERATOR_KINDS",
    "anisotropic_laplacian",
    "as_operator",
    "build",
    "kim_laplacian",
    "laplacian",
    "load_operator",
    "mass_matrix",
    "Operator",
    "HasMatrices",
    "OperatorLike",
    "stiffness_matrix",
]

MASS_TYPES = ("voronoi", "barycentric", "fem")
# corner pairs (a, b) of the three off-diagonal entries, and the third corner c
_PAIR_A = np.array([0, 1, 2])
_PAIR_B = np.array([1, 2, 0])
_PAIR_C = np.array([2, 0, 1])


@dataclass(frozen=True, eq=False)
class Operator(Immutable):
    """A discrete Laplace-Beltrami operator L = −M⁻¹S.

    Attributes
    ----------
    stiffness : scipy.sparse.csr_matrix, shape (n, n)
        S: symmetric positive semi-definite, S·1 = 0. Read-only (``data``, ``indices``,
        ``indptr``), canonical CSR; a copy of the matrix given.
    mass : scipy.sparse.csr_matrix, shape (n, n)
        M: symmetric positive (semi-)definite; diagonal for lumped types. Read-only,
        canonical CSR, like ``stiffness``.
    params : dict
        JSON-serializable description: ``kind`` ("alb" | "lb" | "kim"),
        ``alpha``, ``psi``, ``pairing``, ``angle`` (radians), ``mass``,
        ``curvature_method``, ``curvature_scale``, ``normalize_area``, ...
    curvature : Curvature or None
        The per-vertex curvature the tensor was built from (None for "lb").
    """

    stiffness: sp.csr_matrix
    mass: sp.csr_matrix
    params: dict[str, Any] = field(default_factory=dict)
    curvature: Curvature | None = None

    def __post_init__(self) -> None:
        # read-only canonical CSR copies (sorted indices, no duplicates), so that nothing
        # alters an operator after it is built and the caller's matrices stay as they were
        for name in ("stiffness", "mass"):
            matrix = sp.csr_matrix(getattr(self, name), dtype=np.float64, copy=True)
            matrix.sum_duplicates()
            object.__setattr__(self, name, read_only(matrix))
        object.__setattr__(self, "params", dict(self.params))

    @property
    def n(self) -> int:
        """Number of vertices (rows of S and M)."""
        return self.stiffness.shape[0]

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write S, M, params and curvature to one ``.npz`` file.

        Read it back with :func:`load_operator`. Keys: ``stiffness_data``,
        ``stiffness_indices``, ``stiffness_indptr``, ``stiffness_shape`` (same
        for ``mass_``), ``params`` (JSON text) and, if present, ``kmin``,
        ``kmax`` (n,), ``dmin``, ``dmax``, ``normals`` (n, 3).
        """
        arrays: dict[str, np.ndarray] = {"params": np.array(json.dumps(self.params))}
        for name, matrix in (("stiffness", self.stiffness), ("mass", self.mass)):
            csr = sp.csr_matrix(matrix)
            arrays[f"{name}_data"] = csr.data
            arrays[f"{name}_indices"] = csr.indices
            arrays[f"{name}_indptr"] = csr.indptr
            arrays[f"{name}_shape"] = np.array(csr.shape)
        if self.curvature is not None:
            arrays.update(self.curvature.to_arrays())
        with atomic_open(path, "wb") as handle:
            np.savez_compressed(handle, allow_pickle=False, **arrays)


def load_operator(path: str | os.PathLike[str]) -> Operator:
    """Read an :class:`Operator` written by :meth:`Operator.save` (or ``albo operator``).

    Parameters
    ----------
    path : str or path-like
        ``.npz`` file.

    Returns
    -------
    Operator
    """
    with np.load(path, allow_pickle=False) as data:
        matrices = {
            name: sp.csr_matrix(
                (data[f"{name}_data"], data[f"{name}_indices"], data[f"{name}_indptr"]),
                shape=tuple(int(s) for s in data[f"{name}_shape"]),
            )
            for name in ("stiffness", "mass")
        }
        curvature = Curvature.from_arrays(data) if "kmin" in data else None
        params = json.loads(str(data["params"]))
    return Operator(matrices["stiffness"], matrices["mass"], params, curvature)


class _FaceGeometry:
    """Edge vectors, areas and Voronoi corner areas of the non-degenerate faces."""

    def __init__(self, mesh: Mesh) -> None:
        keep = mesh.face_areas > 0
        every = bool(keep.all())
        self.keep = slice(None) if every else keep
        self.faces = mesh.faces if every else mesh.faces[keep]
        self.areas = mesh.face_areas if every else mesh.face_areas[keep]
        self.normals = mesh.face_normals if every else mesh.face_normals[keep]
        squared = mesh.face_edge_squared_lengths
        self.edges = mesh.face_edges if every else mesh.face_edges[keep]  # e_a opposite corner a
        self.squared_lengths = squared if every else squared[keep]
        # e_a · e_b for the three pairs; the cotangent of the angle at c is −e_a·e_b / 2A
        self.pair_dots = np.empty(self.squared_lengths.shape)
        for pair, (a, b) in enumerate(zip(_PAIR_A, _PAIR_B, strict=True)):
            np.einsum("ij,ij->i", self.edges[:, a], self.edges[:, b], out=self.pair_dots[:, pair])

    @classmethod
    def of(cls, mesh: Mesh) -> _FaceGeometry:
        """The geometry of ``mesh``, cached on it."""
        return cached(mesh, cls)

    @derived
    def basis_coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates (x_a, y_a) of the edges e_a in :func:`albo.tensor.face_basis`, (k, 3) each.

        b1 = e_2/|e_2| and b2 = n × b1, so x_a = e_a·e_2/|e_2| comes from the pair dot
        products and y_a = n·(e_2 × e_a)/|e_2| from e_2 × e_0 = −e_2 × e_1 = 2A n.
        """
        length = np.sqrt(self.squared_lengths[:, 2])
        dots = self.pair_dots  # e0·e1, e1·e2, e2·e0
        x = np.empty_like(dots)
        np.divide(dots[:, 2], length, out=x[:, 0])
        np.divide(dots[:, 1], length, out=x[:, 1])
        np.divide(self.squared_lengths[:, 2], length, out=x[:, 2])
        y = np.zeros_like(dots)
        np.divide(2.0 * self.areas, length, out=y[:, 0])
        np.negative(y[:, 0], out=y[:, 1])
        return x, y

    @derived
    def identity_stiffness(self) -> np.ndarray:
        """Local stiffness K_f[a, b] = r_a · r_b / 4A_f of D_f = I − n nᵀ, pairs (k, 3).

        r_a · r_b = e_a · e_b, so these are the cotangent weights −cot θ_c / 2.
        """
        return self.pair_dots / (4.0 * self.areas[:, None])

    @derived
    def deviator_stiffness(self) -> tuple[np.ndarray, np.ndarray]:
        """Local stiffness of the two unit deviators b1b1ᵀ − b2b2ᵀ and b1b2ᵀ + b2b1ᵀ, (k, 3) each.

        In the face basis e_a = (x_a, y_a) and r_a = (−y_a, x_a), so the pair entries
        are (y_a y_b − x_a x_b) / 4A and −(y_a x_b + x_a y_b) / 4A.
        """
        x, y = self.basis_coordinates  # columns in corner order: pair a starts at corner a
        xb, yb = x[:, _PAIR_B], y[:, _PAIR_B]
        quarter_area = 4.0 * self.areas[:, None]
        cos_part = y * yb
        cos_part -= x * xb
        cos_part /= quarter_area
        sin_part = y * xb
        sin_part += x * yb
        sin_part /= -quarter_area
        return cos_part, sin_part

    @derived
    def voronoi_corner_areas(self) -> np.ndarray:
        """Meyer et al. (2003) mixed Voronoi area of each face corner, shape (k, 3)."""
        areas = self.areas[:, None]
        # cot at the corner c of each pair (a, b) is −e_a·e_b / 2A; reorder to corner index
        cot = np.empty_like(self.pair_dots)
        np.divide(self.pair_dots, -2.0 * areas, out=cot)
        cot = cot[:, [1, 2, 0]]  # pair p = (p, p+1) has corner c = p+2: cot[:, c]
        # corner a touches edges e_{a+1} (opposite corner a+1) and e_{a+2}:
        # weighted[:, b] = |e_b|² cot_b, summed over b = a+1, a+2
        weighted = self.squared_lengths * cot
        voronoi = np.empty_like(weighted)
        for corner, (b, c) in enumerate(zip(_PAIR_B, _PAIR_C, strict=True)):  # b, c = a+1, a+2
            np.add(weighted[:, b], weighted[:, c], out=voronoi[:, corner])
        voronoi /= 8.0
        obtuse = cot < 0
        any_obtuse = obtuse.any(axis=1)
        voronoi[any_obtuse] = np.where(obtuse[any_obtuse], 0.5, 0.25) * areas[any_obtuse]
        return voronoi


class _SymmetricPattern:
    """Sparsity pattern of a symmetric (n, n) CSR matrix with an entry per edge and vertex.

    Row v holds its lower neighbours, then v itself, then its upper neighbours, each
    in increasing column order (canonical CSR). ``upper_slot`` and ``lower_slot``
    (e,) are the positions in the data array of (low, high) and (high, low) of every
    edge of :attr:`albo.Mesh.edge_topology`, ``diagonal_slot`` (n,) those of (v, v).
    """

    def __init__(self, mesh: Mesh) -> None:
        topology = mesh.edge_topology
        low, high = topology.low, topology.high
        n, count = mesh.n_vertices, len(low)
        upper_count = np.bincount(low, minlength=n)
        lower_count = np.bincount(high, minlength=n)
        self.indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(upper_count + lower_count + 1, out=self.indptr[1:])
        self.diagonal_slot = self.indptr[:-1] + lower_count
        # edges are sorted by (low, high): the upper entries of a row are consecutive
        upper_start = np.cumsum(upper_count) - upper_count
        edge_index = np.arange(count)
        self.upper_slot = self.diagonal_slot[low] + 1 + edge_index - upper_start[low]
        # the lower entries in (high, low) order: a stable sort of the edges by high
        _, by_high = sort_with_order(high.copy(), n)
        lower_start = np.cumsum(lower_count) - lower_count
        rows = high[by_high]
        self.lower_slot = np.empty(count, dtype=np.int64)
        self.lower_slot[by_high] = self.indptr[rows] + edge_index - lower_start[rows]
        # SciPy stores indices as int32 when they fit: so does the pattern, sparing the
        # conversion of every matrix built from it
        index_type = np.int32 if max(self.indptr[-1], n) < 2**31 else np.int64
        self.indices = np.empty(self.indptr[-1], dtype=index_type)
        self.indices[self.upper_slot] = high
        self.indices[self.lower_slot] = low
        self.indices[self.diagonal_slot] = np.arange(n)
        self.indptr = self.indptr.astype(index_type)

    @classmethod
    def of(cls, mesh: Mesh) -> _SymmetricPattern:
        """The pattern of ``mesh``, cached on it."""
        return cached(mesh, cls)


def _pair_matrix(
    mesh: Mesh,
    geometry: _FaceGeometry,
    off_diagonal: np.ndarray,
    diagonal: np.ndarray | None = None,
) -> sp.csr_matrix:
    """Symmetric (n, n) CSR matrix from per-face values (k, 3) at corner pairs (0,1), (1,2), (2,0).

    The pairs of face f are its half-edges 3f, 3f+1, 3f+2, so the values are summed
    per edge with one bincount and written at (low, high) and (high, low) directly in
    CSR form (:class:`_SymmetricPattern`), so the result is symmetric bit for bit.
    ``diagonal`` (n,) defaults to minus the off-diagonal row sums (stiffness
    matrices: S·1 = 0). Zero entries are not stored.
    """
    n = mesh.n_vertices
    topology = mesh.edge_topology
    halfedge_edge = topology.halfedge_edge.reshape(-1, 3)[geometry.keep].ravel()
    edge_values = np.bincount(
        halfedge_edge, weights=off_diagonal.ravel(), minlength=len(topology.low)
    )
    if diagonal is None:
        diagonal = np.bincount(topology.low, weights=edge_values, minlength=n)
        diagonal += np.bincount(topology.high, weights=edge_values, minlength=n)
        np.negative(diagonal, out=diagonal)
    pattern = _SymmetricPattern.of(mesh)
    data = np.empty(len(pattern.indices))
    data[pattern.upper_slot] = edge_values
    data[pattern.lower_slot] = edge_values
    data[pattern.diagonal_slot] = diagonal
    matrix = sp.csr_matrix((data, pattern.indices.copy(), pattern.indptr.copy()), shape=(n, n))
    matrix.has_sorted_indices = True
    matrix.eliminate_zeros()
    return matrix


def _fem_off_diagonal(
    geometry: _FaceGeometry, tensors: FaceTensors | np.ndarray | None
) -> np.ndarray:
    """K_f[a, b] = r_aᵀ D_f r_b / (4 A_f) for the three corner pairs, shape (k, 3).

    ``tensors`` are given for the kept faces only: None (face-plane identity),
    compact :class:`~albo.tensor.FaceTensors`, or (k, 3, 3) matrices.
    """
    if tensors is None:
        return geometry.identity_stiffness
    if isinstance(tensors, FaceTensors):
        # D_f = mean·(I − nnᵀ) + half_gap·(cos2·(b1b1ᵀ − b2b2ᵀ) + sin2·(b1b2ᵀ + b2b1ᵀ)),
        # and K_f is linear in D_f
        cos_part, sin_part = geometry.deviator_stiffness
        products = tensors.mean[:, None] * geometry.identity_stiffness
        products += (tensors.half_gap * tensors.cos2)[:, None] * cos_part
        products += (tensors.half_gap * tensors.sin2)[:, None] * sin_part
        return products
    rotated = np.cross(geometry.normals[:, None, :], geometry.edges)  # r_a, (k, 3, 3)
    applied = np.einsum("fij,faj->fai", tensors, rotated)  # D r_a
    quarter_area = 4.0 * geometry.areas[:, None]
    return np.einsum("fpk,fpk->fp", rotated[:, _PAIR_A], applied[:, _PAIR_B]) / quarter_area


@overload
def _kept(geometry: _FaceGeometry, tensors: FaceTensors, m: int) -> FaceTensors: ...
@overload
def _kept(geometry: _FaceGeometry, tensors: np.ndarray | None, m: int) -> np.ndarray | None: ...
def _kept(
    geometry: _FaceGeometry, tensors: FaceTensors | np.ndarray | None, m: int
) -> FaceTensors | np.ndarray | None:
    """Restrict per-face tensors (m faces) to the non-degenerate ones."""
    if tensors is None:
        return None
    if isinstance(tensors, FaceTensors):
        return FaceTensors(*(part[geometry.keep] for part in tensors))
    tensors = np.asarray(tensors, dtype=np.float64)
    if tensors.shape != (m, 3, 3):
        raise ValueError(f"tensors must have shape ({m}, 3, 3), got {tensors.shape}")
    return tensors[geometry.keep]


def stiffness_matrix(
    mesh: MeshLike, tensors: FaceTensors | np.ndarray | None = None
) -> sp.csr_matrix:
    """FEM stiffness S_ab = Σ_f ∫_f ∇Φ_aᵀ D_f ∇Φ_b for per-face tensors D_f.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Mesh with n vertices and m faces.
    tensors : FaceTensors or ndarray of shape (m, 3, 3), optional
        Symmetric PSD tensors acting on the face planes; None = identity
        (the cotangent stiffness, equal to ``-igl.cotmatrix``).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        Symmetric, S·1 = 0, PSD when every D_f is. Zero-area faces are skipped.
    """
    mesh = as_mesh(mesh)
    return _stiffness(mesh, _FaceGeometry.of(mesh), tensors)


def _stiffness(
    mesh: Mesh,
    geometry: _FaceGeometry,
    tensors: FaceTensors | np.ndarray | None,
    weights: np.ndarray | None = None,
) -> sp.csr_matrix:
    off = _fem_off_diagonal(geometry, _kept(geometry, tensors, mesh.n_faces))
    return _pair_matrix(mesh, geometry, _weighted(geometry, off, weights))


def _weighted(
    geometry: _FaceGeometry, values: np.ndarray, weights: np.ndarray | None
) -> np.ndarray:
    """Per-face values (k, ...) of the kept faces times their face weights (all faces, (m,))."""
    if weights is None:
        return values
    kept = weights[geometry.keep]
    return values * kept.reshape(-1, *([1] * (values.ndim - 1)))


def mass_matrix(mesh: MeshLike, kind: str = "voronoi") -> sp.csr_matrix:
    """Mass matrix of linear hat functions.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Mesh with n vertices.
    kind : {"voronoi", "barycentric", "fem"}, default "voronoi"
        ``voronoi``: lumped mixed Voronoi areas (Meyer et al. 2003; equals
        libigl's MASSMATRIX_TYPE_VORONOI). ``barycentric``: lumped A/3.
        ``fem``: consistent, A/12·(1 + δ_ab).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (n, n)
        In squared length units; diagonal for the lumped types. Zero-area faces
        contribute nothing.
    """
    mesh = as_mesh(mesh)
    _check_mass(kind)
    return _mass(mesh, _FaceGeometry.of(mesh), kind)


def _check_mass(kind: str) -> None:
    if kind not in MASS_TYPES:
        raise ValueError(f"unknown mass type {kind!r}; choose one of {MASS_TYPES}")


def _mass(
    mesh: Mesh, geometry: _FaceGeometry, kind: str, weights: np.ndarray | None = None
) -> sp.csr_matrix:
    """Mass matrix of the given type; ``weights`` (m,) scale each face's contribution."""
    n = mesh.n_vertices
    areas = _weighted(geometry, geometry.areas, weights)
    if kind == "fem":
        diagonal = np.bincount(
            geometry.faces.ravel(), weights=np.repeat(areas / 6.0, 3), minlength=n
        )
        off = np.repeat(areas[:, None] / 12.0, 3, axis=1)
        return _pair_matrix(mesh, geometry, off, diagonal)
    if kind == "barycentric" and weights is None:  # A/3 per corner: the mesh's vertex areas
        lumped = mesh.vertex_areas
    else:
        corners = (
            np.repeat(areas[:, None] / 3.0, 3, axis=1)
            if kind == "barycentric"
            else _weighted(geometry, geometry.voronoi_corner_areas, weights)
        )
        lumped = np.bincount(geometry.faces.ravel(), weights=corners.ravel(), minlength=n)
    return sp.diags(lumped, format="csr", dtype=np.float64)  # bincount of nothing is int64


class _Surface(NamedTuple):
    """What an operator is built on: a mesh, or a cloud's local triangulation (weighted)."""

    mesh: Mesh
    factor: float  # lengths were multiplied by it (normalize_area)
    weights: np.ndarray | None  # face weights of a cloud's local triangulation, (m,)
    cloud: PointCloud | None


def _prepare(shape: MeshLike | PointCloud, normalize_area: bool) -> _Surface:
    """The surface to build on: a point cloud is checked and triangulated locally."""
    cloud, weights = None, None
    if isinstance(shape, PointCloud):
        cloud = shape
        check_points(cloud, cloud.name, warn=False)
        triangulation = local_triangulation(cloud)
        mesh, weights = triangulation.mesh, triangulation.weights
    else:
        mesh = as_mesh(shape)
    if not normalize_area:
        return _Surface(mesh, 1.0, weights, cloud)
    _require_surface(mesh)
    area = mesh.area if weights is None else float(weights @ mesh.face_areas)
    factor = 1.0 / np.sqrt(area)
    return _Surface(mesh.with_vertices(mesh.vertices * factor), float(factor), weights, cloud)


def _require_surface(mesh: Mesh) -> None:
    if mesh.n_faces == 0 or mesh.area <= 0:
        raise ValueError("the mesh has no face of positive area; an operator needs surface")


def _prefetch(mesh: Mesh, *, kind: str, mass: str, estimate: tuple[str, int, int] | None) -> None:
    """Fill the caches a build reads, two independent steps at a time on two cores.

    The one place where the build is scheduled (see :mod:`albo.threads`); every step
    only fills a cache of the mesh, so the build after it reads the same values, bit
    for bit, as it would compute them alone. First the matrix pattern (integer work on
    the edges) beside the face geometry, the lumped-mass areas and the vertex normals
    and areas the curvature needs; then, for "alb" and "kim", the curvature
    (``estimate`` = method, rings, smoothing; None when it is given) beside its
    curvature-free companions: the vertex frames, the face bases and the local
    stiffness parts of the deviators ("alb") or the face-basis edge coordinates ("kim").
    """

    def geometry() -> None:
        if estimate is not None:
            _ = mesh.vertex_normals, mesh.vertex_areas
        face_geometry = _FaceGeometry.of(mesh)
        if mass == "voronoi":
            _ = face_geometry.voronoi_corner_areas
        elif mass == "barycentric":
            _ = mesh.vertex_areas

    run_both(lambda: _SymmetricPattern.of(mesh), geometry)
    if kind == "lb" or not mesh.area > 0:  # no surface: the build refuses the mesh next
        return

    def curvature_free_parts() -> None:
        if estimate is not None:
            vertex_frames(mesh)
        face_basis(mesh)
        face_geometry = _FaceGeometry.of(mesh)
        _ = face_geometry.deviator_stiffness if kind == "alb" else face_geometry.basis_coordinates

    def estimated_curvature() -> None:
        if estimate is not None:
            method, rings, smoothing = estimate
            principal_curvature(mesh, method=method, rings=rings, smoothing=smoothing)

    run_both(curvature_free_parts, estimated_curvature)


def _curvature_for(
    surface: _Surface, curvature: Curvature | None, settings: CurvatureSettings
) -> Curvature:
    mesh, factor = surface.mesh, surface.factor
    if curvature is None and surface.cloud is not None:  # estimated before any rescaling
        curvature = shape_curvature(surface.cloud, method=settings.method)
    elif curvature is None:
        return principal_curvature(
            mesh, method=settings.method, rings=settings.rings, smoothing=settings.smoothing
        )
    if curvature.n != mesh.n_vertices:
        raise ValueError(f"curvature has {curvature.n} vertices but the mesh has {mesh.n_vertices}")
    # lengths scaled by `factor` → curvature (1/length) scaled by 1/factor
    return curvature if factor == 1.0 else curvature.scaled(1.0 / factor)


def _psi_name(psi: PsiLike) -> str:
    return psi if isinstance(psi, str) else f"callable:{getattr(psi, '__name__', 'psi')}"


def _mesh_params(surface: _Surface) -> dict[str, Any]:
    mesh = surface.mesh
    params: dict[str, Any] = {
        "n_vertices": mesh.n_vertices,
        "n_faces": mesh.n_faces,
        "skipped_faces": int(np.count_nonzero(mesh.face_areas <= 0)),
    }
    if surface.cloud is not None:
        params.update(
            input="points", neighbors=surface.cloud.neighbors, smooth=surface.cloud.smooth
        )
        if surface.weights is not None:  # built on the local triangulation
            params["slivers"] = local_triangulation(surface.cloud).slivers
    return params


def laplacian(
    mesh: MeshLike | PointCloud,
    mass: str = "voronoi",
    *,
    normalize_area: bool = False,
    tufted: bool | None = None,
    mollify_factor: float = 1e-5,
) -> Operator:
    """The isotropic Laplace-Beltrami operator (α = 0).

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple, trimesh.Trimesh or PointCloud
        Mesh with n vertices (any triangle soup: non-manifold edges and vertices are
        fine), or a cloud of n points.
    mass : {"voronoi", "barycentric", "fem"}, default "voronoi"
        Ignored by the tufted operator, whose mass is robust-laplacian's (lumped areas
        of the intrinsic triangulation); "fem" is refused there.
    normalize_area : bool, default False
        Scale the shape to unit total area first.
    tufted : bool, optional
        True: the intrinsic Delaunay Laplacian of the tufted cover (Sharp & Crane 2020),
        built by robust-laplacian (``mesh_laplacian`` / ``point_cloud_laplacian`` with
        the cloud's ``neighbors``). False: the extrinsic cotangent operator of the mesh
        or of the cloud's local triangulation (equal to ``anisotropic_laplacian`` at
        α = 0). Default: True for a point cloud, False for a mesh. See docs/operator.md.
    mollify_factor : float, default 1e-5
        robust-laplacian's intrinsic mollification (tufted operator only).

    Returns
    -------
    Operator
        ``stiffness`` (n, n) symmetric PSD with S·1 = 0 (= −cotmatrix for a mesh by
        default), ``mass`` (n, n), ``params["kind"] == "lb"``.
    """
    _check_mass(mass)
    cloud = mesh if isinstance(mesh, PointCloud) else None
    if tufted is None:
        tufted = cloud is not None
    if tufted:
        return _tufted_laplacian(mesh, cloud, mass, normalize_area, mollify_factor)
    surface = _prepare(mesh, normalize_area)
    mesh = surface.mesh
    _prefetch(mesh, kind="lb", mass=mass, estimate=None)
    _require_surface(mesh)
    geometry = _FaceGeometry.of(mesh)
    params = {
        "kind": "lb",
        "alpha": 0.0,
        "mass": mass,
        "normalize_area": bool(normalize_area),
        **_mesh_params(surface),
    }
    stiffness = _stiffness(mesh, geometry, None, surface.weights)
    return Operator(stiffness, _mass(mesh, geometry, mass, surface.weights), params)


def _tufted_laplacian(
    shape: MeshLike | PointCloud,
    cloud: PointCloud | None,
    mass: str,
    normalize_area: bool,
    mollify_factor: float,
) -> Operator:
    """robust-laplacian's operator: its L is albo's S, its lumped M is the mass."""
    import robust_laplacian

    if mass == "fem":
        raise ValueError(
            "the tufted Laplacian has robust-laplacian's lumped mass only; use mass="
            "'voronoi' or 'barycentric' (both mean that mass), or tufted=False"
        )
    mollify = float(mollify_factor)
    if not np.isfinite(mollify) or mollify < 0:
        raise ValueError(f"mollify_factor must be a finite number ≥ 0, got {mollify_factor!r}")
    if cloud is not None:
        check_points(cloud, cloud.name, warn=False)
        stiffness, lumped = robust_laplacian.point_cloud_laplacian(
            np.ascontiguousarray(cloud.points), mollify, cloud.neighbors
        )
        surface = _Surface(Mesh(cloud.points, np.zeros((0, 3), np.int64)), 1.0, None, cloud)
    else:
        mesh = as_mesh(shape)
        _require_surface(mesh)
        stiffness, lumped = robust_laplacian.mesh_laplacian(
            np.ascontiguousarray(mesh.vertices), np.ascontiguousarray(mesh.faces), mollify
        )
        surface = _Surface(mesh, 1.0, None, None)
    if normalize_area:  # the intrinsic cotangent weights do not change with scale
        lumped = lumped / lumped.sum()
    params = {
        "kind": "lb",
        "alpha": 0.0,
        "mass": "tufted",
        "tufted": True,
        "mollify_factor": mollify,
        "normalize_area": bool(normalize_area),
        **_mesh_params(surface),
    }
    return Operator(stiffness, lumped, params)


def _kim_off_diagonal(geometry: _FaceGeometry, tensors: FaceTensors) -> np.ndarray:
    """Cotangent off-diagonal entries reweighted by ‖D_f ê_ab‖ (PSD-capped), shape (k, 3)."""
    # the edge between the corners a, b of a pair is e_c; work in the face basis
    x, y = (coordinates[:, _PAIR_C] for coordinates in geometry.basis_coordinates)
    mean, gap = tensors.mean[:, None], tensors.half_gap[:, None]
    cos2, sin2 = tensors.cos2[:, None], tensors.sin2[:, None]
    applied_x = mean * x + gap * (cos2 * x + sin2 * y)
    applied_y = mean * y + gap * (sin2 * x - cos2 * y)
    factors = np.hypot(applied_x, applied_y) / np.sqrt(geometry.squared_lengths[:, _PAIR_C])
    cot_off = _fem_off_diagonal(geometry, None)  # K_ab = −cot θ_c / 2
    # a negative edge weight (K_ab > 0, obtuse angle at c) may not be damped less
    # than the two other edges of its face: this keeps the face block PSD
    others_min = np.minimum(factors[:, [1, 2, 0]], factors[:, [2, 0, 1]])
    factors = np.where(cot_off > 0, np.minimum(factors, others_min), factors)
    return cot_off * factors


def _curvature_operator(
    kind: str,
    mesh: MeshLike,
    *,
    anisotropy: Anisotropy,
    settings: CurvatureSettings,
    curvature: Curvature | None,
    mass: str,
    normalize_area: bool,
) -> Operator:
    """Shared body of :func:`anisotropic_laplacian` ("alb") and :func:`kim_laplacian` ("kim")."""
    _check_mass(mass)
    surface = _prepare(mesh, normalize_area)
    mesh = surface.mesh
    estimate = (
        None
        if curvature is not None or surface.cloud is not None
        else (settings.method, int(settings.rings), int(settings.smoothing))
    )
    _prefetch(mesh, kind=kind, mass=mass, estimate=estimate)
    _require_surface(mesh)
    geometry = _FaceGeometry.of(mesh)
    mass_matrix = _mass(mesh, geometry, mass, surface.weights)
    curvature = _curvature_for(surface, curvature, settings)
    tensors = face_tensors(mesh, curvature, anisotropy=anisotropy)
    if kind == "alb":
        stiffness = _stiffness(mesh, geometry, tensors, surface.weights)
    else:
        off = _kim_off_diagonal(geometry, _kept(geometry, tensors, mesh.n_faces))
        stiffness = _pair_matrix(mesh, geometry, _weighted(geometry, off, surface.weights))
    resolved_scale = resolve_curvature_scale(curvature, anisotropy.curvature_scale)
    params = {
        "kind": kind,
        "alpha": float(anisotropy.alpha),
        "psi": _psi_name(anisotropy.psi),
        "pairing": anisotropy.pairing,
        "angle": float(anisotropy.angle),
        "mass": mass,
        "curvature_method": curvature.method,
        "curvature_scale": (
            resolved_scale if isinstance(resolved_scale, str) else float(resolved_scale)
        ),
        "rings": int(settings.rings),
        "smoothing": int(settings.smoothing),
        "normalize_area": bool(normalize_area),
        "normalize_tensor": bool(anisotropy.normalize_tensor),
        **_mesh_params(surface),
    }
    return Operator(stiffness, mass_matrix, params, curvature)


def anisotropic_laplacian(
    mesh: MeshLike,
    alpha: float = 10.0,
    *,
    psi: PsiLike = "rational",
    pairing: str = "own",
    angle: float = 0.0,
    curvature: Curvature | None = None,
    curvature_method: str = "normal_cycle",
    mass: str = "voronoi",
    normalize_area: bool = False,
    normalize_tensor: bool = False,
    curvature_scale: str | float = "auto",
    rings: int = 1,
    smoothing: int = 3,
    anisotropy: Anisotropy | None = None,
    curvature_settings: CurvatureSettings | None = None,
) -> Operator:
    """The anisotropic Laplace-Beltrami operator Δ_D f = div(D_α ∇f) of Andreux et al. (2014).

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple, trimesh.Trimesh or PointCloud
        Mesh with n vertices and m faces (any triangle soup), or a cloud of n points: the
        operator is then built on its weighted local triangulations with its jet curvature
        (:mod:`albo.local_triangulation`, docs/operator.md, "Point clouds").
    alpha : float >= 0, default 10.0
        Anisotropy strength (0 = cotangent Laplacian).
    psi : {"rational", "exp"} or callable, default "rational"
        Damping ψ_α(κ) = 1/(1+α|κ|), exp(−α|κ|) or ``psi(kappa, alpha)``.
    pairing : {"own", "cross"}, default "own"
        See :func:`albo.tensor.anisotropy_tensor`.
    angle : float, default 0.0
        Rotation of the principal frame about the normal, radians.
    curvature : Curvature, optional
        Precomputed curvature of ``mesh`` (saves the estimation when building
        several operators); computed with ``curvature_method`` otherwise.
    curvature_method : {"normal_cycle", "reference"}, default "normal_cycle"
        Meshes only; a point cloud's curvature is the jet fit ("jet", which the default
        stands for there).
    mass : {"voronoi", "barycentric", "fem"}, default "voronoi"
    normalize_area : bool, default False
        Scale the mesh to unit total area first (a supplied curvature is
        rescaled accordingly).
    normalize_tensor : bool, default False
        Divide each D_f by √det D_f.
    curvature_scale : {"auto", "mean_edge", "sqrt_area", "none"} or float, default "auto"
        Length multiplying κ before ψ; ``"auto"`` is ``"mean_edge"`` for normal-cycle
        and ``"none"`` for reference curvature. See ``docs/operator.md``.
    rings, smoothing : int
        Passed to :func:`albo.principal_curvature` when ``curvature`` is None.
    anisotropy : Anisotropy, optional
        ``alpha``, ``psi``, ``pairing``, ``angle``, ``normalize_tensor`` and
        ``curvature_scale`` as one value (:class:`albo.tensor.Anisotropy`).
    curvature_settings : CurvatureSettings, optional
        ``curvature_method``, ``rings`` and ``smoothing`` as one value
        (:class:`albo.curvature.CurvatureSettings`). Either form of an option, never
        both: a flat keyword away from its default beside its object raises ``TypeError``.

    Returns
    -------
    Operator
        ``stiffness`` (n, n) symmetric PSD with S·1 = 0, ``mass`` (n, n),
        ``params["kind"] == "alb"``, and the curvature used.
    """
    return _curvature_operator(
        "alb",
        mesh,
        anisotropy=Anisotropy.resolve(
            anisotropy,
            "anisotropic_laplacian",
            alpha=alpha,
            psi=psi,
            pairing=pairing,
            angle=angle,
            normalize_tensor=normalize_tensor,
            curvature_scale=curvature_scale,
        ),
        settings=CurvatureSettings.resolve(
            curvature_settings,
            "anisotropic_laplacian",
            curvature_method=curvature_method,
            rings=rings,
            smoothing=smoothing,
        ),
        curvature=curvature,
        mass=mass,
        normalize_area=normalize_area,
    )


def kim_laplacian(
    mesh: MeshLike,
    alpha: float = 10.0,
    *,
    psi: PsiLike = "rational",
    pairing: str = "own",
    angle: float = 0.0,
    curvature: Curvature | None = None,
    curvature_method: str = "normal_cycle",
    mass: str = "voronoi",
    normalize_area: bool = False,
    normalize_tensor: bool = False,
    curvature_scale: str | float = "auto",
    rings: int = 1,
    smoothing: int = 3,
    anisotropy: Anisotropy | None = None,
    curvature_settings: CurvatureSettings | None = None,
) -> Operator:
    """Edge-reweighted curvature-aware Laplacian (discretization of Kim et al., ICCV 2013).

    Each face's cotangent weight of edge (a, b), w = cot θ_c / 2, is multiplied
    by s_ab = ‖D_f ê_ab‖ (D_f the ALB tensor, ê_ab the unit edge direction);
    the diagonal is minus the row sum. On an obtuse face the weight of the
    edge opposite the obtuse angle is negative; its factor is capped at the
    smaller factor of the two other edges, which keeps every face's 3×3 block,
    and so S, positive semi-definite (see ``docs/operator.md``).

    Parameters
    ----------
    mesh, alpha, psi, pairing, angle, curvature, curvature_method, mass,
    normalize_area, normalize_tensor, curvature_scale, rings, smoothing, anisotropy,
    curvature_settings
        As in :func:`anisotropic_laplacian`.

    Returns
    -------
    Operator
        ``params["kind"] == "kim"``; α = 0 gives the cotangent Laplacian.
    """
    return _curvature_operator(
        "kim",
        mesh,
        anisotropy=Anisotropy.resolve(
            anisotropy,
            "kim_laplacian",
            alpha=alpha,
            psi=psi,
            pairing=pairing,
            angle=angle,
            normalize_tensor=normalize_tensor,
            curvature_scale=curvature_scale,
        ),
        settings=CurvatureSettings.resolve(
            curvature_settings,
            "kim_laplacian",
            curvature_method=curvature_method,
            rings=rings,
            smoothing=smoothing,
        ),
        curvature=curvature,
        mass=mass,
        normalize_area=normalize_area,
    )


OPERATOR_KINDS: Mapping[str, Callable[..., Operator]] = MappingProxyType(
    {"alb": anisotropic_laplacian, "lb": laplacian, "kim": kim_laplacian}
)
"""The operator kinds (``Operator.params["kind"]``) and the function that builds each."""


def build(kind: str, mesh: MeshLike, /, **options: Any) -> Operator:
    """Build the operator of the given kind: the one registry every caller goes through.

    Parameters
    ----------
    kind : {"alb", "lb", "kim"}
        :func:`anisotropic_laplacian`, :func:`laplacian` or :func:`kim_laplacian`.
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Mesh with n vertices.
    **options
        Keyword options of that function (``alpha``, ``mass``, ...); omitted ones take
        the function's defaults.

    Returns
    -------
    Operator

    Raises
    ------
    ValueError
        For an unknown kind, or an option the kind does not take.
    """
    if kind not in OPERATOR_KINDS:
        raise ValueError(f"unknown operator kind {kind!r}; choose one of {tuple(OPERATOR_KINDS)}")
    builder = OPERATOR_KINDS[kind]
    accepted = list(inspect.signature(builder).parameters)[1:]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValueError(
            f"operator kind {kind!r} takes no option {', '.join(map(repr, unknown))}; "
            f"its options are {', '.join(accepted)}"
        )
    return builder(mesh, **options)


class HasMatrices(Protocol):
    """An object with a stiffness and a mass matrix (and optionally ``params``, ``curvature``)."""

    @property
    def stiffness(self) -> sp.spmatrix | sp.sparray:
        """The stiffness matrix S (n, n)."""
        ...

    @property
    def mass(self) -> sp.spmatrix | sp.sparray:
        """The mass matrix M (n, n)."""
        ...


OperatorLike: TypeAlias = (
    "Operator | tuple[sp.spmatrix | sp.sparray, sp.spmatrix | sp.sparray] | HasMatrices"
)
"""Anything :func:`as_operator` accepts: an Operator, a ``(stiffness, mass)`` pair or an
object with ``stiffness`` and ``mass`` matrices."""


def as_operator(obj: OperatorLike) -> Operator:
    """The one conversion of operator-like input, used by :func:`albo.eigen` and diffusion.

    Parameters
    ----------
    obj : Operator, tuple of (sparse (n, n), sparse (n, n)), or an object with ``stiffness``
        and ``mass`` (and optionally ``params`` and ``curvature``) attributes
        The operator; a pair is read as (S, M) with empty params.

    Returns
    -------
    Operator
        ``obj`` itself when it is one. Shapes and values are checked by the consumers
        (:func:`albo.eigen` refuses NaN and a non-positive mass diagonal).

    Raises
    ------
    TypeError
        For anything else.
    """
    if isinstance(obj, Operator):
        return obj
    if isinstance(obj, tuple) and len(obj) == 2:
        return Operator(obj[0], obj[1])
    if hasattr(obj, "stiffness") and hasattr(obj, "mass"):
        params = dict(getattr(obj, "params", None) or {})
        return Operator(obj.stiffness, obj.mass, params, getattr(obj, "curvature", None))
    raise TypeError(
        f"cannot use {type(obj).__name__} as an operator; pass an albo Operator or a "
        "(stiffness, mass) pair of sparse matrices"
    )
