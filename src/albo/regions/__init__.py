"""Stable regions: consensus segmentation and diffusion-geometric maximally stable components.

Modules: :mod:`~albo.regions.regionset` (the :class:`RegionSet` result type of every
detector), :mod:`~albo.regions.tree` (component trees), :mod:`~albo.regions.mser` (stable
selection and the MSER detectors), :mod:`~albo.regions.consensus` (consensus segmentation),
:mod:`~albo.regions.inputs` (vertex areas and checked inputs shared by the detectors).
"""

from albo.regions.consensus import (
    ConsensusResult,
    consensus_from_labelings,
    consensus_objective,
    consensus_segmentation,
    label_regions,
)
from albo.regions.mser import diffusion_mser, mser, resolve_kind, select_stable
from albo.regions.regionset import RegionSet
from albo.regions.tree import ComponentTree, component_tree, edge_component_tree

__all__ = [
    "ComponentTree",
    "ConsensusResult",
    "RegionSet",
    "component_tree",
    "consensus_from_labelings",
    "consensus_objective",
    "consensus_segmentation",
    "diffusion_mser",
    "edge_component_tree",
    "label_regions",
    "mser",
    "resolve_kind",
    "select_stable",
]
