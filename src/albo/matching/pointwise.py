"""Point-to-point maps from functional maps and back, and ZoomOut refinement (Melzi et al. 2019).

A point map is given, like every correspondence in albo, from the target Y to the source X:
``p2p[i]`` is the vertex of X matched to vertex i of Y.
"""

from __future__ import annotations

import numpy as np
from sklearn.neighbors import NearestNeighbors
from threadpoolctl import threadpool_limits

from albo.matching.fmap import FunctionalMap
from albo.matching.nearest import farthest_point_sampling
from albo.matching.shape import SpectralShape
from albo.mesh import MeshLike, as_mesh

__all__ = [
    "ZOOMOUT_STEPS",
    "fmap_from_pointwise",
    "pointwise_map",
    "zoomout",
    "zoomout_samples",
]

ZOOMOUT_STEPS = 15
"""Default number of ZoomOut iterations (one basis function more on each side per step)."""


def _matrix(fmap: FunctionalMap | np.ndarray) -> np.ndarray:
    matrix = fmap.matrix if isinstance(fmap, FunctionalMap) else np.asarray(fmap, float)
    if matrix.ndim != 2 or not np.all(np.isfinite(matrix)):
        raise ValueError(f"a functional map is a finite (k_y, k_x) matrix, got {matrix.shape}")
    return matrix


