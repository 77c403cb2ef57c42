"""Runners for the experiments of Andreux et al. (2014), Figs. 1–4, 6 and 7.

Each runner computes one figure or table and returns plain data: :class:`Panels`
(meshes with one per-vertex field each, for :func:`albo.viz.render_panels`) for the
qualitative figures, dictionaries of NumPy arrays for the curves of Fig. 7. Nothing
here draws or writes files; :mod:`albo.report` and the ``albo reproduce`` / ``albo
demo`` commands do.

All operators and spectra of one run go through a :class:`SpectrumCache`, so a
shape's curvature, each operator and each spectrum are computed once however many
figures use them.

Choices the paper leaves open, fixed here (and stated in the report):

- Fig. 3: the paper's time t = 3·10⁻³ is for a shape of unit area; on a shape of area
  A the same diffusion is t·A (heat spreads over a length ∝ √t). The initial
  condition is a Gaussian of the Euclidean distance to the source vertex with
  σ = 2 mean edge lengths. Default source: the vertex nearest to the top centre of
  the bounding box (on TOSCA animals, the middle of the back).
- Fig. 4: φ₁₀ counts from φ₀ = constant; on a second pose the sign is chosen to
  agree with the first through the ground-truth correspondence.
- Fig. 7: HKS times are those of the null shape's spectrum, used on both shapes;
  descriptors are compared with the log-L2 distance; repeatability pools the best
  overlaps of all regions of all shapes of a deformation type, and the average
  over types is the mean of their curves.
"""

from __future__ import annotations

import hashlib
import time
import weakref
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment
from tqdm.auto import tqdm

from albo.evaluation.protocols import (
    DEFAULT_FRACTIONS,
    DEFAULT_THRESHOLDS,
    best_overlaps,
    hit_ratio,
    repeatability_curve,
    vertex_weights,
)
from albo.matching import farthest_point_sampling
from albo.mesh import Mesh, as_mesh

__all__ = [
    "ALB",
    "CLAIM_OVERLAP",
    "DATASET_NAMES",
    "HIT_FRACTIONS_REPORTED",
    "KIM",
    "LB",
    "OVERLAPS_REPORTED",
    "PAPER_HEAT_TIME",
    "POSE_AGREEMENT",
    "POSE_CORRELATION",
    "DeformationPair",
    "OperatorSpec",
    "Panels",
    "SpectrumCache",
    "covered_samples",
    "detect_regions",
    "eigenfunction_correlation",
    "fig1_consensus",
    "fig2_curvature",
    "fig3_heat",
    "fig4_eigenfunction",
    "fig6_mser",
    "fig7_hit_ratio",
    "fig7_repeatability",
    "load_pair",
    "match_labels",
    "mesh_key",
    "pose_scores",
    "regions_to_labels",
    "segment_agreement",
    "synthetic_pairs",
    "top_centre_vertex",
    "value_at",
]


PAPER_HEAT_TIME = 3e-3
"""Fig. 3 diffusion time for a unit-area shape."""

HIT_FRACTIONS_REPORTED = (0.0025, 0.005, 0.01)
"""Hit-ratio fractions of the deformed shape's points stated in the report (0.25 %, 0.5 %, 1 %)."""

OVERLAPS_REPORTED = (0.5, 0.75)
"""Overlap levels ν at which repeatability is stated in the report."""

CLAIM_OVERLAP = 0.5
"""Overlap level ν of the per-pair repeatability scores the §3.1 claim is decided on."""

POSE_AGREEMENT = "area share with the same segment on both poses"
"""Fig. 1 measurement, recorded in ``Panels.numbers`` as ``"<operator>: <this>"``."""

POSE_CORRELATION = "|correlation| of the eigenfunction across poses"
"""Fig. 4 measurement, recorded in ``Panels.numbers`` as ``"<operator>: <this>"``."""


