"""Correspondences between shapes: descriptor matching and functional maps.

- :mod:`albo.matching.nearest`: farthest point sampling, nearest descriptors, ranks of the
  true correspondents (the SHREC'10 protocol of the paper);
- :mod:`albo.matching.shape`: a mesh with the eigenbasis and mass matrix of one operator;
- :mod:`albo.matching.terms`, :mod:`albo.matching.fmap`: functional maps by least squares
  (``docs/matching.md``);
- :mod:`albo.matching.pointwise`: point maps ↔ functional maps, ZoomOut;
- :mod:`albo.matching.landmarks`: landmark pairs and the wave kernels centred at them;
- :mod:`albo.matching.quality`: truth-free quality of a point map (stretch, coverage, orientation);
- :mod:`albo.matching.pipeline`: the whole nearest-descriptor and functional-map pipelines;
- :mod:`albo.matching.partial`: a part matched to its full shape (partial functional maps).

Correspondences follow the SHREC'10 convention used everywhere in albo: one entry per
vertex of the target (deformed) shape Y, the 0-based vertex of the source (null) shape X,
−1 for "no correspondent".
"""

from albo.matching.fmap import (
    DEFAULT_WEIGHTS,
    FunctionalMap,
    MapEnergy,
    functional_map,
    map_energy,
)
from albo.matching.landmarks import check_landmarks, landmark_wks, wks_energies
from albo.matching.nearest import (
    DEFAULT_CHUNK,
    METRICS,
    check_truth,
    correspondence_ranks,
    farthest_point_sampling,
    match_descriptors,
)
from albo.matching.partial import match_partial, oriented_refit, part_indicator, partial_wks
from albo.matching.pipeline import (
    FULL_ZOOMOUT_UP_TO,
    LANDMARK_SIZE,
    LANDMARK_STEPS,
    ZOOMOUT_SAMPLES,
    Correspondence,
    choose_map,
    descriptor_pair,
    fmap_schedule,
    fmap_wks,
    match_fmap,
    match_nearest,
)
from albo.matching.pointwise import (
    ZOOMOUT_STEPS,
    fmap_from_pointwise,
    pointwise_map,
    zoomout,
    zoomout_samples,
)
from albo.matching.quality import (
    COLLAPSED_COVERAGE,
    DOUBTFUL_STRETCH,
    MIRRORED_AGREEMENT,
    map_coverage,
    map_orientation,
    map_quality,
    map_stretch,
)
from albo.matching.shape import NORMALIZATIONS, SpectralShape, normalize_pair, spectral_shape

__all__ = [
    "COLLAPSED_COVERAGE",
    "DEFAULT_CHUNK",
    "DEFAULT_WEIGHTS",
    "DOUBTFUL_STRETCH",
    "FULL_ZOOMOUT_UP_TO",
    "LANDMARK_SIZE",
    "LANDMARK_STEPS",
    "METRICS",
    "MIRRORED_AGREEMENT",
    "NORMALIZATIONS",
    "ZOOMOUT_SAMPLES",
    "ZOOMOUT_STEPS",
    "Correspondence",
    "FunctionalMap",
    "MapEnergy",
    "SpectralShape",
    "check_truth",
    "check_landmarks",
    "choose_map",
    "correspondence_ranks",
    "descriptor_pair",
    "farthest_point_sampling",
    "fmap_from_pointwise",
    "fmap_schedule",
    "fmap_wks",
    "functional_map",
    "landmark_wks",
    "map_coverage",
    "map_energy",
    "map_orientation",
    "map_quality",
    "map_stretch",
    "match_descriptors",
    "match_fmap",
    "match_nearest",
    "match_partial",
    "normalize_pair",
    "oriented_refit",
    "part_indicator",
    "partial_wks",
    "pointwise_map",
    "spectral_shape",
    "wks_energies",
    "zoomout",
    "zoomout_samples",
]
