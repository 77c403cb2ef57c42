"""Functional maps by least squares (Ovsjanikov et al. 2012), as in ``docs/matching.md``.

The energy of a map C (k_y, k_x) from X to Y is, with reduced descriptors A = Φₓᵀ Mₓ Fₓ
(k_x, p) and B = Φ_yᵀ M_y F_y (k_y, p),

    E(C) = μ_d/2 ‖C A − B‖² + μ_l/2 Σ W ⊙ C²
         + μ_c/2 Σᵢ ‖C Xᵢ − Yᵢ C‖² + μ_o/2 Σᵢ ‖C Gₓᵢ − G_yᵢ C‖²,

descriptor preservation, Laplacian commutativity (mask W,
:func:`~albo.matching.terms.laplacian_mask`), commutativity with the descriptors'
multiplication operators Xᵢ, Yᵢ and with their orientation operators G. The first
column of C, the image of the constant function, is fixed to ±√(area_Y / area_X) e₁.
The weights follow pyFM 1.3's ``FunctionalMapping.fit``: the user weights w are divided
by their sum and every term by a normalizer τ that makes it O(1) at C = I
(``canonical_taus``), μ = w / τ.

Every term is quadratic in C, so E has one minimizer (when its Hessian is definite), found
here exactly: the Hessian is assembled from Kronecker products in O(p k⁴) and the normal
equations solved by Cholesky. Beyond :data:`EXACT_LIMIT` unknowns the Hessian no longer
fits comfortably and SciPy's L-BFGS-B minimizes E from the matrix-free gradient.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from scipy.optimize import fmin_l_bfgs_b

from albo.atomic import atomic_open
from albo.matching.shape import SpectralShape
from albo.matching.terms import (
    check_descriptors,
    effective_descriptor_count,
    laplacian_mask,
    multiplication_operators,
    normalize_descriptors,
    orientation_operators,
)
from albo.options import resolve_options

__all__ = [
    "DEFAULT_SIZE",
    "DEFAULT_WEIGHTS",
    "EXACT_LIMIT",
    "SOLVERS",
    "FunctionalMap",
    "MapEnergy",
    "MapWeights",
    "functional_map",
    "map_energy",
]

DEFAULT_WEIGHTS = {"descriptor": 1.0, "laplacian": 1e-2, "commutativity": 1e-1, "orientation": 1.0}
"""Default weights w (only their ratios matter). Descriptor, Laplacian and descriptor
commutativity weights are the usual pyFM example settings; the orientation term is on because
left–right symmetric shapes flip without it (measured in ``docs/matching.md``)."""


@dataclass(frozen=True)
class MapWeights:
    """The relative weights w ≥ 0 of the four energy terms, as one value.

    The ``weights=`` of :func:`functional_map` and :func:`map_energy`, which also take
    them as the flat keywords ``descriptor_weight``, ``laplacian_weight``,
    ``commutativity_weight``, ``orientation_weight`` (either form, never one weight in
    both: :mod:`albo.options`). Defaults :data:`DEFAULT_WEIGHTS`; only ratios matter.
    """

    descriptor: float = DEFAULT_WEIGHTS["descriptor"]
    laplacian: float = DEFAULT_WEIGHTS["laplacian"]
    commutativity: float = DEFAULT_WEIGHTS["commutativity"]
    orientation: float = DEFAULT_WEIGHTS["orientation"]

    @classmethod
    def resolve(cls, given: MapWeights | None, caller: str, **flat: float) -> MapWeights:
        """The weights of a call: ``given``, or the flat ``<term>_weight`` keywords."""
        fields = {name: (name.removesuffix("_weight"), value) for name, value in flat.items()}
        return resolve_options(cls, given, fields, caller=caller, keyword="weights")


DEFAULT_SIZE = 35
"""Default functional map size k (source and target)."""

EXACT_LIMIT = 4096
"""Largest number of unknowns k_y (k_x − 1) solved exactly (a dense Hessian of ≤ 134 MB)."""

SOLVERS = ("auto", "exact", "lbfgs")
"""``"exact"`` (normal equations), ``"lbfgs"`` (L-BFGS-B), ``"auto"`` (exact up to the limit)."""

LBFGS_OPTIONS = {"factr": 10.0, "pgtol": 1e-12, "maxiter": 15000}
"""Tight L-BFGS-B stopping rules (relative decrease 10 ε, projected gradient 1e-12)."""


@dataclass(frozen=True, eq=False)
class FunctionalMap:
    """A functional map from X to Y.

    Attributes
    ----------
    matrix : ndarray, shape (k_y, k_x)
        C: the coefficients of f∘T⁻¹ on Y's first k_y eigenfunctions are C times those of f
        on X's first k_x (T the point map X → Y).
    params : dict
        JSON-serializable settings: sizes, weights, mask, solver, energy, refinement.
    """

    matrix: np.ndarray
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def k_x(self) -> int:
        """Source basis size (columns)."""
        return self.matrix.shape[1]

    @property
    def k_y(self) -> int:
        """Target basis size (rows)."""
        return self.matrix.shape[0]

    def save(self, path: str | os.PathLike) -> None:
        """Write ``matrix`` and ``params`` (JSON text) to an ``.npz`` file."""
        with atomic_open(path, "wb") as handle:
            np.savez_compressed(
                handle, matrix=self.matrix, params=np.array(json.dumps(self.params))
            )


@dataclass(frozen=True, eq=False)
class MapEnergy:
    """The quadratic energy E(C) of the module docstring, terms already reduced and weighted.

    Attributes
    ----------
    reduced_x, reduced_y : ndarray, shapes (k_x, p), (k_y, p)
        Reduced descriptors A and B.
    mask : ndarray, shape (k_y, k_x)
        Laplacian commutativity weights W.
    operators_x, operators_y : tuple of ndarray
        Commutativity pairs, stacked (q, k_x, k_x) and (q, k_y, k_y), each block already
        scaled by √μ of its term (multiplication, then orientation operators).
    scales : dict
        μ of each term (``descriptor``, ``laplacian``, ``commutativity``, ``orientation``).
    first_column : ndarray, shape (k_y,)
        The fixed image of the constant function.
    params : dict
        The settings that produced the energy.
    """

    reduced_x: np.ndarray
    reduced_y: np.ndarray
    mask: np.ndarray
    operators_x: np.ndarray
    operators_y: np.ndarray
    scales: dict[str, float]
    first_column: np.ndarray
    params: dict[str, Any]

    @property
    def shape(self) -> tuple[int, int]:
        """(k_y, k_x)."""
        return self.mask.shape

    def value(self, matrix: np.ndarray) -> float:
        """E(C) for a (k_y, k_x) matrix (its first column is used as given)."""
        return self.value_and_gradient(matrix)[0]

    def value_and_gradient(self, matrix: np.ndarray) -> tuple[float, np.ndarray]:
        """E(C) and ∂E/∂C (k_y, k_x)."""
        c = np.asarray(matrix, dtype=np.float64).reshape(self.shape)
        residual = c @ self.reduced_x - self.reduced_y
        weighted = self.mask * c
        value = self.scales["descriptor"] / 2 * np.sum(residual**2)
        value += self.scales["laplacian"] / 2 * np.sum(weighted * c)
        gradient = self.scales["descriptor"] * residual @ self.reduced_x.T
        gradient += self.scales["laplacian"] * weighted
        if len(self.operators_x):
            commutator = np.matmul(c, self.operators_x) - np.matmul(self.operators_y, c)
            value += np.sum(commutator**2) / 2
            gradient += np.sum(
                np.matmul(commutator, self.operators_x.transpose(0, 2, 1))
                - np.matmul(self.operators_y.transpose(0, 2, 1), commutator),
                axis=0,
            )
        return float(value), gradient

    def hessian(self) -> tuple[np.ndarray, np.ndarray]:
        """Hessian H (k_y k_x, k_y k_x) and linear term b of E = ½ cᵀHc − bᵀc + const.

        c is C flattened row by row. With vec(A X B) = (A ⊗ Bᵀ) vec(X) for that order, the
        commutator C X − Y C has the matrix I ⊗ Xᵀ − Y ⊗ I, whose Gram matrix is
        I ⊗ X Xᵀ + YᵀY ⊗ I − Y ⊗ X − Yᵀ ⊗ Xᵀ, summed over the operator pairs.
        """
        k_y, k_x = self.shape
        a = self.reduced_x
        hessian = np.kron(np.eye(k_y), self.scales["descriptor"] * (a @ a.T))
        hessian[np.diag_indices_from(hessian)] += self.scales["laplacian"] * self.mask.ravel()
        if len(self.operators_x):
            ox, oy = self.operators_x, self.operators_y
            hessian += np.kron(np.eye(k_y), np.einsum("ijk,ilk->jl", ox, ox))
            hessian += np.kron(np.einsum("iks,ikr->sr", oy, oy), np.eye(k_x))
            # Σᵢ Yᵢ ⊗ Xᵢ as a (k_y², k_x²) product, reordered to rows (r, j), columns (s, l)
            cross = (oy.reshape(len(oy), -1).T @ ox.reshape(len(ox), -1)).reshape(
                k_y, k_y, k_x, k_x
            )
            cross = cross.transpose(0, 2, 1, 3).reshape(k_y * k_x, k_y * k_x)
            hessian -= cross
            hessian -= cross.T
        linear = (self.scales["descriptor"] * self.reduced_y @ a.T).ravel()
        return hessian, linear

    def minimize(self, solver: str = "auto") -> FunctionalMap:
        """The minimizer of E over C with the first column fixed.

        Parameters
        ----------
        solver : {"auto", "exact", "lbfgs"}
            See :data:`SOLVERS`.

        Returns
        -------
        FunctionalMap
            ``params`` hold the energy settings, ``solver`` and the minimal ``energy``.
        """
        if solver not in SOLVERS:
            raise ValueError(f"unknown solver {solver!r}; choose one of {SOLVERS}")
        k_y, k_x = self.shape
        if solver == "auto":
            solver = "exact" if k_y * (k_x - 1) <= EXACT_LIMIT else "lbfgs"
        matrix = np.zeros(self.shape)
        matrix[:, 0] = self.first_column
        unknown = np.ones(self.shape, dtype=bool)
        unknown[:, 0] = False
        free = unknown.ravel()
        if solver == "exact":
            hessian, linear = self.hessian()
            right = linear[free] - hessian[np.ix_(free, ~free)] @ self.first_column
            system = hessian[np.ix_(free, free)]
            try:
                solution = scipy.linalg.solve(system, right, assume_a="pos")
            except (np.linalg.LinAlgError, scipy.linalg.LinAlgWarning):
                # a singular Hessian (too few terms to pin every coefficient down):
                # the minimizer of least norm
                solution = scipy.linalg.lstsq(system, right)[0]
            matrix.ravel()[free] = solution
        else:

            def objective(values: np.ndarray) -> tuple[float, np.ndarray]:
                matrix.ravel()[free] = values
                value, gradient = self.value_and_gradient(matrix)
                return value, gradient.ravel()[free]

            solution = fmin_l_bfgs_b(objective, np.zeros(int(free.sum())), **LBFGS_OPTIONS)[0]
            matrix.ravel()[free] = solution
        params = {**self.params, "solver": solver, "energy": self.value(matrix)}
        return FunctionalMap(matrix, params)


def _check_pair(x: SpectralShape, y: SpectralShape, k_x: int, k_y: int) -> None:
    for name, shape, k in (("X", x, k_x), ("Y", y, k_y)):
        shape.basis(k)  # raises when too few eigenpairs were computed
        if k < 2:
            raise ValueError(f"k_{name.lower()} must be ≥ 2 (the constant and one more), got {k}")
        zero = shape.spectrum.zero_mask
        if not zero[0] or np.count_nonzero(zero) != 1:
            raise ValueError(
                f"functional maps need one constant eigenfunction first (one connected "
                f"component, Neumann boundary); {name} ({shape.mesh.name or 'unnamed'}) has "
                f"{np.count_nonzero(zero)} zero eigenvalue(s): repair or split the mesh"
            )


def _operator_scale(ox: np.ndarray, oy: np.ndarray, *, cross: bool, factor: float) -> float:
    """τ of a commutativity term: factor Σᵢ (k_y‖Xᵢ‖² + k_x‖Yᵢ‖² − 2 tr Xᵢ tr Yᵢ), or 1."""
    k_x, k_y = ox.shape[1], oy.shape[1]
    positive = k_y * np.sum(ox**2) + k_x * np.sum(oy**2)
    total = positive
    if cross:
        total -= 2 * np.sum(np.trace(ox, axis1=1, axis2=2) * np.trace(oy, axis1=1, axis2=2))
    total = max(float(total), 0.0)
    return 1.0 if total <= 1e-12 * positive else total * factor


def map_energy(
    x: SpectralShape,
    y: SpectralShape,
    desc_x: np.ndarray,
    desc_y: np.ndarray,
    *,
    k_x: int = DEFAULT_SIZE,
    k_y: int | None = None,
    descriptor_weight: float = DEFAULT_WEIGHTS["descriptor"],
    laplacian_weight: float = DEFAULT_WEIGHTS["laplacian"],
    commutativity_weight: float = DEFAULT_WEIGHTS["commutativity"],
    orientation_weight: float = DEFAULT_WEIGHTS["orientation"],
    orientation_reversing: bool = False,
    mask: str = "resolvent",
    gamma: float = 0.5,
    normalize: bool = True,
    weights: MapWeights | None = None,
) -> MapEnergy:
    """Build the energy E(C) minimized by :func:`functional_map` (same parameters)."""
    k_y = k_x if k_y is None else k_y
    _check_pair(x, y, k_x, k_y)
    chosen = MapWeights.resolve(
        weights,
        "map_energy",
        descriptor_weight=descriptor_weight,
        laplacian_weight=laplacian_weight,
        commutativity_weight=commutativity_weight,
        orientation_weight=orientation_weight,
    )
    w = np.array(
        [chosen.descriptor, chosen.laplacian, chosen.commutativity, chosen.orientation], float
    )
    if np.any(w < 0) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ValueError(f"the weights must be finite, ≥ 0 and not all zero, got {w}")
    w = w / w.sum()
    prepare = normalize_descriptors if normalize else check_descriptors
    desc_x, desc_y = prepare(x, desc_x), prepare(y, desc_y)
    if desc_x.shape[1] != desc_y.shape[1]:
        raise ValueError(
            f"the shapes need the same descriptors: X has {desc_x.shape[1]} columns, "
            f"Y {desc_y.shape[1]}"
        )
    reduced_x, reduced_y = x.project(desc_x, k_x), y.project(desc_y, k_y)
    weight_mask = laplacian_mask(
        x.spectrum.values[:k_x], y.spectrum.values[:k_y], kind=mask, gamma=gamma
    )
    smaller = min(k_x, k_y)
    count = max(effective_descriptor_count(reduced_x, reduced_y), 1e-12)
    factor = smaller / (k_x * k_y) / count
    taus = {
        "descriptor": smaller * np.sum(reduced_x[1:] ** 2) / k_x / count,
        "laplacian": smaller * np.sum(weight_mask) / (k_x * k_y),
    }
    taus = {name: value if value > 0 else 1.0 for name, value in taus.items()}
    blocks_x, blocks_y = [], []
    for name, weight, build, cross in (
        ("commutativity", w[2], multiplication_operators, True),
        ("orientation", w[3], orientation_operators, False),
    ):
        taus[name] = 1.0
        if weight > 0:
            options = {"reversing": orientation_reversing} if name == "orientation" else {}
            ox, oy = build(x, desc_x, k_x), build(y, desc_y, k_y, **options)
            taus[name] = _operator_scale(ox, oy, cross=cross, factor=factor)
            root = np.sqrt(weight / taus[name])
            blocks_x.append(root * ox)
            blocks_y.append(root * oy)
    scales = {name: float(wi / taus[name]) for name, wi in zip(DEFAULT_WEIGHTS, w, strict=True)}
    sign = np.sign(x.spectrum.vectors[0, 0] * y.spectrum.vectors[0, 0])
    first_column = np.zeros(k_y)
    first_column[0] = sign * np.sqrt(y.area / x.area)
    empty_x, empty_y = np.zeros((0, k_x, k_x)), np.zeros((0, k_y, k_y))
    params = {
        "k_x": k_x,
        "k_y": k_y,
        "weights": dict(zip(DEFAULT_WEIGHTS, w.tolist(), strict=True)),
        "orientation_reversing": orientation_reversing,
        "mask": mask,
        "gamma": gamma,
        "normalize": normalize,
        "descriptors": int(desc_x.shape[1]),
    }
    return MapEnergy(
        reduced_x,
        reduced_y,
        weight_mask,
        np.concatenate(blocks_x) if blocks_x else empty_x,
        np.concatenate(blocks_y) if blocks_y else empty_y,
        scales,
        first_column,
        params,
    )


def functional_map(
    x: SpectralShape,
    y: SpectralShape,
    desc_x: np.ndarray,
    desc_y: np.ndarray,
    *,
    k_x: int = DEFAULT_SIZE,
    k_y: int | None = None,
    descriptor_weight: float = DEFAULT_WEIGHTS["descriptor"],
    laplacian_weight: float = DEFAULT_WEIGHTS["laplacian"],
    commutativity_weight: float = DEFAULT_WEIGHTS["commutativity"],
    orientation_weight: float = DEFAULT_WEIGHTS["orientation"],
    orientation_reversing: bool = False,
    mask: str = "resolvent",
    gamma: float = 0.5,
    normalize: bool = True,
    weights: MapWeights | None = None,
    solver: str = "auto",
) -> FunctionalMap:
    """The functional map X → Y that minimizes the energy of the module docstring.

    Parameters
    ----------
    x, y : SpectralShape
        Source X and target Y, each with at least k eigenpairs of its operator (the first
        one constant: one connected component, Neumann boundary).
    desc_x, desc_y : array_like, shapes (n_x, p), (n_y, p)
        The same p descriptors on both shapes (e.g. WKS on the same number of energies).
    k_x : int, default 35 (:data:`DEFAULT_SIZE`)
        Source basis size.
    k_y : int, optional
        Target basis size (default k_x).
    descriptor_weight, laplacian_weight, commutativity_weight, orientation_weight : float
        Relative weights w ≥ 0 of the four terms (divided by their sum). Default
        :data:`DEFAULT_WEIGHTS`; ``orientation_weight=0`` drops the orientation term.
    orientation_reversing : bool, default False
        Look for an orientation-reversing map (a mirror image) instead.
    mask : {"resolvent", "difference"}, default "resolvent"
        Laplacian commutativity mask (:func:`albo.matching.terms.laplacian_mask`).
    gamma : float, default 0.5
        Exponent of the resolvent mask.
    normalize : bool, default True
        Divide each descriptor column by its M-norm first (pyFM's normalization).
    weights : MapWeights, optional
        The four weights as one value instead of the ``<term>_weight`` keywords (a weight
        given in both raises ``TypeError``).
    solver : {"auto", "exact", "lbfgs"}, default "auto"
        See :data:`SOLVERS`.

    Returns
    -------
    FunctionalMap
        C of shape (k_y, k_x); ``params`` record every setting and the energy reached.
    """
    chosen = MapWeights.resolve(
        weights,
        "functional_map",
        descriptor_weight=descriptor_weight,
        laplacian_weight=laplacian_weight,
        commutativity_weight=commutativity_weight,
        orientation_weight=orientation_weight,
    )
    energy = map_energy(
        x, y, desc_x, desc_y, k_x=k_x, k_y=k_y, weights=chosen,
        orientation_reversing=orientation_reversing, mask=mask, gamma=gamma,
        normalize=normalize,
    )  # fmt: skip
    return energy.minimize(solver)
