"""What is wrong with a mesh, how badly, and what can be repaired safely.

:func:`validate` lists every finding with its count. Findings are *fatal* when an
operator built on the mesh would be wrong or singular (zero-area faces, duplicate
faces, vertices no face uses, inconsistent face orientation, non-finite
coordinates, no faces) and *tolerable* otherwise (boundary, several components,
non-manifold edges, non-orientable or inward-facing components).
:func:`check` raises :class:`~albo.MeshError` for fatal findings and warns once for
tolerable ones; :func:`repair` fixes the repairable ones without reordering the
vertices that remain, and returns the old→new vertex index map.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from albo.mesh import Mesh, MeshError, MeshLike, ReindexedMesh, as_mesh

__all__ = [
    "ZERO_AREA_RTOL",
    "MAX_COORDINATE",
    "MAX_TOTAL_AREA",
    "MIN_FACE_SPAN",
    "check",
    "enforce",
    "coincident_vertices",
    "degenerate_faces",
    "duplicate_faces",
    "Finding",
    "MeshWarning",
    "non_manifold_vertices",
    "repair",
    "unreferenced_vertices",
    "validate",
    "ValidationReport",
]

ZERO_AREA_RTOL = 1e-12
"""A face is degenerate when 2·area ≤ ZERO_AREA_RTOL · (longest edge)² (scale-free)."""

MAX_COORDINATE = 1e150
"""Largest |coordinate| accepted; below it, overflow of the derived quantities (squared
lengths, areas, their sum) is still checked one by one."""

MAX_TOTAL_AREA = 1e150
"""Largest surface area accepted: the eigensolver forms sums of squared mass entries
(length⁴ · vertices), which overflow float64 above about this area."""

MIN_FACE_SPAN = (np.finfo(np.float64).tiny / np.finfo(np.float64).eps) ** 0.25
"""Smallest edge extent (≈ 1e-73 length units) of a face whose squared area (length⁴)
keeps full float64 precision; smaller non-degenerate faces underflow."""


class MeshWarning(UserWarning):
    """A tolerable mesh problem (the result is still computed)."""


@dataclass(frozen=True)
class Finding:
    """One validation finding.

    Attributes
    ----------
    code : str
        Stable identifier, e.g. ``"zero_area_faces"``.
    count : int
        How many elements it affects.
    fatal : bool
        Whether it stops albo from using the mesh (without repair).
    message : str
        A sentence for people, naming the problem, the count and what to do.

    """

    code: str
    count: int
    fatal: bool
    message: str


@dataclass(frozen=True)
class ValidationReport:
    """All findings on one mesh, plus its topology summary.

    Attributes
    ----------
    findings : list of Finding
        Fatal and tolerable findings, in a fixed order.
    n_components : int
        Connected components (over faces).
    n_boundary_loops : int
        Closed chains of boundary edges.
    euler_characteristic : int
        χ = V − E + F over the referenced vertices.
    genus : int or None
        (2c − b − χ)/2 for an orientable mesh with c components and b boundary loops,
        None when it is not a whole number or the mesh is not orientable.

    """

    findings: list[Finding] = field(default_factory=list)
    n_components: int = 0
    n_boundary_loops: int = 0
    euler_characteristic: int = 0
    genus: int | None = None

    @property
    def fatal(self) -> list[Finding]:
        """The findings that make the mesh unusable without repair."""
        return [f for f in self.findings if f.fatal]

    @property
    def usable(self) -> bool:
        """True when no finding is fatal."""
        return not self.fatal

    def finding(self, code: str) -> Finding | None:
        """Return the finding with this code, or None."""
        return next((f for f in self.findings if f.code == code), None)


def degenerate_faces(mesh: Mesh) -> np.ndarray:
    """Mask of faces with a repeated vertex or (numerically) zero area, shape (m,)."""
    f = mesh.faces
    repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 0] == f[:, 2])
    v = mesh.vertices[f]
    longest = np.max([np.sum((v[:, (c + 1) % 3] - v[:, c]) ** 2, axis=1) for c in range(3)], axis=0)
    flat = 2.0 * mesh.face_areas <= ZERO_AREA_RTOL * longest
    return repeated | flat


def duplicate_faces(mesh: Mesh) -> np.ndarray:
    """Mask of faces whose vertex set already appeared in an earlier face, shape (m,)."""
    if mesh.n_faces == 0:
        return np.zeros(0, dtype=bool)
    _, first = np.unique(_row_keys(np.sort(mesh.faces, axis=1)), return_index=True)
    mask = np.ones(mesh.n_faces, dtype=bool)
    mask[first] = False
    return mask


def _row_keys(rows: np.ndarray) -> np.ndarray:
    """One int64 per row of non-negative ints, ordered as the rows (lexicographically).

    Sorting these is several times faster than ``np.unique(rows, axis=0)``; the place
    values are the columns' maxima + 1, so a key overflows only past 2⁶³ combinations,
    where the rows are compared as such instead.
    """
    rows = np.asarray(rows, dtype=np.int64)
    if rows.size == 0:
        return np.zeros(len(rows), dtype=np.int64)
    bases = rows.max(axis=0) + 1
    if float(np.prod(bases.astype(np.float64))) >= 2.0**63:
        _, keys = np.unique(rows, axis=0, return_inverse=True)
        return keys.astype(np.int64).ravel()
    keys = rows[:, 0].copy()
    for column in range(1, rows.shape[1]):
        keys *= bases[column]
        keys += rows[:, column]
    return keys


def unreferenced_vertices(mesh: Mesh) -> np.ndarray:
    """Mask of vertices that no face uses, shape (n,)."""
    used = np.zeros(mesh.n_vertices, dtype=bool)
    used[mesh.faces.ravel()] = True
    return ~used


def non_manifold_vertices(mesh: Mesh) -> np.ndarray:
    """Mask (n,) of vertices whose incident faces form more than one fan.

    Two faces around a vertex are in one fan when a chain of faces, each sharing with
    the next an edge (incident to the vertex, used by exactly two faces), joins them.
    A bowtie vertex (two triangles touching at one corner) has two fans.
    """
    faces = mesh.faces
    n_faces = len(faces)
    corners = np.arange(3 * n_faces).reshape(n_faces, 3)
    # Half-edge i of face f runs from corner (f, i) to corner (f, i + 1).
    tail_corner = corners.ravel()
    head_corner = corners[:, [1, 2, 0]].ravel()
    tail, head = faces.ravel(), faces[:, [1, 2, 0]].ravel()
    key = np.minimum(tail, head).astype(np.int64) * mesh.n_vertices + np.maximum(tail, head)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    starts = np.flatnonzero(np.r_[True, sorted_key[1:] != sorted_key[:-1]])
    counts = np.diff(np.r_[starts, len(key)])
    first, second = order[starts[counts == 2]], order[starts[counts == 2] + 1]
    # Link the corners of the shared endpoints, matched by vertex id.
    same = tail[first] == tail[second]
    a1, a2 = tail_corner[first], np.where(same, tail_corner[second], head_corner[second])
    b1, b2 = head_corner[first], np.where(same, head_corner[second], tail_corner[second])
    links = sp.coo_matrix(
        (np.ones(2 * len(first)), (np.r_[a1, b1], np.r_[a2, b2])),
        shape=(3 * n_faces, 3 * n_faces),
    )
    _, fan = connected_components(links, directed=False)
    n_fans = int(fan.max(initial=0)) + 1
    vertex_fans = np.unique(faces.ravel().astype(np.int64) * n_fans + fan) // n_fans
    return np.bincount(vertex_fans, minlength=mesh.n_vertices) > 1


def coincident_vertices(mesh: Mesh) -> np.ndarray:
    """Mask (n,) of vertices with exactly the coordinates of an earlier vertex."""
    _, first = np.unique(mesh.vertices, axis=0, return_index=True)
    mask = np.ones(mesh.n_vertices, dtype=bool)
    mask[first] = False
    return mask


def _manifold_edge_pairs(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Half-edge index pairs (a, b) of every edge shared by exactly two faces."""
    order = np.argsort(mesh.halfedge_edge, kind="stable")
    counts = mesh.edge_face_count
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    two = counts == 2
    return order[starts[two]], order[starts[two] + 1]


