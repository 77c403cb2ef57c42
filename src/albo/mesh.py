"""The triangle mesh every albo computation starts from.

A :class:`Mesh` is an immutable pair of arrays, ``vertices`` (n, 3) float64 and
``faces`` (m, 3) int64, with lazily cached geometry (face areas and normals, the
unique edge list, vertex areas, connected components). Vertex order is never
changed: ground-truth correspondences between shapes are vertex indices.

Mesh *checking* (what is wrong with a mesh and how badly) lives in
:mod:`albo.validation`; this module only stores arrays and derives geometry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, TypeAlias, TypeVar, cast

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

if TYPE_CHECKING:
    import trimesh
    from numpy.typing import ArrayLike

__all__ = [
    "as_mesh",
    "cached",
    "cross_rows",
    "derived",
    "EdgeTopology",
    "HasSurfaceMesh",
    "Immutable",
    "Mesh",
    "MeshError",
    "MeshLike",
    "read_only",
    "ReindexedMesh",
    "row_norms",
    "sort_with_order",
]

T = TypeVar("T")
OwnerT = TypeVar("OwnerT")
_CACHE = "_albo_cache"  # the instance attribute holding an object's cache of derived data


def read_only(value: T) -> T:
    """Mark ``value``'s arrays read-only in place and return ``value``.

    ``value`` may be an ndarray, a SciPy sparse matrix (its ``data``, ``indices``,
    ``indptr``), or a tuple, NamedTuple or dataclass holding them (frozen recursively);
    anything else is returned as it is.

    The rule (docs/design.md, Conventions): albo freezes arrays it has just computed and
    owns; it never freezes an array it was given — constructors taking a caller's arrays
    copy them first, so the caller's arrays stay writeable.
    """
    if isinstance(value, np.ndarray):
        value.setflags(write=False)
    elif sp.issparse(value):
        for name in ("data", "indices", "indptr", "row", "col", "offsets"):
            part = getattr(value, name, None)
            if isinstance(part, np.ndarray):
                part.setflags(write=False)
    elif isinstance(value, tuple):
        for item in value:
            read_only(item)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        for item in dataclasses.fields(value):
            read_only(getattr(value, item.name))
    return value


def cached(owner: object, compute: Callable[..., T], *args: Hashable) -> T:
    """``compute(owner, *args)``, computed once per ``owner``, cached on it and read-only.

    The one cache of derived data (docs/design.md, Conventions): a :class:`Mesh` and a
    :class:`~albo.curvature.Curvature` are immutable, so what is derived from them is
    kept on them and dropped with them. The key is the function ``compute`` itself (a
    module-level function or class, never a lambda) with the hashable ``args``, so
    entries need no names. Two threads computing the same entry at once get the same
    (first stored) value.
    """
    store = owner.__dict__.setdefault(_CACHE, {})
    key = (compute, *args) if args else compute
    try:
        return store[key]
    except KeyError:
        pass
    return store.setdefault(key, read_only(compute(owner, *args)))


class Immutable:
    """Base of albo's immutable value objects (Mesh, Curvature, Operator, Spectrum).

    Their arrays stay read-only when they are pickled or copied (for another process,
    say): pickle does not keep the flag, so it is set again on unpickling. The
    :func:`cached` store is not part of the value and is left out; it is rebuilt there
    on first use.
    """

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state.pop(_CACHE, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for value in state.values():
            read_only(value)
        self.__dict__.update(state)


def derived(compute: Callable[[OwnerT], T]) -> property:
    """Decorator: a property computed once through :func:`cached` (read-only result)."""

    def get(self: OwnerT) -> T:
        return cached(self, compute)

    return property(get, doc=compute.__doc__)


class MeshError(ValueError):
    """A mesh that albo cannot use as it is.

    The message names the problem, how many elements it affects, and what to do.
    """


@dataclass(frozen=True)
class EdgeTopology:
    """Unique edges of a mesh, the half-edges on them, and the interior (two-face) edges.

    Attributes
    ----------
    low, high : ndarray of int64, shape (e,)
        Endpoints ``low < high`` of every edge, sorted by (low, high).
    halfedge_edge : ndarray of int64, shape (3m,)
        Edge of each half-edge (row ``3f + c`` runs from corner c to c+1 of face f).
    face_count : ndarray of int64, shape (e,)
        Number of faces on every edge (1 on the boundary, 2 inside, more where
        the mesh is non-manifold).
    tail, head : ndarray of int64, shape (k,)
        Interior edges as traversed by their first face ``face_a``.
    face_a, face_b : ndarray of int64, shape (k,)
        The two faces of each interior edge.
    b_same_direction : ndarray of bool, shape (k,)
        ``face_b`` traverses the edge tail → head too (inconsistent orientation).
    """

    low: np.ndarray
    high: np.ndarray
    halfedge_edge: np.ndarray
    face_count: np.ndarray
    tail: np.ndarray
    head: np.ndarray
    face_a: np.ndarray
    face_b: np.ndarray
    b_same_direction: np.ndarray


def sort_with_order(keys: np.ndarray, bound: int) -> tuple[np.ndarray, np.ndarray]:
    """Stable sort of non-negative integer keys below ``bound``, and the sorting order.

    Parameters
    ----------
    keys : ndarray of int64, shape (k,)
        Overwritten.
    bound : int
        Every key is smaller.

    Returns
    -------
    sorted_keys, order : ndarray of int64, shape (k,)
        ``sorted_keys == keys[order]`` (the input keys), ties in index order.

    Notes
    -----
    When it fits, (key, index) is packed into one int64, the index in the low bits:
    one plain sort of those is several times faster than a stable argsort, and is
    unpacked with a mask and a shift.
    """
    count = len(keys)
    shift = max(count - 1, 0).bit_length()
    if bound << shift <= 2**63:  # the largest packed value is (bound << shift) - 1
        packed = np.left_shift(keys, shift, out=keys)
        packed |= np.arange(count)
        packed.sort()
        order = packed & ((1 << shift) - 1)
        return np.right_shift(packed, shift, out=packed), order
    order = np.argsort(keys, kind="stable")
    return keys[order], order


def row_norms(vectors: np.ndarray) -> np.ndarray:
    """Euclidean norm of every row of a (k, 3) array, shape (k,)."""
    return np.sqrt(np.einsum("ij,ij->i", vectors, vectors))


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (faster than ``np.cross`` for tall arrays)."""
    # built component by component into contiguous rows, returned as a (k, 3) column-major view
    out = np.empty((3, len(a)))
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        np.multiply(a[:, i], b[:, j], out=out[k])
        out[k] -= a[:, j] * b[:, i]
    return out.T