# -- operators and the per-run cache -------------------------------------------------------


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
        from albo.operators import OPERATOR_KINDS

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

    def build(self, mesh: Mesh, curvature: Any) -> Any:
        """The :class:`albo.operators.Operator` of ``mesh`` (curvature reused)."""
        from albo.operators import build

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
        self._curvatures: dict[str, Any] = {}
        self._operators: dict[tuple[str, OperatorSpec], Any] = {}
        self._spectra: dict[tuple[str, OperatorSpec], Any] = {}
        self.eigen_seconds = 0.0
        self.eigen_count = 0

    def key(self, mesh: Mesh) -> str:
        """The :func:`mesh_key` of ``mesh``, computed once per Mesh object."""
        key = self._mesh_keys.get(mesh)
        if key is None:
            key = self._mesh_keys[mesh] = mesh_key(mesh)
        return key

    def curvature(self, mesh: Mesh) -> Any:
        """:func:`albo.principal_curvature` of ``mesh``."""
        from albo.curvature import principal_curvature

        key = self.key(mesh)
        if key not in self._curvatures:
            self._curvatures[key] = principal_curvature(mesh)
        return self._curvatures[key]

    def operator(self, mesh: Mesh, spec: OperatorSpec) -> Any:
        """The operator ``spec`` on ``mesh``."""
        key = (self.key(mesh), spec)
        if key not in self._operators:
            curvature = None if spec.kind == "lb" else self.curvature(mesh)
            self._operators[key] = spec.build(mesh, curvature)
        return self._operators[key]

    def spectrum(self, mesh: Mesh, spec: OperatorSpec, k: int | None = None) -> Any:
        """The ``k`` (default ``self.k``) smallest eigenpairs of operator ``spec`` on ``mesh``.

        A cached spectrum with at least ``k`` pairs is truncated rather than recomputed.
        """
        from albo.spectrum import eigen

        k = min(self.k if k is None else k, mesh.n_vertices - 1)
        key = (self.key(mesh), spec)
        cached = self._spectra.get(key)
        if cached is None or cached.k < k:
            start = time.perf_counter()
            cached = eigen(self.operator(mesh, spec), k=k)
            self.eigen_seconds += time.perf_counter() - start
            self.eigen_count += 1
            self._spectra[key] = cached
        return cached if cached.k == k else cached.head(k)

    def forget(self, mesh: Mesh) -> None:
        """Drop everything cached for ``mesh`` (to bound memory on large runs)."""
        key = self.key(mesh)
        self._curvatures.pop(key, None)
        for store in (self._operators, self._spectra):
            for cached in [c for c in store if c[0] == key]:
                del store[cached]


# -- qualitative figures ----------------------------------------------------------------------


@dataclass
class Panels:
    """A row of meshes, each coloured by one per-vertex field (one figure of the paper).

    Attributes
    ----------
    name : str
        Figure id, e.g. ``"fig2"``; also the output file stem.
    caption : str
        What is shown and how it was computed.
    meshes : list of Mesh
        One per panel.
    fields : list of ndarray, each shape (n_p,)
        Per-vertex scalars (``kind="scalar"``) or integer labels, −1 = none.
    titles : list of str
        Panel captions.
    kind : {"scalar", "labels"}
    cmap : str
        Matplotlib colormap for scalars.
    clim : list of (low, high) or None
        Per-panel colour limits (None = the field's range).
    bar_title : str
        What the colour bar of scalar panels measures, with its units.
    numbers : dict of str to float
        Measurements that go with the figure (stated in the report).
    """

    name: str
    caption: str
    meshes: list[Mesh]
    fields: list[np.ndarray]
    titles: list[str]
    kind: str = "scalar"
    cmap: str = "viridis"
    clim: list[tuple[float, float] | None] | None = None
    bar_title: str = ""
    numbers: dict[str, float] = field(default_factory=dict)


def _robust_limits(values: np.ndarray, low: float = 5.0, high: float = 95.0) -> tuple[float, float]:
    lo, hi = np.percentile(values, [low, high])
    return float(lo), float(hi if hi > lo else lo + 1.0)


def fig2_curvature(meshes: Sequence[Mesh], cache: SpectrumCache) -> Panels:
    """Fig. 2: the maximal principal curvature κ_max on each shape.

    Parameters
    ----------
    meshes : sequence of Mesh
        Shapes to show (the paper shows two TOSCA shapes).
    cache : SpectrumCache
        Supplies the curvature (normal-cycle estimate).

    Returns
    -------
    Panels
        κ_max (1/length) per vertex, colour limits at the 5th/95th percentiles, blue = low.
    """
    meshes = [as_mesh(m) for m in meshes]
    kmax = [cache.curvature(m).kmax for m in meshes]
    return Panels(
        name="fig2",
        caption="Fig. 2: maximal principal curvature κ_max (normal-cycle estimate, 1/length); "
        "blue = low, colour limits at the 5th and 95th percentiles.",
        meshes=meshes,
        fields=kmax,
        titles=[f"{m.name or 'shape'}: κ_max" for m in meshes],
        cmap="jet",
        clim=[_robust_limits(k) for k in kmax],
        bar_title="κ_max [1/length]",
    )


def top_centre_vertex(mesh: Mesh) -> int:
    """The vertex nearest to the centre of the top face (+z) of the bounding box.

    On z-up TOSCA animals this is a point in the middle of the back.
    """
    mesh = as_mesh(mesh)
    low, high = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    target = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, high[2]])
    return int(np.argmin(np.linalg.norm(mesh.vertices - target, axis=1)))


