"""The claims section of report.md: rule, verdicts, intervals, per-row tables, notes."""

from __future__ import annotations

import numpy as np

from albo_paper import report
from albo_paper.claims import (
    PairScores,
    hit_ratio_decisions,
    pose_decisions,
    repeatability_decisions,
)


def _pairs(row, kind, n, lb, gain, seed=0):
    rng = np.random.default_rng(seed)
    return [
        PairScores(
            f"{kind}{i}",
            row,
            kind,
            False,
            {
                "LB": lb + rng.normal(0, 1),
                "ALB α=10": lb + gain + rng.normal(0, 1),
                "Kim α=10": lb + gain + rng.normal(0, 1),
            },
        )
        for i in range(n)
    ]


def test_report_gives_the_rule_verdicts_and_intervals(tmp_path):
    cuts = _pairs("cuts (SHREC'16)", "cuts", 12, 60.0, 15.0)
    poses = _pairs("pose (TOSCA)", "pose", 3, 98.0, 0.0, seed=1)
    hits = [
        PairScores(p.name, p.row, p.kind, False, {"isotropic HKS": 3.0, "anisotropic HKS α=5": 2.0})
        for p in cuts
    ]
    agreement = [
        PairScores(f"p{i}", "pose (TOSCA)", "pose", False, {"LB": 0.9, "ALB α=10": 0.8})
        for i in range(7)
    ]
    claims = (
        repeatability_decisions(cuts + poses)
        + hit_ratio_decisions(hits)
        + pose_decisions(agreement, agreement)
    )
    text = report.write_report(
        tmp_path / "report.md", "t", {}, claims=claims, hit_pairs=hits
    ).read_text()
    assert "percentile-bootstrap interval over pairs (10000 resamples, seed 0)" in text
    assert "fewer than 6 pairs every verdict is inconclusive" in text
    assert "- **REPRODUCED** (real shapes, non-isometric deformations; 12 pairs)" in text
    assert "- **INCONCLUSIVE** (real shapes, all pairs; 15 pairs)" in text
    assert "LB averages" in text and "wilcoxon p = " in text
    # per-row decisions are a table; the three TOSCA pairs are too few for any verdict
    assert "| pairs of | pairs | LB mean | ALB α=10 − LB | Kim α=10 − LB | verdict |" in text
    assert "| pose (TOSCA) | 3 | " in text and text.count("| inconclusive |") >= 1
    # hit ratio: the isotropic HKS is near the floor, and the report says what that means
    assert "- **REPRODUCED** (cuts (SHREC'16); 12 pairs)" in text
    assert "near the floor" in text
    assert "| cuts (SHREC'16) | 12 | 3.0 | 2.0 |" in text
    # Fig. 1: ALB agrees less than LB on all seven pairs: contradicted
    assert "- **CONTRADICTED** (near-isometric real pairs (pose (TOSCA)); 7 pairs)" in text


def test_report_names_a_ceiling_and_an_excluded_margin(tmp_path):
    isometries = _pairs("isometry (SHREC'10)", "isometry", 8, 99.0, 0.5)
    decisions = repeatability_decisions(isometries, per_row=False)
    decisions = [d for d in decisions if d.claim == decisions[0].claim]
    text = report.write_report(tmp_path / "r.md", "t", {}, claims=decisions).read_text()
    assert "LB is within 10 points of 100 %: no method can beat it by the margin" in text
    # the intervals lie below the margin: rejected as stated, with the bound
    bound = max(d.comparisons[n].interval[1] for d in decisions for n in d.comparisons)
    assert "- **NOT REPRODUCED: SMALLER THAN CLAIMED** (real shapes, all pairs; 8 pairs; " in text
    assert f"≤ {bound:+.1f} points, the claim needs more than +10). Paper:" in text
    assert "**not reproduced: smaller than claimed** when it lies below +m" in text