@dataclass(frozen=True, eq=False)
class Mesh(Immutable):
    """An immutable triangle mesh.

    Parameters
    ----------
    vertices : array_like, shape (n, 3)
        Vertex positions, converted to float64.
    faces : array_like, shape (m, 3)
        Triangles as 0-based vertex indices, converted to int64.
    name : str, optional
        A label for reports (usually the file stem).

    Notes
    -----
    Construction checks only the array shapes and that every index is in range,
    so that every cached quantity is well defined. Use
    :func:`albo.validation.validate` for the full list of findings.
    Arrays are stored read-only; derived quantities are computed on first use, cached
    on the mesh (:func:`cached`) and read-only too.

    """

    vertices: np.ndarray
    faces: np.ndarray
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        vertices = np.array(self.vertices, dtype=np.float64, copy=True)
        faces = np.array(self.faces, copy=True)
        if vertices.ndim != 2 or vertices.shape[1] != 3:
            raise MeshError(
                f"vertices must have shape (n, 3), got {vertices.shape}; "
                "pass one row of x, y, z per vertex"
            )
        if faces.size == 0:
            faces = faces.reshape(0, 3)
        if faces.ndim != 2 or faces.shape[1] != 3:
            raise MeshError(
                f"faces must have shape (m, 3), got {faces.shape}; "
                "triangulate polygons first (albo.load_mesh does it on load)"
            )
        if faces.size and not np.issubdtype(faces.dtype, np.integer):
            if not np.all(np.isfinite(faces)) or np.any(faces != np.round(faces)):
                raise MeshError("faces must hold integer vertex indices")
        faces = faces.astype(np.int64)
        n = len(vertices)
        if faces.size:
            lo, hi = int(faces.min()), int(faces.max())
            if lo < 0 or hi >= n:
                bad = int(np.count_nonzero(np.any((faces < 0) | (faces >= n), axis=1)))
                raise MeshError(
                    f"{bad} face(s) use vertex indices outside [0, {n - 1}] "
                    f"(found {lo}..{hi}); the file is corrupt or 1-based"
                )
        object.__setattr__(self, "vertices", read_only(vertices))
        object.__setattr__(self, "faces", read_only(faces))

    # -- sizes ---------------------------------------------------------------
    @property
    def n_vertices(self) -> int:
        """Number of vertices n."""
        return len(self.vertices)

    @property
    def n_faces(self) -> int:
        """Number of faces m."""
        return len(self.faces)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Mesh({label}n_vertices={self.n_vertices}, n_faces={self.n_faces})"

    # -- face geometry -------------------------------------------------------
    @derived
    def face_edges(self) -> np.ndarray:
        """Edge vectors per face, shape (m, 3, 3): row a is x_{a+2} − x_{a+1}, opposite corner a.

        Built from contiguous per-corner gathers (``np.take``, several times faster
        than fancy indexing), without stacking copies; shared by
        :attr:`face_cross`, the face bases and the FEM assembly. Read-only.
        """
        x0, x1, x2 = (np.take(self.vertices, self.faces[:, c], axis=0) for c in range(3))
        vectors = np.empty((self.n_faces, 3, 3))
        np.subtract(x2, x1, out=vectors[:, 0])
        np.subtract(x0, x2, out=vectors[:, 1])
        np.subtract(x1, x0, out=vectors[:, 2])
        return vectors

    @derived
    def face_cross(self) -> np.ndarray:
        """Cross product (v1 − v0) × (v2 − v0) per face, shape (m, 3): 2·area·normal.

        Computed as e_1 × e_2 of :attr:`face_edges` (e_2 = v1 − v0, e_1 = −(v2 − v0)),
        which is the same product bit for bit.
        """
        return cross_rows(self.face_edges[:, 1], self.face_edges[:, 2])

    @derived
    def face_edge_squared_lengths(self) -> np.ndarray:
        """|e_a|² of the :attr:`face_edges`, shape (m, 3). Read-only."""
        return np.einsum("fak,fak->fa", self.face_edges, self.face_edges)

    @derived
    def face_areas(self) -> np.ndarray:
        """Triangle areas, shape (m,), in squared length units."""
        cross = self.face_cross
        squared = cross[:, 0] * cross[:, 0]
        squared += cross[:, 1] * cross[:, 1]
        squared += cross[:, 2] * cross[:, 2]
        return 0.5 * np.sqrt(squared)

    @derived
    def face_normals(self) -> np.ndarray:
        """Unit face normals (right-hand rule on the face order), shape (m, 3).

        Degenerate faces get the zero vector rather than NaN.
        """
        twice = 2.0 * self.face_areas[:, None]
        out = np.zeros_like(self.face_cross)
        return np.divide(self.face_cross, twice, out=out, where=twice > 0)

    @derived
    def vertex_normals(self) -> np.ndarray:
        """Area-weighted unit vertex normals, shape (n, 3); zero where undefined."""
        corners = self.faces.ravel()
        acc = np.empty((self.n_vertices, 3))
        squared = np.zeros(self.n_vertices)
        for k in range(3):
            acc[:, k] = np.bincount(corners, np.repeat(self.face_cross[:, k], 3), self.n_vertices)
            squared += acc[:, k] * acc[:, k]
        norm = np.sqrt(squared)[:, None]
        return np.divide(acc, norm, out=np.zeros_like(acc), where=norm > 0)

    @derived
    def vertex_areas(self) -> np.ndarray:
        """Barycentric vertex areas (one third of each incident face), shape (n,)."""
        return np.bincount(
            self.faces.ravel(),
            weights=np.repeat(self.face_areas / 3.0, 3),
            minlength=self.n_vertices,
        )

    @property
    def area(self) -> float:
        """Total surface area."""
        return float(self.face_areas.sum())

    # -- connectivity --------------------------------------------------------
    @derived
    def halfedges(self) -> np.ndarray:
        """Directed edges (i → j) of every face corner, shape (3m, 2).

        Row ``3*f + c`` is the edge from corner c to corner c+1 of face f, so it is
        the edge opposite corner c+2.
        """
        return np.column_stack(self._halfedge_ends())

    def _halfedge_ends(self) -> tuple[np.ndarray, np.ndarray]:
        """Tails and heads of :attr:`halfedges` as contiguous (3m,) arrays."""
        heads = np.empty_like(self.faces)
        heads[:, :2] = self.faces[:, 1:]
        heads[:, 2] = self.faces[:, 0]
        return self.faces.ravel(), heads.ravel()

    @derived
    def edge_topology(self) -> EdgeTopology:
        """Unique edges, the half-edges on them and the interior edges (one integer sort)."""
        n = self.n_vertices
        tails, heads = self._halfedge_ends()
        count = len(tails)
        low = np.minimum(tails, heads)
        high = np.maximum(tails, heads)
        # large temporaries are updated in place: fresh pages are a large part of the cost
        key = np.multiply(low, n)
        key += high
        sorted_key, order = sort_with_order(key, n * n)
        is_start = np.empty(count, dtype=bool)
        is_start[:1] = True
        np.not_equal(sorted_key[1:], sorted_key[:-1], out=is_start[1:])
        starts = np.flatnonzero(is_start)
        counts = np.diff(starts, append=count)
        rank = np.cumsum(is_start, out=sorted_key)  # edge index of every sorted half-edge
        rank -= 1
        halfedge_edge = np.empty(count, dtype=np.int64)
        halfedge_edge[order] = rank
        pair_start = starts[counts == 2]
        he_a, he_b = order[pair_start], order[pair_start + 1]
        first = order[starts]  # the first half-edge on every edge
        return EdgeTopology(
            low=low[first],
            high=high[first],
            halfedge_edge=halfedge_edge,
            face_count=counts,
            tail=tails[he_a],
            head=heads[he_a],
            face_a=he_a // 3,
            face_b=he_b // 3,
            b_same_direction=tails[he_b] == tails[he_a],
        )

    @derived
    def edges(self) -> np.ndarray:
        """Unique undirected edges (i < j), shape (e, 2), lexicographically sorted."""
        return np.column_stack([self.edge_topology.low, self.edge_topology.high])

    @property
    def halfedge_edge(self) -> np.ndarray:
        """Index into :attr:`edges` of every half-edge, shape (3m,)."""
        return self.edge_topology.halfedge_edge

    @property
    def edge_face_count(self) -> np.ndarray:
        """Number of faces incident to each edge, shape (e,)."""
        return self.edge_topology.face_count

    @derived
    def edge_lengths(self) -> np.ndarray:
        """Length of every edge in :attr:`edges`, shape (e,)."""
        e = self.edges
        return np.linalg.norm(self.vertices[e[:, 1]] - self.vertices[e[:, 0]], axis=1)

    @derived
    def boundary_edges(self) -> np.ndarray:
        """Edges with exactly one incident face, shape (b, 2)."""
        return self.edges[self.edge_face_count == 1]

    @derived
    def n_boundary_loops(self) -> int:
        """Components of the boundary-edge graph (loops that touch at a vertex count once)."""
        boundary = self.boundary_edges
        if len(boundary) == 0:
            return 0
        ends, local = np.unique(boundary, return_inverse=True)
        local = local.reshape(-1, 2)
        graph = sp.coo_matrix(
            (np.ones(len(local)), (local[:, 0], local[:, 1])), shape=(len(ends), len(ends))
        )
        return int(connected_components(graph, directed=False)[0])

    @derived
    def adjacency(self) -> sp.csr_matrix:
        """Symmetric vertex adjacency matrix of the edge graph, shape (n, n), 0/1 entries."""
        e = self.edges
        n = self.n_vertices
        data = np.ones(2 * len(e))
        rows = np.concatenate([e[:, 0], e[:, 1]])
        cols = np.concatenate([e[:, 1], e[:, 0]])
        return sp.csr_matrix((data, (rows, cols)), shape=(n, n))

    @derived
    def component_labels(self) -> np.ndarray:
        """Connected-component label of every vertex, shape (n,), int.

        Components of the edge graph; a vertex in no face is a component of its own.
        """
        return connected_components(self.adjacency, directed=False)[1]

    @property
    def n_components(self) -> int:
        """Number of connected components of the referenced vertices' edge graph."""
        return len(np.unique(self.component_labels[self.faces.ravel()]))

    @property
    def euler_characteristic(self) -> int:
        """χ = V − E + F, counting only vertices referenced by a face."""
        used = len(np.unique(self.faces.ravel()))
        return int(used - len(self.edges) + self.n_faces)

    # -- transforms ----------------------------------------------------------
    def with_vertices(self, vertices: np.ndarray) -> Mesh:
        """Return a mesh with the same faces and new vertex positions, shape (n, 3)."""
        return Mesh(vertices, self.faces, name=self.name)

    def submesh(self, face_mask: np.ndarray | None = None) -> ReindexedMesh:
        """The mesh on the selected faces, without the vertices none of them uses.

        Parameters
        ----------
        face_mask : ndarray of bool, shape (m,), optional
            Faces to keep; all of them by default (then only unreferenced vertices go).

        Returns
        -------
        ReindexedMesh
            The new mesh (kept vertices in their original relative order, same name) and
            the map from every vertex of this mesh to its new index (−1 if dropped).
        """
        faces = self.faces if face_mask is None else self.faces[np.asarray(face_mask, dtype=bool)]
        used = np.zeros(self.n_vertices, dtype=bool)
        used[faces.ravel()] = True
        index_map = np.full(self.n_vertices, -1, dtype=np.int64)
        index_map[used] = np.arange(np.count_nonzero(used))
        index_map.setflags(write=False)
        return ReindexedMesh(Mesh(self.vertices[used], index_map[faces], name=self.name), index_map)


