"""Curvature-driven anisotropy tensors, one per face (paper §2.1, Eqs. (3)–(4)).

For a face f with unit normal n_f, the three vertex shape operators
Sᵥ = κ_min dmin dminᵀ + κ_max dmax dmaxᵀ are averaged (tensors, not directions,
because directions have no sign), projected onto the face plane and split in an
orthonormal face basis into face curvatures κ_m ≤ κ_M with unit directions
u_m ⟂ u_M. The physical diffusion tensor is then

    D_f = ψ_α(κ_m) u_m u_mᵀ + ψ_α(κ_M) u_M u_Mᵀ            (pairing="own", default)
    D_f = ψ_α(κ_M) u_m u_mᵀ + ψ_α(κ_m) u_M u_Mᵀ            (pairing="cross", Eq. (3) literally)

with ψ_α(x) = 1/(1+α|x|) (``"rational"``, Eq. (4)) or exp(−α|x|) (``"exp"``).
``angle`` rotates (u_m, u_M) about n_f before D is built. D is written as
ψ̄ (I − n nᵀ) + ½(ψ_m − ψ_M)(u_m u_mᵀ − u_M u_Mᵀ), ψ̄ = ½(ψ_m + ψ_M), so that at
α = 0 it is *exactly* the face-plane identity I − n nᵀ.

Curvature units: ψ sees κ·ℓ where ℓ is chosen by ``curvature_scale``:
``"auto"`` (default: ``"mean_edge"`` for normal-cycle curvature, which is in
1/length, and ``"none"`` for the dimensionless ``reference`` curvature),
``"mean_edge"`` (ℓ = mean edge length; dimensionless, scale invariant,
the magnitude of the reference toolbox the paper's α values were tuned with),
``"sqrt_area"`` (ℓ = √(total area); invariant to scale *and* resolution),
``"none"`` (ℓ = 1, raw 1/length) or a positive float ℓ. See ``docs/operator.md``.

Strong damping (large α with ``"exp"``) can make every face around a vertex nearly
insulating; the vertex is then almost decoupled from the rest of the surface and the
spectrum gets spurious near-zero eigenvalues. :func:`face_tensors` warns
(:class:`TensorWarning`) when that happens.
"""

from __future__ import annotations

import warnings
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from albo.curvature import (
    Curvature,
    eigen_in_plane,
    half_angle,
    symmetric_outer,
)
from albo.mesh import Mesh, MeshLike, as_mesh, cached, cross_rows, read_only, row_norms
from albo.options import resolve_options

__all__ = [
    "CURVATURE_SCALES",
    "INSULATING",
    "PAIRINGS",
    "PSI_FUNCTIONS",
    "Anisotropy",
    "anisotropy_tensor",
    "curvature_length_scale",
    "face_basis",
    "face_curvature",
    "face_tensors",
    "FaceCurvature",
    "FaceTensors",
    "psi_function",
    "PsiLike",
    "resolve_curvature_scale",
    "TensorWarning",
    "MAX_ALPHA",
]

MAX_ALPHA = 1e8
"""Largest anisotropy strength α accepted (paper values: 5 to 20)."""

PsiLike = str | Callable[[np.ndarray, float], np.ndarray]
CURVATURE_SCALES = ("mean_edge", "sqrt_area", "none")


@dataclass(frozen=True)
class Anisotropy:
    """How curvature shapes the face tensors D_α (paper Eqs. 3–4), as one value.

    The ``anisotropy=`` of :func:`anisotropy_tensor`, :func:`face_tensors`,
    :func:`albo.anisotropic_laplacian` and :func:`albo.kim_laplacian`, which also take
    each field as a flat keyword of the same name (either form, never one option in
    both: :mod:`albo.options`).

    Attributes
    ----------
    alpha, psi, pairing, angle, normalize_tensor, curvature_scale
        As in :func:`anisotropy_tensor`; the defaults are its defaults.
    """

    alpha: float = 10.0
    psi: PsiLike = "rational"
    pairing: str = "own"
    angle: float = 0.0
    normalize_tensor: bool = False
    curvature_scale: str | float = "auto"

    @classmethod
    def resolve(cls, given: Anisotropy | None, caller: str, **flat: object) -> Anisotropy:
        """The anisotropy of a call: ``given``, or the flat keywords ``flat`` (same names)."""
        fields = {name: (name, value) for name, value in flat.items()}
        return resolve_options(cls, given, fields, caller=caller, keyword="anisotropy")


