"""Correspondences between shapes: descriptor matching and functional maps.

- :mod:`albo.matching.nearest`: farthest point sampling, nearest descriptors, ranks of the
  true correspondents (the SHREC'10 protocol of the paper);
- :mod:`albo.matching.shape`: a mesh with the eigenbasis and mass matrix of one operator;
- :mod:`albo.matching.terms`, :mod:`albo.matching.fmap`: functional maps by least squares
  (``docs/matching.md``);
- :mod:`albo.matching.pointwise`: point maps ↔ functional maps, ZoomOut;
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
from albo.matching.nearest import (
    DEFAULT_CHUNK,
    METRICS,
    check_labels,
    correspondence_ranks,
    farthest_point_sampling,
    match_descriptors,
)
from albo.matching.partial import match_partial, part_indicator, partial_wks
from albo.matching.pipeline import (
    FULL_ZOOMOUT_UP_TO,
    ZOOMOUT_SAMPLES,
    Correspondence,
    descriptor_pair,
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
from albo.matching.shape import SpectralShape, spectral_shape

__all__ = [
    "DEFAULT_CHUNK",
    "DEFAULT_WEIGHTS",
    "FULL_ZOOMOUT_UP_TO",
    "METRICS",
    "ZOOMOUT_SAMPLES",
    "ZOOMOUT_STEPS",
    "Correspondence",
    "FunctionalMap",
    "MapEnergy",
    "SpectralShape",
    "check_labels",
    "correspondence_ranks",
    "descriptor_pair",
    "farthest_point_sampling",
    "fmap_from_pointwise",
    "fmap_wks",
    "functional_map",
    "map_energy",
    "match_descriptors",
    "match_fmap",
    "match_nearest",
    "match_partial",
    "part_indicator",
    "partial_wks",
    "pointwise_map",
    "spectral_shape",
    "zoomout",
    "zoomout_samples",
]