def fig3_heat(
    mesh: Mesh,
    cache: SpectrumCache,
    alpha: float = 10.0,
    unit_area_time: float = PAPER_HEAT_TIME,
    source: int | None = None,
    steps: int = 40,
) -> Panels:
    """Fig. 3: heat diffusion from a peaked Gaussian, anisotropic (both pairings) vs isotropic.

    Parameters
    ----------
    mesh : Mesh
        The shape (the paper uses a horse).
    cache : SpectrumCache
        Supplies the operators.
    alpha : float
        Anisotropy strength of the two ALB operators.
    unit_area_time : float
        Diffusion time for a unit-area shape; the time used is ``unit_area_time · area``.
    source : int, optional
        Centre vertex of the initial Gaussian; default :func:`top_centre_vertex`.
    steps : int
        Implicit Euler steps (each of length t / steps).

    Returns
    -------
    Panels
        u(t) / max u(t) for ALB "own" pairing, LB, ALB "cross" pairing (left to right);
        ``numbers`` holds the area fraction where u ≥ ½ max u for each.
    """
    from albo.diffusion import heat_diffusion

    mesh = as_mesh(mesh)
    source = top_centre_vertex(mesh) if source is None else int(source)
    if not 0 <= source < mesh.n_vertices:
        raise ValueError(f"source vertex {source} is outside [0, {mesh.n_vertices - 1}]")
    sigma = 2.0 * float(mesh.edge_lengths.mean())
    distance = np.linalg.norm(mesh.vertices - mesh.vertices[source], axis=1)
    initial = np.exp(-0.5 * (distance / sigma) ** 2)
    t = unit_area_time * mesh.area
    specs = [
        OperatorSpec("alb", alpha, "own"),
        LB,
        OperatorSpec("alb", alpha, "cross"),
    ]
    fields, numbers = [], {}
    for spec in specs:
        heat = np.asarray(
            heat_diffusion(cache.operator(mesh, spec), initial, t, method="implicit", steps=steps)
        )
        heat = heat / heat.max()
        fields.append(heat)
        numbers[f"{spec.label}: area share with u ≥ ½ max"] = float(
            mesh.vertex_areas[heat >= 0.5].sum() / mesh.area
        )
    return Panels(
        name="fig3",
        caption=f"Fig. 3: heat u(t) from a Gaussian (σ = 2 mean edges) at vertex {source}, "
        f"t = {unit_area_time:g} × area (implicit Euler, {steps} steps), each panel "
        f"divided by its maximum. Left: ALB α={alpha:g} own pairing; middle: isotropic LB; "
        f"right: ALB α={alpha:g} cross pairing (Eq. 3).",
        meshes=[mesh] * 3,
        fields=fields,
        titles=[
            s.label + (" own" if s.kind == "alb" and s.pairing == "own" else "") for s in specs
        ],
        cmap="turbo",
        clim=[(0.0, 1.0)] * 3,
        bar_title="u(t) / max u(t) [dimensionless]",
        numbers=numbers,
    )


def eigenfunction_correlation(
    phi_a: np.ndarray, phi_b: np.ndarray, labels_b: np.ndarray, mass_b: Any
) -> float:
    """Area-weighted correlation of an eigenfunction of shape A with one of shape B.

    Parameters
    ----------
    phi_a : ndarray, shape (n_a,)
    phi_b : ndarray, shape (n_b,)
    labels_b : ndarray of int, shape (n_b,)
        Ground truth B → A (−1 = none); φ_a is pulled back to B through it.
    mass_b : sparse (n_b, n_b) or ndarray (n_b,)
        Vertex areas of B.

    Returns
    -------
    float
        ⟨φ_a∘g, φ_b⟩ / (‖φ_a∘g‖ ‖φ_b‖) over the matched vertices of B, in [−1, 1] (its sign
        says whether φ_b must be flipped to agree with φ_a).
    """
    labels_b = np.asarray(labels_b)
    valid = labels_b >= 0
    pulled, own = np.asarray(phi_a)[labels_b[valid]], np.asarray(phi_b)[valid]
    weights = vertex_weights(mass_b, len(labels_b))[valid]
    norms = np.sqrt(np.sum(weights * pulled**2) * np.sum(weights * own**2))
    return float(np.sum(weights * pulled * own) / norms) if norms > 0 else 0.0


