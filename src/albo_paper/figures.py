"""The qualitative figures of Andreux et al. (2014), Figs. 1–4 and 6, and the pose measures.

Each runner returns :class:`Panels` (meshes with one per-vertex field each, for
:func:`albo.viz.render_panels`); nothing here draws or writes files
(:mod:`albo_paper.reproduction` and the ``albo demo`` command do). Figs. 1 and 4 and the
per-pair :func:`pose_scores` share one computation each (:func:`consensus_pair`,
:func:`eigenfunction_pair`).

Choices the paper leaves open, fixed here (and stated in the report):

- Fig. 3: the paper's time t = 3·10⁻³ is for a shape of unit area; on a shape of area
  A the same diffusion is t·A (heat spreads over a length ∝ √t). The initial
  condition is a Gaussian of the Euclidean distance to the source vertex with
  σ = 2 mean edge lengths. Default source: the vertex nearest to the top centre of
  the bounding box (on TOSCA animals, the middle of the back).
- Fig. 4: φ₁₀ counts from φ₀ = constant; on a second pose the sign is chosen to
  agree with the first through the truth.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from albo.diffusion import heat_diffusion
from albo.evaluation.protocols import vertex_weights
from albo.evaluation.segments import segment_agreement
from albo.mesh import Mesh, as_mesh
from albo.pairs import ShapePair
from albo.regions import RegionSet, consensus_segmentation, diffusion_mser
from albo.viz.fields import top_centre_vertex
from albo_paper.spectra import LB, OperatorSpec, SpectrumCache

__all__ = [
    "PAPER_HEAT_TIME",
    "POSE_AGREEMENT",
    "POSE_CORRELATION",
    "Panels",
    "PoseMeasures",
    "consensus_pair",
    "detect_regions",
    "eigenfunction_correlation",
    "eigenfunction_pair",
    "fig1_consensus",
    "fig2_curvature",
    "fig3_heat",
    "fig4_eigenfunction",
    "fig6_mser",
    "pose_operators",
    "pose_scores",
    "regions_to_labels",
    "top_centre_vertex",
]


PAPER_HEAT_TIME = 3e-3
"""Fig. 3 diffusion time for a unit-area shape."""

POSE_AGREEMENT = "area share with the same segment on both poses"
"""Fig. 1 measurement, recorded in ``Panels.numbers`` as ``"<operator>: <this>"``."""

POSE_CORRELATION = "|correlation| of the eigenfunction across poses"
"""Fig. 4 measurement, recorded in ``Panels.numbers`` as ``"<operator>: <this>"``."""


@dataclass(frozen=True)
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
    phi_a: np.ndarray, phi_b: np.ndarray, truth_b: np.ndarray, mass_b: Any
) -> float:
    """Area-weighted correlation of an eigenfunction of shape A with one of shape B.

    Parameters
    ----------
    phi_a : ndarray, shape (n_a,)
    phi_b : ndarray, shape (n_b,)
    truth_b : ndarray of int, shape (n_b,)
        Truth B → A (−1 = none); φ_a is pulled back to B through it.
    mass_b : sparse (n_b, n_b) or ndarray (n_b,)
        Vertex areas of B.

    Returns
    -------
    float
        ⟨φ_a∘g, φ_b⟩ / (‖φ_a∘g‖ ‖φ_b‖) over the matched vertices of B, in [−1, 1] (its sign
        says whether φ_b must be flipped to agree with φ_a).
    """
    truth_b = np.asarray(truth_b)
    valid = truth_b >= 0
    pulled, own = np.asarray(phi_a)[truth_b[valid]], np.asarray(phi_b)[valid]
    weights = vertex_weights(mass_b, len(truth_b))[valid]
    norms = np.sqrt(np.sum(weights * pulled**2) * np.sum(weights * own**2))
    return float(np.sum(weights * pulled * own) / norms) if norms > 0 else 0.0


def pose_operators(alpha: float) -> tuple[OperatorSpec, OperatorSpec]:
    """The two operators Figs. 1 and 4 compare: LB and ALB α."""
    return LB, OperatorSpec("alb", alpha)


def eigenfunction_pair(
    mesh_a: Mesh,
    mesh_b: Mesh,
    cache: SpectrumCache,
    spec: OperatorSpec,
    truth_b: np.ndarray | None,
    *,
    index: int = 10,
    k: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float | None]:
    """φ_index of ``spec`` on both shapes, B's sign aligned with A's through the truth.

    Returns
    -------
    phi_a, phi_b : ndarray, shapes (n_a,), (n_b,)
        ``phi_b`` flipped when it correlates negatively with ``phi_a``.
    correlation : float or None
        |:func:`eigenfunction_correlation`| (None without a truth).
    """
    phi_a = cache.spectrum(mesh_a, spec, k).vectors[:, index]
    phi_b = cache.spectrum(mesh_b, spec, k).vectors[:, index].copy()
    if truth_b is None:
        return phi_a, phi_b, None
    correlation = eigenfunction_correlation(
        phi_a, phi_b, truth_b, cache.operator(mesh_b, spec).mass
    )
    return phi_a, (-phi_b if correlation < 0 else phi_b), abs(correlation)


def fig4_eigenfunction(
    mesh_a: Mesh,
    mesh_b: Mesh,
    cache: SpectrumCache,
    truth_b: np.ndarray | None = None,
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
    truth_b : ndarray of int, shape (n_b,), optional
        Truth mesh_b → mesh_a (−1 = none). When given, φ on mesh_b is sign-aligned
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
    for spec in pose_operators(alpha):
        phi_a, phi_b, correlation = eigenfunction_pair(
            mesh_a, mesh_b, cache, spec, truth_b, index=index
        )
        if correlation is not None:
            numbers[f"{spec.label}: {POSE_CORRELATION}"] = correlation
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
) -> RegionSet:
    """Diffusion-geometric MSER (:func:`albo.regions.diffusion_mser`) with operator ``spec``.

    The autodiffusivity is computed from ``k`` eigenpairs (default ``cache.k``).

    Returns
    -------
    albo.regions.RegionSet
        ``regions`` is a tuple of vertex index arrays.
    """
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


def consensus_pair(
    mesh_a: Mesh,
    mesh_b: Mesh,
    cache: SpectrumCache,
    spec: OperatorSpec,
    truth_b: np.ndarray,
    *,
    seed: int = 0,
    k: int | None = None,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Consensus segmentations of both shapes with ``spec`` and their agreement.

    Returns
    -------
    seg_a, seg_b : ndarray of int64, shapes (n_a,), (n_b,)
        ``seg_b`` relabelled to agree with ``seg_a`` (:func:`albo.evaluation.match_labels`).
    share : float
        Area share of B in the same segment as its correspondent on A
        (:func:`albo.evaluation.segment_agreement`).
    """
    seg_a, seg_b = (
        consensus_segmentation(
            cache.spectrum(m, spec, k), m, seed=seed, areas=cache.operator(m, spec).mass
        ).labels
        for m in (mesh_a, mesh_b)
    )
    seg_b, share = segment_agreement(seg_a, seg_b, truth_b, mesh_b.vertex_areas)
    return seg_a, seg_b, share


