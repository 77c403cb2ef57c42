"""Everything a reproduction run measures on one pair, computed from that pair alone.

:func:`measure_pair` is the unit of work of the pair loop of ``albo reproduce``: the best
region overlaps of Fig. 7 middle/right on every pair; the Fig. 1 / Fig. 4 measures on the
near-isometric real pairs; the Fig. 7 left hit ratio where the plan asks for it. A pair's
numbers depend on the pair and the settings only, never on which pairs ran before it
(:class:`PairCaches`): that is what lets a batch run (:mod:`albo_paper.pair_batch`) store
them and reuse them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from albo.pairs import ShapePair
from albo_paper.claims import ISOMETRIC_KINDS
from albo_paper.fig7 import HitRatio, PairOverlaps, fig7_hit_ratio, pair_overlaps
from albo_paper.figures import PoseMeasures, detect_regions, pose_scores
from albo_paper.spectra import OperatorSpec, SpectrumCache

__all__ = ["PairCaches", "PairMeasures", "PairSettings", "measure_pair"]


@dataclass(frozen=True)
class PairSettings:
    """The plan's settings that a pair's measures depend on.

    Attributes
    ----------
    k : int
        Eigenpairs of the hit-ratio HKS.
    k_regions : int
        Eigenpairs of the MSER autodiffusivity and of the Fig. 1 / Fig. 4 measures.
    hks_alphas : tuple of float
        α of the anisotropic HKS curves.
    hit_samples : int
        Farthest-point samples for the hit ratio.
    seed : int
        Seeds the sampling and the consensus runs.
    consensus_max_vertices : int
        Largest shape on which the (costly) consensus segmentation of Fig. 1 runs.
    """

    k: int
    k_regions: int
    hks_alphas: tuple[float, ...]
    hit_samples: int
    seed: int
    consensus_max_vertices: int


@dataclass(frozen=True, eq=False)
class PairMeasures:
    """One pair's measures.

    Attributes
    ----------
    overlaps : PairOverlaps
        Fig. 7 middle/right.
    pose : PoseMeasures or None
        Figs. 1 and 4 (near-isometric real pairs only).
    hit : HitRatio or None
        Fig. 7 left (when asked for).
    """

    overlaps: PairOverlaps
    pose: PoseMeasures | None = None
    hit: HitRatio | None = None


class PairCaches:
    """The spectrum caches of the pairs of one null shape.

    A pair measured with the hit ratio reads one cache of ``k`` eigenpairs, the hit ratio
    first: its regions and pose measures then use the first ``k_regions`` eigenpairs of
    the hit ratio's LB and ALB spectra (computed once, not a second time at
    ``k_regions``), and spectra of their own ``k_regions`` for an operator the hit ratio
    does not use (Kim). A pair without it reads a cache of ``k_regions`` eigenpairs. So a
    pair's numbers depend on the pair and its settings only, never on which pairs of the
    same null shape ran before. The null shape's spectra and regions are kept between its
    pairs; each deformed shape is dropped after its pair (:meth:`done`).
    """

    def __init__(self, settings: PairSettings) -> None:
        self.hit = SpectrumCache(settings.k)
        self._regions = SpectrumCache(settings.k_regions)
        # the hit ratio's spectra serve the regions only if they have enough eigenpairs
        self._shared = settings.k_regions <= settings.k
        # the null shape's regions, by whether they came from the hit ratio's cache
        self._null_regions: dict[bool, dict[tuple[str, OperatorSpec], tuple[np.ndarray, ...]]]
        self._null_regions = {True: {}, False: {}}

    def regions(self, *, hit: bool) -> SpectrumCache:
        """The cache of the regions and pose measures of a pair with / without the hit ratio."""
        return self.hit if hit and self._shared else self._regions

    def null_regions(self, *, hit: bool) -> dict[tuple[str, OperatorSpec], tuple[np.ndarray, ...]]:
        """The null shape's regions computed from :meth:`regions` (``hit`` alike)."""
        return self._null_regions[self.regions(hit=hit) is self.hit]

    def done(self, pair: ShapePair) -> None:
        """Drop everything cached for the deformed shape of ``pair``."""
        self._regions.forget(pair.deformed)
        self.hit.forget(pair.deformed)


def measure_pair(
    pair: ShapePair,
    settings: PairSettings,
    *,
    hit: bool = False,
    caches: PairCaches | None = None,
) -> PairMeasures:
    """Measure one pair for Figs. 1, 4 and 7.

    Parameters
    ----------
    pair : ShapePair
    settings : PairSettings
    hit : bool
        Also the hit ratio of Fig. 7 left.
    caches : PairCaches, optional
        Shared with the other pairs of the same null shape (default: caches of its own);
        the numbers are the same either way.

    Returns
    -------
    PairMeasures
    """
    caches = PairCaches(settings) if caches is None else caches
    ratio = None
    if hit:  # first: the regions below reuse its spectra (PairCaches)
        ratio = fig7_hit_ratio(
            pair,
            caches.hit,
            alphas=settings.hks_alphas,
            n_samples=settings.hit_samples,
            seed=settings.seed,
        )
    regions = caches.regions(hit=hit)
    overlaps = pair_overlaps(
        pair,
        regions,
        detector=partial(detect_regions, k=settings.k_regions),
        null_regions=caches.null_regions(hit=hit),
    )
    pose = None
    if not pair.synthetic and pair.kind in ISOMETRIC_KINDS:
        size = max(pair.null.n_vertices, pair.deformed.n_vertices)
        pose = pose_scores(
            pair,
            regions,
            k=settings.k_regions,
            consensus=size <= settings.consensus_max_vertices,
            seed=settings.seed,
        )
    caches.done(pair)
    return PairMeasures(overlaps, pose, ratio)