def fig4_eigenfunction(
    mesh_a: Mesh,
    mesh_b: Mesh,
    cache: SpectrumCache,
    labels_b: np.ndarray | None = None,
    index: int = 10,
    alpha: float = 10.0,
) -> Panels:
    """Fig. 4: the eigenfunction φ_index of LB and of ALB on two poses.

    Parameters
    ----------
    mesh_a, mesh_b : Mesh
        Two poses (or two shapes).
    cache : SpectrumCache
        Supplies the spectra (needs ``cache.k > index``).
    labels_b : ndarray of int, shape (n_b,), optional
        Ground truth mesh_b → mesh_a (−1 = none). When given, φ on mesh_b is sign-aligned
        with mesh_a and ``numbers`` holds the area-weighted correlation |⟨φ_a∘g, φ_b⟩| for
        each operator (1 = the eigenfunction is preserved across the poses).
    index : int
        Which eigenfunction (φ₀ is the constant one).
    alpha : float
        Anisotropy strength of the ALB operator.

    Returns
    -------
    Panels
        LB on a, LB on b, ALB on a, ALB on b; colour limits symmetric about 0.
    """
    mesh_a, mesh_b = as_mesh(mesh_a), as_mesh(mesh_b)
    if index >= cache.k:
        raise ValueError(f"eigenfunction {index} needs k > {index}, the cache has k = {cache.k}")
    fields, titles, numbers = [], [], {}
    for spec in (LB, OperatorSpec("alb", alpha)):
        phi_a = cache.spectrum(mesh_a, spec).vectors[:, index]
        phi_b = cache.spectrum(mesh_b, spec).vectors[:, index].copy()
        if labels_b is not None:
            mass_b = cache.operator(mesh_b, spec).mass
            correlation = eigenfunction_correlation(phi_a, phi_b, labels_b, mass_b)
            if correlation < 0:
                phi_b = -phi_b
            numbers[f"{spec.label}: {POSE_CORRELATION}"] = abs(correlation)
        fields += [phi_a, phi_b]
        titles += [f"{spec.label} φ{index}, {mesh_a.name}", f"{spec.label} φ{index}, {mesh_b.name}"]
    meshes = [mesh_a, mesh_b, mesh_a, mesh_b]
    clim = [(-float(np.abs(f).max()), float(np.abs(f).max())) for f in fields]
    return Panels(
        name="fig4",
        caption=f"Fig. 4: eigenfunction φ{index} (φ₀ = constant) of the isotropic LB operator "
        f"(left pair) and of ALB α={alpha:g} (right pair) on {mesh_a.name} and {mesh_b.name}.",
        meshes=meshes,
        fields=fields,
        titles=titles,
        cmap="coolwarm",
        clim=clim,
        bar_title=f"φ{index} [1/length, M-orthonormal]",
        numbers=numbers,
    )


def detect_regions(
    mesh: Mesh, cache: SpectrumCache, spec: OperatorSpec, k: int | None = None
) -> Any:
    """Diffusion-geometric MSER (:func:`albo.regions.diffusion_mser`) with operator ``spec``.

    The autodiffusivity is computed from ``k`` eigenpairs (default ``cache.k``).

    Returns
    -------
    albo.regions.RegionSet
        ``regions`` is a tuple of vertex index arrays.
    """
    from albo.regions import diffusion_mser

    op = cache.operator(mesh, spec)
    return diffusion_mser(cache.spectrum(mesh, spec, k), mesh, areas=op.mass)


def regions_to_labels(regions: Sequence[np.ndarray], n_vertices: int) -> np.ndarray:
    """Paint possibly nested regions into one label per vertex, smaller regions on top.

    Parameters
    ----------
    regions : sequence of ndarray of int
        Vertex indices of each region.
    n_vertices : int

    Returns
    -------
    ndarray of int64, shape (n_vertices,), read-only
        Index of the smallest region containing each vertex, −1 for none
        (:meth:`albo.regions.RegionSet.to_labels`).
    """
    from albo.regions import RegionSet

    return RegionSet(regions).to_labels(n_vertices)


def fig6_mser(
    mesh: Mesh,
    cache: SpectrumCache,
    alphas: Sequence[float] = (0.0, 5.0, 10.0),
    k: int | None = None,
) -> Panels:
    """Fig. 6: maximally stable components of the ALB diffusion for several α.

    Parameters
    ----------
    mesh : Mesh
        The shape (the paper uses a horse).
    cache : SpectrumCache
    alphas : sequence of float
        α = 0 is the isotropic LB operator.
    k : int, optional
        Eigenpairs for the diffusion (default ``cache.k``).

    Returns
    -------
    Panels
        Region labels (smallest region on top, −1 = none); ``numbers`` counts the regions.
    """
    mesh = as_mesh(mesh)
    fields, titles, numbers = [], [], {}
    for alpha in alphas:
        spec = LB if alpha == 0 else OperatorSpec("alb", float(alpha))
        regions = detect_regions(mesh, cache, spec, k).regions
        fields.append(regions_to_labels(regions, mesh.n_vertices))
        titles.append(f"α = {alpha:g} ({len(regions)} regions)")
        numbers[f"α={alpha:g}: number of regions"] = float(len(regions))
    return Panels(
        name="fig6",
        caption="Fig. 6: maximally stable components of the ALB diffusion (diffusion-geometric "
        f"MSER) on {mesh.name} for α = {', '.join(f'{a:g}' for a in alphas)} "
        "(α = 0 is the standard LB operator); gray = in no region, nested regions drawn "
        "smallest on top.",
        meshes=[mesh] * len(alphas),
        fields=fields,
        titles=titles,
        kind="labels",
        numbers=numbers,
    )


