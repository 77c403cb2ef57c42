"""Reading point clouds (issue 20).

Formats
-------
- ``.ply`` with vertices only (ASCII or binary, through trimesh, order kept); ``nx ny nz``
  vertex properties, when present, become the cloud's normals.
- ``.xyz``, ``.pts``, ``.txt``: whitespace-separated columns, one point per line, 3 (x y z)
  or 6 (x y z nx ny nz) numbers; ``#`` comments and blank lines are skipped, and a first
  line holding a single integer (the point count some ``.pts`` writers put there) is read
  as a count and checked.
- ``.npy``: an (n, 3) or (n, 6) array.
- any mesh file albo reads (``.off``, ``.obj``, ``.ply``, ``.stl``) with ``as_points=True``:
  its vertices, in file order, faces ignored.

Every problem is a :class:`~albo.MeshError` naming the file (and the line for text), then
the cloud is checked by :func:`albo.point_validation.check_points`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from albo.io.meshes import READ_FORMATS, parse_mesh
from albo.mesh import MeshError
from albo.point_validation import check_points
from albo.points import DEFAULT_NEIGHBORS, PointCloud

__all__ = ["POINT_FORMATS", "TEXT_POINT_FORMATS", "is_point_file", "load_points"]

TEXT_POINT_FORMATS = (".xyz", ".pts", ".txt")
POINT_FORMATS = (".ply", *TEXT_POINT_FORMATS, ".npy")


def is_point_file(path: str | Path) -> bool:
    """Whether the file holds a point cloud: a text or ``.npy`` cloud, or a PLY without faces."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix in (*TEXT_POINT_FORMATS, ".npy"):
        return True
    return suffix == ".ply" and path.is_file() and _ply_face_count(path) == 0


def _ply_face_count(path: Path) -> int | None:
    """The face count a PLY header declares (0 without a face element), None if unreadable."""
    with path.open("rb") as handle:
        header = handle.read(4096).split(b"end_header", 1)[0]
    for line in header.decode("ascii", errors="replace").splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[:2] == ["element", "face"]:
            return int(parts[2]) if parts[2].isdigit() else None
    return 0


def _columns(values: np.ndarray, path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    if values.ndim != 2 or values.shape[1] not in (3, 6):
        raise MeshError(
            f"{path.name}: expected 3 columns (x y z) or 6 (x y z nx ny nz), got shape "
            f"{values.shape}; keep only those columns"
        )
    return values[:, :3], (values[:, 3:] if values.shape[1] == 6 else None)


def _read_text(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    rows: list[list[str]] = []
    numbers: list[int] = []
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        tokens = line.split("#", 1)[0].split()
        if tokens:
            rows.append(tokens)
            numbers.append(number)
    declared = None
    if rows and len(rows[0]) == 1 and rows[0][0].isdigit():
        declared = int(rows[0][0])
        rows, numbers = rows[1:], numbers[1:]
    if not rows:
        raise MeshError(f"{path.name}: no points in the file")
    width = len(rows[0])
    for tokens, number in zip(rows, numbers, strict=True):
        if len(tokens) != width or width not in (3, 6):
            raise MeshError(
                f"{path.name}, line {number}: {len(tokens)} columns; every line needs 3 "
                "numbers (x y z) or 6 (x y z nx ny nz), all lines alike"
            )
    try:
        values = np.array(rows, dtype=np.float64)
    except ValueError:
        for tokens, number in zip(rows, numbers, strict=True):
            try:
                np.array(tokens, dtype=np.float64)
            except ValueError:
                raise MeshError(
                    f"{path.name}, line {number}: not a number in {' '.join(tokens)!r}"
                ) from None
        raise
    if declared is not None and declared != len(values):
        raise MeshError(
            f"{path.name}: the first line declares {declared} points but {len(values)} follow; "
            "the file is truncated or the first line is not a count"
        )
    return _columns(values, path)


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None]:
    import trimesh

    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many types on malformed files
        raise MeshError(f"{path.name}: could not be parsed as PLY: {exc}") from None
    points = np.asarray(getattr(loaded, "vertices", np.zeros((0, 3))), dtype=np.float64)
    raw = getattr(loaded, "metadata", {}).get("_ply_raw", {}).get("vertex", {}).get("data")
    names = raw.dtype.names if hasattr(raw, "dtype") else tuple(raw or ())
    normals = None
    if raw is not None and all(name in names for name in ("nx", "ny", "nz")):
        normals = np.stack([np.asarray(raw[name], dtype=np.float64) for name in "nx ny nz".split()])
        normals = normals.reshape(3, -1).T
    return points, normals


def _read(path: Path, as_points: bool) -> tuple[np.ndarray, np.ndarray | None]:
    suffix = path.suffix.lower()
    if suffix == ".ply" and not as_points:
        faces = _ply_face_count(path)
        if faces:
            raise MeshError(
                f"{path.name}: a mesh with {faces} faces; load it with albo.load_mesh, or as "
                "points with as_points=True (--as-points)"
            )
        return _read_ply(path)
    if suffix in READ_FORMATS:
        if not as_points:
            raise MeshError(
                f"{path.name}: a mesh file; load it with albo.load_mesh, or its vertices as "
                "points with as_points=True (--as-points)"
            )
        return parse_mesh(path).vertices, None
    if suffix == ".npy":
        try:
            values = np.load(path, allow_pickle=False)
        except ValueError as exc:
            raise MeshError(f"{path.name}: not a plain .npy array: {exc}") from None
        return _columns(np.asarray(values, dtype=np.float64), path)
    if suffix in TEXT_POINT_FORMATS:
        return _read_text(path)
    raise MeshError(
        f"{path.name}: unsupported point-cloud format {suffix!r}; albo reads "
        f"{', '.join(POINT_FORMATS)} and, with as_points=True, {', '.join(READ_FORMATS)}"
    )


def load_points(
    path: str | Path,
    *,
    neighbors: int = DEFAULT_NEIGHBORS,
    as_points: bool = False,
    smooth: int = 0,
) -> PointCloud:
    """Load a point cloud, check it, and keep its point order.

    Parameters
    ----------
    path : str or Path
        ``.ply`` (vertices only), ``.xyz`` / ``.pts`` / ``.txt``, ``.npy``, or with
        ``as_points`` any mesh file albo reads (module notes).
    neighbors : int, default 30
        k of the cloud's neighbourhoods (:class:`~albo.points.PointCloud`).
    as_points : bool, default False
        Read a mesh file's vertices as the points (faces ignored).
    smooth : int, default 0
        Jet-smoothing passes before the estimates (:class:`~albo.points.PointCloud`).

    Returns
    -------
    PointCloud
        Named after the file stem.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    MeshError
        If it cannot be parsed or the cloud has a fatal problem
        (:func:`albo.point_validation.validate_points`); tolerable ones warn.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not a point-cloud file")
    if not path.is_file():
        raise FileNotFoundError(f"no such point-cloud file: {path}")
    if path.stat().st_size == 0:
        raise MeshError(f"{path.name}: the file is empty")
    points, normals = _read(path, as_points)
    cloud = PointCloud(points, normals, neighbors, name=path.stem, smooth=smooth)
    check_points(cloud, path.name)
    return cloud
