"""Evaluation protocols of the paper (Section 3) and synthetic SHREC'10-style deformations.

Generic measures of any method on shape pairs with a truth (the paper's reproduction,
:mod:`albo_paper`, is built on them):

- :mod:`albo.evaluation.protocols`: region overlap (Eq. 18), repeatability, hit ratio;
- :mod:`albo.evaluation.segments`: agreement of two segmentations through the truth;
- :mod:`albo.evaluation.geodesic`: geodesic error of a correspondence;
- :mod:`albo.evaluation.statistics`: paired differences, bootstrap intervals, paired tests
  and the verdict against a margin;
- :mod:`albo.evaluation.deformations`: deformation types missing as real data, generated
  from a null shape with exact truth (:class:`albo.pairs.ShapePair`, ``synthetic=True``).

Farthest point sampling and descriptor ranking live in :mod:`albo.matching` and are
re-exported here.
"""

from albo.evaluation.deformations import (
    KINDS,
    DeformationUnavailable,
    deform,
    generate,
)
from albo.evaluation.geodesic import error_curve, geodesic_distances, geodesic_errors
from albo.evaluation.protocols import (
    DEFAULT_FRACTIONS,
    DEFAULT_THRESHOLDS,
    HIT_FRACTIONS_REPORTED,
    best_overlaps,
    hit_ratio,
    overlap,
    overlap_matrix,
    rank_cutoffs,
    region_indicator,
    repeatability,
    repeatability_curve,
    vertex_weights,
)
from albo.evaluation.segments import match_labels, segment_agreement
from albo.matching import correspondence_ranks, farthest_point_sampling, match_descriptors

__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_THRESHOLDS",
    "HIT_FRACTIONS_REPORTED",
    "KINDS",
    "DeformationUnavailable",
    "deform",
    "error_curve",
    "geodesic_distances",
    "geodesic_errors",
    "generate",
    "best_overlaps",
    "correspondence_ranks",
    "farthest_point_sampling",
    "hit_ratio",
    "match_descriptors",
    "match_labels",
    "overlap",
    "overlap_matrix",
    "rank_cutoffs",
    "region_indicator",
    "repeatability",
    "repeatability_curve",
    "segment_agreement",
    "vertex_weights",
]
