"""The operators and masks that enter the functional map energy (see ``docs/matching.md``).

A functional map C (k_y, k_x) carries coefficients on the first k_x eigenfunctions of X to
coefficients on the first k_y eigenfunctions of Y. Every term of its energy compares an
object reduced to both bases: descriptors (Ovsjanikov et al. 2012), the Laplacian through
its eigenvalues (commutativity, with the resolvent mask of Ren et al. 2019), the
multiplication operators of the descriptors (Nogneng & Ovsjanikov 2017) and the
orientation operators g ↦ ⟨n × ∇f, ∇g⟩ of the descriptors (Ren et al. 2018).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from albo.matching.shape import SpectralShape
from albo.mesh import Mesh, cross_rows

__all__ = [
    "LAPLACIAN_MASKS",
    "check_descriptors",
    "effective_descriptor_count",
    "laplacian_mask",
    "multiplication_operators",
    "normalize_descriptors",
    "orientation_operators",
]

LAPLACIAN_MASKS = ("resolvent", "difference")
"""Laplacian commutativity masks: Ren et al.'s resolvent, or (λᵢ − μⱼ)² (Ovsjanikov et al.)."""


def check_descriptors(shape: SpectralShape, descriptors: np.ndarray) -> np.ndarray:
    """Validate descriptors of a shape: finite, shape (n, p) with p ≥ 1 ((n,) is one column).

    Returns
    -------
    ndarray of float64, shape (n, p)
    """
    values = np.asarray(descriptors, dtype=np.float64)
    values = values[:, None] if values.ndim == 1 else values
    if values.ndim != 2 or len(values) != shape.mesh.n_vertices or values.shape[1] == 0:
        raise ValueError(
            f"descriptors must have shape ({shape.mesh.n_vertices}, p) with p ≥ 1 for "
            f"{shape.mesh.name or 'the shape'}, got {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        raise ValueError(f"descriptors hold {np.count_nonzero(~np.isfinite(values))} NaN/Inf")
    return values


def normalize_descriptors(shape: SpectralShape, descriptors: np.ndarray) -> np.ndarray:
    """Divide every descriptor column by its M-norm √(fᵀ M f).

    Parameters
    ----------
    shape : SpectralShape
        The shape the descriptors live on (n vertices).
    descriptors : array_like, shape (n, p) or (n,)

    Returns
    -------
    ndarray, shape (n, p)
        Columns of unit L² norm on the surface (units 1/length).
    """
    values = check_descriptors(shape, descriptors)
    norms = np.sqrt(np.einsum("ip,ip->p", values, shape.mass @ values))
    if np.any(norms == 0):
        raise ValueError(
            f"descriptor column(s) {np.flatnonzero(norms == 0).tolist()} are zero on "
            f"{shape.mesh.name or 'the shape'}: drop them"
        )
    return values / norms


def laplacian_mask(
    values_x: np.ndarray, values_y: np.ndarray, kind: str = "resolvent", gamma: float = 0.5
) -> np.ndarray:
    """Weights W (k_y, k_x) of the Laplacian commutativity term ½ Σ W ⊙ C².

    Parameters
    ----------
    values_x, values_y : ndarray, shapes (k_x,), (k_y,)
        Eigenvalues of X and Y (1/length²).
    kind : {"resolvent", "difference"}
        ``"resolvent"``: with both spectra divided by their common maximum and raised to
        γ, W_ij = |R(μ_i) − R(λ_j)|² for the resolvent R(t) = 1/(t − i) (bounded as k
        grows, Ren et al. 2019). ``"difference"``: W_ij = (μ_i − λ_j)².
    gamma : float
        Exponent of the resolvent mask, in (0, 1].

    Returns
    -------
    ndarray, shape (k_y, k_x)
    """
    if kind == "difference":
        return np.square(values_y[:, None] - values_x[None, :])
    if kind != "resolvent":
        raise ValueError(f"unknown Laplacian mask {kind!r}; choose one of {LAPLACIAN_MASKS}")
    if not 0 < gamma <= 1:
        raise ValueError(f"the resolvent exponent gamma must be in (0, 1], got {gamma}")
    scale = max(np.abs(values_x).max(), np.abs(values_y).max())
    if scale == 0:
        raise ValueError("both spectra are zero: compute more than the constant eigenpair")

    def resolvent(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        powered = (np.abs(values) / scale) ** gamma
        return powered / (powered**2 + 1), 1 / (powered**2 + 1)

    (real_x, imag_x), (real_y, imag_y) = resolvent(values_x), resolvent(values_y)
    return np.square(real_y[:, None] - real_x[None, :]) + np.square(
        imag_y[:, None] - imag_x[None, :]
    )


def multiplication_operators(shape: SpectralShape, descriptors: np.ndarray, k: int) -> np.ndarray:
    """Reduced multiplication operators Φₖᵀ M diag(fᵢ) Φₖ of every descriptor column.

    Parameters
    ----------
    shape : SpectralShape
    descriptors : ndarray, shape (n, p)
    k : int
        Basis size.

    Returns
    -------
    ndarray, shape (p, k, k)
    """
    basis = shape.basis(k)
    projector = (shape.mass @ basis).T  # (k, n)
    return np.stack([projector @ (column[:, None] * basis) for column in descriptors.T])


def _face_gradient_weights(mesh: Mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit face normals (m, 3), areas (m,) and J_c = n × e_c / 2 (m, 3, 3), e_c opposite c.

    J_c is A_f ∇φ_c, the area-weighted gradient of corner c's hat function; zero-area faces
    get n = 0 and so J = 0 (they carry no gradient).
    """
    normals, edges = mesh.face_normals, mesh.face_edges  # edges[:, c] = e_c, opposite c
    weights = np.stack([cross_rows(normals, edges[:, c]) for c in range(3)], axis=1) / 2
    return normals, mesh.face_areas, weights


def orientation_operators(
    shape: SpectralShape, descriptors: np.ndarray, k: int, *, reversing: bool = False
) -> np.ndarray:
    """Reduced orientation operators Φₖᵀ M Oᵢ Φₖ of every descriptor column fᵢ.

    Oᵢ g at vertex v is the area average, over the faces around v, of ⟨n × ∇fᵢ, ∇g⟩ (a
    third of every face's integral goes to each corner, divided by v's area, the row sum
    of M); it changes sign under a reflection, which lets the energy tell a shape from
    its mirror image (Ren et al. 2018).

    Parameters
    ----------
    shape : SpectralShape
    descriptors : ndarray, shape (n, p)
    k : int
        Basis size.
    reversing : bool
        Negate the operators (for a map meant to reverse the orientation).

    Returns
    -------
    ndarray, shape (p, k, k)
    """
    mesh, basis = shape.mesh, shape.basis(k)
    faces = mesh.faces
    normals, areas, weights = _face_gradient_weights(mesh)
    inverse_area = np.divide(1.0, areas, out=np.zeros_like(areas), where=areas > 0)
    # A_f ∇φ for every basis function on every face: (m, 3, k)
    basis_gradients = np.einsum("fcd,fck->fdk", weights, basis[faces])
    # face → corner spreading with a third of the value, divided by the vertex area
    spread = sp.csr_matrix(
        (np.full(faces.size, 1.0 / 3.0), (faces.ravel(), np.repeat(np.arange(len(faces)), 3))),
        shape=(mesh.n_vertices, len(faces)),
    )
    spread = sp.diags(1.0 / shape.vertex_areas) @ spread
    projector = (shape.mass @ basis).T  # (k, n)
    sign = -1.0 if reversing else 1.0
    operators = []
    for column in descriptors.T:
        gradient = np.einsum("fcd,fc->fd", weights, column[faces]) * inverse_area[:, None]
        rotated = cross_rows(normals, gradient)
        per_face = np.einsum("fd,fdk->fk", rotated, basis_gradients)  # A_f ⟨n×∇f, ∇φ⟩
        operators.append(sign * (projector @ (spread @ per_face)))
    return np.stack(operators)


def effective_descriptor_count(*reduced: np.ndarray) -> float:
    """Number of independent descriptors, (tr G)² / ‖G‖²_F with G = FᵀF (constant mode dropped).

    Parameters
    ----------
    *reduced : ndarray, shape (k, p)
        Descriptors reduced to each basis.

    Returns
    -------
    float
        The mean over the shapes.
    """
    counts = []
    for coefficients in reduced:
        gram = coefficients[1:].T @ coefficients[1:]
        denominator = np.sum(np.square(gram))
        counts.append(np.trace(gram) ** 2 / denominator if denominator > 0 else 1.0)
    return float(np.mean(counts))
