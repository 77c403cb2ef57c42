"""Diffusion-geometric maximally stable components (Litman, Bronstein & Bronstein 2011).

The detector follows VLFeat's image MSER, transplanted to a mesh graph:

1. The *component tree* of a function (:mod:`albo.regions.tree`): every connected
   component of every sublevel set ``{f <= level}`` of the mesh graph, with its area.
2. The *variation* of a component C at level l: ``(area(C_top) - area(C)) / area(C)`` where
   ``C_top`` is the largest ancestor with level ``<= l + delta`` (VLFeat's one-sided form,
   the default), or, with ``stability="two-sided"``, ``(area(C_top) - area(C_bottom)) /
   area(C)`` across ``±delta`` (Matas et al.'s form): ``C_bottom`` is the component at level
   ``l - delta`` on C's main branch, which follows the larger child at every merge (area 0
   if the branch starts above that level).
3. *Maximally stable*: for every node, the node or its parent loses (the parent if the node
   varies strictly less, the node otherwise); the root always loses. What remains are the
   local minima of the variation along each branch.
4. *Filters*: area fraction in ``[min_area, max_area]``, variation ``< max_variation``, and
   duplicate suppression from the largest region down: a region whose nearest kept
   ancestor (the root if there is none) is less than ``min_diversity`` larger, relative
   to the ancestor's area, is dropped in favour of the ancestor.

Levels are compared after rescaling the function linearly to ``[0, 1]``, so ``delta`` is a
fraction of the function's range (VLFeat's default 5 grey levels out of 255 is 0.02).
Results are :class:`albo.regions.RegionSet` objects with the per-region values ``level``,
``area_fraction``, ``variation`` and ``polarity``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, cast, get_args

import numpy as np

from albo.descriptors import default_times, hks
from albo.mesh import Mesh, MeshLike, as_mesh
from albo.operators import Operator
from albo.regions.inputs import AreasLike, function_values, vertex_areas
from albo.regions.regionset import RegionSet
from albo.regions.tree import (
    ComponentTree,
    ancestor_within,
    component_tree,
    edge_component_tree,
    main_branch_below,
    pointer_jump,
)
from albo.spectrum import Spectrum, eigen

__all__ = [
    "STABILITIES",
    "diffusion_mser",
    "mser",
    "resolve_kind",
    "select_stable",
]

Polarity = Literal["min", "max", "both"]
Stability = Literal["one-sided", "two-sided"]
Kind = Literal["hks", "commute", "diffusion", "heat"]
#: The variations :func:`select_stable` measures (see the module docstring, item 2).
STABILITIES: tuple[str, ...] = get_args(Stability)


def select_stable(
    tree: ComponentTree,
    delta: float,
    *,
    min_area: float = 0.0,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    total_area: float | None = None,
    stability: Stability = "one-sided",
) -> tuple[np.ndarray, np.ndarray]:
    """Maximally stable nodes of a component tree (VLFeat's selection and filters).

    Parameters
    ----------
    tree : ComponentTree
        Levels in any units; ``delta`` is in the same units.
    delta : float
        Level step for the variation ``(area(top) - area) / area``, where ``top`` is the
        largest ancestor with level ``<= level + delta``.
    min_area, max_area : float
        Bounds on the area fraction (of ``total_area``) of a kept region.
    max_variation : float
        Regions with variation ``>= max_variation`` are dropped.
    min_diversity : float
        Duplicate suppression, largest regions first: a region whose nearest kept
        ancestor (the root if none) has ``(area(ancestor) - area) / area(ancestor) <
        min_diversity`` is dropped.
    total_area : float, optional
        Area the fractions refer to; default the summed area of the tree's roots.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        ``"one-sided"``: VLFeat's variation above. ``"two-sided"``: ``(area(top) -
        area(bottom)) / area`` with ``bottom`` the component at ``level - delta`` on the
        node's main branch (the larger child at every merge; area 0 if none).

    Returns
    -------
    nodes : ndarray, shape (r,), int64
        Selected node indices, ascending.
    variation : ndarray, shape (N,)
        Variation of every node.
    """
    if not delta > 0:
        raise ValueError(f"delta must be positive, got {delta}")
    if stability not in STABILITIES:
        raise ValueError(f"stability must be one of {STABILITIES}, got {stability!r}")
    node = np.arange(len(tree))
    is_root = tree.parent == node
    if total_area is None:
        total_area = float(tree.area[is_root].sum())
    top = ancestor_within(tree, tree.level + delta)
    lower = tree.area
    if stability == "two-sided":
        bottom = main_branch_below(tree, tree.level - delta)
        lower = np.where(bottom >= 0, tree.area[bottom], 0.0)
    variation = (tree.area[top] - lower) / tree.area

    # Each node competes with its parent; the loser is not maximally stable. The root
    # compares with itself and always loses.
    stable = np.ones(len(tree), dtype=bool)
    parent_loses = variation < variation[tree.parent]
    stable[tree.parent[parent_loses]] = False
    stable[~parent_loses] = False

    fraction = tree.area / total_area
    kept = stable & (fraction >= min_area) & (fraction <= max_area) & (variation < max_variation)
    # Duplicates, largest first (VLFeat's vl_mser_process): a candidate is dropped when
    # (area(A) - area) < min_diversity * area(A), A its nearest kept ancestor (the root if
    # none). Along any downward path from a kept region, the candidates are dropped until
    # the first one that is diverse enough, which is kept and becomes the reference of
    # the ones below it. So every round settles, below each current reference, the
    # candidates down to and including the first diverse one on each path (pointer
    # jumping over the candidates' nesting forest); the rounds number the nesting depth
    # of the kept regions, not the candidates (thousands on a large mesh).
    candidates = np.flatnonzero(kept)  # the root always loses, so no root is a candidate
    nodes = np.concatenate([candidates, np.flatnonzero(is_root)])
    compact = np.empty(len(tree), dtype=np.int64)
    compact[nodes] = np.arange(len(nodes))
    nearest_candidate = pointer_jump(np.where(kept | is_root, node, tree.parent))
    up = compact[nearest_candidate[tree.parent[nodes]]]  # roots point to themselves
    own = np.arange(len(nodes))
    area = tree.area[nodes]
    undecided = own < len(candidates)
    accepted = ~undecided  # the roots are every candidate's last reference
    while np.any(undecided):
        reference = pointer_jump(np.where(accepted, own, up))[up]
        diverse = (area[reference] - area) >= min_diversity * area[reference]
        stop = accepted | (undecided & diverse)
        settled = undecided & accepted[pointer_jump(np.where(stop, own, up))[up]]
        accepted |= settled & diverse
        undecided &= ~settled
    kept[candidates] = accepted[: len(candidates)]
    return np.flatnonzero(kept), variation


def _check_fraction(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be in [0, 1], got {value}")


def _polarities(polarity: str) -> list[str]:
    if polarity not in ("min", "max", "both"):
        raise ValueError(f"polarity must be 'min', 'max' or 'both', got {polarity!r}")
    return ["min", "max"] if polarity == "both" else [polarity]


@dataclass(frozen=True)
class _Selection:
    """The selection settings shared by :func:`mser` and :func:`diffusion_mser`.

    Attributes
    ----------
    delta : float
        Level step as a fraction of the function's range.
    min_area, max_area : float
        Allowed region area as a fraction of the mesh area.
    max_variation : float
        Largest allowed relative area change over ``delta``.
    min_diversity : float
        Duplicate suppression threshold.
    polarity : {"both", "min", "max"}
        Which sublevel (``"min"``) or superlevel (``"max"``) trees to search.
    stability : {"one-sided", "two-sided"}
        The variation measured (:func:`select_stable`).
    """

    delta: float
    min_area: float
    max_area: float
    max_variation: float
    min_diversity: float
    polarity: str
    stability: Stability

    def params(self, **leading: Any) -> dict[str, Any]:
        """The ``RegionSet.params`` record: ``leading`` entries first, then the settings.

        Parameters
        ----------
        **leading
            Detector-specific entries (weighting, kind, time) placed before the settings.

        Returns
        -------
        dict
            ``leading`` followed by delta, min_area, max_area, max_variation,
            min_diversity, polarity and stability, as given.
        """
        return {
            **leading,
            "delta": self.delta,
            "min_area": self.min_area,
            "max_area": self.max_area,
            "max_variation": self.max_variation,
            "min_diversity": self.min_diversity,
            "polarity": self.polarity,
            "stability": self.stability,
        }


def _detect(
    build_tree: Callable[[np.ndarray], ComponentTree],
    values: np.ndarray,
    areas: np.ndarray,
    selection: _Selection,
    params: dict[str, Any],
) -> RegionSet:
    """Run the selection on the tree of ``values`` (and of ``-values``) and collect regions.

    Parameters
    ----------
    build_tree : callable
        Maps level values (``values`` or ``-values``) to their component tree.
    values : ndarray
        The vertex or edge function.
    areas : ndarray, shape (n,)
        Vertex areas; their sum is the total area the fractions refer to.
    selection : _Selection
        Area, variation, diversity and polarity settings.
    params : dict
        Stored as ``RegionSet.params``.

    Returns
    -------
    RegionSet
        Minimum-polarity regions first, then maximum-polarity ones.
    """
    min_area, max_area = selection.min_area, selection.max_area
    for name, value in (("min_area", min_area), ("max_area", max_area)):
        _check_fraction(name, value)
    if min_area > max_area:
        raise ValueError(f"min_area ({min_area}) exceeds max_area ({max_area})")
    sides = _polarities(selection.polarity)
    total_area = float(areas.sum())
    value_range = float(values.max() - values.min()) if values.size else 0.0
    vertices: list[np.ndarray] = []
    level, fraction, variation, signs = [], [], [], []
    for side in sides if value_range > 0.0 else []:  # a constant function has no regions
        sign = 1.0 if side == "min" else -1.0
        tree = build_tree(sign * values)
        nodes, node_variation = select_stable(
            tree,
            selection.delta * value_range,
            min_area=min_area,
            max_area=max_area,
            max_variation=selection.max_variation,
            min_diversity=selection.min_diversity,
            total_area=total_area,
            stability=selection.stability,
        )
        vertices.extend(tree.members(i) for i in nodes)
        level.append(sign * tree.level[nodes])
        fraction.append(tree.area[nodes] / total_area)
        variation.append(node_variation[nodes])
        signs.append(np.full(len(nodes), side))
    region_values = {
        "level": np.concatenate(level) if level else np.zeros(0),
        "area_fraction": np.concatenate(fraction) if fraction else np.zeros(0),
        "variation": np.concatenate(variation) if variation else np.zeros(0),
        "polarity": np.concatenate(signs) if signs else np.zeros(0, dtype="<U3"),
    }
    return RegionSet(tuple(vertices), region_values, params=params, detector="mser")


def mser(
    mesh: MeshLike,
    f: np.ndarray,
    *,
    delta: float = 0.02,
    min_area: float = 0.005,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    polarity: Polarity = "both",
    areas: AreasLike = None,
    stability: Stability = "one-sided",
) -> RegionSet:
    """Maximally stable components of the level sets of a vertex function.

    Parameters
    ----------
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        Triangle mesh with n vertices; its edge graph defines connectivity.
    f : array_like, shape (n,)
        Finite vertex function (e.g. the heat kernel signature at one time).
    delta : float, default 0.02
        Level step, as a fraction of the range ``max f - min f``.
    min_area, max_area : float
        Allowed region area as a fraction of the mesh area.
    max_variation : float, default 0.25
        Largest allowed relative area change over ``delta``.
    min_diversity : float, default 0.2
        Duplicate suppression threshold (relative area difference to the nearest maximally
        stable ancestor).
    polarity : {"both", "min", "max"}
        ``"min"``: components of ``{f <= l}`` (around minima); ``"max"``: of ``{f >= l}``.
    areas : sparse matrix (n, n) or array_like (n,), optional
        Vertex areas, or a lumped mass whose diagonal gives them (e.g. ``Operator.mass``);
        default the mesh's barycentric vertex areas.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        VLFeat's variation over ``+delta``, or the area change across ``±delta``
        (:func:`select_stable`).

    Returns
    -------
    RegionSet
        Minimum-polarity regions first, then maximum-polarity ones.
    """
    mesh = as_mesh(mesh)
    f = function_values(f, mesh.n_vertices, "f")
    areas = vertex_areas(mesh, areas)
    selection = _Selection(
        delta, min_area, max_area, max_variation, min_diversity, polarity, stability
    )
    return _detect(
        lambda values: component_tree(mesh, values, areas=areas),
        f,
        areas,
        selection,
        selection.params(weighting="vertex"),
    )


def _spectrum_and_areas(
    op_or_spectrum: Operator | Spectrum, mesh: Mesh, areas: AreasLike, k: int
) -> tuple[Spectrum, np.ndarray]:
    """The eigenpairs to use (computed for an Operator) and the vertex areas (n,)."""
    if isinstance(op_or_spectrum, Spectrum):
        spectrum = op_or_spectrum
    elif hasattr(op_or_spectrum, "stiffness") and hasattr(op_or_spectrum, "mass"):
        spectrum = eigen(op_or_spectrum, k=k)
        if areas is None:
            areas = op_or_spectrum.mass
    else:
        raise TypeError(
            "diffusion_mser needs an albo Operator or Spectrum, "
            f"got {type(op_or_spectrum).__name__}"
        )
    if spectrum.vectors.shape[0] != mesh.n_vertices:
        raise ValueError(
            f"the spectrum has {spectrum.vectors.shape[0]} rows but the mesh has "
            f"{mesh.n_vertices} vertices"
        )
    return spectrum, vertex_areas(mesh, areas)


def _edge_distances(spectrum: Spectrum, edges: np.ndarray, kind: str, t: float) -> np.ndarray:
    """Spectral distance between the endpoints of each edge, shape (e,).

    Eigenpairs whose filter is below 1e-14 of the largest are left out (their share of
    any distance is below double precision); edges are processed in cache-sized chunks.
    """
    values = spectrum.values
    if kind == "commute":  # every non-constant eigenfunction weighted by 1/lambda
        nonzero = ~spectrum.zero_mask
        filters = np.where(nonzero, 1.0 / np.where(nonzero, values, 1.0), 0.0)
    else:
        filters = np.exp(-(2.0 if kind == "diffusion" else 1.0) * values * t)
    used = filters > 1e-14 * filters.max()
    scaled = spectrum.vectors[:, used] * np.sqrt(filters[used])
    result = np.empty(len(edges))
    chunk = 8192
    for begin in range(0, len(edges), chunk):
        head = scaled[edges[begin : begin + chunk, 0]]
        tail = scaled[edges[begin : begin + chunk, 1]]
        if kind == "heat":
            result[begin : begin + chunk] = np.einsum("ek,ek->e", head, tail)
        else:
            result[begin : begin + chunk] = np.sqrt(np.einsum("ek,ek->e", head - tail, head - tail))
    if kind == "heat":
        if np.any(result <= 0):
            raise ValueError(
                f"the truncated heat kernel is not positive on {int(np.sum(result <= 0))} "
                "edges at this t; use a larger t or more eigenpairs"
            )
        return 1.0 / result
    return result


def resolve_kind(weighting: str, kind: str | None) -> Kind:
    """Check a weighting/kind pair of :func:`diffusion_mser` and fill in the default kind.

    Returns ``kind``, or ``"hks"`` (vertex) / ``"diffusion"`` (edge) when it is None.
    """
    if weighting not in ("vertex", "edge"):
        raise ValueError(f"weighting must be 'vertex' or 'edge', got {weighting!r}")
    kind = kind or ("hks" if weighting == "vertex" else "diffusion")
    allowed = ("hks",) if weighting == "vertex" else ("commute", "diffusion", "heat")
    if kind not in allowed:
        raise ValueError(
            f"kind {kind!r} does not go with {weighting} weighting; use one of {allowed}"
        )
    return cast(Kind, kind)


def diffusion_mser(
    op_or_spectrum: Operator | Spectrum,
    mesh: MeshLike,
    *,
    t: float | None = None,
    weighting: Literal["vertex", "edge"] = "vertex",
    kind: Kind | None = None,
    delta: float = 0.02,
    min_area: float = 0.005,
    max_area: float = 0.75,
    max_variation: float = 0.25,
    min_diversity: float = 0.2,
    polarity: Polarity | None = None,
    areas: AreasLike = None,
    k: int = 100,
    stability: Stability = "one-sided",
) -> RegionSet:
    """Diffusion-geometric maximally stable components of a shape.

    Parameters
    ----------
    op_or_spectrum : Operator or Spectrum
        An operator (eigenpairs are computed with :func:`albo.eigen`, its mass gives the
        areas) or precomputed eigenpairs (:class:`albo.Spectrum`).
    mesh : Mesh, (V, F) tuple or trimesh.Trimesh
        The shape (n vertices) the operator lives on; gives the edge graph.
    t : float, optional
        Diffusion time (units of area). Default ``4 ln 10 / sqrt(lambda_1 lambda_max)``,
        the geometric middle of the default HKS time range
        (:func:`albo.descriptors.default_times`). It depends on the number of eigenpairs
        (``lambda_max = lambda_k``) and is a coarse scale: about ``1 / lambda_1`` for
        k = 50, where on TOSCA horse0 only 6 eigenfunctions weigh more than 1 % of the
        first non-constant one, so the regions are low-frequency blobs.
    weighting : {"vertex", "edge"}
        Vertex-weighted tree of a diffusion function, or edge-weighted tree of a distance
        between edge endpoints.
    kind : {"hks", "commute", "diffusion", "heat"}, optional
        ``"hks"`` (vertex weighting, the default there): autodiffusivity
        ``h_t(x, x) = sum_i exp(-lambda_i t) phi_i(x)^2``. Edge weighting (default
        ``"diffusion"``): diffusion distance ``sqrt(sum_i exp(-2 lambda_i t) (phi_i(x) -
        phi_i(y))^2)``, commute-time distance ``sqrt(sum_{i>=1} (phi_i(x) - phi_i(y))^2 /
        lambda_i)`` or the inverse heat kernel ``1 / h_t(x, y)``.
    delta, min_area, max_area, max_variation, min_diversity
        As in :func:`mser`.
    polarity : {"both", "min", "max"}, optional
        Default ``"both"`` for vertex weighting, ``"min"`` (components joined by short
        distances) for edge weighting.
    areas : sparse matrix (n, n) or array_like (n,), optional
        Vertex areas or a lumped mass; default the operator's mass, else the mesh's
        barycentric vertex areas.
    k : int, default 100
        Number of eigenpairs computed when an Operator is given.
    stability : {"one-sided", "two-sided"}, default "one-sided"
        As in :func:`mser`.

    Returns
    -------
    RegionSet
    """
    mesh = as_mesh(mesh)
    kind = resolve_kind(weighting, kind)
    spectrum, areas = _spectrum_and_areas(op_or_spectrum, mesh, areas, k)
    if t is None:
        t = float(default_times(spectrum, 3)[1])
    if not t > 0:
        raise ValueError(f"diffusion time t must be positive, got {t}")
    polarity = polarity or ("both" if weighting == "vertex" else "min")
    selection = _Selection(
        delta, min_area, max_area, max_variation, min_diversity, polarity, stability
    )
    if weighting == "vertex":
        function = hks(spectrum, times=[t])[:, 0]

        def build_tree(level_values: np.ndarray) -> ComponentTree:
            return component_tree(mesh, level_values, areas=areas)

    else:
        function = _edge_distances(spectrum, mesh.edges, kind, t)

        def build_tree(level_values: np.ndarray) -> ComponentTree:
            return edge_component_tree(mesh, level_values, areas=areas)

    return _detect(
        build_tree,
        function,
        areas,
        selection,
        selection.params(weighting=weighting, kind=kind, t=float(t)),
    )
