"""Evaluation protocols of the paper (Section 3) and synthetic SHREC'10-style deformations.

- :mod:`albo.evaluation.protocols`: region overlap (Eq. 18), repeatability, hit ratio;
- :mod:`albo.evaluation.deformations`: deformation types missing as real data, generated
  from a null shape with ground-truth labels (always flagged ``synthetic=True``);
- :mod:`albo.evaluation.experiments`: one runner per figure of the paper;
- :mod:`albo.evaluation.reproduction`: the plan of a reproduction run, data selection and
  orchestration (what ``albo reproduce`` calls).

Farthest point sampling and descriptor ranking live in :mod:`albo.matching` and are
re-exported here.
"""

from albo.evaluation.deformations import (
    KINDS,
    DeformationUnavailable,
    Deformed,
    deform,
    generate,
)
from albo.evaluation.geodesic import error_curve, geodesic_distances, geodesic_errors
from albo.evaluation.protocols import (
    DEFAULT_FRACTIONS,
    DEFAULT_THRESHOLDS,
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
from albo.matching import correspondence_ranks, farthest_point_sampling, match_descriptors

__all__ = [
    "DEFAULT_FRACTIONS",
    "DEFAULT_THRESHOLDS",
    "KINDS",
    "DeformationUnavailable",
    "Deformed",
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
    "overlap",
    "overlap_matrix",
    "rank_cutoffs",
    "region_indicator",
    "repeatability",
    "repeatability_curve",
    "vertex_weights",
]