@dataclass(frozen=True)
class PoseMeasures:
    """The measurements of Figs. 1 and 4 on one pair, per operator label.

    Attributes
    ----------
    correlation : mapping of str to float
        Fig. 4: |correlation| of φ_index across the poses.
    agreement : mapping of str to float or None
        Fig. 1: area share with the same consensus segment on both poses (None when the
        consensus segmentation was not run).
    """

    correlation: Mapping[str, float]
    agreement: Mapping[str, float] | None


def pose_scores(
    pair: ShapePair,
    cache: SpectrumCache,
    *,
    k: int | None = None,
    alpha: float = 10.0,
    index: int = 10,
    consensus: bool = True,
    seed: int = 0,
) -> PoseMeasures:
    """The measurements of Figs. 1 and 4 on one pair, for LB and ALB.

    Parameters
    ----------
    pair : ShapePair
        Two poses with their truth.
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
    PoseMeasures
    """
    correlation: dict[str, float] = {}
    agreement: dict[str, float] | None = {} if consensus else None
    for spec in pose_operators(alpha):
        _, _, correlation[spec.label] = eigenfunction_pair(
            pair.null, pair.deformed, cache, spec, pair.truth, index=index, k=k
        )
        if agreement is not None:
            agreement[spec.label] = consensus_pair(
                pair.null, pair.deformed, cache, spec, pair.truth, seed=seed, k=k
            )[2]
    return PoseMeasures(correlation, agreement)


def fig1_consensus(
    mesh_a: Mesh,
    mesh_b: Mesh,
    truth_b: np.ndarray,
    cache: SpectrumCache,
    alpha: float = 10.0,
    seed: int = 0,
) -> Panels:
    """Fig. 1: consensus segmentation with LB and with ALB on two poses.

    Parameters
    ----------
    mesh_a, mesh_b : Mesh
        Two poses of one shape.
    truth_b : ndarray of int, shape (n_b,)
        Truth mesh_b → mesh_a (−1 = none).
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
    mesh_a, mesh_b = as_mesh(mesh_a), as_mesh(mesh_b)
    truth_b = np.asarray(truth_b)
    fields, titles, numbers = [], [], {}
    for spec in pose_operators(alpha):
        seg_a, seg_b, share = consensus_pair(mesh_a, mesh_b, cache, spec, truth_b, seed=seed)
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