def _nearest_rows(reference: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Index of the nearest row of ``reference`` for each row of ``query`` (exhaustive L2)."""
    search = NearestNeighbors(n_neighbors=1, algorithm="brute").fit(reference)
    return search.kneighbors(np.ascontiguousarray(query), return_distance=False)[:, 0]


def pointwise_map(
    fmap: FunctionalMap | np.ndarray,
    x: SpectralShape,
    y: SpectralShape,
    *,
    fixed: np.ndarray | None = None,
) -> np.ndarray:
    """Nearest neighbours in the aligned spectral embedding: vertex of X for each vertex of Y.

    Vertex i of Y is matched to the vertex j of X whose row of Φₓ Cᵀ (X's basis carried to
    Y's by the map) is nearest to row i of Φ_y (Euclidean, exhaustive: scikit-learn's
    chunked brute-force search, as pyFM's above 8 dimensions). In the 35–50 dimensions of a
    map a k-d tree is far slower: one query on horse0 → horse5 took 96 s (k = 35) and 170 s
    (k = 50) with SciPy's ``cKDTree`` against 8.2 s and 10.0 s (loaded machine, same
    answers).

    Parameters
    ----------
    fmap : FunctionalMap or ndarray, shape (k_y, k_x)
    x, y : SpectralShape
        Source and target, with at least k_x and k_y eigenpairs.
    fixed : ndarray of int, shape (L, 2), optional
        Landmarks (i_x, i_y): vertex i_y is matched to i_x whatever the embedding says.

    Returns
    -------
    ndarray of int64, shape (n_y,)
    """
    matrix = _matrix(fmap)
    k_y, k_x = matrix.shape
    p2p = _nearest_rows(x.basis(k_x) @ matrix.T, y.basis(k_y)).astype(np.int64)
    if fixed is not None and len(fixed):
        p2p[fixed[:, 1]] = fixed[:, 0]
    return p2p


def fmap_from_pointwise(
    p2p: np.ndarray, x: SpectralShape, y: SpectralShape, *, k_x: int, k_y: int | None = None
) -> FunctionalMap:
    """The functional map C = Φ_yᵀ M_y Π Φₓ of a point map Π (Y → X).

    Parameters
    ----------
    p2p : array_like of int, shape (n_y,)
        Vertex of X for every vertex of Y.
    x, y : SpectralShape
    k_x : int
        Source basis size.
    k_y : int, optional
        Target basis size (default k_x).

    Returns
    -------
    FunctionalMap
        Shape (k_y, k_x).
    """
    k_y = k_x if k_y is None else k_y
    p2p = np.asarray(p2p)
    if p2p.shape != (y.mesh.n_vertices,) or not np.issubdtype(p2p.dtype, np.integer):
        raise ValueError(
            f"a point map Y → X holds one integer per vertex of Y ({y.mesh.n_vertices}), "
            f"got {p2p.dtype} of shape {p2p.shape}"
        )
    if p2p.size and (p2p.min() < 0 or p2p.max() >= x.mesh.n_vertices):
        raise ValueError(f"point map entries must be vertices of X in [0, {x.mesh.n_vertices})")
    pulled_back = x.basis(k_x)[p2p]
    matrix = y.basis(k_y).T @ (y.mass @ pulled_back)
    return FunctionalMap(matrix, {"k_x": k_x, "k_y": k_y, "from": "pointwise"})


def zoomout_samples(x: MeshLike, y: MeshLike, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """The vertices a subsampled ZoomOut iterates on: farthest-point samples of X and of Y.

    Parameters
    ----------
    x, y : Mesh-like
        Source and target meshes.
    samples : int
        Samples per shape (≥ 1); a shape with at most that many referenced vertices keeps
        them all.

    Returns
    -------
    sub_x, sub_y : ndarray of int64, shapes (s_x,), (s_y,)
        :func:`~albo.matching.farthest_point_sampling` from the vertex farthest from the
        centroid of the referenced vertices: the same points whatever the vertex order, so
        that a shape and a reordered copy of it get the same samples.
    """
    if samples < 1:
        raise ValueError(f"zoomout needs samples ≥ 1 (vertices per shape), got {samples}")
    chosen = []
    for mesh in (as_mesh(x), as_mesh(y)):
        referenced = np.unique(mesh.faces)
        if samples >= len(referenced):
            chosen.append(referenced.astype(np.int64))
        else:
            points = mesh.vertices[referenced]
            outermost = np.argmax(np.sum((points - points.mean(axis=0)) ** 2, axis=1))
            chosen.append(farthest_point_sampling(mesh, samples, first=referenced[outermost]))
    return chosen[0], chosen[1]


def zoomout(
    fmap: FunctionalMap | np.ndarray,
    x: SpectralShape,
    y: SpectralShape,
    *,
    steps: int = ZOOMOUT_STEPS,
    step: int = 1,
    samples: int | None = None,
    fixed: np.ndarray | None = None,
) -> FunctionalMap:
    """ZoomOut: alternate point map and functional map while the bases grow by ``step``.

    Each iteration takes the point map of the current C (:func:`pointwise_map`) and
    converts it back (:func:`fmap_from_pointwise`) with ``step`` more functions on each
    side, so a (k_y, k_x) map becomes (k_y + steps·step, k_x + steps·step).

    With ``samples``, the iterations run on farthest-point samples of both shapes
    (:func:`zoomout_samples`; the speed-up of Melzi et al. 2019): each sample of Y is matched to the
    nearest sample of X in the aligned embedding, and C is the least-squares solution of
    Φ_y[sub_y] C = Φₓ[sub_x][matches] (the mass matrix does not apply to a subsample). Each
    search then costs samples² instead of n_x·n_y; the accuracy it keeps is measured in
    ``docs/matching.md``.

    Parameters
    ----------
    fmap : FunctionalMap or ndarray, shape (k_y, k_x)
        The initial map.
    x, y : SpectralShape
        Source and target, with at least k + steps·step eigenpairs each.
    steps : int, default 15
        Number of iterations (0 returns the initial map).
    step : int, default 1
        Basis growth per iteration.
    samples : int, optional
        Iterate on this many farthest-point samples per shape; default all vertices.
    fixed : ndarray of int, shape (L, 2), optional
        Landmarks (i_x, i_y) whose rows of every point map are fixed (and which join the
        samples of a subsampled ZoomOut).

    Returns
    -------
    FunctionalMap
        ``params`` add ``zoomout`` (steps, step, samples) to those of the initial map.
    """
    matrix = _matrix(fmap)
    if steps < 0 or step < 1:
        raise ValueError(f"zoomout needs steps ≥ 0 and step ≥ 1, got {steps} and {step}")
    k_y, k_x = matrix.shape
    basis_x, basis_y = x.basis(k_x + steps * step), y.basis(k_y + steps * step)  # or raise
    if samples is None:
        for iteration in range(1, steps + 1):
            p2p = pointwise_map(matrix, x, y, fixed=fixed)
            matrix = fmap_from_pointwise(
                p2p, x, y, k_x=k_x + iteration * step, k_y=k_y + iteration * step
            ).matrix
    elif steps:
        sub_x, sub_y = zoomout_samples(x.mesh, y.mesh, samples)
        n_fixed = 0 if fixed is None else len(fixed)
        if fixed is not None and n_fixed:
            # the landmarks are the last samples, matched to each other
            sub_x, sub_y = np.r_[sub_x, fixed[:, 0]], np.r_[sub_y, fixed[:, 1]]
        basis_x, basis_y = basis_x[sub_x], basis_y[sub_y]
        # problems this small run slower on several threads, much slower on a busy machine
        with threadpool_limits(limits=1):
            for iteration in range(1, steps + 1):
                matches = _nearest_rows(
                    basis_x[:, : matrix.shape[1]] @ matrix.T, basis_y[:, : matrix.shape[0]]
                )
                if n_fixed:
                    matches[-n_fixed:] = np.arange(len(sub_x) - n_fixed, len(sub_x))
                new_x, new_y = k_x + iteration * step, k_y + iteration * step
                solution = np.linalg.lstsq(basis_y[:, :new_y], basis_x[matches, :new_x], rcond=None)
                matrix = solution[0]
    params = dict(fmap.params) if isinstance(fmap, FunctionalMap) else {}
    params.update(
        k_x=matrix.shape[1],
        k_y=matrix.shape[0],
        zoomout={"steps": steps, "step": step, "samples": samples},
        **({"landmarks_fixed": len(fixed)} if fixed is not None and len(fixed) else {}),
    )
    return FunctionalMap(matrix, params)
