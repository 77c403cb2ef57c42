"""The smallest reproduction plan that still draws every figure (test helper)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

from albo.evaluation import reproduction


def tiny_plan(**changes: Any) -> reproduction.Plan:
    """The quick plan on a wolf0/wolf1 folder: k = 12, one synthetic noise strength."""
    return replace(
        reproduction.PLANS["quick"],
        k=12,  # the least Fig. 1 (10 GPS dimensions) and Fig. 4 (φ10) need
        k_regions=12,
        synthetic_strengths=(2,),
        synthetic_kinds=("noise",),
        figure_poses=("wolf0", "wolf1"),
        horse="wolf0",
        curvature_shapes=("wolf0",),
        **changes,
    )
