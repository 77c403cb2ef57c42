"""The operators of the paper's experiments and the per-run cache of their spectra.

:class:`OperatorSpec` names an operator (built through :func:`albo.operators.build`);
:class:`SpectrumCache` computes a shape's curvature, each operator and each spectrum once
however many figures use them.
"""

from __future__ import annotations

import hashlib
import time
import weakref
from dataclasses import dataclass

import numpy as np

from albo.curvature import Curvature, principal_curvature
from albo.descriptors import default_times, hks
from albo.mesh import Mesh
from albo.operators import OPERATOR_KINDS, Operator, build
from albo.spectrum import Spectrum, eigen

__all__ = ["ALB", "KIM", "LB", "OperatorSpec", "SpectrumCache", "mesh_key"]


@dataclass(frozen=True)
class OperatorSpec:
    """Which Laplace-Beltrami operator to build.

    Attributes
    ----------
    kind : {"lb", "alb", "kim"}
        Isotropic cotangent, anisotropic (Andreux et al.) or edge-reweighted (Kim et al.).
    alpha : float
        Anisotropy strength (ignored for ``"lb"``).
    pairing : {"own", "cross"}
        Which principal curvature damps which direction (see :mod:`albo.tensor`).
    """

    kind: str
    alpha: float = 0.0
    pairing: str = "own"

    def __post_init__(self) -> None:
        if self.kind not in OPERATOR_KINDS:
            raise ValueError(
                f"operator kind must be one of {tuple(OPERATOR_KINDS)}, got {self.kind!r}"
            )

    @property
    def label(self) -> str:
        """Short name for legends and tables, e.g. ``"ALB α=10"``."""
        if self.kind == "lb":
            return "LB"
        name = {"alb": "ALB", "kim": "Kim"}[self.kind]
        cross = " cross" if self.pairing == "cross" else ""
        return f"{name} α={self.alpha:g}{cross}"

    def build(self, mesh: Mesh, curvature: Curvature | None) -> Operator:
        """The :class:`albo.operators.Operator` of ``mesh`` (curvature reused)."""
        if self.kind == "lb":
            return build("lb", mesh)
        return build(self.kind, mesh, alpha=self.alpha, pairing=self.pairing, curvature=curvature)


LB = OperatorSpec("lb")
ALB = OperatorSpec("alb", 10.0)
KIM = OperatorSpec("kim", 10.0)


def mesh_key(mesh: Mesh) -> str:
    """Content fingerprint of a mesh (vertices and faces), for caching."""
    digest = hashlib.blake2b(digest_size=16)
    digest.update(np.ascontiguousarray(mesh.vertices).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces).tobytes())
    return digest.hexdigest()


class SpectrumCache:
    """Curvatures, operators and spectra of the shapes of one run, each computed once.

    Parameters
    ----------
    k : int
        Number of eigenpairs computed per spectrum.
    """

    def __init__(self, k: int = 100) -> None:
        if k < 2:
            raise ValueError(f"k must be at least 2, got {k}")
        self.k = k
        # Mesh is immutable and hashed by identity: fingerprint each object once
        self._mesh_keys: weakref.WeakKeyDictionary[Mesh, str] = weakref.WeakKeyDictionary()
        self._curvatures: dict[str, Curvature] = {}
        self._operators: dict[tuple[str, OperatorSpec], Operator] = {}
        self._spectra: dict[tuple[str, OperatorSpec], Spectrum] = {}
        self._signatures: dict[tuple[str, OperatorSpec], tuple[np.ndarray, np.ndarray]] = {}
        self.eigen_seconds = 0.0
        self.eigen_count = 0

    def key(self, mesh: Mesh) -> str:
        """The :func:`mesh_key` of ``mesh``, computed once per Mesh object."""
        key = self._mesh_keys.get(mesh)
        if key is None:
            key = self._mesh_keys[mesh] = mesh_key(mesh)
        return key

    def curvature(self, mesh: Mesh) -> Curvature:
        """:func:`albo.principal_curvature` of ``mesh``."""
        key = self.key(mesh)
        if key not in self._curvatures:
            self._curvatures[key] = principal_curvature(mesh)
        return self._curvatures[key]

    def operator(self, mesh: Mesh, spec: OperatorSpec) -> Operator:
        """The operator ``spec`` on ``mesh``."""
        key = (self.key(mesh), spec)
        if key not in self._operators:
            curvature = None if spec.kind == "lb" else self.curvature(mesh)
            self._operators[key] = spec.build(mesh, curvature)
        return self._operators[key]

    def spectrum(self, mesh: Mesh, spec: OperatorSpec, k: int | None = None) -> Spectrum:
        """The ``k`` (default ``self.k``) smallest eigenpairs of operator ``spec`` on ``mesh``.

        A cached spectrum with at least ``k`` pairs is truncated rather than recomputed.
        """
        k = min(self.k if k is None else k, mesh.n_vertices - 1)
        key = (self.key(mesh), spec)
        cached = self._spectra.get(key)
        if cached is None or cached.k < k:
            start = time.perf_counter()
            cached = eigen(self.operator(mesh, spec), k=k)
            self.eigen_seconds += time.perf_counter() - start
            self.eigen_count += 1
            self._spectra[key] = cached
            self._signatures.pop(key, None)  # computed from the spectrum this replaces
        return cached if cached.k == k else cached.head(k)

    def hks(self, mesh: Mesh, spec: OperatorSpec) -> tuple[np.ndarray, np.ndarray]:
        """:func:`albo.descriptors.hks` of :meth:`spectrum` at its default times.

        Returns
        -------
        times : ndarray, shape (T,)
            :func:`albo.descriptors.default_times` of the spectrum.
        signature : ndarray, shape (n, T)
        """
        key = (self.key(mesh), spec)
        if key not in self._signatures:
            spectrum = self.spectrum(mesh, spec)
            times = default_times(spectrum)
            self._signatures[key] = times, hks(spectrum, times=times)
        return self._signatures[key]

    def forget(self, mesh: Mesh) -> None:
        """Drop everything cached for ``mesh`` (to bound memory on large runs)."""
        key = self.key(mesh)
        self._curvatures.pop(key, None)
        for store in (self._operators, self._spectra, self._signatures):
            for cached in [c for c in store if c[0] == key]:
                del store[cached]