class ReindexedMesh(NamedTuple):
    """A mesh derived from another by dropping vertices, and where each vertex went.

    Attributes
    ----------
    mesh : Mesh
        The derived mesh.
    index_map : ndarray of int64, shape (n_original,)
        New index of every original vertex, −1 where it was dropped, so that
        correspondences given as vertex indices can be carried over. Read-only.
    """

    mesh: Mesh
    index_map: np.ndarray

    @property
    def kept(self) -> np.ndarray:
        """Original indices of the vertices of :attr:`mesh`, ascending, shape (n,)."""
        return np.flatnonzero(self.index_map >= 0)


class HasSurfaceMesh(Protocol):
    """A shape that is not a mesh but has one: an :class:`albo.PointCloud`.

    Its ``surface_mesh`` is its local triangulation. A protocol, since ``albo.points`` is a
    layer above this module.
    """

    @property
    def surface_mesh(self) -> Mesh:
        """The triangle mesh the operators are built on."""
        ...


MeshLike: TypeAlias = "Mesh | tuple[ArrayLike, ArrayLike] | trimesh.Trimesh | HasSurfaceMesh"
"""Anything :func:`as_mesh` accepts: a Mesh, a ``(V, F)`` pair, a ``trimesh.Trimesh`` or a
shape with a ``surface_mesh`` (:class:`albo.PointCloud`).

The one place to extend when the builders take more kinds of input."""