def match_labels(
    labels_a: np.ndarray, labels_b: np.ndarray, correspondence_b: np.ndarray, areas_b: np.ndarray
) -> np.ndarray:
    """Relabel a segmentation of shape B so that its labels agree with shape A's.

    Labels are paired by maximum total overlap area (Hungarian assignment on the
    area-weighted contingency table through the correspondence); unpaired B labels get
    fresh numbers after A's.

    Parameters
    ----------
    labels_a : ndarray of int, shape (n_a,)
    labels_b : ndarray of int, shape (n_b,)
    correspondence_b : ndarray of int, shape (n_b,)
        Vertex of A for each vertex of B (−1 = none).
    areas_b : ndarray, shape (n_b,)
        Vertex areas of B.

    Returns
    -------
    ndarray of int64, shape (n_b,)
    """
    labels_a, labels_b = np.asarray(labels_a), np.asarray(labels_b)
    valid = (correspondence_b >= 0) & (labels_b >= 0)
    valid[valid] &= labels_a[correspondence_b[valid]] >= 0
    n_a, n_b = int(labels_a.max()) + 1, int(labels_b.max()) + 1
    table = np.zeros((n_b, n_a))
    np.add.at(table, (labels_b[valid], labels_a[correspondence_b[valid]]), areas_b[valid])
    rows, cols = linear_sum_assignment(table, maximize=True)
    mapping = np.arange(n_a, n_a + n_b)
    mapping[rows] = cols
    unpaired = np.setdiff1d(np.arange(n_b), rows)
    mapping[unpaired] = n_a + np.arange(len(unpaired))
    out = np.where(labels_b >= 0, mapping[np.maximum(labels_b, 0)], -1)
    return out.astype(np.int64)


def segment_agreement(
    labels_a: np.ndarray, labels_b: np.ndarray, correspondence_b: np.ndarray, areas_b: np.ndarray
) -> tuple[np.ndarray, float]:
    """How much of shape B lands in the same segment as its correspondent on shape A.

    Parameters are those of :func:`match_labels`.

    Returns
    -------
    relabelled_b : ndarray of int64, shape (n_b,)
        B's segmentation relabelled to agree with A's (:func:`match_labels`).
    share : float
        Area share of B's matched vertices whose segment equals their correspondent's, in
        [0, 1] (1 = both poses produce the same regions).
    """
    correspondence_b = np.asarray(correspondence_b)
    relabelled = match_labels(labels_a, labels_b, correspondence_b, areas_b)
    valid = correspondence_b >= 0
    agree = valid.copy()
    agree[valid] = np.asarray(labels_a)[correspondence_b[valid]] == relabelled[valid]
    return relabelled, float(areas_b[agree].sum() / areas_b[valid].sum())


def pose_scores(
    pair: DeformationPair,
    cache: SpectrumCache,
    *,
    k: int | None = None,
    alpha: float = 10.0,
    index: int = 10,
    consensus: bool = True,
    seed: int = 0,
) -> dict[str, dict[str, float]]:
    """The measurements of Figs. 1 and 4 on one pair, for LB and ALB.

    Parameters
    ----------
    pair : DeformationPair
        Two poses with their ground truth.
    cache : SpectrumCache
    k : int, optional
        Eigenpairs used (default ``cache.k``; a cached larger spectrum is truncated).
    alpha : float
        α of the ALB operator.
    index : int
        The eigenfunction of Fig. 4.
    consensus : bool
        Also run the consensus segmentation of Fig. 1 (the costly part).
    seed : int
        Seed of the consensus k-means runs.

    Returns
    -------
    dict
        ``{"fig4": {label: |correlation| of φ_index}, "fig1": {label: agreement share}}``
        (``"fig1"`` only with ``consensus``).
    """
    from albo.regions import consensus_segmentation

    scores: dict[str, dict[str, float]] = {"fig4": {}}
    if consensus:
        scores["fig1"] = {}
    for spec in (LB, OperatorSpec("alb", alpha)):
        spectra = [cache.spectrum(m, spec, k) for m in (pair.null, pair.deformed)]
        mass_b = cache.operator(pair.deformed, spec).mass
        scores["fig4"][spec.label] = abs(
            eigenfunction_correlation(
                spectra[0].vectors[:, index], spectra[1].vectors[:, index], pair.labels, mass_b
            )
        )
        if consensus:
            seg_a, seg_b = (
                consensus_segmentation(
                    spectrum, m, seed=seed, areas=cache.operator(m, spec).mass
                ).labels
                for spectrum, m in zip(spectra, (pair.null, pair.deformed), strict=True)
            )
            areas_b = pair.deformed.vertex_areas
            scores["fig1"][spec.label] = segment_agreement(seg_a, seg_b, pair.labels, areas_b)[1]
    return scores


