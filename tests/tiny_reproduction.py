"""The smallest reproduction plan that still draws every figure, and its numbers (test helper).

``tiny_numbers`` turns what a run hands to its report into plain JSON data (floats kept
exact, per-vertex fields as SHA-256 of their bytes); ``tests/data/tiny_reproduction.json``
holds the numbers of the tiny plan recorded before the reproduction was refactored, and
``tests/test_experiments.py`` compares every later run with them. Re-record on purpose
only, when a change is meant to alter the numbers::

    PYTHONPATH=src python tests/tiny_reproduction.py
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from albo_paper import plan as plans
from albo_paper import reproduction

RECORDED = Path(__file__).parent / "data" / "tiny_reproduction.json"


def tiny_plan(**changes: Any) -> plans.Plan:
    """The quick plan on a wolf0/wolf1 folder: k = 12, one synthetic noise strength."""
    return replace(
        plans.PLANS["quick"],
        k=12,  # the least Fig. 1 (10 GPS dimensions) and Fig. 4 (φ10) need
        k_regions=12,
        synthetic_strengths=(2,),
        synthetic_kinds=("noise",),
        figure_poses=("wolf0", "wolf1"),
        horse="wolf0",
        curvature_shapes=("wolf0",),
        **changes,
    )


def tiny_collection(wolf: Any, folder: Path) -> Path:
    """wolf0 decimated to under 1000 vertices and a rotated copy (an exact isometry)."""
    from albo.evaluation.deformations import sampling
    from albo.io import save_mesh

    small = sampling(wolf, strength=5).deformed
    angle = 0.3  # wolf1 = wolf0 rotated about z: identity ground truth
    rotation = np.array(
        [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]]
    )
    save_mesh(folder / "wolf0.off", small)
    save_mesh(folder / "wolf1.off", small.with_vertices(small.vertices @ rotation.T))
    return folder


def _sha(array: Any) -> str:
    array = np.ascontiguousarray(array)
    return hashlib.sha256(f"{array.dtype}{array.shape}".encode() + array.tobytes()).hexdigest()


def _floats(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=np.float64).ravel()]


def _comparison(comparison: Any) -> dict[str, Any]:
    return {
        "differences": _floats(comparison.differences),
        "interval": _floats(comparison.interval),
        "p_value": float(comparison.test.p_value),
    }


def tiny_numbers(
    *,
    figures: list[tuple[str, Mapping[str, float], list[Any]]],
    repeatability: Mapping[str, Any],
    pair_scores: list[tuple[str, str, Mapping[str, float]]],
    claims: list[tuple[str, str, Mapping[str, Any]]],
) -> dict[str, Any]:
    """The numbers of one run as JSON data.

    Parameters
    ----------
    figures : list of (name, numbers, fields)
    repeatability : mapping
        ``thresholds`` and ``rows`` {row: {label: curve}}.
    pair_scores : list of (name, row, scores)
    claims : list of (claim, scope, {comparison name: Comparison})
    """
    return {
        "figures": {
            name: {"numbers": dict(numbers), "fields": [_sha(f) for f in fields]}
            for name, numbers, fields in figures
        },
        "thresholds": _floats(repeatability["thresholds"]),
        "curves": {
            row: {label: _floats(curve) for label, curve in curves.items()}
            for row, curves in repeatability["rows"].items()
        },
        "pair_scores": [
            {"name": name, "row": row, "scores": dict(scores)} for name, row, scores in pair_scores
        ],
        "claims": [
            {
                "claim": claim,
                "scope": scope,
                "comparisons": {k: _comparison(c) for k, c in cs.items()},
            }
            for claim, scope, cs in claims
        ],
    }


def run_tiny(wolf: Any, folder: Path) -> dict[str, Any]:
    """Run the tiny plan on :func:`tiny_collection` under ``folder``; its numbers.

    The report and figures go to ``folder / "out"``, the real pairs' batch cache to
    ``folder / "out" / "cache"`` (a second call with the same folder reads it back).
    """
    data = tiny_collection(wolf, folder / "data")
    result = reproduction.measure(
        str(data), tiny_plan(), cache_dir=folder / "out" / "cache", workers=0, progress=False
    )
    reproduction.write_outputs(result, folder / "out")
    rep = result.repeatability
    return tiny_numbers(
        figures=[(p.name, p.numbers, p.fields) for p in result.figures],
        repeatability={
            "thresholds": rep.thresholds,
            "rows": {row: value.curves for row, value in rep.rows.items()},
        },
        pair_scores=[(p.name, p.row, p.scores) for p in rep.pairs],
        claims=[(d.claim, d.scope, d.comparisons) for d in result.claims],
    )


if __name__ == "__main__":
    import tempfile

    from albo.datasets import sample

    with tempfile.TemporaryDirectory() as tmp:
        numbers = run_tiny(sample("wolf"), Path(tmp))
    RECORDED.write_text(json.dumps(numbers, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    print(f"wrote {RECORDED}")