def as_mesh(obj: MeshLike) -> Mesh:
    """Coerce a mesh-like object to :class:`Mesh` without reordering anything.

    Parameters
    ----------
    obj : Mesh, tuple of (array_like (n, 3), array_like (m, 3)), trimesh.Trimesh or PointCloud
        The input. A ``trimesh.Trimesh`` is read through its raw ``vertices`` and
        ``faces`` arrays; an :class:`albo.PointCloud` gives the mesh of its local
        triangulations (its ``surface_mesh``: the points, in order, and the triangles of
        :func:`albo.local_triangulation.local_triangulation`).

    Returns
    -------
    Mesh

    """
    if isinstance(obj, Mesh):
        return obj
    surface = getattr(type(obj), "surface_mesh", None)
    if isinstance(surface, property):  # a point cloud: its local triangulation
        return cast("HasSurfaceMesh", obj).surface_mesh
    if isinstance(obj, tuple | list) and len(obj) == 2:
        return Mesh(np.asarray(obj[0]), np.asarray(obj[1]))
    if hasattr(obj, "vertices") and hasattr(obj, "faces"):
        return Mesh(np.asarray(obj.vertices), np.asarray(obj.faces))
    raise TypeError(
        f"cannot make a Mesh from {type(obj).__name__}; "
        "pass an albo.Mesh, a (vertices, faces) pair or a trimesh.Trimesh"
    )