def fig1_consensus(
    mesh_a: Mesh,
    mesh_b: Mesh,
    labels_b: np.ndarray,
    cache: SpectrumCache,
    alpha: float = 10.0,
    seed: int = 0,
) -> Panels:
    """Fig. 1: consensus segmentation with LB and with ALB on two poses.

    Parameters
    ----------
    mesh_a, mesh_b : Mesh
        Two poses of one shape.
    labels_b : ndarray of int, shape (n_b,)
        Ground truth mesh_b → mesh_a (−1 = none).
    cache : SpectrumCache
    alpha : float
        Anisotropy strength of the ALB operator.
    seed : int
        Seed of the k-means runs.

    Returns
    -------
    Panels
        Labels (pose b relabelled to agree with pose a); ``numbers`` holds, per operator,
        the area share of pose b whose segment agrees with its correspondent's on pose a
        (1 = both poses produce the same regions).
    """
    from albo.regions import consensus_segmentation

    mesh_a, mesh_b = as_mesh(mesh_a), as_mesh(mesh_b)
    labels_b = np.asarray(labels_b)
    fields, titles, numbers = [], [], {}
    for spec in (LB, OperatorSpec("alb", alpha)):
        seg_a, seg_b = (
            consensus_segmentation(
                cache.spectrum(m, spec), m, seed=seed, areas=cache.operator(m, spec).mass
            ).labels
            for m in (mesh_a, mesh_b)
        )
        seg_b, share = segment_agreement(seg_a, seg_b, labels_b, mesh_b.vertex_areas)
        numbers[f"{spec.label}: {POSE_AGREEMENT}"] = share
        fields += [seg_a, seg_b]
        titles += [f"{spec.label}, {mesh_a.name}", f"{spec.label}, {mesh_b.name}"]
    return Panels(
        name="fig1",
        caption="Fig. 1: consensus segmentation (k-means on the GPS embedding, probabilistic "
        f"consensus) with the standard LB operator (left pair) and ALB α={alpha:g} (right "
        f"pair) on {mesh_a.name} and {mesh_b.name}; segments of the second pose are "
        "coloured like their best-overlapping segment on the first.",
        meshes=[mesh_a, mesh_b, mesh_a, mesh_b],
        fields=fields,
        titles=titles,
        kind="labels",
        numbers=numbers,
    )


# -- Fig. 7: quantitative experiments ---------------------------------------------------------


def fig7_hit_ratio(
    null: Mesh,
    deformed: Mesh,
    labels: np.ndarray,
    cache: SpectrumCache,
    alphas: Sequence[float] = (1.0, 5.0, 10.0, 20.0),
    n_samples: int = 1000,
    fractions: np.ndarray = DEFAULT_FRACTIONS,
    seed: int = 0,
    progress: bool = False,
) -> dict[str, Any]:
    """Fig. 7 left: hit ratio of isotropic HKS vs anisotropic HKS (ALB spectra).

    Parameters
    ----------
    null, deformed : Mesh
        The null pose and a nearly isometric deformation of it.
    labels : ndarray of int, shape (n_deformed,)
        Ground truth deformed → null (−1 = none).
    cache : SpectrumCache
    alphas : sequence of float
        α of the anisotropic HKS curves.
    n_samples : int
        Farthest-point samples on the null vertices that have a correspondent
        (:func:`covered_samples`).
    fractions : ndarray, shape (P,)
        Fractions p of the deformed shape's points (0 to 1 %).
    seed : int
        Seed of the farthest point sampling.
    progress : bool
        Show a progress bar on stderr when it is a terminal.

    Returns
    -------
    dict
        ``fractions`` (P,), ``curves`` {label: (P,) hit ratio in [0, 1]}, ``scores``
        {label: mean hit ratio in % at :data:`HIT_FRACTIONS_REPORTED`}, ``n_samples``,
        ``null`` and ``deformed`` names.
    """
    from albo.descriptors import default_times, hks

    null, deformed = as_mesh(null), as_mesh(deformed)

    samples = covered_samples(null, labels, n_samples, seed=seed)
    specs = [LB] + [OperatorSpec("alb", float(a)) for a in alphas]
    curves = {}
    for spec in tqdm(
        specs, desc="Fig. 7 hit ratio", disable=None if progress else True, leave=False
    ):
        spectrum_null = cache.spectrum(null, spec)
        times = default_times(spectrum_null)
        desc_null = hks(spectrum_null, times=times)
        desc_deformed = hks(cache.spectrum(deformed, spec), times=times)
        label = "isotropic HKS" if spec.kind == "lb" else f"anisotropic HKS α={spec.alpha:g}"
        curves[label] = hit_ratio(
            desc_null, desc_deformed, samples, labels, fractions, metric="log-l2"
        )
    fractions = np.asarray(fractions, dtype=np.float64)
    return {
        "fractions": fractions,
        "curves": curves,
        "scores": {
            label: 100
            * float(np.mean([value_at(fractions, curve, p) for p in HIT_FRACTIONS_REPORTED]))
            for label, curve in curves.items()
        },
        "n_samples": len(samples),
        "null": null.name,
        "deformed": deformed.name,
    }


