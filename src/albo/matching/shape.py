"""A shape as functional maps see it: mesh, mass matrix and eigenbasis of one operator."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from albo.mesh import Mesh, MeshLike, as_mesh
from albo.operators import OperatorLike, as_operator
from albo.spectrum import Spectrum, eigen

__all__ = ["NORMALIZATIONS", "SpectralShape", "normalize_pair", "spectral_shape"]

NORMALIZATIONS = ("each", "source", "none")
"""Scale normalizations of a pair (:func:`normalize_pair`)."""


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
                f"a basis of {k} functions needs at least {k} computed eigenpairs, but "
                f"{self.mesh.name or 'the shape'} has {self.spectrum.k}: compute more eigenpairs"
            )
        return self.spectrum.vectors[:, :k]

    def scaled(self, factor: float) -> SpectralShape:
        """The same shape with every length multiplied by ``factor``, centred at its centroid.

        The vertices are moved to the area-weighted centroid and scaled; the eigenpairs and
        the mass follow exactly (λ / factor², φ / factor, M · factor²), as they do for an
        operator whose stiffness matrix does not change with scale (the cotangent LB, the
        ALB with a dimensionless curvature scale).

        Parameters
        ----------
        factor : float
            Positive length factor.

        Returns
        -------
        SpectralShape
        """
        if not (np.isfinite(factor) and factor > 0):
            raise ValueError(f"a scale factor must be positive and finite, got {factor}")
        weights = self.vertex_areas
        centroid = weights @ self.mesh.vertices / weights.sum()
        mesh = Mesh((self.mesh.vertices - centroid) * factor, self.mesh.faces, name=self.mesh.name)
        spectrum = Spectrum(
            self.spectrum.values / factor**2,
            self.spectrum.vectors / factor,
            self.spectrum.residuals,
            dict(self.spectrum.params, length_scale=factor),
        )
        return SpectralShape(mesh, spectrum, sp.csr_matrix(self.mass * factor**2))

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


def normalize_pair(
    x: SpectralShape, y: SpectralShape, how: str = "each"
) -> tuple[SpectralShape, SpectralShape]:
    """Scale two shapes for matching (centred; see :meth:`SpectralShape.scaled`).

    Parameters
    ----------
    x, y : SpectralShape
        Source and target.
    how : {"each", "source", "none"}, default "each"
        ``"each"``: both to unit area (two complete shapes, as pyFM does); ``"source"``:
        both by the source's area, so that X has unit area and a part Y keeps its share
        (a part and its whole: normalizing the part on its own would inflate it);
        ``"none"``: unchanged (the files' units).

    Returns
    -------
    x, y : SpectralShape
    """
    if how not in NORMALIZATIONS:
        raise ValueError(f"unknown normalization {how!r}; choose one of {NORMALIZATIONS}")
    if how == "none":
        return x, y
    factor_x = 1 / np.sqrt(x.area)
    factor_y = factor_x if how == "source" else 1 / np.sqrt(y.area)
    return x.scaled(factor_x), y.scaled(factor_y)
