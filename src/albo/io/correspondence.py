"""Reading ground-truth correspondence files.

Formats
-------
- SHREC'10 ``.labels``: one 1-based null vertex per line of the deformed shape.
- KIDS / SHREC'16 topology ``_ref.txt``: 1-based ``i j`` pairs (deformed vertex, null
  vertex); trailing vertices without a match may be left out.
- SHREC'16 partial ``.baryc_gt``: ``t w1 w2 w3`` per deformed vertex, ``t`` a 1-based null
  face and ``w`` barycentric weights of its corners (:class:`Barycentric`).

:func:`read_correspondence` picks the reader from the file name. Every problem becomes an
error naming the file and what to do (:class:`CorrespondenceError` or
:class:`~albo.MeshError` for unusable content, ``ValueError`` for a row count that does not
fit the mesh).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from albo.mesh import MeshError

__all__ = [
    "BARYCENTRIC_SUFFIX",
    "WEIGHT_TOLERANCE",
    "Barycentric",
    "CorrespondenceError",
    "load_labels",
    "load_ref",
    "read_barycentric",
    "read_correspondence",
    "remap_labels",
]


BARYCENTRIC_SUFFIX = ".baryc_gt"
"""Suffix of SHREC'16 partial ground truths (``t w1 w2 w3`` per vertex, ``t`` 1-based)."""
WEIGHT_TOLERANCE = 1e-4
"""Largest accepted |w1 + w2 + w3 − 1| and negative weight in a ``.baryc_gt`` file (the
benchmark's files are within 1e-8)."""


@dataclass(frozen=True, eq=False)
class Barycentric:
    """A point on the null surface for every deformed vertex, in barycentric coordinates.

    Attributes
    ----------
    corners : ndarray of int64, shape (n_deformed, 3)
        Null vertices of the triangle each point lies in (−1 where the null's repair
        removed the vertex).
    weights : ndarray of float64, shape (n_deformed, 3)
        Barycentric weights of the three corners (non-negative, sum 1).
    """

    corners: np.ndarray
    weights: np.ndarray

    def labels(self) -> np.ndarray:
        """Vertex-to-vertex ground truth: the corner of largest weight.

        Returns
        -------
        ndarray of int64, shape (n_deformed,)
            0-based null vertex of every deformed vertex (−1 = removed by repair).
        """
        return self.corners[np.arange(len(self.corners)), np.argmax(self.weights, axis=1)]

    def points(self, null_vertices: np.ndarray) -> np.ndarray:
        """The points on the null surface, ``sum_i w_i V_null[corner_i]``.

        Parameters
        ----------
        null_vertices : ndarray, shape (n_null, 3)
            Vertex positions of the null shape the corners index.

        Returns
        -------
        ndarray of float64, shape (n_deformed, 3)
            In the null shape's units.

        Raises
        ------
        ValueError
            When a corner was removed by the null's repair (its point is undefined).
        """
        if self.corners.size and self.corners.min() < 0:
            missing = int(np.count_nonzero(np.any(self.corners < 0, axis=1)))
            raise ValueError(
                f"{missing} barycentric point(s) lie on null triangles whose vertices the "
                "repair removed; load without repair or drop them with labels() >= 0"
            )
        null_vertices = np.asarray(null_vertices, dtype=np.float64)
        return np.einsum("ij,ijk->ik", self.weights, null_vertices[self.corners])

    def remap(self, null_map: np.ndarray, deformed_map: np.ndarray) -> Barycentric:
        """Carry the points through the index maps of :func:`albo.io.load_repaired`.

        Parameters
        ----------
        null_map, deformed_map : ndarray of int64, shapes (n_null_file,), (n_deformed_file,)
            Index of each file vertex in the repaired mesh (−1 = removed).

        Returns
        -------
        Barycentric
            Rows of the kept deformed vertices, corners in repaired null indices.
        """
        kept = deformed_map >= 0
        return Barycentric(null_map[self.corners[kept]], self.weights[kept])


def load_labels(path: str | Path, n_null: int | None = None) -> np.ndarray:
    """Read a SHREC'10 ``.labels`` file: one 1-based null-shape vertex per line.

    Parameters
    ----------
    path : str or Path
        The labels file of a transformed shape ``X.T.s.off``.
    n_null : int, optional
        Number of vertices of the null shape, to check the range.

    Returns
    -------
    ndarray of int64, shape (n_Y,)
        ``labels[i]`` is the 0-based null vertex corresponding to vertex i.

    """
    path = Path(path)
    values = _read_int_table(path, 1, "a .labels file must hold one integer per line")
    return _check_indices(values.ravel() - 1, n_null, path)