PAIRINGS = ("own", "cross")
INSULATING = 1e-8
"""A face whose largest diffusivity is below this fraction of the largest on the mesh
counts as insulating in the :class:`TensorWarning` check."""


class TensorWarning(UserWarning):
    """Tensors that decouple part of the surface (see the module notes)."""


class FaceCurvature(NamedTuple):
    """Principal curvatures of the averaged, face-projected shape operator.

    Attributes
    ----------
    kappa_m, kappa_M : ndarray, shape (m,)
        Face curvatures, ``kappa_m <= kappa_M`` (units of the input curvature).
    cos2, sin2 : ndarray, shape (m,)
        cos 2φ and sin 2φ of the angle φ of ``u_m`` in the face basis (b1, b2).
    b1, b2 : ndarray, shape (m, 3)
        Orthonormal face basis: b1 along v1 − v0, b2 = n × b1 (zero on degenerate faces).
    normals : ndarray, shape (m, 3)
        Unit face normals.
    """

    kappa_m: np.ndarray
    kappa_M: np.ndarray
    cos2: np.ndarray
    sin2: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    normals: np.ndarray

    @property
    def u_m(self) -> np.ndarray:
        """Unit in-plane direction of ``kappa_m``, shape (m, 3) (zero on degenerate faces)."""
        cos, sin = half_angle(self.cos2, self.sin2)
        return cos[:, None] * self.b1 + sin[:, None] * self.b2

    @property
    def u_M(self) -> np.ndarray:
        """Unit in-plane direction of ``kappa_M`` = n × u_m, shape (m, 3)."""
        return cross_rows(self.normals, self.u_m)


