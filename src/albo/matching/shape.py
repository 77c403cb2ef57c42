"""A shape as functional maps see it: mesh, mass matrix and eigenbasis of one operator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from albo.mesh import Mesh, MeshLike, as_mesh
from albo.operators import OperatorLike, as_operator
from albo.spectrum import Spectrum, eigen

__all__ = ["SpectralShape", "spectral_shape"]


@dataclass(frozen=True, eq=False)
class SpectralShape:
    """The eigenbasis of an operator on a mesh, with the mass matrix that makes it orthonormal.

    Attributes
    ----------
    mesh : Mesh
        The shape (n vertices); its faces give the gradients of the orientation term. A
        point cloud given here is replaced by its local triangulation (:func:`albo.as_mesh`).
    spectrum : Spectrum
        Eigenpairs S φ = λ M φ, ascending; ``spectrum.vectors`` (n, k) is M-orthonormal.
    mass : scipy.sparse.csr_matrix, shape (n, n)
        The mass matrix M of the operator (units length²).
    """

    mesh: Mesh
    spectrum: Spectrum
    mass: sp.csr_matrix

    def __post_init__(self) -> None:
        object.__setattr__(self, "mesh", as_mesh(self.mesh))  # a point cloud: its triangulation
        n = self.mesh.n_vertices
        if self.spectrum.n != n or self.mass.shape != (n, n):
            raise ValueError(
                f"SpectralShape: the mesh has {n} vertices but the spectrum has "
                f"{self.spectrum.n} rows and the mass matrix shape {self.mass.shape}"
            )

    @property
    def area(self) -> float:
        """Total area 1ᵀ M 1 (length²)."""
        return float(self.mass.sum())

    @property
    def vertex_areas(self) -> np.ndarray:
        """Row sums of M, shape (n,) (length²)."""
        return np.asarray(self.mass.sum(axis=1)).ravel()

    def basis(self, k: int) -> np.ndarray:
        """The first ``k`` eigenvectors, shape (n, k); raises if fewer were computed."""
        if not 1 <= k <= self.spectrum.k:
            raise ValueError(
                f"a basis of {k} functions needs k ≤ {self.spectrum.k} computed eigenpairs "
                f"on {self.mesh.name or 'the shape'}: compute more eigenpairs"
            )
        return self.spectrum.vectors[:, :k]

    def project(self, functions: np.ndarray, k: int) -> np.ndarray:
        """Coefficients Φₖᵀ M f of functions (n, p) on the first k eigenvectors, shape (k, p)."""
        return self.basis(k).T @ (self.mass @ functions)


def spectral_shape(mesh: MeshLike, op: OperatorLike, k: int, **eigen_options: Any) -> SpectralShape:
    """Compute ``k`` eigenpairs of ``op`` on ``mesh`` (:func:`albo.eigen`) and bundle them.

    Parameters
    ----------
    mesh : Mesh-like
        The shape the operator was built on.
    op : Operator or (S, M) pair
        Any albo operator (``albo.laplacian``, ``albo.anisotropic_laplacian``, ...).
    k : int
        Number of eigenpairs.
    **eigen_options
        Passed to :func:`albo.eigen` (``tol``, ``solver``, ...).

    Returns
    -------
    SpectralShape
    """
    op = as_operator(op)
    return SpectralShape(as_mesh(mesh), eigen(op, k, **eigen_options), sp.csr_matrix(op.mass))
