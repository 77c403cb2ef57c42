"""Fig. 7 of Andreux et al. (2014): hit ratio (left) and MSER repeatability (middle/right).

Typed results: :class:`HitRatio` for one pair's hit-ratio curves, :class:`PairOverlaps`
for one pair's best region overlaps (the unit of work that a batch run caches), and
:class:`Repeatability` for their pooling into the table rows and averages.

Choices the paper leaves open, fixed here (and stated in the report): HKS times are those
of the null shape's spectrum, used on both shapes; descriptors are compared with the
log-L2 distance; repeatability pools the best overlaps of all regions of all shapes of a
deformation type, and the average over types is the mean of their curves.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, MutableMapping, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from albo.descriptors import hks
from albo.evaluation.protocols import (
    DEFAULT_FRACTIONS,
    DEFAULT_THRESHOLDS,
    HIT_FRACTIONS_REPORTED,
    best_overlaps,
    hit_ratio,
    repeatability_curve,
)
from albo.matching import farthest_point_sampling
from albo.mesh import Mesh
from albo.pairs import ShapePair
from albo.regions import RegionSet
from albo_paper.claims import PairScores
from albo_paper.figures import detect_regions
from albo_paper.spectra import ALB, KIM, LB, OperatorSpec, SpectrumCache

__all__ = [
    "CLAIM_OVERLAP",
    "OVERLAPS_REPORTED",
    "HitRatio",
    "PairOverlaps",
    "Repeatability",
    "RepeatabilityRow",
    "covered_samples",
    "fig7_hit_ratio",
    "fig7_repeatability",
    "pair_overlaps",
    "pool_repeatability",
    "value_at",
]

OVERLAPS_REPORTED = (0.5, 0.75)
"""Overlap levels ν at which repeatability is stated in the report."""

CLAIM_OVERLAP = 0.5
"""Overlap level ν of the per-pair repeatability scores the §3.1 claim is decided on."""

Detector = Callable[[Mesh, SpectrumCache, OperatorSpec], RegionSet]


def value_at(x: np.ndarray, y: np.ndarray, at: float) -> float:
    """Linear interpolation of a curve y(x) at ``at`` (x ascending)."""
    return float(np.interp(at, np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)))


@dataclass(frozen=True, eq=False)
class HitRatio:
    """Fig. 7 left on one pair.

    Attributes
    ----------
    fractions : ndarray, shape (P,)
        Fractions p of the deformed shape's points.
    curves : mapping of str to ndarray, shape (P,)
        Descriptor label → hit ratio in [0, 1].
    n_samples : int
        Farthest-point samples used.
    null, deformed : str
        The shapes' names.
    """

    fractions: np.ndarray
    curves: Mapping[str, np.ndarray]
    n_samples: int
    null: str
    deformed: str

    @property
    def scores(self) -> dict[str, float]:
        """Label → mean hit ratio in % at :data:`HIT_FRACTIONS_REPORTED`."""
        return {
            label: 100
            * float(np.mean([value_at(self.fractions, curve, p) for p in HIT_FRACTIONS_REPORTED]))
            for label, curve in self.curves.items()
        }


def fig7_hit_ratio(
    pair: ShapePair,
    cache: SpectrumCache,
    *,
    alphas: Sequence[float] = (1.0, 5.0, 10.0, 20.0),
    n_samples: int = 1000,
    fractions: np.ndarray = DEFAULT_FRACTIONS,
    seed: int = 0,
    progress: bool = False,
) -> HitRatio:
    """Fig. 7 left: hit ratio of isotropic HKS vs anisotropic HKS (ALB spectra).

    Parameters
    ----------
    pair : ShapePair
        The null pose, a nearly isometric deformation of it and the truth.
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
    HitRatio
    """
    null, deformed = pair.null, pair.deformed
    samples = covered_samples(null, pair.truth, n_samples, seed=seed)
    specs = [LB] + [OperatorSpec("alb", float(a)) for a in alphas]
    curves = {}
    for spec in tqdm(
        specs, desc="Fig. 7 hit ratio", disable=None if progress else True, leave=False
    ):
        times, desc_null = cache.hks(null, spec)  # once per null shape and operator
        desc_deformed = hks(cache.spectrum(deformed, spec), times=times)
        label = "isotropic HKS" if spec.kind == "lb" else f"anisotropic HKS α={spec.alpha:g}"
        curves[label] = hit_ratio(
            desc_null, desc_deformed, samples, pair.truth, fractions, metric="log-l2"
        )
    return HitRatio(
        np.asarray(fractions, dtype=np.float64), curves, len(samples), null.name, deformed.name
    )


def covered_samples(null: Mesh, truth: np.ndarray, n_samples: int, seed: int = 0) -> np.ndarray:
    """Farthest-point samples among the null vertices that some deformed vertex maps to.

    On a partial deformed shape (SHREC'16 holes and cuts) the rest of the null shape has
    no correspondent, so a sample there could never be hit; on a complete shape every
    vertex is covered and this is plain farthest point sampling of the null shape.

    Parameters
    ----------
    null : Mesh
    truth : ndarray of int, shape (n_deformed,)
        Truth deformed → null (−1 = none).
    n_samples : int
        At most this many samples (fewer when fewer vertices are covered).
    seed : int
        Seed of :func:`albo.matching.farthest_point_sampling`.

    Returns
    -------
    ndarray of int64, shape (s,)
        Null vertices.
    """
    truth = np.asarray(truth)
    covered = np.zeros(null.n_vertices, dtype=bool)
    covered[truth[truth >= 0]] = True
    if covered.all():
        return farthest_point_sampling(null, min(n_samples, null.n_vertices), seed=seed)
    faces = null.faces[covered[null.faces].all(axis=1)]  # FPS takes the vertices of faces
    if len(faces) == 0:
        raise ValueError("the truth covers no face of the null shape: nothing to sample")
    inside = Mesh(null.vertices, faces, name=null.name)
    n_inside = len(np.unique(faces))
    return farthest_point_sampling(inside, min(n_samples, n_inside), seed=seed)


@dataclass(frozen=True, eq=False)
class PairOverlaps:
    """One pair's best region overlaps (Eq. 18) under each operator.

    Attributes
    ----------
    name, row, kind : str
        The deformed shape's name, its table row and deformation type.
    synthetic : bool
    overlaps : mapping of str to ndarray, shape (r,)
        Operator label → best overlap with a null region of each deformed region.
    """

    name: str
    row: str
    kind: str
    synthetic: bool
    overlaps: Mapping[str, np.ndarray]

    def scores(self) -> PairScores:
        """The pair's own repeatability in % at :data:`CLAIM_OVERLAP`, per operator."""
        level = np.array([CLAIM_OVERLAP])
        own = {
            label: float(repeatability_curve(values, level)[0])
            for label, values in self.overlaps.items()
        }
        return PairScores(self.name, self.row, self.kind, self.synthetic, own)


def pair_overlaps(
    pair: ShapePair,
    cache: SpectrumCache,
    specs: Sequence[OperatorSpec] = (LB, ALB, KIM),
    *,
    detector: Detector = detect_regions,
    null_regions: MutableMapping[tuple[str, OperatorSpec], tuple[np.ndarray, ...]] | None = None,
) -> PairOverlaps:
    """Detect regions on both shapes of ``pair`` and pool each deformed region's best overlap.

    Parameters
    ----------
    pair : ShapePair
    cache : SpectrumCache
    specs : sequence of OperatorSpec
    detector : callable, optional
        ``detector(mesh, cache, spec) -> RegionSet``; default :func:`detect_regions`.
    null_regions : mutable mapping, optional
        Memo of the null shapes' regions, keyed by (``cache.key(null)``, spec), shared
        between the pairs of one null shape.

    Returns
    -------
    PairOverlaps
    """
    memo = {} if null_regions is None else null_regions
    null_key = cache.key(pair.null)
    overlaps = {}
    for spec in specs:
        key = (null_key, spec)
        if key not in memo:
            memo[key] = detector(pair.null, cache, spec).regions
        regions_deformed = detector(pair.deformed, cache, spec).regions
        mass = cache.operator(pair.deformed, spec).mass
        overlaps[spec.label] = best_overlaps(memo[key], regions_deformed, pair.truth, mass)
    return PairOverlaps(pair.deformed.name, pair.row, pair.kind, pair.synthetic, overlaps)


@dataclass(frozen=True, eq=False)
class RepeatabilityRow:
    """One table row of Fig. 7 middle: the pairs of one deformation type and source.

    Attributes
    ----------
    synthetic : bool
    kind : str
    pairs : int
    curves : mapping of str to ndarray, shape (T,)
        Operator label → repeatability in % at each overlap level.
    regions : mapping of str to float
        Operator label → mean regions per deformed shape.
    """

    synthetic: bool
    kind: str
    pairs: int
    curves: Mapping[str, np.ndarray]
    regions: Mapping[str, float]


@dataclass(frozen=True, eq=False)
class Repeatability:
    """Fig. 7 middle/right.

    Attributes
    ----------
    thresholds : ndarray, shape (T,)
        Overlap levels ν.
    rows : mapping of str to RepeatabilityRow
    average : mapping of str to mapping of str to ndarray, shape (T,)
        ``"real"`` / ``"synthetic"`` → operator label → mean of the rows' curves.
    operators : tuple of str
        Operator labels.
    pairs : tuple of PairScores
        Each pair's own repeatability in % at :data:`CLAIM_OVERLAP` per operator, for the
        paired statistics of :mod:`albo_paper.claims`.
    """

    thresholds: np.ndarray
    rows: Mapping[str, RepeatabilityRow]
    average: Mapping[str, Mapping[str, np.ndarray]]
    operators: tuple[str, ...]
    pairs: tuple[PairScores, ...]


def pool_repeatability(
    measured: Sequence[PairOverlaps],
    operators: Sequence[str],
    thresholds: np.ndarray = DEFAULT_THRESHOLDS,
) -> Repeatability:
    """Pool the pairs' best overlaps per table row into Fig. 7 middle/right.

    Parameters
    ----------
    measured : sequence of PairOverlaps
        In the order of the run (rows appear in the order of their first pair).
    operators : sequence of str
        Operator labels, in the order of the columns.
    thresholds : ndarray, shape (T,)

    Returns
    -------
    Repeatability
    """
    thresholds = np.asarray(thresholds, dtype=np.float64)
    rows = {}
    for name in dict.fromkeys(m.row for m in measured):
        members = [m for m in measured if m.row == name]
        rows[name] = RepeatabilityRow(
            synthetic=members[0].synthetic,
            kind=members[0].kind,
            pairs=len(members),
            curves={
                label: repeatability_curve(
                    np.concatenate([m.overlaps[label] for m in members]), thresholds
                )
                for label in operators
            },
            regions={
                label: float(np.mean([len(m.overlaps[label]) for m in members]))
                for label in operators
            },
        )
    average = {}
    for group, synthetic in (("real", False), ("synthetic", True)):
        chosen = [r for r in rows.values() if r.synthetic is synthetic]
        if chosen:
            average[group] = {
                label: np.mean([r.curves[label] for r in chosen], axis=0) for label in operators
            }
    return Repeatability(
        thresholds, rows, average, tuple(operators), tuple(m.scores() for m in measured)
    )


def fig7_repeatability(
    pairs: Iterable[ShapePair],
    cache: SpectrumCache,
    specs: Sequence[OperatorSpec] = (LB, ALB, KIM),
    *,
    thresholds: np.ndarray = DEFAULT_THRESHOLDS,
    progress: bool = False,
    total: int | None = None,
    detector: Detector = detect_regions,
    on_pair: Callable[[ShapePair], None] | None = None,
) -> Repeatability:
    """Fig. 7 middle/right: MSER repeatability per deformation type, real and synthetic apart.

    Regions are detected on every null shape once per operator and on every deformed
    shape (:func:`pair_overlaps`); each deformed region's best overlap (Eq. 18) with a null
    region is pooled per table row (:func:`pool_repeatability`); the row's curve is the
    percentage of pooled regions above each overlap level. Deformed shapes are dropped from
    the cache after use.

    Parameters
    ----------
    pairs : iterable of ShapePair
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
    Repeatability
    """
    null_regions: dict[tuple[str, OperatorSpec], tuple[np.ndarray, ...]] = {}
    measured = []
    for pair in tqdm(
        pairs, desc="Fig. 7 repeatability", total=total, disable=None if progress else True
    ):
        measured.append(
            pair_overlaps(pair, cache, specs, detector=detector, null_regions=null_regions)
        )
        if on_pair is not None:
            on_pair(pair)
        cache.forget(pair.deformed)
    return pool_repeatability(measured, [s.label for s in specs], thresholds)
