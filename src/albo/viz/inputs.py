"""What ``albo view`` reads: meshes, and albo's result files assigned to them.

A result file belongs to the mesh named before it (``a.off a_spectrum.npz b.off
b_spectrum.npz``); a point map (``albo match``'s CSV) belongs to the first two meshes
(SOURCE, TARGET). Every file is checked (it exists, its kind is known, its length
matches its mesh) before any page is built; :class:`ViewInputError` names the file and
the problem.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from albo.mesh import Mesh

__all__ = [
    "MESH_SUFFIXES",
    "ShapeInputs",
    "ViewInputError",
    "ViewInputs",
    "ply_vertex_properties",
    "read_inputs",
]

MESH_SUFFIXES = (".off", ".obj", ".ply", ".stl")
"""Files read as a new shape (PLY vertex properties such as kmin/kmax or heat come along)."""

_GEOMETRY = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue", "alpha"}


class ViewInputError(ValueError):
    """An input file ``albo view`` cannot show: missing, of an unknown kind, or of another mesh."""


@dataclass
class ShapeInputs:
    """One shape of the page and the results read for it.

    Attributes
    ----------
    mesh : Mesh
    properties : dict of str to ndarray, shape (n,)
        Per-vertex float properties of its PLY file (``kmin``, ``kmax``, ``heat`` ...).
    results : list of (Path, object)
        Spectrum, RegionSet or Curvature objects read from the files that follow it.
    """

    mesh: Mesh
    properties: dict[str, np.ndarray] = field(default_factory=dict)
    results: list[tuple[Path, Any]] = field(default_factory=list)


@dataclass
class ViewInputs:
    """Everything named on the command line: the shapes and the point maps between them."""

    shapes: list[ShapeInputs]
    matches: list[tuple[Path, np.ndarray]]


def read_inputs(specs: list[str]) -> ViewInputs:
    """Read meshes and result files, each result attached to the mesh before it.

    Parameters
    ----------
    specs : list of str
        Paths (or ``sample:NAME``), in command-line order.

    Returns
    -------
    ViewInputs

    Raises
    ------
    ViewInputError
        For a missing file, a result before any mesh, a file of unknown kind, a point
        map without two meshes before it, or a result whose length is not its mesh's.
    """
    from albo.datasets import sample_path

    paths = [sample_path(s.split(":", 1)[1]) if s.startswith("sample:") else Path(s) for s in specs]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise ViewInputError(f"no such file: {', '.join(missing)}")
    shapes: list[ShapeInputs] = []
    matches: list[tuple[Path, np.ndarray]] = []
    for path in paths:
        suffix = path.suffix.lower()
        if suffix in MESH_SUFFIXES:
            shapes.append(_read_shape(path))
        elif not shapes:
            raise ViewInputError(f"{path}: name the mesh first; a result file follows its mesh")
        elif suffix == ".csv":
            matches.append((path, _read_matches(path, shapes)))
        elif suffix == ".npz":
            shapes[-1].results.append((path, _read_result(path)))
        else:
            raise ViewInputError(
                f"{path}: unknown input; give meshes ({', '.join(MESH_SUFFIXES)}), albo "
                "result files (.npz of albo spectrum/segment/curvature) or albo match's .csv"
            )
    return ViewInputs(shapes, matches)


def _read_shape(path: Path) -> ShapeInputs:
    from albo.io import load_mesh

    mesh = load_mesh(path)
    properties = ply_vertex_properties(path) if path.suffix.lower() == ".ply" else {}
    for name, values in properties.items():
        if len(values) != mesh.n_vertices:
            raise ViewInputError(
                f"{path}: property {name!r} has {len(values)} values for {mesh.n_vertices} vertices"
            )
    return ShapeInputs(mesh, properties)


def ply_vertex_properties(path: str | Path) -> dict[str, np.ndarray]:
    """The per-vertex scalar properties of a PLY file other than position, normal, colour.

    Parameters
    ----------
    path : str or Path
        A PLY file (``albo curvature``'s ``kmin``/``kmax``, ``albo heat``'s ``heat``,
        ``albo segment``'s ``region``, ``albo match``'s ``match``).

    Returns
    -------
    dict of str to ndarray, shape (n,)
        In the file's order, as float64.
    """
    import trimesh

    loaded = trimesh.load(str(path), process=False)
    raw = getattr(loaded, "metadata", {}).get("_ply_raw", {})
    data = raw.get("vertex", {}).get("data")
    if data is None or data.dtype.names is None:
        return {}
    return {
        name: np.asarray(data[name], dtype=np.float64).ravel()
        for name in data.dtype.names
        if name not in _GEOMETRY and data[name].ndim == 1
    }


def _read_result(path: Path) -> Any:
    from albo.curvature import load_curvature
    from albo.regions.regionset import RegionSet
    from albo.spectrum import Spectrum

    try:
        with np.load(path, allow_pickle=False) as archive:
            keys = set(archive.files)
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ViewInputError(f"{path}: not an .npz archive ({type(exc).__name__})") from None
    if {"values", "vectors", "residuals", "params"} <= keys:
        return Spectrum.load(path)
    if "region_vertices" in keys:
        return RegionSet.load(path)  # checked against the mesh when its field is built
    if {"kmin", "kmax"} <= keys:
        return load_curvature(path)
    if "matrix" in keys:
        raise ViewInputError(f"{path}: a functional map; give albo match's point-map CSV instead")
    raise ViewInputError(
        f"{path}: not an albo spectrum, segment or curvature file (keys {sorted(keys)})"
    )


def _read_matches(path: Path, shapes: list[ShapeInputs]) -> np.ndarray:
    if len(shapes) != 2:
        raise ViewInputError(
            f"{path}: a point map needs exactly two meshes before it (SOURCE TARGET), "
            f"got {len(shapes)}"
        )
    source, target = (s.mesh for s in shapes)
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=1, dtype=np.int64, ndmin=2)
    except ValueError as exc:
        raise ViewInputError(
            f"{path}: not albo match's CSV (target_vertex,source_vertex): {exc}"
        ) from None
    if table.shape[1] != 2 or not np.array_equal(table[:, 0], np.arange(target.n_vertices)):
        raise ViewInputError(
            f"{path}: needs one row 'target_vertex,source_vertex' for each of the "
            f"{target.n_vertices} TARGET vertices in order, got {len(table)} rows: "
            "a map of another pair?"
        )
    if table[:, 1].min() < 0 or table[:, 1].max() >= source.n_vertices:
        raise ViewInputError(
            f"{path}: source vertices must lie in [0, {source.n_vertices - 1}]: "
            "a map of another pair?"
        )
    return table[:, 1]
