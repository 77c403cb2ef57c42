"""The paper's claims decided over pairs (albo_paper.claims)."""

from __future__ import annotations

import numpy as np

from albo_paper.claims import (
    FIG1_CLAIM,
    FIG4_CLAIM,
    MINOR_CLAIM,
    REPEATABILITY_CLAIM,
    PairScores,
    hit_ratio_decisions,
    pose_decisions,
    repeatability_decisions,
)

RNG = np.random.default_rng(0)


def _pairs(row, kind, n, gain_alb, gain_kim, synthetic=False, spread=1.0):
    lb = RNG.uniform(40, 70, n)
    return [
        PairScores(
            f"{kind}{i}",
            row,
            kind,
            synthetic,
            {
                "LB": lb[i],
                "ALB α=10": lb[i] + gain_alb + RNG.normal(0, spread),
                "Kim α=10": lb[i] + gain_kim + RNG.normal(0, spread),
            },
        )
        for i in range(n)
    ]


def _by_scope(decisions, claim):
    return {d.scope: d for d in decisions if d.claim == claim}


def test_repeatability_is_decided_per_row_and_on_non_isometric_pairs():
    holes = _pairs("holes (SHREC'16)", "holes", 8, 15.0, 14.0)
    poses = _pairs("pose (TOSCA)", "pose", 6, 0.0, 0.0, spread=0.0)
    synthetic = _pairs("noise (synthetic, from wolf0)", "noise", 7, -15.0, 2.0, synthetic=True)
    decisions = repeatability_decisions(holes + poses + synthetic)
    main = _by_scope(decisions, REPEATABILITY_CLAIM)
    assert main["holes (SHREC'16)"].verdict == "reproduced"
    assert main["real shapes, non-isometric deformations"].verdict == "reproduced"
    assert main["real shapes, non-isometric deformations"].n_pairs == 8
    # identical on six pairs: the interval [0, 0] excludes the margin
    assert main["pose (TOSCA)"].verdict == "smaller than claimed"
    assert main["real shapes, all pairs"].n_pairs == 14
    # ALB much worse than LB on the synthetic pairs: the claim needs both, one contradicts
    assert main["SYNTHETIC deformations, all pairs"].verdict == "contradicted"
    assert set(main["real shapes, all pairs"].comparisons) == {"ALB α=10 − LB", "Kim α=10 − LB"}
    minor = _by_scope(decisions, MINOR_CLAIM)
    assert set(minor) == {
        "real shapes, all pairs",
        "real shapes, non-isometric deformations",
        "SYNTHETIC deformations, all pairs",
    }
    assert minor["real shapes, non-isometric deformations"].verdict == "reproduced"
    assert minor["SYNTHETIC deformations, all pairs"].verdict == "contradicted"  # 17 apart


def test_hit_ratio_claim_checks_every_alpha():
    def scores(gains):
        iso = RNG.uniform(50, 80)
        return {"isotropic HKS": iso} | {
            f"anisotropic HKS α={a}": iso + g + RNG.normal(0, 0.5) for a, g in gains.items()
        }

    small = [
        PairScores(f"p{i}", "cuts (SHREC'16)", "cuts", False, scores({1: 1, 20: -10}))
        for i in range(8)
    ]
    decisions = hit_ratio_decisions(small)
    assert [d.scope for d in decisions] == ["cuts (SHREC'16)"]
    assert decisions[0].verdict == "reproduced"  # a worse α=20 agrees with "only minimal"
    large = [
        PairScores(f"q{i}", "holes (SHREC'16)", "holes", False, scores({1: 1, 20: 12}))
        for i in range(8)
    ]
    decisions = {d.scope: d for d in hit_ratio_decisions(small + large)}
    assert decisions["holes (SHREC'16)"].verdict == "contradicted"
    assert decisions["all pairs"].n_pairs == 16


def _pose_scores(lb: float, alb: float) -> list[PairScores]:
    """Six pose pairs whose scores rise together, ALB's a fixed step from LB's."""
    return [
        PairScores(
            f"p{i}",
            "pose (TOSCA)",
            "pose",
            False,
            {"LB": lb + 0.01 * i, "ALB α=10": alb + 0.01 * i},
        )
        for i in range(6)
    ]


def test_pose_claims_have_the_papers_directions():
    agreement = _pose_scores(0.80, 0.90)
    correlation = _pose_scores(0.90, 0.95)
    fig1, fig4 = pose_decisions(agreement, correlation)
    assert (fig1.claim, fig1.verdict) == (FIG1_CLAIM, "reproduced")  # ALB agrees more
    assert (fig4.claim, fig4.verdict) == (FIG4_CLAIM, "contradicted")  # ALB correlates more
    assert list(fig4.comparisons) == ["LB − ALB α=10"]
    assert pose_decisions([], []) == []
