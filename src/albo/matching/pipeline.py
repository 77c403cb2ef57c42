"""Whole matching pipelines on two computed eigenbases: nearest descriptors, or a functional map.

These are what ``albo match`` runs (``--method nearest`` and ``--method fmap``); the
settings and their measured effect are in ``docs/matching.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from albo import descriptors as signatures
from albo.matching.fmap import DEFAULT_SIZE, FunctionalMap, functional_map
from albo.matching.landmarks import check_landmarks, landmark_wks, wks_energies
from albo.matching.nearest import match_descriptors
from albo.matching.pointwise import ZOOMOUT_STEPS, pointwise_map, zoomout
from albo.matching.quality import map_quality
from albo.matching.shape import SpectralShape, normalize_pair
from albo.spectrum import Spectrum

__all__ = [
    "DESCRIPTOR_KINDS",
    "FULL_ZOOMOUT_UP_TO",
    "LANDMARK_SIZE",
    "LANDMARK_STEPS",
    "REFINEMENTS",
    "WKS_EVERY",
    "ZOOMOUT_SAMPLES",
    "Correspondence",
    "choose_map",
    "descriptor_pair",
    "fmap_schedule",
    "fmap_wks",
    "match_fmap",
    "match_nearest",
]

DESCRIPTOR_KINDS = ("hks", "wks")
"""Descriptors of :func:`match_nearest`: HKS compared in log-L2, WKS in L2."""

REFINEMENTS = ("zoomout", "none")
"""Refinements of :func:`match_fmap`."""

WKS_EVERY = 5
"""Every WKS_EVERY-th energy of :func:`fmap_wks` is kept (20 of 100 by default)."""

ZOOMOUT_SAMPLES = 2000
"""Farthest-point samples per shape of :func:`match_fmap`'s subsampled ZoomOut."""

FULL_ZOOMOUT_UP_TO = 15_000**2
"""Largest n_x·n_y for which :func:`match_fmap` runs ZoomOut on all vertices by default.

Above it, ZoomOut's exhaustive searches (cost n_x·n_y·k each) dominate the pipeline and the
subsample keeps the error; below it, the full ZoomOut takes seconds and the subsample's
coarser maps showed (measurements in ``docs/matching.md``).
"""

LANDMARK_SIZE = 20
"""Functional map size k of :func:`match_fmap` when landmarks are given (35 without)."""

LANDMARK_STEPS = 60
"""ZoomOut iterations of :func:`match_fmap` when landmarks are given (15 without).

With :data:`LANDMARK_SIZE` the map grows from k = 20 to 80: the setting measured best
with landmarks on the TOSCA gorilla → human pairs (``docs/matching.md``, § Landmarks).
"""


@dataclass(frozen=True, eq=False)
class Correspondence:
    """A dense map Y → X and what produced it.

    Attributes
    ----------
    p2p : ndarray of int64, shape (n_y,)
        Matched vertex of X for every vertex of Y.
    fmap : FunctionalMap or None
        The (refined) functional map, for ``match_fmap``.
    desc_x, desc_y : ndarray, shapes (n_x, d), (n_y, d)
        The descriptors used.
    metric : str or None
        Descriptor distance (``match_nearest``; see :data:`albo.matching.nearest.METRICS`).
    params : dict
        JSON-serializable settings.
    indicator : ndarray of float64, shape (n_x,), or None
        For a part Y matched to a full shape X (:func:`~albo.matching.match_partial`): the
        part of X that Y covers, a 0/1 mask (1 = matched) of area ≈ area(Y); None for
        complete shapes.
    """

    p2p: np.ndarray
    fmap: FunctionalMap | None
    desc_x: np.ndarray
    desc_y: np.ndarray
    metric: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    indicator: np.ndarray | None = None


def descriptor_pair(
    kind: str, spectrum_x: Spectrum, spectrum_y: Spectrum, n_scales: int = signatures.N_SCALES
) -> tuple[np.ndarray, np.ndarray, str]:
    """HKS or WKS of both shapes on X's times or energies, and the metric to compare them.

    Parameters
    ----------
    kind : {"hks", "wks"}
    spectrum_x, spectrum_y : Spectrum
        Eigenpairs of the same operator kind on X and Y.
    n_scales : int, default 100
        Number of times or energies (chosen from X's spectrum, used for both).

    Returns
    -------
    desc_x, desc_y : ndarray, shapes (n_x, n_scales), (n_y, n_scales)
    metric : {"log-l2", "l2"}
        Log-L2 for HKS (its values span orders of magnitude), L2 for WKS.
    """
    if kind not in DESCRIPTOR_KINDS:
        raise ValueError(f"unknown descriptor {kind!r}; choose one of {DESCRIPTOR_KINDS}")
    if n_scales < 1:
        raise ValueError(f"the number of times/energies must be positive, got {n_scales}")
    if kind == "hks":
        times = signatures.default_times(spectrum_x, n_scales)
        return signatures.hks(spectrum_x, times), signatures.hks(spectrum_y, times), "log-l2"
    energies = signatures.default_energies(spectrum_x, n_scales)
    return signatures.wks(spectrum_x, energies), signatures.wks(spectrum_y, energies), "l2"