def _orientation(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Consistent orientation per face by the signed double cover of the face graph.

    Returns
    -------
    flip : ndarray of bool, shape (m,)
        Faces to flip so each orientable component agrees with its majority.
    inconsistent : ndarray of bool, shape (p,)
        Per manifold edge pair, whether its two faces disagree.
    non_orientable : ndarray of bool, shape (m,)
        Faces in a component that no flipping makes consistent.

    """
    m = mesh.n_faces
    a, b = _manifold_edge_pairs(mesh)
    he = mesh.halfedges
    inconsistent = (he[a, 0] < he[a, 1]) == (he[b, 0] < he[b, 1])
    fa, fb = a // 3, b // 3
    rows = np.concatenate([fa, fa + m])
    cols = np.concatenate([np.where(inconsistent, fb + m, fb), np.where(inconsistent, fb, fb + m)])
    cover = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    _, side = connected_components(cover, directed=False)
    non_orientable = side[:m] == side[m:]
    # majority vote per cover component: keep the side that more faces already lie on
    keep_votes = np.bincount(side[:m], minlength=side.max() + 1)
    flip = (keep_votes[side[m:]] > keep_votes[side[:m]]) & ~non_orientable
    return flip, inconsistent, non_orientable


def _signed_volumes(mesh: Mesh, face_component: np.ndarray) -> np.ndarray:
    """Signed enclosed volume per face component (positive = outward normals)."""
    v = mesh.vertices[mesh.faces]
    centre = mesh.vertices.mean(axis=0)
    tet = np.einsum("ij,ij->i", v[:, 0] - centre, np.cross(v[:, 1] - centre, v[:, 2] - centre))
    return np.bincount(face_component, weights=tet / 6.0)


def _face_spans(mesh: Mesh) -> np.ndarray:
    """Largest coordinate difference along any edge of each face, shape (m,) (never squared)."""
    v = mesh.vertices[mesh.faces]
    return np.abs(v - v[:, [1, 2, 0]]).max(axis=(1, 2))


def _scale_findings(mesh: Mesh) -> list[Finding]:
    """Overflow or underflow of what albo derives from the coordinates, with the remedy.

    Squared edge lengths and areas (the square root of a sum of squared cross-product
    entries, in length⁴ before the root) must be finite, their sum at most
    :data:`MAX_TOTAL_AREA`, and the squared
    areas of faces with distinct corners must stay above float64's normal range
    (:data:`MIN_FACE_SPAN`); both are cured by rescaling, never by ``--repair``.
    """
    advice = "rescale the mesh (e.g. to unit size) before using it"
    largest = float(np.abs(mesh.vertices).max())
    if largest > MAX_COORDINATE:
        message = (
            f"coordinates reach {largest:.3g}: squared lengths and areas overflow double "
            f"precision above about {MAX_COORDINATE:.0e}; {advice}"
        )
        return [Finding("coordinate_overflow", 1, True, message)]
    with np.errstate(over="ignore", invalid="ignore", under="ignore"):
        areas = mesh.face_areas
        total = float(areas.sum())
        squared = np.square(_face_spans(mesh))
    overflowing = ~np.isfinite(areas) | ~np.isfinite(squared)
    if overflowing.any() or not total <= MAX_TOTAL_AREA:
        count = int(np.count_nonzero(overflowing)) or mesh.n_faces
        message = (
            f"{count} face(s) overflow double precision (edges up to "
            f"{float(_face_spans(mesh).max()):.3g} long, surface area {total:.3g}: areas, "
            f"or products of the mass matrix above about {MAX_TOTAL_AREA:.0e}, are "
            f"infinite); {advice}"
        )
        return [Finding("coordinate_overflow", count, True, message)]
    spans = _face_spans(mesh)
    tiny = (spans > 0) & (spans < MIN_FACE_SPAN)
    if tiny.any():
        message = (
            f"{int(np.count_nonzero(tiny))} face(s) are so small (edges down to "
            f"{float(spans[tiny].min()):.3g}) that their squared areas underflow double "
            f"precision and they look degenerate; {advice} (--repair would remove them)"
        )
        return [Finding("coordinate_underflow", int(np.count_nonzero(tiny)), True, message)]
    return []


def _face_components(mesh: Mesh) -> np.ndarray:
    """Component label of every face, shape (m,)."""
    return mesh.component_labels[mesh.faces[:, 0]]


def validate(mesh: MeshLike) -> ValidationReport:
    """List every problem of a mesh with its count.

    Parameters
    ----------
    mesh : Mesh, (V, F) pair or trimesh.Trimesh
        The mesh to check.

    Returns
    -------
    ValidationReport
        Findings (fatal first in the order they are checked) and topology summary.

    """
    mesh = as_mesh(mesh)
    findings: list[Finding] = []
    repair_hint = "load with albo.load_repaired (or 'albo ... --repair') to remove them"

    def add(code: str, count: int, fatal: bool, message: str) -> None:
        if count:
            findings.append(Finding(code, int(count), fatal, message))

    if mesh.n_faces == 0:
        add("no_faces", 1, True, "the mesh has no faces; albo needs a triangle mesh")
        return ValidationReport(findings)
    bad_rows = int(np.count_nonzero(~np.all(np.isfinite(mesh.vertices), axis=1)))
    add(
        "nonfinite_vertices",
        bad_rows,
        True,
        f"{bad_rows} vertices have NaN or infinite coordinates; fix them in the source",
    )
    if bad_rows:
        return ValidationReport(findings)
    scale_problems = _scale_findings(mesh)
    findings.extend(scale_problems)
    if scale_problems:
        return ValidationReport(findings)
    n_degenerate = int(np.count_nonzero(degenerate_faces(mesh)))
    add("zero_area_faces", n_degenerate, True, f"{n_degenerate} zero-area faces; {repair_hint}")
    n_dup = int(np.count_nonzero(duplicate_faces(mesh)))
    add("duplicate_faces", n_dup, True, f"{n_dup} duplicate faces; {repair_hint}")
    n_unref = int(np.count_nonzero(unreferenced_vertices(mesh)))
    add(
        "unreferenced_vertices",
        n_unref,
        True,
        f"{n_unref} vertices are used by no face (isolated); {repair_hint} "
        "(the returned index map keeps correspondences)",
    )
    flip, inconsistent, non_orientable = _orientation(mesh)
    n_non_orientable = int(np.count_nonzero(non_orientable))
    n_flip = int(np.count_nonzero(flip))
    add(
        "inconsistent_orientation",
        n_flip,
        True,
        f"{n_flip} faces are oriented against their neighbours "
        f"({int(np.count_nonzero(inconsistent))} edges disagree); {repair_hint} "
        "(repair flips them; vertex order is unchanged)",
    )
    n_nonmanifold = int(np.count_nonzero(mesh.edge_face_count > 2))
    add(
        "non_manifold_edges",
        n_nonmanifold,
        False,
        f"{n_nonmanifold} edges are shared by more than two faces; operators are still "
        "defined, curvature ignores those edges",
    )
    pinched = np.flatnonzero(non_manifold_vertices(mesh))
    add(
        "non_manifold_vertices",
        len(pinched),
        False,
        f"{len(pinched)} vertices join separate fans of faces (bowtie or pinch, e.g. vertex "
        f"{int(pinched[0]) if len(pinched) else 0}); the surface is not a manifold there "
        "and curvature at those vertices mixes the fans",
    )
    n_coincident = int(np.count_nonzero(coincident_vertices(mesh)))
    add(
        "coincident_vertices",
        n_coincident,
        False,
        f"{n_coincident} vertices have exactly the coordinates of an earlier vertex; faces "
        "meeting there are not connected (a seam: heat and eigenfunctions do not cross it)",
    )
    add(
        "non_orientable",
        n_non_orientable,
        False,
        f"{n_non_orientable} faces lie in non-orientable components; curvature signs there "
        "are not meaningful",
    )
    n_boundary = len(mesh.boundary_edges)
    loops = mesh.n_boundary_loops
    add(
        "boundary_edges",
        n_boundary,
        False,
        f"{n_boundary} boundary edges in {loops} loop(s); natural (Neumann) boundary "
        "conditions apply unless you ask for Dirichlet",
    )
    components = mesh.n_components
    add(
        "components",
        components if components > 1 else 0,
        False,
        f"{components} connected components; each gives its own zero eigenvalue",
    )
    if n_flip == 0 and n_boundary == 0 and n_non_orientable == 0:
        face_component = _face_components(mesh)
        volumes = _signed_volumes(mesh, face_component)
        inward = int(np.count_nonzero(volumes[np.unique(face_component)] < 0))
        add(
            "inward_orientation",
            inward,
            False,
            f"{inward} closed component(s) have inward-facing normals; curvature signs are "
            "flipped there (albo.load_repaired turns them outward)",
        )
    chi = mesh.euler_characteristic
    genus2 = 2 * components - loops - chi
    genus = genus2 // 2 if genus2 % 2 == 0 and genus2 >= 0 and not n_non_orientable else None
    return ValidationReport(findings, components, loops, chi, genus)


def check(mesh: MeshLike, source: str = "") -> ValidationReport:
    """Validate, raise on fatal findings and warn once for tolerable ones.

    Parameters
    ----------
    mesh : Mesh, (V, F) pair or trimesh.Trimesh
        The mesh to check.
    source : str, optional
        File name used in messages.

    Returns
    -------
    ValidationReport

    Raises
    ------
    MeshError
        Listing every fatal finding.

    """
    return enforce(validate(mesh), source)


def enforce(report: ValidationReport, source: str = "", *, warn: bool = True) -> ValidationReport:
    """Raise on a report's fatal findings and warn once, in one line, on the tolerable ones.

    Parameters
    ----------
    report : ValidationReport
        What :func:`validate` (or ``albo.point_validation.validate_points``) found.
    source : str, optional
        File name used in messages.
    warn : bool, default True
        Issue the :class:`MeshWarning` for tolerable findings.

    Returns
    -------
    ValidationReport
        ``report``, when nothing in it is fatal.

    Raises
    ------
    MeshError
        Listing every fatal finding.
    """
    label = f"{source}: " if source else ""
    if report.fatal:
        raise MeshError(label + "; ".join(f.message for f in report.fatal))
    tolerable = [f.message for f in report.findings if not f.fatal]
    if tolerable and warn:  # at the caller of check / check_points
        warnings.warn(label + "; ".join(tolerable), MeshWarning, stacklevel=4)
    return report


def repair(mesh: MeshLike) -> ReindexedMesh:
    """Remove what can be removed safely and orient faces consistently.

    Removes faces that are degenerate (zero area or repeated vertex) or duplicates of
    an earlier face, flips faces that disagree with the majority of their component,
    turns closed inward-facing components outward, then drops vertices no face uses.
    The remaining vertices keep their relative order.

    Parameters
    ----------
    mesh : Mesh, (V, F) pair or trimesh.Trimesh
        The mesh to repair (vertex coordinates must be finite).

    Returns
    -------
    ReindexedMesh
        ``(mesh, index_map)``: the repaired mesh and the new index of each original
        vertex, −1 where the vertex was removed.

    """
    mesh = as_mesh(mesh)
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError("cannot repair non-finite vertex coordinates; fix them in the source")
    if mesh.n_faces:
        scale_problems = _scale_findings(mesh)
        if scale_problems:
            raise MeshError(f"cannot repair: {scale_problems[0].message}")
    keep = ~degenerate_faces(mesh)
    if not np.any(keep):
        raise MeshError(
            f"repair would remove every face (all {mesh.n_faces} have zero area): "
            "nothing is left to analyze"
        )
    mesh = Mesh(mesh.vertices, mesh.faces[keep], name=mesh.name)
    mesh = Mesh(mesh.vertices, mesh.faces[~duplicate_faces(mesh)], name=mesh.name)
    flip, _, _ = _orientation(mesh)
    faces = mesh.faces.copy()
    faces[flip] = faces[flip][:, ::-1]
    mesh = Mesh(mesh.vertices, faces, name=mesh.name)
    if len(mesh.boundary_edges) == 0:
        component = _face_components(mesh)
        inward = _signed_volumes(mesh, component) < 0
        turn = inward[component]
        faces[turn] = faces[turn][:, ::-1]
    return Mesh(mesh.vertices, faces, name=mesh.name).submesh()
