"""Point-to-point maps from functional maps and back, and ZoomOut refinement (Melzi et al. 2019).

A point map is given, like every correspondence in albo, from the target Y to the source X:
``p2p[i]`` is the vertex of X matched to vertex i of Y.
"""

from __future__ import annotations

import numpy as np
from sklearn.neighbors import NearestNeighbors

from albo.matching.fmap import FunctionalMap
from albo.matching.shape import SpectralShape

__all__ = ["ZOOMOUT_STEPS", "fmap_from_pointwise", "pointwise_map", "zoomout"]

ZOOMOUT_STEPS = 15
"""Default number of ZoomOut iterations (one basis function more on each side per step)."""


def _matrix(fmap: FunctionalMap | np.ndarray) -> np.ndarray:
    matrix = fmap.matrix if isinstance(fmap, FunctionalMap) else np.asarray(fmap, float)
    if matrix.ndim != 2 or not np.all(np.isfinite(matrix)):
        raise ValueError(f"a functional map is a finite (k_y, k_x) matrix, got {matrix.shape}")
    return matrix


def pointwise_map(
    fmap: FunctionalMap | np.ndarray, x: SpectralShape, y: SpectralShape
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

    Returns
    -------
    ndarray of int64, shape (n_y,)
    """
    matrix = _matrix(fmap)
    k_y, k_x = matrix.shape
    search = NearestNeighbors(n_neighbors=1, algorithm="brute").fit(x.basis(k_x) @ matrix.T)
    nearest = search.kneighbors(np.ascontiguousarray(y.basis(k_y)), return_distance=False)
    return nearest[:, 0].astype(np.int64)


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


def zoomout(
    fmap: FunctionalMap | np.ndarray,
    x: SpectralShape,
    y: SpectralShape,
    *,
    steps: int = ZOOMOUT_STEPS,
    step: int = 1,
) -> FunctionalMap:
    """ZoomOut: alternate point map and functional map while the bases grow by ``step``.

    Each iteration takes the point map of the current C (:func:`pointwise_map`) and
    converts it back (:func:`fmap_from_pointwise`) with ``step`` more functions on each
    side, so a (k_y, k_x) map becomes (k_y + steps·step, k_x + steps·step).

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

    Returns
    -------
    FunctionalMap
        ``params`` add ``zoomout`` (steps, step) to those of the initial map.
    """
    matrix = _matrix(fmap)
    if steps < 0 or step < 1:
        raise ValueError(f"zoomout needs steps ≥ 0 and step ≥ 1, got {steps} and {step}")
    k_y, k_x = matrix.shape
    x.basis(k_x + steps * step), y.basis(k_y + steps * step)  # enough eigenpairs, or raise
    for iteration in range(1, steps + 1):
        p2p = pointwise_map(matrix, x, y)
        matrix = fmap_from_pointwise(
            p2p, x, y, k_x=k_x + iteration * step, k_y=k_y + iteration * step
        ).matrix
    params = dict(fmap.params) if isinstance(fmap, FunctionalMap) else {}
    params.update(k_x=matrix.shape[1], k_y=matrix.shape[0], zoomout={"steps": steps, "step": step})
    return FunctionalMap(matrix, params)