def match_nearest(
    spectrum_x: Spectrum,
    spectrum_y: Spectrum,
    *,
    kind: str = "hks",
    n_scales: int = signatures.N_SCALES,
) -> Correspondence:
    """Match every vertex of Y to the X vertex with the nearest descriptor (Sun et al. 2009).

    Parameters
    ----------
    spectrum_x, spectrum_y : Spectrum
        Eigenpairs of the same operator on X and Y.
    kind : {"hks", "wks"}, default "hks"
    n_scales : int, default 100
        Times or energies (:func:`descriptor_pair`).

    Returns
    -------
    Correspondence
        With ``fmap=None`` and the metric used.
    """
    desc_x, desc_y, metric = descriptor_pair(kind, spectrum_x, spectrum_y, n_scales)
    p2p = match_descriptors(desc_y, desc_x, metric=metric)
    params = {"method": "nearest", "kind": kind, "n_scales": n_scales, "metric": metric}
    return Correspondence(p2p, None, desc_x, desc_y, metric, params)


def fmap_wks(spectrum: Spectrum, n_energies: int = 100, every: int = WKS_EVERY) -> np.ndarray:
    """WKS for functional maps, pyFM 1.3's recipe: σ = 7 (e_max − e_min) / n_energies.

    Log-energies are evenly spaced in [log λ₁ + 2σ, log λ_max − 2σ] over the non-zero
    eigenvalues of the spectrum (each shape its own), and every ``every``-th is kept.

    Parameters
    ----------
    spectrum : Spectrum
    n_energies : int, default 100
    every : int, default 5

    Returns
    -------
    ndarray, shape (n, ⌈n_energies / every⌉)
    """
    if n_energies < 2 or every < 1:
        raise ValueError(f"need n_energies ≥ 2 and every ≥ 1, got {n_energies} and {every}")
    energies, sigma = wks_energies(spectrum, n_energies)
    return signatures.wks(spectrum, energies, sigma=sigma)[:, ::every]


def fmap_schedule(
    *, landmarks: bool, k_x: int | None = None, steps: int | None = None
) -> tuple[int, int]:
    """The initial map size and the ZoomOut iterations of :func:`match_fmap`.

    Parameters
    ----------
    landmarks : bool
        Whether landmarks are given (at least one pair).
    k_x, steps : int, optional
        The caller's values; each one given wins over its default.

    Returns
    -------
    k_x, steps : int
        Without landmarks k = 35 (:data:`~albo.matching.fmap.DEFAULT_SIZE`) and 15 steps
        (:data:`~albo.matching.pointwise.ZOOMOUT_STEPS`); with landmarks k = 20
        (:data:`LANDMARK_SIZE`) and 60 steps (:data:`LANDMARK_STEPS`), so the refined map
        has k_x + steps functions and needs that many eigenpairs per shape.
    """
    default_size, default_steps = (
        (LANDMARK_SIZE, LANDMARK_STEPS) if landmarks else (DEFAULT_SIZE, ZOOMOUT_STEPS)
    )
    return (default_size if k_x is None else k_x, default_steps if steps is None else steps)


