"""Reading and writing meshes.

Formats
-------
- OFF: parsed here, because the SHREC'10 benchmark writes a variant that standard
  readers misread (faces as ``i j k``, 1-based, without the leading vertex count).
  Both are detected per file. Polygons are fan-triangulated with a warning.
- OBJ, PLY, STL: read through trimesh with ``process=False`` (vertex order kept).
  STL stores a triangle soup, so exact duplicate positions are merged in order of
  first appearance (the only format where vertex identity is not in the file).
- Writing: OFF and PLY are written here with full float64 precision (trimesh's PLY
  writer stores float32), PLY optionally with per-vertex RGBA colors and named
  scalar properties; OBJ and STL through trimesh.

Every parse problem becomes a :class:`~albo.MeshError` naming the file, the line
and what to do, never a traceback from deep inside a parser.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import cast

import numpy as np

from albo.atomic import atomic_path
from albo.mesh import Mesh, MeshError, MeshLike, ReindexedMesh, as_mesh
from albo.validation import MeshWarning, check
from albo.validation import repair as repair_mesh

READ_FORMATS = (".off", ".obj", ".ply", ".stl")

SAMPLES = {"horse": "horse0.off", "wolf": "wolf0.off"}
"""Bundled TOSCA shapes (see ``albo/data/SOURCE.md`` for origin and citation)."""


def sample_path(name: str = "horse") -> Path:
    """Path of a bundled sample shape file.

    Parameters
    ----------
    name : {"horse", "wolf"}
        ``horse`` is TOSCA horse0 (19248 vertices), ``wolf`` is TOSCA wolf0 (4344 vertices).

    """
    if name not in SAMPLES:
        raise ValueError(f"unknown sample {name!r}; choose one of {sorted(SAMPLES)}")
    return Path(str(resources.files("albo") / "data" / SAMPLES[name]))


def mesh_file(path: str | Path) -> Path:
    """The file a mesh argument names: a path, or ``"sample:NAME"`` for a bundled shape."""
    text = str(path)
    return sample_path(text.split(":", 1)[1]) if text.startswith("sample:") else Path(path)


WRITE_FORMATS = (".off", ".ply", ".obj", ".stl")


def load_mesh(path: str | Path) -> Mesh:
    """Load a triangle mesh, validate it, and keep its vertex order.

    Parameters
    ----------
    path : str or Path
        An ``.off`` (standard or SHREC'10 variant), ``.obj``, ``.ply`` or ``.stl`` file, or
        ``"sample:horse"`` / ``"sample:wolf"`` for a bundled shape.

    Returns
    -------
    Mesh
        The mesh as in the file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    MeshError
        If the file cannot be parsed, or the mesh has a fatal problem (see
        :func:`albo.validation.validate`); :func:`load_repaired` removes the
        problems that can be removed safely.

    Warns
    -----
    MeshWarning
        Once, listing tolerable findings (boundary, several components, polygons
        triangulated, ...).

    """
    path = mesh_file(path)
    mesh = parse_mesh(path)
    check(mesh, source=path.name)
    return mesh


def load_repaired(path: str | Path) -> ReindexedMesh:
    """Load a mesh, repair what can be repaired safely, validate it.

    Duplicate and zero-area faces and vertices no face uses are removed and face
    orientation is made consistent (:func:`albo.validation.repair`); the remaining
    vertices keep their relative order.

    Parameters
    ----------
    path : str or Path
        As for :func:`load_mesh`.

    Returns
    -------
    ReindexedMesh
        ``(mesh, index_map)``: the repaired mesh and, for every vertex of the file, its
        index in the repaired mesh (−1 where it was removed), so that correspondences
        given as vertex indices survive.

    Raises
    ------
    FileNotFoundError, MeshError
        As for :func:`load_mesh`, for the problems repair cannot remove.

    Warns
    -----
    MeshWarning
        As for :func:`load_mesh`.
    """
    path = mesh_file(path)
    repaired = repair_mesh(parse_mesh(path))
    check(repaired.mesh, source=path.name)
    return repaired


def parse_mesh(path: str | Path) -> Mesh:
    """Read a mesh file without validating it beyond what parsing needs.

    Parameters
    ----------
    path : str or Path
        An ``.off``, ``.obj``, ``.ply`` or ``.stl`` file.

    Returns
    -------
    Mesh
        Finite coordinates and in-range triangle indices are guaranteed; zero-area or
        duplicate faces, orientation etc. are not checked (see
        :func:`albo.validation.validate`).

    Raises
    ------
    FileNotFoundError, MeshError

    """
    path = mesh_file(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not a mesh file")
    if not path.is_file():
        raise FileNotFoundError(f"no such mesh file: {path}")
    suffix = path.suffix.lower()
    if suffix not in READ_FORMATS:
        raise MeshError(
            f"{path.name}: unsupported format {suffix!r}; albo reads {', '.join(READ_FORMATS)}"
        )
    if path.stat().st_size == 0:
        raise MeshError(f"{path.name}: the file is empty")
    if suffix == ".off":
        vertices, faces = _read_off(path)
    else:
        vertices, faces = _read_with_trimesh(path)
    return _make_mesh(vertices, _triangulate(faces, path.name), path)


def _make_mesh(vertices: np.ndarray, faces: list[np.ndarray], path: Path) -> Mesh:
    if len(vertices) == 0:
        raise MeshError(f"{path.name}: the mesh has no vertices")
    nonfinite = np.flatnonzero(~np.all(np.isfinite(vertices), axis=1))
    if nonfinite.size:
        raise MeshError(
            f"{path.name}: vertex {int(nonfinite[0])} (0-based) has a NaN or infinite "
            f"coordinate ({nonfinite.size} such vertex row(s)); fix or remove those vertices "
            "in the file"
        )
    tri = faces[0] if faces else np.zeros((0, 3), dtype=np.int64)
    if len(tri) == 0:
        raise MeshError(f"{path.name}: the mesh has no faces (a point cloud?)")
    n = len(vertices)
    negative = np.flatnonzero(np.any(tri < 0, axis=1))
    if negative.size:
        raise MeshError(
            f"{path.name}: {negative.size} face(s) have negative vertex indices, the first "
            f"is face {int(negative[0])} (0-based, after triangulation) {tri[negative[0]].tolist()}"
        )
    too_big = np.flatnonzero(np.any(tri >= n, axis=1))
    if too_big.size:
        raise MeshError(
            f"{path.name}: {too_big.size} face(s) reference vertex indices ≥ {n} (the vertex "
            f"count), the first is face {int(too_big[0])} (0-based, after triangulation) "
            f"{tri[too_big[0]].tolist()}; the file is truncated, corrupt or uses 1-based indices"
        )
    return Mesh(vertices, tri, name=path.stem)


# -- OFF ---------------------------------------------------------------------


def _read_off(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    """Parse OFF into vertices (n, 3) and face groups for :func:`_triangulate`.

    The groups are one (k, d) index array per polygon size d present in the file
    (a single (m, 3) array for a triangle mesh).
    """
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except UnicodeDecodeError as exc:
        raise MeshError(f"{path.name}: not a text OFF file (binary OFF is not supported)") from exc
    lines, numbers = _data_lines(text)
    if not lines:
        raise MeshError(f"{path.name}: the file holds no data")
    header = lines[0].split()
    keyword = header[0].upper() if header else ""
    if not keyword.endswith("OFF"):
        raise MeshError(f"{path.name}: missing the 'OFF' header line")
    if keyword != "OFF":
        raise MeshError(f"{path.name}: OFF variant {keyword!r} is not supported (plain OFF only)")
    counts_tokens = header[1:] or (lines[1].split() if len(lines) > 1 else [])
    body_start = 1 if header[1:] else 2
    try:
        counts = [int(t) for t in counts_tokens[:3]]
    except ValueError as exc:
        raise MeshError(
            f"{path.name}: the counts line {' '.join(counts_tokens)!r} is not 'nV nF nE'"
        ) from exc
    if len(counts) < 2 or counts[0] < 0 or counts[1] < 0:
        raise MeshError(f"{path.name}: the counts line must give nV nF (nE), got {counts_tokens}")
    n_vertices, n_faces = counts[0], counts[1]
    body, body_numbers = lines[body_start:], numbers[body_start:]
    if len(body) < n_vertices + n_faces:
        raise MeshError(
            f"{path.name}: the header announces {n_vertices} vertices and {n_faces} faces "
            f"but the file has only {len(body)} data lines; it is truncated or the counts are wrong"
        )
    if len(body) > n_vertices + n_faces:
        raise MeshError(
            f"{path.name}: the header announces {n_vertices} vertices and {n_faces} faces "
            f"but the file has {len(body)} data lines; the counts in the header are wrong"
        )
    vertices = _parse_rows(body[:n_vertices], float, path, body_numbers, "vertex")
    if vertices.ndim != 2 or vertices.shape[1] < 3:
        raise MeshError(f"{path.name}: vertex lines must hold x y z")
    vertices = vertices[:, :3]
    nonfinite = np.flatnonzero(~np.all(np.isfinite(vertices), axis=1))
    if nonfinite.size:
        first = int(nonfinite[0])
        raise MeshError(
            f"{path.name}: line {body_numbers[first]}: vertex {first} has a NaN or infinite "
            f"coordinate in {body[first]!r} ({nonfinite.size} such vertex row(s)); fix or "
            "remove those vertices in the file"
        )
    face_lines = body[n_vertices:]
    face_numbers = body_numbers[n_vertices:]
    return vertices, _parse_off_faces(face_lines, n_vertices, path, face_numbers)


def _data_lines(text: str) -> tuple[list[str], Sequence[int]]:
    """The lines holding data (comments and blank lines dropped), and their 1-based numbers."""
    raw = text.splitlines()
    if "#" not in text and not any(not line or line.isspace() for line in raw):
        return raw, range(1, len(raw) + 1)  # the common case: line i + 1 is data row i
    lines, numbers = [], []
    for number, line in enumerate(raw, start=1):
        content = line.split("#", 1)[0].strip()
        if content:
            lines.append(content)
            numbers.append(number)
    return lines, numbers


def _parse_rows(
    lines: list[str], kind: type, path: Path, numbers: Sequence[int], what: str
) -> np.ndarray:
    """Parse equal-length whitespace rows; on failure name the first bad line (``numbers``)."""
    if not lines:
        return np.zeros((0, 3))
    try:  # NumPy's C reader; whatever it refuses is parsed (or reported) below
        return np.loadtxt(lines, dtype=kind, ndmin=2, comments=None)
    except ValueError:
        pass
    try:
        return np.array([row.split() for row in lines], dtype=kind)
    except ValueError:
        pass
    for offset, row in enumerate(lines):
        tokens = row.split()
        try:
            [kind(t) for t in tokens]
        except ValueError:
            raise MeshError(
                f"{path.name}: line {numbers[offset]}: non-numeric token in {what} {offset} {row!r}"
            ) from None
    lengths = sorted({len(r.split()) for r in lines})
    raise MeshError(f"{path.name}: {what} lines have different lengths ({lengths})")


def _parse_off_faces(
    lines: list[str], n_vertices: int, path: Path, numbers: Sequence[int]
) -> list[np.ndarray]:
    """Face groups of OFF face lines (``numbers``: their line numbers in the file)."""
    if not lines:
        return []
    try:  # the common case, "3 i j k" on every line, by NumPy's C reader
        table = np.loadtxt(lines, dtype=np.int64, ndmin=2, comments=None)
    except ValueError:
        table = None
    if table is not None and table.shape[1] == 4 and np.all(table[:, 0] == 3):
        triangles = table[:, 1:]
        if triangles.min() >= 0 and triangles.max() < n_vertices:
            return [np.ascontiguousarray(triangles)]
    rows = [row.split() for row in lines]
    lengths = np.array([len(r) for r in rows])
    try:
        first_token = np.array([int(r[0]) for r in rows])
    except (ValueError, IndexError):
        bad = next(i for i, r in enumerate(rows) if not r or not _is_int(r[0]))
        raise MeshError(
            f"{path.name}: line {numbers[bad]}: non-integer token in face {bad} {lines[bad]!r}"
        ) from None
    if np.all(lengths == 3) and not np.all(first_token == 3):
        # SHREC'10 variant: "i j k", 1-based, no leading count
        faces = _int_rows(rows, path, numbers) - 1
        if faces.min() < 0 or faces.max() >= n_vertices:
            raise MeshError(
                f"{path.name}: faces have three entries without a count (SHREC'10 style, "
                f"1-based) but their indices span {faces.min() + 1}..{faces.max() + 1}, "
                f"not 1..{n_vertices}"
            )
        return [faces]
    declared = first_token
    if np.any(lengths < declared + 1) or np.any(declared < 3):
        bad = int(np.flatnonzero((lengths < declared + 1) | (declared < 3))[0])
        raise MeshError(
            f"{path.name}: line {numbers[bad]}: face {bad} {lines[bad]!r} does not give "
            "'count i j k ...' with count ≥ 3 indices"
        )
    groups = []
    for size in np.unique(declared):
        which = np.flatnonzero(declared == size)
        group = _int_rows(
            [rows[i][1 : size + 1] for i in which], path, [numbers[int(i)] for i in which]
        )
        outside = np.flatnonzero(np.any((group < 0) | (group >= n_vertices), axis=1))
        if outside.size:
            face, row = int(which[outside[0]]), group[outside[0]]
            index = int(row[(row < 0) | (row >= n_vertices)][0])
            problem = (
                f"the negative vertex index {index}"
                if index < 0
                else f"vertex index {index} ≥ {n_vertices} (the vertex count)"
            )
            raise MeshError(
                f"{path.name}: line {numbers[face]}: face {face} {lines[face]!r} uses {problem} "
                f"({outside.size} such face(s) of {size} vertices); the file is truncated, "
                "corrupt or uses 1-based indices"
            )
        groups.append(group)
    return groups


def _is_int(token: str) -> bool:
    try:
        int(token)
    except ValueError:
        return False
    return True


def _int_rows(rows: list[list[str]], path: Path, numbers: Sequence[int]) -> np.ndarray:
    try:
        return np.array(rows, dtype=np.int64)
    except ValueError:
        bad = next(i for i, row in enumerate(rows) if not all(map(_is_int, row)))
        raise MeshError(
            f"{path.name}: line {numbers[bad]}: face {bad} holds a non-integer vertex index "
            f"in {' '.join(rows[bad])!r}"
        ) from None


# -- other formats via trimesh ---------------------------------------------


def _read_with_trimesh(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    import trimesh

    try:
        # NaN/inf coordinates (STL's float32 turns 1e300 into inf) are reported below,
        # not as NumPy warnings from trimesh's normals
        with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
            loaded = trimesh.load(path, process=False, maintain_order=True, force="mesh")
    except Exception as exc:  # trimesh raises many types on malformed files
        raise MeshError(
            f"{path.name}: could not be parsed as {path.suffix[1:].upper()}: {exc}"
        ) from None
    # force='mesh' makes trimesh return one Trimesh
    vertices = np.asarray(cast("trimesh.Trimesh", loaded).vertices, dtype=np.float64)
    faces = np.asarray(cast("trimesh.Trimesh", loaded).faces, dtype=np.int64).reshape(-1, 3)
    if len(faces) == 0:
        raw = trimesh.load(path, process=False)
        points = len(getattr(raw, "vertices", ()))
        if points:
            raise MeshError(
                f"{path.name}: {points} vertices and no faces (a point cloud?); "
                "albo needs a triangle mesh"
            )
    declared = _declared_faces(path)
    if declared is not None and len(faces) > declared:
        warnings.warn(
            f"{path.name}: polygon faces with more than 3 vertices were triangulated "
            f"({declared} faces in the file, {len(faces)} triangles)",
            MeshWarning,
            stacklevel=4,
        )
    if path.suffix.lower() == ".stl" and len(vertices):
        _, first, inverse = np.unique(vertices, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first)  # unique positions in order of first appearance
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        vertices = vertices[first[order]]
        faces = rank[inverse.ravel()][faces]
    return vertices, [faces]


def _declared_faces(path: Path) -> int | None:
    """Faces an OBJ or PLY file declares (before trimesh triangulates its polygons)."""
    suffix = path.suffix.lower()
    if suffix == ".obj":
        with path.open("rb") as handle:
            return sum(1 for line in handle if line.startswith((b"f ", b"f\t")))
    if suffix == ".ply":
        with path.open("rb") as handle:
            for line in handle:
                words = line.split()
                if words[:2] == [b"element", b"face"] and len(words) == 3:
                    return int(words[2]) if words[2].isdigit() else None
                if words[:1] == [b"end_header"]:
                    return None
    return None


def _triangulate(groups: list[np.ndarray], name: str) -> list[np.ndarray]:
    """Fan-triangulate polygon groups into one (m, 3) array; warn if any were polygons."""
    if not groups:
        return []
    polygons = sum(len(g) for g in groups if g.shape[1] > 3)
    triangles = [g[:, [0, i, i + 1]] for g in groups for i in range(1, g.shape[1] - 1)]
    if polygons:
        warnings.warn(
            f"{name}: {polygons} polygon face(s) with more than 3 vertices were fan-triangulated",
            MeshWarning,
            stacklevel=3,
        )
    return [np.concatenate(triangles).astype(np.int64)]


# -- headers -----------------------------------------------------------------


def off_vertex_count(path: str | Path) -> int:
    """Number of vertices declared in an OFF file's header, read without parsing the mesh.

    Parameters
    ----------
    path : str or Path
        An OFF file (standard or the SHREC'10 variant; ``#`` comments are skipped).

    Returns
    -------
    int

    """
    path = Path(path)
    tokens: list[str] = []
    with path.open() as handle:
        for line in handle:
            tokens += line.split("#", 1)[0].split()
            if len(tokens) >= 2:
                break
    if not tokens or not tokens[0].upper().endswith("OFF"):
        raise ValueError(f"{path.name}: not an OFF file (the header must start with 'OFF')")
    try:
        return int(tokens[1])
    except (ValueError, IndexError):
        raise ValueError(f"{path.name}: cannot read the vertex count from the OFF header") from None


# -- writing -----------------------------------------------------------------


def save_mesh(
    path: str | Path,
    mesh: MeshLike,
    *,
    vertex_colors: np.ndarray | None = None,
    vertex_data: dict[str, np.ndarray] | None = None,
) -> Path:
    """Write a mesh; OFF and PLY keep full float64 precision.

    Parameters
    ----------
    path : str or Path
        Output file; the format follows the suffix (``.off``, ``.ply``, ``.obj``, ``.stl``).
    mesh : Mesh, (V, F) pair, trimesh.Trimesh or PointCloud
        The mesh to write (a cloud: its points and local triangulation, by
        :func:`albo.as_mesh`).
    vertex_colors : ndarray of uint8, shape (n, 3) or (n, 4), optional
        Per-vertex RGB(A) colors (PLY only).
    vertex_data : dict of str to ndarray, shape (n,), optional
        Named per-vertex scalars written as float64 PLY properties (PLY only).

    Returns
    -------
    Path
        The path written.

    """
    mesh = as_mesh(mesh)
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in WRITE_FORMATS:
        raise ValueError(f"cannot write {suffix!r}; albo writes {', '.join(WRITE_FORMATS)}")
    if (vertex_colors is not None or vertex_data) and suffix != ".ply":
        raise ValueError("per-vertex colors and data can only be written to .ply")
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as temporary:
        if suffix == ".off":
            _write_off(temporary, mesh)
        elif suffix == ".ply":
            _write_ply(temporary, mesh, vertex_colors, vertex_data or {})
        else:
            import trimesh

            trimesh.Trimesh(mesh.vertices, mesh.faces, process=False).export(temporary)
    return path


def _write_off(path: Path, mesh: Mesh) -> None:
    with path.open("w", encoding="ascii") as out:
        out.write(f"OFF\n{mesh.n_vertices} {mesh.n_faces} {len(mesh.edges)}\n")
        np.savetxt(out, mesh.vertices, fmt="%.17g")
        np.savetxt(out, np.column_stack([np.full(mesh.n_faces, 3), mesh.faces]), fmt="%d")


def _write_ply(
    path: Path, mesh: Mesh, colors: np.ndarray | None, data: dict[str, np.ndarray]
) -> None:
    n = mesh.n_vertices
    fields = [("x", "<f8"), ("y", "<f8"), ("z", "<f8")]
    if colors is not None:
        colors = np.asarray(colors)
        if colors.shape not in {(n, 3), (n, 4)}:
            raise ValueError(
                f"vertex_colors must have shape ({n}, 3) or ({n}, 4), got {colors.shape}"
            )
        channels = ("red", "green", "blue", "alpha")[: colors.shape[1]]
        fields += [(c, "u1") for c in channels]
    for name, values in data.items():
        if np.shape(values) != (n,):
            raise ValueError(f"vertex_data[{name!r}] must have shape ({n},)")
        if not name.isidentifier():
            raise ValueError(f"vertex_data name {name!r} must be a plain identifier")
        fields.append((name, "<f8"))
    vertex = np.empty(n, dtype=fields)
    vertex["x"], vertex["y"], vertex["z"] = mesh.vertices.T
    if colors is not None:
        for i, c in enumerate(channels):
            vertex[c] = colors[:, i]
    for name, values in data.items():
        vertex[name] = values
    face = np.empty(mesh.n_faces, dtype=[("n", "u1"), ("v", "<i4", (3,))])
    face["n"] = 3
    face["v"] = mesh.faces
    ply_types = {"<f8": "double", "u1": "uchar"}
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {n}"]
    header += [f"property {ply_types[t]} {name}" for name, t in fields]
    header += [
        f"element face {mesh.n_faces}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    with path.open("wb") as out:
        out.write(("\n".join(header) + "\n").encode("ascii"))
        out.write(vertex.tobytes())
        out.write(face.tobytes())


__all__ = [
    "READ_FORMATS",
    "SAMPLES",
    "WRITE_FORMATS",
    "load_mesh",
    "load_repaired",
    "mesh_file",
    "off_vertex_count",
    "parse_mesh",
    "sample_path",
    "save_mesh",
]
