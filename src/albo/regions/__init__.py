"""Stable regions: consensus segmentation and diffusion-geometric maximally stable components.

Modules: :mod:`~albo.regions.regionset` (the :class:`RegionSet` result type of every
detector), :mod:`~albo.regions.tree` (component trees), :mod:`~albo.regions.mser` (stable
selection and the MSER detectors), :mod:`~albo.regions.consensus` (consensus segmentation),
:mod:`~albo.regions.inputs` (vertex areas and checked inputs shared by the detectors).
``Regions`` and ``Segmentation`` are deprecated names of :class:`RegionSet` constructors.
"""

from typing import Any

from albo.regions.consensus import (
    ConsensusResult,
    consensus_from_labelings,
    consensus_objective,
    consensus_segmentation,
    label_regions,
)
from albo.regions.mser import diffusion_mser, mser, resolve_kind, select_stable
from albo.regions.regionset import RegionSet, consensus_regions, mser_regions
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

_DEPRECATED = {"Regions": mser_regions, "Segmentation": consensus_regions}


def __getattr__(name: str) -> Any:
    # the deprecated constructors warn when called (they build a RegionSet)
    if name in _DEPRECATED:
        return _DEPRECATED[name]
    raise AttributeError(f"module 'albo.regions' has no attribute {name!r}")