def load_ref(path: str | Path, n_null: int | None = None) -> np.ndarray:
    """Read a SHREC'16 ``kidNN_ref.txt`` file of 1-based ``i j`` pairs.

    Parameters
    ----------
    path : str or Path
        Pairs of (vertex of kidNN, vertex of the null shape kid00), both 1-based.
    n_null : int, optional
        Number of vertices of the null shape, to check the range.

    Returns
    -------
    ndarray of int64, shape (n_Y,)
        ``labels[i]`` is the 0-based null vertex matched to vertex i of kidNN
        (−1 where the file gives none).

    """
    path = Path(path)
    pairs = _read_int_table(path, 2, "a _ref file must hold two integers per line")
    if pairs.shape[1] != 2:
        raise MeshError(f"{path.name}: expected two columns 'i j', got {pairs.shape[1]}")
    if pairs[:, 0].min() < 1:
        raise MeshError(f"{path.name}: indices are 1-based; found {pairs[:, 0].min()}")
    labels = np.full(int(pairs[:, 0].max()), -1, dtype=np.int64)
    labels[pairs[:, 0] - 1] = pairs[:, 1] - 1
    return _check_indices(labels, n_null, path, allow_missing=True)


class CorrespondenceError(MeshError):
    """A correspondence file (``.labels``, ``_ref.txt``) that cannot be used.

    A :class:`albo.MeshError` for compatibility; the command line reports it as an
    error about that file, not as an unusable mesh.
    """


def _read_int_table(path: Path, ndmin: Literal[1, 2], expectation: str) -> np.ndarray:
    """Read a whitespace table of integers, turning parse failures into MeshError."""
    if not path.is_file():
        raise FileNotFoundError(f"no such correspondence file: {path}")
    try:
        return np.loadtxt(path, dtype=np.int64, ndmin=ndmin)
    except ValueError as exc:
        raise CorrespondenceError(f"{path.name}: {expectation} ({exc})") from None


def _check_indices(
    labels: np.ndarray, n_null: int | None, path: Path, allow_missing: bool = False
) -> np.ndarray:
    low = -1 if allow_missing else 0
    if labels.size and labels.min() < low:
        raise CorrespondenceError(f"{path.name}: correspondence indices must be ≥ 1 (1-based)")
    if n_null is not None and labels.size and labels.max() >= n_null:
        raise CorrespondenceError(
            f"{path.name}: correspondence index {labels.max() + 1} exceeds the null shape's "
            f"{n_null} vertices; is this the right null shape?"
        )
    return labels


def read_correspondence(
    path: Path | None,
    n_deformed: int,
    n_null: int,
    deformed_name: str = "the deformed mesh",
    *,
    null_faces: np.ndarray | None = None,
) -> np.ndarray:
    """Ground-truth correspondence deformed → null from a ``.labels`` or ``_ref.txt`` file.

    Parameters
    ----------
    path : Path or None
        KIDS/SHREC'16 ``*_ref.txt`` file, SHREC'16 partial ``.baryc_gt`` file (needs
        ``null_faces``; see :func:`read_barycentric`), or any other name: SHREC'10
        ``.labels`` (1-based null vertex per line); None for one shared vertex order (the
        identity).
    n_deformed, n_null : int
        Vertex counts of the two files the correspondence refers to.
    deformed_name : str
        How an error message names the deformed mesh.
    null_faces : ndarray of int, shape (m, 3), optional
        Faces of the null file in file order, which a ``.baryc_gt`` file indexes.

    Returns
    -------
    ndarray of int64, shape (n_deformed,)
        0-based null vertex of every deformed vertex (−1 where a ``_ref.txt`` file gives
        no match; its trailing vertices without one may be left out of the file).
    """
    if path is None:
        return np.arange(n_deformed, dtype=np.int64)
    path = Path(path)
    if path.suffix == BARYCENTRIC_SUFFIX:
        if null_faces is None:
            raise ValueError(
                f"{path.name} gives null triangles, not vertices: pass the null shape's "
                "faces (null_faces=...) to read it"
            )
        barycentric = read_barycentric(path, null_faces, n_deformed, deformed_name=deformed_name)
        labels = barycentric.labels()
        if labels.max(initial=-1) >= n_null:
            raise ValueError(f"{path.name}: null_faces index beyond the null's {n_null} vertices")
    elif not path.name.endswith("_ref.txt"):
        labels = load_labels(path, n_null=n_null)
    else:
        labels = load_ref(path, n_null=n_null)
        if len(labels) < n_deformed:  # trailing vertices without a match
            labels = np.concatenate([labels, np.full(n_deformed - len(labels), -1, dtype=np.int64)])
    if len(labels) != n_deformed:
        raise ValueError(
            f"{path.name} has {len(labels)} entries but {deformed_name} has {n_deformed} vertices"
        )
    return labels