def covered_samples(null: Mesh, labels: np.ndarray, n_samples: int, seed: int = 0) -> np.ndarray:
    """Farthest-point samples among the null vertices that some deformed vertex maps to.

    On a partial deformed shape (SHREC'16 holes and cuts) the rest of the null shape has
    no correspondent, so a sample there could never be hit; on a complete shape every
    vertex is covered and this is plain farthest point sampling of the null shape.

    Parameters
    ----------
    null : Mesh
    labels : ndarray of int, shape (n_deformed,)
        Ground truth deformed → null (−1 = none).
    n_samples : int
        At most this many samples (fewer when fewer vertices are covered).
    seed : int
        Seed of :func:`albo.matching.farthest_point_sampling`.

    Returns
    -------
    ndarray of int64, shape (s,)
        Null vertices.
    """
    labels = np.asarray(labels)
    covered = np.zeros(null.n_vertices, dtype=bool)
    covered[labels[labels >= 0]] = True
    if covered.all():
        return farthest_point_sampling(null, min(n_samples, null.n_vertices), seed=seed)
    faces = null.faces[covered[null.faces].all(axis=1)]  # FPS takes the vertices of faces
    if len(faces) == 0:
        raise ValueError("the ground truth covers no face of the null shape: nothing to sample")
    inside = Mesh(null.vertices, faces, name=null.name)
    n_inside = len(np.unique(faces))
    return farthest_point_sampling(inside, min(n_samples, n_inside), seed=seed)


@dataclass
class DeformationPair:
    """A null shape, a deformation of it and the ground truth between them.

    Attributes
    ----------
    null, deformed : Mesh
    labels : ndarray of int, shape (n_deformed,)
        Null vertex of each deformed vertex (−1 = none).
    kind : str
        Deformation type (``"isometry"``, ``"topology"``, ``"holes"``, ...).
    strength : int
        Strength level 1–5 (0 when the data give none).
    synthetic : bool
        True when generated by :mod:`albo.evaluation.deformations`.
    source : str
        Where it comes from, e.g. ``"SHREC'10 horse"``, ``"TOSCA poses"``.
    """

    null: Mesh
    deformed: Mesh
    labels: np.ndarray
    kind: str
    strength: int
    synthetic: bool
    source: str

    @property
    def row(self) -> str:
        """Table row name: deformation type and source; synthetic rows say so."""
        if self.synthetic:
            return f"{self.kind} (synthetic, from {self.source})"
        return f"{self.kind} ({self.source})"


