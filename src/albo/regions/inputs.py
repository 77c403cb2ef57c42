"""Inputs shared by the region detectors: vertex areas and checked function values."""

from __future__ import annotations

from typing import TypeAlias, cast

import numpy as np
import scipy.sparse as sp
from numpy.typing import ArrayLike

from albo.mesh import Mesh

__all__ = ["AreasLike", "function_values", "vertex_areas"]

AreasLike: TypeAlias = "sp.spmatrix | sp.sparray | ArrayLike | None"
"""The ``areas=`` of every detector: a lumped mass (n, n), a vector (n,), or None."""


def vertex_areas(mesh: Mesh, areas: AreasLike = None) -> np.ndarray:
    """Vertex areas (n,): a lumped mass's diagonal, a vector, or the mesh's barycentric areas.

    Parameters
    ----------
    mesh : Mesh
        The mesh (n vertices).
    areas : sparse matrix (n, n) or array_like (n,), optional
        A lumped mass matrix (its diagonal is taken) or the areas themselves (mesh units
        squared); default ``mesh.vertex_areas``.

    Returns
    -------
    ndarray, shape (n,), float64
        Finite positive areas.

    Raises
    ------
    ValueError
        On a wrong shape or a non-finite or non-positive area (saying what to pass).
    """
    if areas is None:
        default = mesh.vertex_areas
        if np.any(default <= 0):
            raise ValueError(
                f"{int(np.sum(default <= 0))} vertices have zero area (unreferenced or only in "
                "degenerate faces); load the mesh with albo.load_repaired(path) or pass areas="
            )
        return default
    if sp.issparse(areas):  # a lumped mass: its diagonal
        areas = cast("sp.spmatrix", areas).diagonal()
    values = np.asarray(areas, dtype=np.float64)
    if values.shape != (mesh.n_vertices,):
        raise ValueError(
            f"areas must be an (n, n) lumped mass or an (n,) vector with n = {mesh.n_vertices}, "
            f"got shape {values.shape}"
        )
    if not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise ValueError("vertex areas (mass diagonal) must be finite and positive")
    return values


def function_values(values: ArrayLike, count: int, what: str) -> np.ndarray:
    """``values`` as a float64 vector of shape (count,); ValueError if not, or not finite."""
    values = np.asarray(values, dtype=np.float64)
    if values.shape != (count,):
        raise ValueError(f"{what} must have shape ({count},), got {values.shape}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{what} contains NaN or infinite values")
    return values