def match_fmap(
    x: SpectralShape,
    y: SpectralShape,
    *,
    desc_x: np.ndarray | None = None,
    desc_y: np.ndarray | None = None,
    landmarks: np.ndarray | list | None = None,
    normalize: str = "each",
    refine: str = "zoomout",
    k_x: int | None = None,
    steps: int | None = None,
    samples: int | str | None = "auto",
    **fmap_options: Any,
) -> Correspondence:
    """Functional map (:func:`~albo.matching.functional_map`), ZoomOut, point map.

    Parameters
    ----------
    x, y : SpectralShape
        Source and target with their eigenbases (k_x + steps eigenpairs at least when
        refining: 50 by default, 80 with landmarks).
    desc_x, desc_y : ndarray, optional
        Descriptors (n_x, p), (n_y, p); default :func:`fmap_wks` of each spectrum.
    landmarks : array_like of int, shape (L, 2), optional
        Known pairs (i_x, i_y), 0-based: their wave kernels
        (:func:`~albo.matching.landmarks.landmark_wks`) are appended to the descriptors and
        their rows of every point map are fixed (ZoomOut and the final map). They also
        change the defaults of ``k_x`` and ``steps`` (:func:`fmap_schedule`).
    normalize : {"each", "source", "none"}, default "each"
        Scale before matching (:func:`~albo.matching.shape.normalize_pair`): each shape to
        unit area (two complete shapes, as pyFM), both by the source's area (a part Y of
        a whole X), or not at all. The point map does not depend on the units when both
        shapes have the same area; it does when they differ (the first column of C is
        √(area_Y / area_X) e₁).
    refine : {"zoomout", "none"}, default "zoomout"
    k_x : int, optional
        Size of the initial functional map (source; the target's ``k_y`` defaults to it):
        35, or 20 with landmarks (:func:`fmap_schedule`).
    steps : int, optional
        ZoomOut iterations: 15, or 60 with landmarks (:func:`fmap_schedule`).
    samples : int, "auto" or None, default "auto"
        Farthest-point samples per shape for ZoomOut's iterations
        (:func:`~albo.matching.zoomout`), None for all vertices; "auto" is None up to
        n_x·n_y = :data:`FULL_ZOOMOUT_UP_TO` and :data:`ZOOMOUT_SAMPLES` above.
    **fmap_options
        Keyword options of :func:`~albo.matching.functional_map` (``k_y``, weights, ...).

    Returns
    -------
    Correspondence
        The point map of the refined functional map, which is kept in ``fmap``;
        ``params["quality"]`` holds the truth-free criteria of the map
        (:func:`~albo.matching.quality.map_quality`: ``stretch``, ``coverage``,
        ``doubtful``).
    """
    if refine not in REFINEMENTS:
        raise ValueError(f"unknown refinement {refine!r}; choose one of {REFINEMENTS}")
    if (desc_x is None) != (desc_y is None):
        raise ValueError("give descriptors for both shapes, or for neither")
    if samples == "auto":
        size = x.mesh.n_vertices * y.mesh.n_vertices
        samples = ZOOMOUT_SAMPLES if size > FULL_ZOOMOUT_UP_TO else None
    elif samples is not None and (isinstance(samples, str) or samples < 1):
        raise ValueError(f"samples must be a positive int, 'auto' or None, got {samples!r}")
    fixed = None
    if landmarks is not None:
        fixed = check_landmarks(landmarks, x.mesh.n_vertices, y.mesh.n_vertices)
    x, y = normalize_pair(x, y, normalize)
    if desc_x is None or desc_y is None:
        desc_x, desc_y = fmap_wks(x.spectrum), fmap_wks(y.spectrum)
    if fixed is not None and len(fixed):
        desc_x = np.hstack([desc_x, landmark_wks(x.spectrum, fixed[:, 0])])
        desc_y = np.hstack([desc_y, landmark_wks(y.spectrum, fixed[:, 1])])
    else:
        fixed = None
    k_x, steps = fmap_schedule(landmarks=fixed is not None, k_x=k_x, steps=steps)
    if refine == "zoomout":
        _check_eigenpairs(x, y, k_x, steps, landmarks=fixed is not None)
    fmap = functional_map(x, y, desc_x, desc_y, k_x=k_x, **fmap_options)
    if refine == "zoomout":
        fmap = zoomout(fmap, x, y, steps=steps, samples=samples, fixed=fixed)
    p2p = pointwise_map(fmap, x, y, fixed=fixed)
    quality = map_quality(p2p, x.mesh, y.mesh)
    params = {
        "method": "fmap",
        "refine": refine,
        **fmap.params,
        "normalize": normalize,
        "landmarks": 0 if fixed is None else len(fixed),
        "quality": quality,
    }
    return Correspondence(p2p, fmap, desc_x, desc_y, None, params)


def _check_eigenpairs(
    x: SpectralShape, y: SpectralShape, k_x: int, steps: int, *, landmarks: bool
) -> None:
    """Refuse, before any work, shapes with fewer eigenpairs than ZoomOut will use."""
    if steps < 0:
        raise ValueError(f"steps must be ≥ 0 ZoomOut iterations, got {steps}")
    needed = k_x + steps
    fewest = min(x.spectrum.k, y.spectrum.k)
    if fewest < needed:
        why = " (the defaults with landmarks)" if landmarks else ""
        raise ValueError(
            f"ZoomOut from k = {k_x} over {steps} steps{why} needs {needed} eigenpairs per "
            f"shape, but a shape has {fewest}: compute more eigenpairs or pass smaller "
            "k_x / steps"
        )


def choose_map(candidates: dict[str, Correspondence]) -> str:
    """The name of the candidate map with the lowest stretch (truth-free; docs/matching.md).

    Maps flagged as doubtful (torn or collapsed, :func:`~albo.matching.quality.map_quality`)
    come after the others: a collapsed map has a small stretch but is no match.

    Parameters
    ----------
    candidates : dict of str to Correspondence
        Maps of one pair (e.g. ``{"lb": ..., "alb": ...}``) from :func:`match_fmap`.

    Returns
    -------
    str
    """
    if not candidates:
        raise ValueError("choose_map needs at least one candidate")

    def rank(name: str) -> tuple[bool, float]:
        quality = candidates[name].params["quality"]
        return bool(quality["doubtful"]), float(quality["stretch"])

    return min(candidates, key=rank)
