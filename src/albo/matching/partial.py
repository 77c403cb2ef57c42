"""Part-to-whole matching: partial functional maps with a part indicator on the full shape.

After Rodolà, Cosmo, Bronstein, Torsello, Cremers, "Partial Functional Correspondence"
(CGF 2017, PFM). The full shape X holds n_x vertices, the part Y n_y, and the map goes, as
everywhere in albo, from Y to X: ``p2p[i]`` is the vertex of the full shape matched to
vertex i of the part; the functional map C (k_y, k_x) carries functions on the full shape
to functions on the part (restriction to the part).

The method (``docs/matching.md``, § Partial matching):

1. **Rectangular functional map.** By Weyl's law the j-th eigenvalue of the part is close
   to the (j / r)-th of the full shape, r = area(Y) / area(X), so the map of the part's
   k_y first functions needs about k_y / r functions of the full shape: C is rectangular,
   and its non-zero coefficients lie along a slanted diagonal of slope r. k_x is the number
   of full-shape eigenvalues below the part's k_y-th (PFM's definition of the slope; it
   is also right for a part with holes, whose low frequencies are those of the whole).
   The Laplacian commutativity mask of :func:`~albo.matching.functional_map`, built on the
   two spectra, carries that slope; the first column (the constant) is fixed to √r e₁,
   exactly the restriction of the constant to the part.
2. **Part indicator** v on the full shape (alternating with 1). The descriptor term
   ‖C A(v) − B‖ compares the part's descriptors B with the full shape's restricted to the
   estimated part, A(v) = Φₓᵀ Mₓ diag(v) Fₓ (PFM's data term, here in the direction
   full → part). v is the relaxation of PFM's area-constrained, perimeter-regularized
   indicator used by this module: the area pushed onto the full shape by the current point
   map, smoothed by a heat filter on the full basis (a Dirichlet, i.e. H¹, penalty instead
   of PFM's total variation), and thresholded where the selected area equals area(Y). The
   result is a 0/1 mask of area ≈ area(Y) with a smooth boundary.
3. **Partial ZoomOut.** Point map and functional map alternate while the part's basis grows
   by ``step`` functions per iteration and the full one with it (the same eigenvalue
   count); each part point is matched to its nearest neighbour in the aligned spectral
   embedding among the full-shape vertices inside a slightly enlarged indicator (area
   (1 + ``margin``) area(Y)), and the indicator is re-estimated from every new point map.

4. **Initialization** (``initial``). ``"curvature"`` (default): every part sample is
   matched to the full-shape sample with the nearest local curvature descriptors
   (:func:`~albo.matching.curvature_descriptors.smoothed_curvatures`, principal curvatures
   averaged over balls of 0.02–0.1 √area(X)), and the partial ZoomOut starts from that
   point map at :data:`CURVATURE_START` part functions: local descriptors survive holes
   and cuts, spectral ones do not (measured in ``docs/matching.md``). ``"wks"``: steps 1–2
   with WKS on the same energies on both shapes (:func:`partial_wks`), with and without
   the lower half of the energies; the map whose aligned embeddings end closest is kept.
   Descriptors given by the caller always take the functional-map route (steps 1–2).

Landmarks (pairs of a full-shape and a part vertex) add two heat kernels per pair, centred
at the landmark on each shape, and are imposed on every point map.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from albo import descriptors as signatures
from albo.matching.curvature_descriptors import CURVATURE_RADII, smoothed_curvatures
from albo.matching.fmap import FunctionalMap, MapEnergy, functional_map
from albo.matching.nearest import farthest_point_sampling, match_descriptors
from albo.matching.pipeline import WKS_EVERY, Correspondence
from albo.matching.pointwise import fmap_from_pointwise
from albo.matching.quality import map_orientation
from albo.matching.shape import SpectralShape
from albo.matching.terms import orientation_operators

__all__ = [
    "AREA_RATIO_LIMIT",
    "CURVATURE_START",
    "GUIDE_WEIGHT",
    "INITIALS",
    "ORIENTATION_UP_TO",
    "ORIENTATION_WEIGHT",
    "DENSE_STEPS",
    "PARTIAL_SAMPLES",
    "SLOPES",
    "WKS_CANDIDATES",
    "WKS_SKIP_LOW",
    "landmark_heat_kernels",
    "match_partial",
    "oriented_refit",
    "part_indicator",
    "partial_wks",
]

INITIALS = ("curvature", "wks")
"""How :func:`match_partial` finds its first point map (its ``initial`` option)."""

CURVATURE_START = 6
"""Part basis size of the first refit of the curvature-descriptor point map (a coarse fit,
tolerant of the descriptor matches' outliers)."""

GUIDE_WEIGHT = 2.0
"""With ``initial="curvature"``, the partial ZoomOut's point maps on the samples search the
aligned embedding (k part functions, rows of norm ≈ √(k / area(X))) joined with the p
curvature descriptor columns (unit spread) times GUIDE_WEIGHT √(k / (p area(X))) (1 − k /
k_final): the descriptors keep the early, coarse maps near the local geometry and fade out
at k_final (measured in ``docs/matching.md``)."""

SLOPES = ("spectral", "area")
"""How :func:`match_partial` sizes the full basis (its ``slope`` option)."""

AREA_RATIO_LIMIT = 1.05
"""Largest area(part) / area(full) accepted (remeshing changes areas by a few per cent)."""

PARTIAL_SAMPLES = 2000
"""Farthest-point samples of the part for the ZoomOut iterations (the full shape gets
proportionally more, so that both are sampled at the same spacing)."""

WKS_SKIP_LOW = 0.5
"""Share of the low log-energies :func:`partial_wks` leaves out by default."""

WKS_CANDIDATES = (0.0, 0.5)
"""``skip_low`` of the descriptor sets :func:`match_partial` tries by default; it keeps the
map whose aligned embeddings end closest (measured in ``docs/matching.md``)."""

DENSE_STEPS = 2
"""Iterations at the final size on all vertices after a subsampled partial ZoomOut."""

ORIENTATION_WEIGHT = 1.0
"""Weight of the orientation term in the early refits of the partial ZoomOut
(:func:`oriented_refit`; 0 turns it off; measured in ``docs/matching.md``)."""

ORIENTATION_UP_TO = 20
"""Part basis size up to which the partial ZoomOut's refits carry the orientation term (the
left/right choice is made by the coarse maps; the later ones only sharpen it)."""

LANDMARK_TIMES = (0.05, 0.2)
"""Heat-kernel times of the landmark descriptors, in units of 1/λ₁ of the full shape."""


def partial_wks(
    full: SpectralShape,
    part: SpectralShape,
    *,
    n_energies: int = 100,
    every: int = WKS_EVERY,
    skip_low: float = WKS_SKIP_LOW,
) -> tuple[np.ndarray, np.ndarray]:
    """WKS of both shapes on the same log-energies, the upper part of both spectra.

    A part and its whole share the units (they are scaled together), so the same energy
    means the same scale on both. The low energies are global (their wave functions see
    the whole shape, and the part lacks what was cut off), so the energies span the upper
    ``1 − skip_low`` of the overlap of the two spectra's log-eigenvalues, with pyFM's width
    σ = 7 (e_max − e_min) / n_energies and 2σ margins (as :func:`~albo.matching.fmap_wks`).

    Parameters
    ----------
    full, part : SpectralShape
    n_energies : int, default 100
    every : int, default 5
        Keep every ``every``-th energy.
    skip_low : float, default 0.5
        Share of the overlapping log-energy range left out at its low end, in [0, 1).

    Returns
    -------
    desc_full, desc_part : ndarray, shapes (n_x, E), (n_y, E)
        E = ⌈n_energies / every⌉ columns (units 1/length²).
    """
    if n_energies < 2 or every < 1 or not 0 <= skip_low < 1:
        raise ValueError(
            f"need n_energies ≥ 2, every ≥ 1 and 0 ≤ skip_low < 1, got {n_energies}, {every} "
            f"and {skip_low}"
        )
    ranges = []
    for shape in (full, part):
        values = shape.spectrum.values[~shape.spectrum.zero_mask]
        if len(values) < 2:
            raise ValueError("the WKS needs at least two non-zero eigenvalues on each shape")
        ranges.append(np.log(values[[0, -1]]))
    low, high = max(ranges[0][0], ranges[1][0]), min(ranges[0][1], ranges[1][1])
    if not high > low:
        raise ValueError(
            "the spectra of the part and the full shape do not overlap: are they in the same "
            "units (scaled together)? compute more eigenpairs of the full shape"
        )
    low += skip_low * (high - low)
    sigma = 7 * (high - low) / n_energies
    energies = np.linspace(low + 2 * sigma, high - 2 * sigma, n_energies)[::every]
    return (
        signatures.wks(full.spectrum, energies, sigma=sigma),
        signatures.wks(part.spectrum, energies, sigma=sigma),
    )


def landmark_heat_kernels(
    shape: SpectralShape, vertices: np.ndarray, times: np.ndarray, *, k: int
) -> np.ndarray:
    """Heat kernels k_t(l, ·) = Σᵢ e^{−t λᵢ} φᵢ(l) φᵢ(·) centred at landmark vertices.

    Parameters
    ----------
    shape : SpectralShape
    vertices : ndarray of int, shape (L,)
        Landmark vertices.
    times : ndarray, shape (T,)
        Diffusion times (length²).
    k : int
        Eigenpairs used.

    Returns
    -------
    ndarray, shape (n, L·T)
        Landmark-major: the T kernels of landmark 0, then of landmark 1, ...
    """
    basis, values = shape.basis(k), shape.spectrum.values[:k]
    decay = np.exp(-np.outer(times, values))  # (T, k)
    centred = basis[vertices][:, None, :] * decay[None, :, :]  # (L, T, k)
    return basis @ centred.reshape(-1, k).T


def _landmark_descriptors(
    full: SpectralShape, part: SpectralShape, landmarks: np.ndarray, k_x: int
) -> tuple[np.ndarray, np.ndarray]:
    """Heat kernels at the landmarks on both shapes, at times relative to the full λ₁."""
    first = full.spectrum.values[~full.spectrum.zero_mask][0]
    times = np.asarray(LANDMARK_TIMES) / first
    k_y = min(part.spectrum.k, k_x)
    return (
        landmark_heat_kernels(full, landmarks[:, 0], times, k=k_x),
        landmark_heat_kernels(part, landmarks[:, 1], times, k=k_y),
    )


def part_indicator(
    full: SpectralShape,
    matched: np.ndarray,
    weights: np.ndarray,
    area: float,
    *,
    k: int,
) -> np.ndarray:
    """The part of the full shape covered by a point map, as a 0/1 mask of a given area.

    The measure Σᵢ wᵢ δ_{matched[i]} (the area of the part carried onto the full shape) is
    smoothed by the heat filter e^{−λ/λ_k} on the full shape's first k eigenfunctions, and
    the vertices of largest smoothed density are selected until their area reaches ``area``.

    Parameters
    ----------
    full : SpectralShape
    matched : ndarray of int, shape (s,)
        Full-shape vertices that part points are matched to.
    weights : ndarray, shape (s,)
        Area each matched part point stands for (length²).
    area : float
        Area of the mask (length²), at most the full shape's.
    k : int
        Eigenfunctions of the smoothing (≥ 2).

    Returns
    -------
    ndarray of bool, shape (n_x,)
    """
    basis, values = full.basis(k), full.spectrum.values[:k]
    measure = np.bincount(matched, weights=weights, minlength=full.mesh.n_vertices)
    density = basis @ (np.exp(-values / values[-1]) * (basis.T @ measure))
    order = np.argsort(-density, kind="stable")
    covered = np.cumsum(full.vertex_areas[order])
    mask = np.zeros(full.mesh.n_vertices, dtype=bool)
    mask[order[: np.searchsorted(covered, area) + 1]] = True
    return mask


def oriented_refit(
    fit: np.ndarray,
    operators_x: np.ndarray,
    operators_y: np.ndarray,
    *,
    weight: float = ORIENTATION_WEIGHT,
) -> np.ndarray:
    """The functional map nearest a fit that commutes with the orientation operators.

    Minimizes, over C with the first column of F,

        E(C) = ½ ‖C − F‖² + ½ (w ‖F‖² / τ) Σᵢ ‖C Gₓᵢ − G_yᵢ C‖²,
        τ = Σᵢ ‖F Gₓᵢ‖² + ‖G_yᵢ F‖²,

    the orientation term of Ren et al. (2018) as in :func:`~albo.matching.functional_map`
    (the same :class:`~albo.matching.MapEnergy`, with the point-map fit F in the place of
    the descriptor term). τ makes both terms dimensionless: a map that reverses the
    orientation has C Gₓ ≈ −G_y C, an orientation term near 2w, a preserving one near 0.
    The operators of the full shape need no indicator: Oᵢ is a local (first-order)
    operator, so restricting to the part commutes with it away from the part's boundary.

    Parameters
    ----------
    fit : ndarray, shape (k_y, k_x)
        F, e.g. the least-squares fit of a point map (``_Search.refit``).
    operators_x, operators_y : ndarray, shapes (p, K_x, K_x), (p, K_y, K_y)
        :func:`~albo.matching.terms.orientation_operators` of the same descriptors (same
        column scale) on the full shape and the part, K_x ≥ k_x, K_y ≥ k_y (the leading
        blocks are the operators of the smaller bases).
    weight : float, default :data:`ORIENTATION_WEIGHT`
        w ≥ 0.

    Returns
    -------
    ndarray, shape (k_y, k_x)
    """
    k_y, k_x = fit.shape
    ox, oy = operators_x[:, :k_x, :k_x], operators_y[:, :k_y, :k_y]
    scale = np.sum(np.square(np.matmul(fit, ox))) + np.sum(np.square(np.matmul(oy, fit)))
    if weight <= 0 or scale <= 0:
        return fit
    root = np.sqrt(weight * np.sum(np.square(fit)) / scale)
    energy = MapEnergy(
        reduced_x=np.eye(k_x),
        reduced_y=fit,
        mask=np.zeros((k_y, k_x)),
        operators_x=root * ox,
        operators_y=root * oy,
        scales={"descriptor": 1.0, "laplacian": 0.0},
        first_column=fit[:, 0],
        params={},
    )
    with threadpool_limits(limits=1):
        return energy.minimize().matrix


def _check_inputs(
    full: SpectralShape,
    part: SpectralShape,
    desc_full: np.ndarray | None,
    desc_part: np.ndarray | None,
    landmarks: np.ndarray | None,
    k_part: int,
    k_final: int,
) -> tuple[float, np.ndarray]:
    """Validate the pair and the sizes; return the area ratio and the landmarks (L, 2)."""
    if not isinstance(full, SpectralShape) or not isinstance(part, SpectralShape):
        raise ValueError("match_partial takes two SpectralShape objects (full shape, part)")
    ratio = part.area / full.area
    if not np.isfinite(ratio) or ratio <= 0:
        raise ValueError(f"the shapes need positive finite areas, got ratio {ratio}")
    if ratio > AREA_RATIO_LIMIT:
        raise ValueError(
            f"the part's area is {ratio:.3g} times the full shape's: the first shape must be "
            "the full one and the second its part (swap them), and both must be in the same "
            "units (scaled together)"
        )
    if (desc_full is None) != (desc_part is None):
        raise ValueError("give descriptors for both shapes, or for neither")
    if k_part < 3 or k_final < k_part:
        raise ValueError(
            f"need 3 ≤ k_part ≤ k_final (part basis sizes), got k_part={k_part}, k_final={k_final}"
        )
    for name, shape, k in (("part", part, k_final), ("full shape", full, 2 * k_part)):
        if shape.spectrum.k < k:
            raise ValueError(
                f"the {name} has {shape.spectrum.k} eigenpairs, the partial map needs at "
                f"least {k}: compute more eigenpairs or lower k_part / k_final"
            )
    if landmarks is None:
        return ratio, np.zeros((0, 2), dtype=np.int64)
    pairs = np.asarray(landmarks)
    if pairs.ndim != 2 or pairs.shape[1] != 2 or not np.issubdtype(pairs.dtype, np.integer):
        raise ValueError(f"landmarks are (L, 2) integer pairs (full vertex, part vertex), got "
                         f"{pairs.dtype} of shape {pairs.shape}")  # fmt: skip
    for column, shape, name in ((0, full, "full shape"), (1, part, "part")):
        if pairs.size and (
            pairs[:, column].min() < 0 or pairs[:, column].max() >= shape.mesh.n_vertices
        ):
            raise ValueError(f"landmark column {column} must hold vertices of the {name} in "
                             f"[0, {shape.mesh.n_vertices})")  # fmt: skip
    return ratio, pairs.astype(np.int64)


def _full_size(k_part: int, full: SpectralShape, part: SpectralShape, slope: str) -> int:
    """Full-shape basis size for k_part part functions (see ``slope`` of match_partial).

    ``"spectral"``: the number of eigenvalues of X below λ_{k_part}(Y), PFM's slope of the
    slanted diagonal; ``"area"``: k_part / r (Weyl's law for a cut-off piece). At least
    k_part, at most the eigenpairs computed.
    """
    if slope == "area":
        wanted = round(k_part * full.area / part.area)
    else:
        wanted = int(
            np.searchsorted(full.spectrum.values, part.spectrum.values[k_part - 1], "right")
        )
    return int(min(full.spectrum.k, max(k_part, wanted)))


def match_partial(
    full: SpectralShape,
    part: SpectralShape,
    *,
    desc_full: np.ndarray | None = None,
    desc_part: np.ndarray | None = None,
    landmarks: np.ndarray | None = None,
    k_part: int = 10,
    k_final: int = 80,
    step: int = 2,
    rounds: int = 2,
    margin: float = 0.2,
    samples: int | str | None = "auto",
    slope: str = "spectral",
    initial: str = "curvature",
    zoom_orientation: float = ORIENTATION_WEIGHT,
    **fmap_options: Any,
) -> Correspondence:
    """Match a part Y to the full shape X it was cut from (partial functional maps).

    Parameters
    ----------
    full : SpectralShape
        The full shape X (n_x vertices), with at least as many eigenpairs as lie below the
        part's k_final-th eigenvalue (≈ k_final / r; fewer are used when fewer were
        computed; at least 2 k_part).
    part : SpectralShape
        The part Y (n_y vertices), in the same units as X (scale both together), with at
        least ``k_final`` eigenpairs, of the same operator kind (LB, ALB, ...).
    desc_full, desc_part : ndarray, optional
        The same p descriptors on both shapes, shapes (n_x, p), (n_y, p), for an initial
        functional map (step 1 of the module docstring; ``initial`` then does not apply).
        Default: as ``initial`` says.
    landmarks : array_like of int, shape (L, 2), optional
        Known pairs (full vertex, part vertex): heat-kernel descriptors centred at them are
        added, and the part vertices keep their landmark in every point map.
    k_part : int, default 10
        Part basis size of the initial functional map (the full one gets the eigenvalues
        below the part's k_part-th).
    k_final : int, default 80
        Part basis size after the partial ZoomOut.
    step : int, default 2
        Part basis functions added per ZoomOut iteration (the full basis grows with it).
    rounds : int, default 2
        Alternations of functional map and indicator before the refinement.
    margin : float, default 0.2
        The point maps search the indicator enlarged to (1 + margin) area(Y).
    samples : int, "auto" or None, default "auto"
        Farthest-point samples of the part for the ZoomOut iterations (None: all vertices;
        "auto": :data:`PARTIAL_SAMPLES` when the part has more vertices, else all). The
        final point map covers every part vertex, after :data:`DENSE_STEPS` iterations on
        all vertices at the final size.
    slope : {"spectral", "area"}, default "spectral"
        Full basis size for k part functions: the number of full-shape eigenvalues below
        the part's k-th (PFM's slope; it suits parts with holes spread over the shape) or
        k / r (Weyl's law for a cut-off piece). Each was better on different SHREC'16
        shapes (``docs/matching.md``).
    initial : {"curvature", "wks"}, default "curvature"
        The first point map without given descriptors: nearest local curvature
        descriptors, or a functional map on WKS run with each ``skip_low`` of
        :data:`WKS_CANDIDATES`, keeping the map whose last point map has the smallest mean
        distance in the aligned embedding (``params["residuals"]``). See the module
        docstring, step 4.
    zoom_orientation : float, default :data:`ORIENTATION_WEIGHT`
        Weight w of the orientation term in the partial ZoomOut's refits up to
        :data:`ORIENTATION_UP_TO` part functions (:func:`oriented_refit`, on the
        orientation operators of the start's descriptors, the same on both shapes);
        0 leaves the refits plain. (``orientation_weight`` in ``fmap_options`` weighs
        the term of an initial functional map.)
    **fmap_options
        Weights and options of :func:`~albo.matching.functional_map` (not k_x, k_y).

    Returns
    -------
    Correspondence
        ``p2p`` (n_y,) full-shape vertex of every part vertex; ``fmap`` the final C
        (k_final, k_x); ``indicator`` (n_x,) the estimated part, a 0/1 float mask of area
        ≈ area(Y); ``params`` the settings, the area ratio and the sizes.

    Raises
    ------
    ValueError
        When the part is larger than the full shape (swapped or differently scaled
        shapes), too few eigenpairs were computed, or the inputs are malformed.
    """
    if {"k_x", "k_y"} & fmap_options.keys():
        raise ValueError("match_partial sets k_x and k_y itself: use k_part and k_final")
    if slope not in SLOPES:
        raise ValueError(f"unknown slope {slope!r}; choose one of {SLOPES}")
    if initial not in INITIALS:
        raise ValueError(f"unknown initial {initial!r}; choose one of {INITIALS}")
    if rounds < 1 or step < 1 or not margin >= 0 or not 0 <= zoom_orientation < np.inf:
        raise ValueError(
            f"need rounds ≥ 1, step ≥ 1, margin ≥ 0 and a finite zoom_orientation ≥ 0, got "
            f"{rounds}, {step}, {margin} and {zoom_orientation}"
        )
    ratio, pairs = _check_inputs(full, part, desc_full, desc_part, landmarks, k_part, k_final)
    by_curvature = desc_full is None and initial == "curvature"
    if by_curvature:
        candidates = [_curvature_pair(full, part)]
        labels: list[float | None] = [None]
    elif desc_full is None:
        candidates = [partial_wks(full, part, skip_low=skip) for skip in WKS_CANDIDATES]
        labels = list(WKS_CANDIDATES)
    else:
        given = [np.asarray(d, float) for d in (desc_full, desc_part)]
        columns = [d[:, None] if d.ndim == 1 else d for d in given]
        candidates = [(columns[0], columns[1])]
        labels = [None]
    for given_full, given_part in candidates:
        if (
            given_full.shape[0] != full.mesh.n_vertices
            or given_part.shape[0] != part.mesh.n_vertices
        ):
            raise ValueError(
                f"descriptors need one row per vertex: full {given_full.shape} for "
                f"{full.mesh.n_vertices} vertices, part {given_part.shape} for "
                f"{part.mesh.n_vertices}"
            )
    if len(pairs) and not by_curvature:
        extra = _landmark_descriptors(full, part, pairs, full.spectrum.k)
        candidates = [(np.hstack([a, extra[0]]), np.hstack([b, extra[1]])) for a, b in candidates]
    guide = candidates[0] if by_curvature else None
    search = _Search(full, part, ratio, margin, pairs, samples, guide)
    sizes = {"k_part": k_part, "k_final": k_final, "step": step, "rounds": rounds, "slope": slope,
             "zoom_orientation": zoom_orientation}  # fmt: skip
    runs = []
    for a, b in candidates:
        start = (_curvature_start(search, a, b, slope) if by_curvature
                 else _fmap_start(search, a, b, sizes, fmap_options))  # fmt: skip
        runs.append(_zoom(search, *start, sizes, _orientation_pair(search, a, b, sizes)))
    residuals = [run[3] for run in runs]
    best = int(np.argmin(residuals))
    matrix, p2p, allowed, _, fit_params = runs[best]
    desc_full, desc_part = candidates[best]
    k_x = matrix.shape[1]
    final = search.dense_match(matrix, allowed)
    for _ in range(search.dense_steps):
        allowed = search.indicator(final, k_x, enlarged=True, dense=True)
        matrix = fmap_from_pointwise(final, full, part, k_x=k_x, k_y=k_final).matrix
        final = search.dense_match(matrix, allowed)
    indicator = search.indicator(final, k_x, enlarged=False, dense=True).astype(np.float64)
    params = {
        **fit_params,
        "orientation": map_orientation(final, full.mesh, part.mesh),
        "method": "partial",
        "area_ratio": ratio,
        **sizes,
        "margin": margin,
        "samples": search.samples,
        "landmarks": len(pairs),
        "initial": "curvature" if by_curvature else "wks" if labels[0] is not None else "given",
        "wks_skip_low": labels[best],
        "residuals": residuals,
        "k_x": matrix.shape[1],
        "k_y": matrix.shape[0],
    }
    result = FunctionalMap(matrix, params)
    return Correspondence(final, result, desc_full, desc_part, None, params, indicator)


def _curvature_pair(full: SpectralShape, part: SpectralShape) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed curvatures of both shapes at radii relative to √area(X), on X's column scale."""
    radii = np.asarray(CURVATURE_RADII) * np.sqrt(full.area)
    on_full = smoothed_curvatures(full.mesh, full.vertex_areas, radii)
    on_part = smoothed_curvatures(part.mesh, part.vertex_areas, radii)
    spread = on_full.std(axis=0)
    spread[spread == 0] = 1.0
    return on_full / spread, on_part / spread


def _curvature_start(
    search: _Search, desc_full: np.ndarray, desc_part: np.ndarray, slope: str
) -> tuple[np.ndarray, np.ndarray, int, dict[str, Any]]:
    """Step 4, ``"curvature"``: nearest descriptors on the samples, its indicator, the size."""
    p2p = search.match_descriptors(desc_full, desc_part)
    k_x = _full_size(CURVATURE_START, search.full, search.part, slope)
    return p2p, search.indicator(p2p, k_x, enlarged=True), CURVATURE_START, {}


def _fmap_start(
    search: _Search,
    desc_full: np.ndarray,
    desc_part: np.ndarray,
    sizes: dict[str, Any],
    fmap_options: dict[str, Any],
) -> tuple[np.ndarray, np.ndarray, int, dict[str, Any]]:
    """Steps 1–2 of the module docstring on the search's samples, for one descriptor set.

    Returns the sample point map, the enlarged indicator, the part basis size reached and
    the initial map's parameters.
    """
    full, part = search.full, search.part
    k_x = _full_size(sizes["k_part"], full, part, sizes["slope"])
    allowed = np.ones(full.mesh.n_vertices, dtype=bool)
    for _ in range(sizes["rounds"]):
        restricted = desc_full * allowed[:, None]
        fmap = functional_map(full, part, restricted, desc_part, k_x=k_x, k_y=sizes["k_part"],
                              **fmap_options)  # fmt: skip
        p2p = search.match(fmap.matrix, allowed)
        allowed = search.indicator(p2p, k_x, enlarged=True)
    return p2p, allowed, sizes["k_part"], fmap.params


def _orientation_pair(
    search: _Search, desc_full: np.ndarray, desc_part: np.ndarray, sizes: dict[str, Any]
) -> tuple[np.ndarray, np.ndarray] | None:
    """Orientation operators of the descriptors for the oriented refits (None when off)."""
    if sizes["zoom_orientation"] <= 0:
        return None
    k_y = min(ORIENTATION_UP_TO, sizes["k_final"])
    k_x = _full_size(k_y, search.full, search.part, sizes["slope"])
    return (
        orientation_operators(search.full, desc_full, k_x),
        orientation_operators(search.part, desc_part, k_y),
    )


def _zoom(
    search: _Search,
    p2p: np.ndarray,
    allowed: np.ndarray,
    start: int,
    fit_params: dict[str, Any],
    sizes: dict[str, Any],
    orientation: tuple[np.ndarray, np.ndarray] | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, dict[str, Any]]:
    """Step 3 (partial ZoomOut) on the search's samples from part basis size ``start``.

    Up to :data:`ORIENTATION_UP_TO` part functions each refit is corrected by
    :func:`oriented_refit` on the ``orientation`` operators (full, part), when given.

    Returns the final C (k_final, k_x), the sample point map, the enlarged indicator, the
    mean embedding distance of the last point map (the criterion between descriptor sets)
    and the initial map's parameters.
    """
    full, part = search.full, search.part
    k_final, step = sizes["k_final"], sizes["step"]
    columns = 1 if search.guide is None else search.guide[0].shape[1]
    for k_y in [*range(start + step, k_final, step), k_final]:
        k_x = _full_size(k_y, full, part, sizes["slope"])
        matrix = search.refit(p2p, k_x, k_y)
        if orientation is not None and k_y <= orientation[1].shape[1]:
            matrix = oriented_refit(matrix, *orientation, weight=sizes["zoom_orientation"])
        # the embedding's coordinates are O(1/√area(X)), the descriptors dimensionless
        fading = max(0.0, 1 - k_y / k_final)
        weight = GUIDE_WEIGHT * np.sqrt(k_y / columns / full.area) * fading
        p2p = search.match(matrix, allowed, weight)
        allowed = search.indicator(p2p, k_x, enlarged=True)
    return matrix, p2p, allowed, search.residual(matrix, p2p), fit_params


class _Search:
    """The point maps of the partial ZoomOut, on all vertices or on farthest-point samples."""

    def __init__(
        self,
        full: SpectralShape,
        part: SpectralShape,
        ratio: float,
        margin: float,
        pairs: np.ndarray,
        samples: int | str | None,
        guide: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        if samples == "auto":
            samples = PARTIAL_SAMPLES if part.mesh.n_vertices > PARTIAL_SAMPLES else None
        elif samples is not None and (isinstance(samples, str) or samples < 1):
            raise ValueError(f"samples must be a positive int, 'auto' or None, got {samples!r}")
        self.full, self.part, self.ratio, self.margin = full, part, ratio, margin
        self.samples = samples
        self.dense_steps = DENSE_STEPS if samples is not None else 0
        if samples is None or samples >= part.mesh.n_vertices:
            self.sub_x = np.arange(full.mesh.n_vertices)
            self.sub_y = np.arange(part.mesh.n_vertices)
        else:
            self.sub_y = farthest_point_sampling(part.mesh, samples)
            count = min(full.mesh.n_vertices, int(np.ceil(samples / ratio)))
            self.sub_x = farthest_point_sampling(full.mesh, count)
        self.weights_y = np.full(len(self.sub_y), part.area / len(self.sub_y))
        if len(self.sub_y) == part.mesh.n_vertices:
            self.weights_y = part.vertex_areas
        # landmarks among the samples: the part samples that are landmarks keep them
        position = np.full(part.mesh.n_vertices, -1)
        position[self.sub_y] = np.arange(len(self.sub_y))
        self.fixed_rows = position[pairs[:, 1]]
        self.fixed_targets = pairs[:, 0][self.fixed_rows >= 0]
        self.fixed_rows = self.fixed_rows[self.fixed_rows >= 0]
        self.pairs = pairs
        self.guide = guide  # descriptors (full, part) joined to the early point maps

    def _nearest(
        self,
        matrix: np.ndarray,
        allowed: np.ndarray,
        rows_x: np.ndarray,
        rows_y: np.ndarray,
        guide_weight: float = 0.0,
    ) -> np.ndarray:
        """Full-shape vertex (of ``rows_x`` ∩ allowed) nearest to each part vertex in rows_y.

        With a positive ``guide_weight``, the guide descriptors times that weight are
        appended to both embeddings.
        """
        k_y, k_x = matrix.shape
        candidates = rows_x[allowed[rows_x]]
        embedded = self.full.basis(k_x)[candidates] @ matrix.T
        own = self.part.basis(k_y)[rows_y]
        if self.guide is not None and guide_weight > 0:
            embedded = np.hstack([embedded, guide_weight * self.guide[0][candidates]])
            own = np.hstack([own, guide_weight * self.guide[1][rows_y]])
        with threadpool_limits(limits=1):
            nearest = match_descriptors(own, embedded)
        return candidates[nearest]

    def match(
        self, matrix: np.ndarray, allowed: np.ndarray, guide_weight: float = 0.0
    ) -> np.ndarray:
        """Full-shape vertex of every part sample (landmarks imposed; guide as ``_nearest``)."""
        p2p = self._nearest(matrix, allowed, self.sub_x, self.sub_y, guide_weight)
        p2p[self.fixed_rows] = self.fixed_targets
        return p2p

    def match_descriptors(self, desc_full: np.ndarray, desc_part: np.ndarray) -> np.ndarray:
        """Full-shape sample of nearest descriptor for every part sample (landmarks imposed)."""
        with threadpool_limits(limits=1):
            nearest = match_descriptors(desc_part[self.sub_y], desc_full[self.sub_x])
        p2p = self.sub_x[nearest]
        p2p[self.fixed_rows] = self.fixed_targets
        return p2p

    def dense_match(self, matrix: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """Full-shape vertex of every part vertex (landmarks imposed)."""
        every_x = np.arange(self.full.mesh.n_vertices)
        every_y = np.arange(self.part.mesh.n_vertices)
        p2p = self._nearest(matrix, allowed, every_x, every_y)
        p2p[self.pairs[:, 1]] = self.pairs[:, 0]
        return p2p

    def indicator(
        self, p2p: np.ndarray, k: int, *, enlarged: bool, dense: bool = False
    ) -> np.ndarray:
        """The mask covered by a sample (or, with ``dense``, a vertex) point map."""
        weights = self.part.vertex_areas if dense else self.weights_y
        area = min(self.full.area, self.part.area * (1 + self.margin if enlarged else 1))
        mask = part_indicator(self.full, p2p, weights, area, k=k)
        mask[self.pairs[:, 0]] = True
        return mask

    def residual(self, matrix: np.ndarray, p2p: np.ndarray) -> float:
        """Mean distance between the part samples and their matches, aligned by C (k_y, k_x)."""
        k_y, k_x = matrix.shape
        aligned = self.full.basis(k_x)[p2p] @ matrix.T
        return float(np.mean(np.linalg.norm(self.part.basis(k_y)[self.sub_y] - aligned, axis=1)))

    def refit(self, p2p: np.ndarray, k_x: int, k_y: int) -> np.ndarray:
        """C (k_y, k_x) of a sample point map: Φ_y[sub] C = Φₓ[p2p] in least squares."""
        if len(self.sub_y) == self.part.mesh.n_vertices:
            return fmap_from_pointwise(p2p, self.full, self.part, k_x=k_x, k_y=k_y).matrix
        with threadpool_limits(limits=1):
            solution = np.linalg.lstsq(
                self.part.basis(k_y)[self.sub_y], self.full.basis(k_x)[p2p], rcond=None
            )
        return solution[0]