def read_barycentric(
    path: str | Path,
    null_faces: np.ndarray,
    n_deformed: int | None = None,
    *,
    deformed_name: str = "the deformed mesh",
) -> Barycentric:
    """Read a SHREC'16 partial ``.baryc_gt`` ground truth.

    Each row ``t w1 w2 w3`` belongs to one deformed vertex (in file order): ``t`` is the
    **1-based** index of a null face, ``w`` the barycentric weights of its three vertices
    in the face's order. The point is ``sum_i w_i V_null[F_null[t-1, i]]``.

    Parameters
    ----------
    path : str or Path
        The ``.baryc_gt`` file.
    null_faces : ndarray of int, shape (m, 3)
        Faces of the null file in file order (``albo.io.parse_mesh(null).faces``; not a
        repaired mesh, whose faces may be dropped or flipped).
    n_deformed : int, optional
        Vertex count of the deformed file, to check the row count.
    deformed_name : str
        How an error message names the deformed mesh.

    Returns
    -------
    Barycentric
        Corners in 0-based null file vertices.

    Raises
    ------
    FileNotFoundError
        When the file does not exist.
    MeshError
        When it is not four numeric columns, a ``t`` is not an integer in 1..m (a ``t``
        of 0, the mark of a 0-based file, is named as such), or weights are negative or
        do not sum to 1.
    ValueError
        When the row count differs from ``n_deformed``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no such correspondence file: {path}")
    try:
        table = np.loadtxt(path, dtype=np.float64, ndmin=2)
    except ValueError as exc:
        raise MeshError(
            f"{path.name}: a {BARYCENTRIC_SUFFIX} file must hold four numbers 't w1 w2 w3' "
            f"per line ({exc})"
        ) from None
    if table.shape[1] != 4 or not np.all(np.isfinite(table)):
        raise MeshError(
            f"{path.name}: expected four finite columns 't w1 w2 w3' per line, got "
            f"{table.shape[1]} columns"
        )
    if n_deformed is not None and len(table) != n_deformed:
        raise ValueError(
            f"{path.name} has {len(table)} rows but {deformed_name} has {n_deformed} vertices"
        )
    null_faces = np.asarray(null_faces, dtype=np.int64)
    n_faces = len(null_faces)
    triangles = table[:, 0]
    if np.any(triangles != np.round(triangles)):
        raise MeshError(f"{path.name}: the triangle column t holds non-integer values")
    if triangles.min() < 1:
        raise MeshError(
            f"{path.name}: triangle index {int(triangles.min())} found, but t is 1-based "
            f"(1..{n_faces}); is the file 0-based? Add 1 to the first column"
        )
    if triangles.max() > n_faces:
        raise MeshError(
            f"{path.name}: triangle index {int(triangles.max())} exceeds the null shape's "
            f"{n_faces} faces; is this the right null shape?"
        )
    weights = table[:, 1:]
    deviation = np.abs(weights.sum(axis=1) - 1)
    if weights.min() < -WEIGHT_TOLERANCE or deviation.max() > WEIGHT_TOLERANCE:
        row = int(
            np.argmax((weights.min(axis=1) < -WEIGHT_TOLERANCE) | (deviation > WEIGHT_TOLERANCE))
        )
        raise MeshError(
            f"{path.name}: line {row + 1} has weights {weights[row].tolist()}, not barycentric "
            f"(non-negative, sum 1 within {WEIGHT_TOLERANCE:g})"
        )
    return Barycentric(null_faces[triangles.astype(np.int64) - 1], weights)


def remap_labels(labels: np.ndarray, null_map: np.ndarray, deformed_map: np.ndarray) -> np.ndarray:
    """Carry labels between file vertices through the index maps of :func:`~albo.io.load_repaired`.

    ``labels`` (n_deformed_file,) gives the null file vertex of every deformed file vertex;
    the maps give each file vertex's index in the repaired mesh (−1 if removed). Returns
    the labels of the repaired deformed mesh's vertices in repaired null indices, a
    removed null vertex becoming −1.
    """
    kept = labels[deformed_map >= 0]
    return np.where(kept >= 0, null_map[kept], -1)