def face_basis(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal in-plane basis per face, ``b1`` along v1 − v0 and ``b2 = n × b1``.

    Parameters
    ----------
    mesh : Mesh

    Returns
    -------
    b1, b2 : ndarray, shape (m, 3)
        Zero rows on zero-area faces. Cached on the mesh.
    """
    return cached(mesh, _face_basis)


def _face_basis(mesh: Mesh) -> tuple[np.ndarray, np.ndarray]:
    first = mesh.face_edges[:, 2]  # v1 − v0
    length = np.sqrt(mesh.face_edge_squared_lengths[:, 2])[:, None]
    ok = (mesh.face_areas > 0)[:, None] & (length > 0)
    b1 = np.zeros((3, len(first))).T  # columns contiguous, as the cross_rows output b2
    np.divide(first, length, out=b1, where=ok)
    return b1, cross_rows(mesh.face_normals, b1)


def face_curvature(mesh: MeshLike, curvature: Curvature) -> FaceCurvature:
    """Average the vertex shape operators over each face and split them in the face plane.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Mesh with n vertices and m faces.
    curvature : Curvature
        Per-vertex curvature of ``mesh`` (n entries).

    Returns
    -------
    FaceCurvature
        Face curvatures and directions, shapes (m,) and (m, 3); cached while both
        ``mesh`` and ``curvature`` exist.
    """
    mesh = as_mesh(mesh)
    if curvature.n != mesh.n_vertices:
        raise ValueError(f"curvature has {curvature.n} vertices but the mesh has {mesh.n_vertices}")
    per_mesh = cached(curvature, _per_mesh_store)
    if mesh not in per_mesh:
        per_mesh[mesh] = read_only(_face_curvature(mesh, curvature))
    return per_mesh[mesh]


def _per_mesh_store(curvature: Curvature) -> weakref.WeakKeyDictionary[Mesh, FaceCurvature]:
    """The face curvatures of ``curvature`` on each mesh, kept while that mesh lives."""
    return weakref.WeakKeyDictionary()


def _face_curvature(mesh: Mesh, curvature: Curvature) -> FaceCurvature:
    b1, b2 = face_basis(mesh)
    # averaged shape operator per face as 6 symmetric entries, split in the face plane
    vertex_operators = symmetric_outer(curvature.dmin, curvature.kmin)
    vertex_operators += symmetric_outer(curvature.dmax, curvature.kmax)
    corners = np.ascontiguousarray(mesh.faces.T)  # (3, m)
    face_operators = np.take(vertex_operators, corners[0], axis=1)  # (6, m)
    corner_operators = np.empty_like(face_operators)
    for corner in corners[1:]:  # indices are valid: "clip" spares the buffering of "raise"
        face_operators += np.take(
            vertex_operators, corner, axis=1, out=corner_operators, mode="clip"
        )
    face_operators /= 3.0
    kappa_m, kappa_M, cos2_major, sin2_major = eigen_in_plane(face_operators, b1, b2)
    # u_m is a quarter turn from u_M: its double angle is half a turn away
    return FaceCurvature(kappa_m, kappa_M, -cos2_major, -sin2_major, b1, b2, mesh.face_normals)


def resolve_curvature_scale(curvature: Curvature, curvature_scale: str | float) -> str | float:
    """Replace ``"auto"`` by ``"mean_edge"`` (normal-cycle curvature) or ``"none"`` (reference).

    Parameters
    ----------
    curvature : Curvature
        Its ``method`` decides: normal-cycle values are in 1/length, reference values are
        already dimensionless.
    curvature_scale : str or float
        Any value accepted by :func:`curvature_length_scale`, or ``"auto"``.

    Returns
    -------
    str or float
    """
    if isinstance(curvature_scale, str) and curvature_scale == "auto":
        # normal-cycle and point-cloud jet (albo.point_curvature) values are in 1/length
        return "mean_edge" if curvature.method in ("normal_cycle", "jet") else "none"
    return curvature_scale


def curvature_length_scale(mesh: Mesh, curvature_scale: str | float) -> float:
    """The length ℓ by which curvatures are multiplied before ψ (see module notes).

    Parameters
    ----------
    mesh : Mesh
    curvature_scale : {"mean_edge", "sqrt_area", "none"} or float > 0

    Returns
    -------
    float
        ℓ in length units (1.0 for ``"none"``).
    """
    if isinstance(curvature_scale, str):
        if curvature_scale == "mean_edge":
            return cached(mesh, _mean_face_edge)
        if curvature_scale == "sqrt_area":
            return float(np.sqrt(mesh.area))
        if curvature_scale == "none":
            return 1.0
        raise ValueError(
            f"unknown curvature_scale {curvature_scale!r}; choose 'auto', "
            + ", ".join(repr(name) for name in CURVATURE_SCALES)
            + " or a positive length"
        )
    scale = float(curvature_scale)
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"curvature_scale must be a positive length, got {curvature_scale!r}")
    return scale


def _mean_face_edge(mesh: Mesh) -> float:
    """Mean length over the 3 edges of every face (interior edges count twice)."""
    lengths = np.sqrt(mesh.face_edge_squared_lengths)
    return float(lengths.mean()) if lengths.size else 1.0


def _warn_about_decoupled_vertices(
    mesh: Mesh, largest: np.ndarray, psi: PsiLike, alpha: float
) -> None:
    """Warn about vertices whose every face of positive area is insulating."""
    surface = mesh.face_areas > 0
    conducting = surface & (largest > INSULATING * largest.max(initial=0.0))
    if np.array_equal(conducting, surface):
        return
    on_surface = np.zeros(mesh.n_vertices, dtype=bool)
    on_surface[mesh.faces[surface].ravel()] = True
    coupled = np.zeros(mesh.n_vertices, dtype=bool)
    coupled[mesh.faces[conducting].ravel()] = True
    decoupled = np.flatnonzero(on_surface & ~coupled)
    if len(decoupled) == 0:
        return
    name = psi if isinstance(psi, str) else "callable"
    warnings.warn(
        f"{len(decoupled)} vertices (e.g. vertex {decoupled[0]}) have diffusivity below "
        f"{INSULATING:g} of the largest on every incident face (psi={name!r}, alpha={alpha:g}): "
        "they are nearly decoupled from the surface, so the spectrum gets spurious "
        "near-zero eigenvalues; lower alpha or use psi='rational'",
        TensorWarning,
        stacklevel=3,
    )


def _rational(kappa: np.ndarray, alpha: float) -> np.ndarray:
    return 1.0 / (1.0 + alpha * np.abs(kappa))


def _exp(kappa: np.ndarray, alpha: float) -> np.ndarray:
    return np.exp(-alpha * np.abs(kappa))


PSI_FUNCTIONS: dict[str, Callable[[np.ndarray, float], np.ndarray]] = {
    "rational": _rational,
    "exp": _exp,
}
"""The named damping functions ψ(κ, α): 1/(1+α|κ|) (Eq. (4)) and exp(−α|κ|)."""


def psi_function(psi: PsiLike) -> Callable[[np.ndarray, float], np.ndarray]:
    """Resolve ``psi`` to a function ``(kappa (k,), alpha) -> diffusivity (k,)``.

    Parameters
    ----------
    psi : {"rational", "exp"} or callable
        ``"rational"``: 1/(1+α|κ|); ``"exp"``: exp(−α|κ|); a callable
        ``psi(kappa, alpha)`` returning non-negative finite values.

    Returns
    -------
    callable
    """
    if callable(psi):
        return psi
    if psi not in PSI_FUNCTIONS:
        names = ", ".join(repr(name) for name in PSI_FUNCTIONS)
        raise ValueError(f"unknown psi {psi!r}; choose {names} or pass a callable")
    return PSI_FUNCTIONS[psi]


def _diffusivities(psi: PsiLike, kappa: np.ndarray, alpha: float) -> np.ndarray:
    values = np.asarray(psi_function(psi)(kappa, alpha), dtype=np.float64)
    if values.shape != kappa.shape:
        raise ValueError(f"psi returned shape {values.shape}, expected {kappa.shape}")
    if not np.all(np.isfinite(values)) or np.any(values < 0):
        raise ValueError("psi must return finite, non-negative diffusivities")
    return values


class FaceTensors(NamedTuple):
    """Per-face tensors D_f = mean·(I − n nᵀ) + half_gap·(u_m u_mᵀ − u_M u_Mᵀ), compactly.

    With φ the angle of the (rotated) u_m in the face basis (b1, b2),
    u_m u_mᵀ − u_M u_Mᵀ = cos2φ (b1b1ᵀ − b2b2ᵀ) + sin2φ (b1b2ᵀ + b2b1ᵀ).

    Attributes
    ----------
    mean : ndarray, shape (m,)
        ½(ψ along u_m + ψ along u_M); 1 at α = 0.
    half_gap : ndarray, shape (m,)
        ½(ψ along u_m − ψ along u_M); exactly 0 at α = 0.
    cos2, sin2 : ndarray, shape (m,)
        cos 2φ, sin 2φ.
    b1, b2 : ndarray, shape (m, 3)
        Orthonormal face basis (zero on degenerate faces).
    normals : ndarray, shape (m, 3)
        Unit face normals (zero on degenerate faces).
    """

    mean: np.ndarray
    half_gap: np.ndarray
    cos2: np.ndarray
    sin2: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    normals: np.ndarray

    def full(self) -> np.ndarray:
        """The tensors as 3×3 matrices, shape (m, 3, 3); zero on degenerate faces."""
        plane = np.eye(3)[None] - self.normals[:, :, None] * self.normals[:, None, :]
        b1, b2 = self.b1, self.b2
        b12 = b1[:, :, None] * b2[:, None, :]
        deviator = self.cos2[:, None, None] * (
            b1[:, :, None] * b1[:, None, :] - b2[:, :, None] * b2[:, None, :]
        ) + self.sin2[:, None, None] * (b12 + b12.transpose(0, 2, 1))
        tensors = self.mean[:, None, None] * plane + self.half_gap[:, None, None] * deviator
        tensors[row_norms(self.normals) == 0] = 0.0
        return tensors


def face_tensors(
    mesh: MeshLike,
    curvature: Curvature,
    alpha: float = 10.0,
    *,
    psi: PsiLike = "rational",
    pairing: str = "own",
    angle: float = 0.0,
    normalize_tensor: bool = False,
    curvature_scale: str | float = "auto",
    anisotropy: Anisotropy | None = None,
) -> FaceTensors:
    """Per-face anisotropy tensors in compact form; see :func:`anisotropy_tensor`.

    Parameters
    ----------
    mesh, curvature, alpha, psi, pairing, angle, normalize_tensor, curvature_scale, anisotropy
        As in :func:`anisotropy_tensor`.

    Returns
    -------
    FaceTensors
        Arrays of m faces; ``.full()`` gives the (m, 3, 3) matrices.
    """
    options = Anisotropy.resolve(
        anisotropy,
        "face_tensors",
        alpha=alpha,
        psi=psi,
        pairing=pairing,
        angle=angle,
        normalize_tensor=normalize_tensor,
        curvature_scale=curvature_scale,
    )
    return _face_tensors(as_mesh(mesh), curvature, options)


def _face_tensors(mesh: Mesh, curvature: Curvature, options: Anisotropy) -> FaceTensors:
    """The body of :func:`face_tensors`, on one resolved :class:`Anisotropy`."""
    psi, pairing, angle = options.psi, options.pairing, options.angle
    alpha = float(options.alpha)
    if not np.isfinite(alpha) or not 0 <= alpha <= MAX_ALPHA:
        raise ValueError(
            f"alpha must be a number in [0, {MAX_ALPHA:g}] (above it ψ_α vanishes on every "
            f"curved face and α·|κ| overflows), got {alpha:g}"
        )
    if pairing not in PAIRINGS:
        raise ValueError(f"unknown pairing {pairing!r}; choose one of {PAIRINGS}")
    face = face_curvature(mesh, curvature)
    scale = curvature_length_scale(
        mesh, resolve_curvature_scale(curvature, options.curvature_scale)
    )
    psi_m = _diffusivities(psi, face.kappa_m * scale, alpha)
    psi_M = _diffusivities(psi, face.kappa_M * scale, alpha)
    along_m, along_M = (psi_m, psi_M) if pairing == "own" else (psi_M, psi_m)
    largest = np.maximum(along_m, along_M)
    if options.normalize_tensor:
        root_det = np.sqrt(along_m * along_M)
        positive = root_det > 0
        along_m = np.divide(along_m, root_det, out=np.zeros_like(along_m), where=positive)
        along_M = np.divide(along_M, root_det, out=np.zeros_like(along_M), where=positive)
        largest = positive.astype(np.float64)  # unit determinant: only a zeroed face insulates
    _warn_about_decoupled_vertices(mesh, largest, psi, alpha)
    cos_t, sin_t = np.cos(2 * angle), np.sin(2 * angle)
    return FaceTensors(
        mean=0.5 * (along_m + along_M),
        half_gap=0.5 * (along_m - along_M),
        cos2=face.cos2 * cos_t - face.sin2 * sin_t,
        sin2=face.sin2 * cos_t + face.cos2 * sin_t,
        b1=face.b1,
        b2=face.b2,
        normals=mesh.face_normals,
    )


def anisotropy_tensor(
    mesh: MeshLike,
    curvature: Curvature,
    alpha: float = 10.0,
    *,
    psi: PsiLike = "rational",
    pairing: str = "own",
    angle: float = 0.0,
    normalize_tensor: bool = False,
    curvature_scale: str | float = "auto",
    anisotropy: Anisotropy | None = None,
) -> np.ndarray:
    """Per-face anisotropic diffusion tensors D_α.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Mesh with n vertices and m faces.
    curvature : Curvature
        Per-vertex principal curvature of ``mesh``.
    alpha : float >= 0, default 10.0
        Anisotropy strength; 0 gives the face-plane identity I − n nᵀ exactly.
    psi : {"rational", "exp"} or callable, default "rational"
        Damping ψ_α(κ); a callable gets ``(kappa, alpha)`` arrays/floats and
        must return finite non-negative values.
    pairing : {"own", "cross"}, default "own"
        ``own``: each principal direction damped by its own curvature (slower
        across ridges; the authors' code). ``cross``: Eq. (3) read literally.
    angle : float, default 0.0
        Rotation θ of (u_m, u_M) about the face normal, in radians.
    normalize_tensor : bool, default False
        Divide D by √det (on the face plane), so that det D = 1.
    curvature_scale : {"auto", "mean_edge", "sqrt_area", "none"} or float, default "auto"
        Length ℓ multiplying κ before ψ (α acts on the dimensionless κ·ℓ); ``"auto"``
        is ``"mean_edge"`` for normal-cycle and ``"none"`` for reference curvature.
    anisotropy : Anisotropy, optional
        All of the above as one value, instead of the flat keywords (giving an option in
        both raises ``TypeError``).

    Returns
    -------
    ndarray, shape (m, 3, 3)
        Symmetric positive semi-definite tensors acting on the face plane
        (D n_f = 0). Zero on zero-area faces.
    """
    options = Anisotropy.resolve(
        anisotropy,
        "anisotropy_tensor",
        alpha=alpha,
        psi=psi,
        pairing=pairing,
        angle=angle,
        normalize_tensor=normalize_tensor,
        curvature_scale=curvature_scale,
    )
    return _face_tensors(as_mesh(mesh), curvature, options).full()