def fig7_repeatability(
    pairs: Iterable[DeformationPair],
    cache: SpectrumCache,
    specs: Sequence[OperatorSpec] = (LB, ALB, KIM),
    thresholds: np.ndarray = DEFAULT_THRESHOLDS,
    progress: bool = False,
    total: int | None = None,
    detector: Callable[[Mesh, SpectrumCache, OperatorSpec], Any] = detect_regions,
    on_pair: Callable[[DeformationPair], None] | None = None,
) -> dict[str, Any]:
    """Fig. 7 middle/right: MSER repeatability per deformation type, real and synthetic apart.

    Regions are detected on every null shape once per operator and on every deformed
    shape; each deformed region's best overlap (Eq. 18) with a null region is pooled per
    table row (deformation type and source); the row's curve is the percentage of pooled
    regions above each overlap level. Deformed shapes are dropped from the cache after use.

    Parameters
    ----------
    pairs : iterable of DeformationPair
    cache : SpectrumCache
    specs : sequence of OperatorSpec
        Operators compared (default LB, ALB α=10, Kim α=10).
    thresholds : ndarray, shape (T,)
        Overlap levels ν.
    progress : bool
        Show a progress bar on stderr when it is a terminal.
    total : int, optional
        Number of pairs, for the progress bar when ``pairs`` is a generator.
    detector : callable, optional
        ``detector(mesh, cache, spec) -> RegionSet``; default :func:`detect_regions`.
    on_pair : callable, optional
        Called with each pair after its regions, before the deformed shape's spectra are
        dropped from the cache (to measure more on the same spectra).

    Returns
    -------
    dict
        ``thresholds`` (T,); ``rows`` {row: {"synthetic": bool, "kind": str, "pairs": int,
        "curves": {spec label: (T,) %}, "regions": {spec label: mean regions per deformed
        shape}}}; ``average`` {"real"|"synthetic": {spec label: (T,) mean of the rows'
        curves}}; ``operators`` [spec labels]; ``pairs`` [PairScores: each pair's own
        repeatability in % at :data:`CLAIM_OVERLAP` per spec label, for the paired
        statistics of :mod:`albo.evaluation.claims`].
    """
    from albo.evaluation.claims import PairScores

    thresholds = np.asarray(thresholds, dtype=np.float64)
    pooled: dict[str, dict[str, list[np.ndarray]]] = defaultdict(lambda: defaultdict(list))
    info: dict[str, dict[str, Any]] = {}
    null_regions: dict[tuple[str, OperatorSpec], Any] = {}
    scores: list[PairScores] = []
    level = np.array([CLAIM_OVERLAP])
    for pair in tqdm(
        pairs, desc="Fig. 7 repeatability", total=total, disable=None if progress else True
    ):
        row = info.setdefault(
            pair.row, {"synthetic": pair.synthetic, "kind": pair.kind, "pairs": 0}
        )
        row["pairs"] += 1
        null_key = cache.key(pair.null)
        for spec in specs:
            key = (null_key, spec)
            if key not in null_regions:
                null_regions[key] = detector(pair.null, cache, spec).regions
            regions_deformed = detector(pair.deformed, cache, spec).regions
            mass = cache.operator(pair.deformed, spec).mass
            pooled[pair.row][spec.label].append(
                best_overlaps(null_regions[key], regions_deformed, pair.labels, mass)
            )
        own = {
            spec.label: float(repeatability_curve(pooled[pair.row][spec.label][-1], level)[0])
            for spec in specs
        }
        scores.append(PairScores(pair.deformed.name, pair.row, pair.kind, pair.synthetic, own))
        if on_pair is not None:
            on_pair(pair)
        cache.forget(pair.deformed)
    rows = {}
    for name, row in info.items():
        curves = {
            label: repeatability_curve(np.concatenate(pooled[name][label]), thresholds)
            for label in (s.label for s in specs)
        }
        counts = {
            label: float(np.mean([len(b) for b in pooled[name][label]]))
            for label in (s.label for s in specs)
        }
        rows[name] = {**row, "curves": curves, "regions": counts}
    average = {}
    for group, synthetic in (("real", False), ("synthetic", True)):
        members = [r for r in rows.values() if r["synthetic"] is synthetic]
        if members:
            average[group] = {
                s.label: np.mean([r["curves"][s.label] for r in members], axis=0) for s in specs
            }
    return {
        "thresholds": thresholds,
        "rows": rows,
        "average": average,
        "operators": [s.label for s in specs],
        "pairs": scores,
    }


def value_at(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """Linear interpolation of a curve y(x) at ``at`` (x ascending)."""
    return float(np.interp(at, np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)))


DATASET_NAMES = {"tosca": "TOSCA", "shrec10": "SHREC'10", "kids": "KIDS", "shrec16": "SHREC'16"}
"""Display names of the layouts found by :func:`albo.datasets.discover`."""


def load_pair(entry: Any) -> DeformationPair:
    """Load a real pair found by :func:`albo.datasets.discover` (meshes repaired, labels kept).

    Parameters
    ----------
    entry : albo.datasets.ShapePair

    Returns
    -------
    DeformationPair
        ``synthetic=False``; ``source`` is the dataset's display name.
    """
    null, deformed, labels = entry.load()
    return DeformationPair(
        null=null,
        deformed=deformed,
        labels=labels,
        kind=entry.kind,
        strength=entry.strength,
        synthetic=False,
        source=DATASET_NAMES.get(entry.dataset, entry.dataset),
    )


def synthetic_pairs(
    null: Mesh,
    kinds: Sequence[str] | None = None,
    strengths: Sequence[int] = (1, 2, 3, 4, 5),
    seed: int = 0,
) -> Iterable[DeformationPair]:
    """SHREC'10-style deformations of a null shape from :mod:`albo.evaluation.deformations`.

    Parameters
    ----------
    null : Mesh
        The null shape (its ``name`` becomes the pairs' ``source``).
    kinds : sequence of str, optional
        Deformation types (default: every type the generator has).
    strengths : sequence of int
        Strength levels 1–5.
    seed : int
        Seed of the generator (outputs are reproducible from it).

    Yields
    ------
    DeformationPair
        ``synthetic=True``.
    """
    from albo.evaluation.deformations import KINDS, generate

    for deformed in generate(null, KINDS if kinds is None else kinds, strengths, seed):
        yield DeformationPair(
            null=null,
            deformed=deformed.mesh,
            labels=np.asarray(deformed.labels),
            kind=deformed.kind,
            strength=int(deformed.strength),
            synthetic=True,
            source=null.name or "null shape",
        )
