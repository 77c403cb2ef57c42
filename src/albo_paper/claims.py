"""The paper's claims decided over pairs of shapes with :mod:`albo.evaluation.statistics`.

Each claim compares methods on the same pairs, one score per pair and method, and is
decided by the rule of :mod:`albo.evaluation.statistics` (a 95 % bootstrap
interval of the mean paired difference against the paper's margin, plus a paired test):

- §3.1, Fig. 7 middle/right: ALB α=10 and Kim α=10 each beat LB by at least
  :data:`REPEATABILITY_MARGIN` points of repeatability at overlap 0.5 (superiority; the claim
  needs both), and differ from each other by less than :data:`MINOR_MARGIN` points
  (equivalence: "only a minor difference in performance between them");
- §3.2, Fig. 7 left: no anisotropic HKS beats isotropic HKS by more than
  :data:`HIT_RATIO_MARGIN` points of hit ratio, averaged over 0.25 %, 0.5 % and 1 % of the
  points ("at-most": "the advantage ... is only minimal"; every α is checked);
- Fig. 1: ALB's consensus segments agree across two poses on a larger area share than
  LB's (superiority, margin 0);
- Fig. 4: LB's φ₁₀ correlates better across two poses than ALB's (superiority, margin 0).

The margins are albo's reading of "a large margin" and "only minimal" (the paper gives no
numbers); they were fixed before the real non-isometric data were run.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from albo.evaluation.statistics import Comparison, all_of, compare

__all__ = [
    "FIG1_CLAIM",
    "FIG4_CLAIM",
    "HIT_RATIO_CLAIM",
    "HIT_RATIO_MARGIN",
    "ISOMETRIC_KINDS",
    "MINOR_CLAIM",
    "MINOR_MARGIN",
    "REPEATABILITY_CLAIM",
    "REPEATABILITY_MARGIN",
    "ClaimDecision",
    "PairScores",
    "decide_claim",
    "hit_ratio_decisions",
    "pose_decisions",
    "repeatability_decisions",
]

REPEATABILITY_CLAIM = (
    "Both anisotropic operators (here computed with α = 10) outperform the standard "
    "Laplacian by a large margin (§3.1, Fig. 7 middle/right)"
)
MINOR_CLAIM = (
    "There is only a minor difference in performance between them [ALB and Kim et al.] "
    "(§3.1, Fig. 7 right)"
)
HIT_RATIO_CLAIM = (
    "The advantage brought by the direct adoption of anisotropic diffusion for shape "
    "matching is only minimal (§3.2, Fig. 7 left)"
)
FIG1_CLAIM = (
    "The outcome of the anisotropic case is more stable (two different poses produce the "
    "same regions) (§3.1, Fig. 1)"
)
FIG4_CLAIM = (
    "While the LB operator is invariant under near-isometries, this property is lost for "
    "the ALB operator: the eigenfunction is preserved more accurately in the first case "
    "(§2.2, Fig. 4)"
)
REPEATABILITY_MARGIN = 10.0
"""Points of repeatability (at overlap 0.5) by which each anisotropic operator must beat LB."""
MINOR_MARGIN = 5.0
"""Points of repeatability within which ALB and Kim must stay of each other."""
HIT_RATIO_MARGIN = 5.0
"""Points of hit ratio that no anisotropic HKS may gain over isotropic HKS."""
ISOMETRIC_KINDS = frozenset({"isometry", "pose"})
"""Deformation types that are (near-)isometries; the rest are "non-isometric"."""


@dataclass(frozen=True)
class PairScores:
    """One pair's score under each method (e.g. repeatability at overlap 0.5, in %).

    Attributes
    ----------
    name : str
        The deformed shape, e.g. ``"cuts_horse_shape_4"``.
    row : str
        Table row (deformation type and source), e.g. ``"cuts (SHREC'16)"``.
    kind : str
        Deformation type.
    synthetic : bool
    scores : mapping of str to float
        Method label → score.
    """

    name: str
    row: str
    kind: str
    synthetic: bool
    scores: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ClaimDecision:
    """One claim decided on one set of pairs.

    Attributes
    ----------
    claim : str
        The paper's statement.
    scope : str
        Which pairs, e.g. ``"real shapes, non-isometric"``.
    rule : str
        The decision rule in words.
    comparisons : dict of str to Comparison
        ``"<treatment> − <control>"`` → the comparison; the claim needs all of them.
    control : str
        The method every treatment is compared with.
    control_mean, control_median : float
        Its mean and median score over the pairs (a ceiling or floor can decide a claim).
    percent : bool
        The scores are percentages (repeatability, hit ratio).
    aggregate : bool
        Decided over a group of rows (False: the pairs of one table row).
    """

    claim: str
    scope: str
    rule: str
    comparisons: dict[str, Comparison]
    control: str = ""
    control_mean: float = float("nan")
    control_median: float = float("nan")
    percent: bool = True
    aggregate: bool = True

    @property
    def verdict(self) -> str:
        """One of :data:`albo.evaluation.statistics.VERDICTS` (see :func:`all_of`)."""
        return all_of(c.verdict for c in self.comparisons.values())

    @property
    def n_pairs(self) -> int:
        """Number of pairs the claim was decided on."""
        return next(iter(self.comparisons.values())).n_pairs


def decide_claim(
    claim: str,
    scope: str,
    pairs: Sequence[PairScores],
    control: str,
    treatments: Sequence[str],
    margin: float,
    *,
    kind: str = "superiority",
    percent: bool = True,
    aggregate: bool = True,
) -> ClaimDecision | None:
    """Compare every treatment with the control over ``pairs``.

    Parameters
    ----------
    claim, scope : str
    pairs : sequence of PairScores
        Each must score the control and every treatment.
    control : str
    treatments : sequence of str
    margin : float
        The paper's margin (≥ 0) in the scores' units.
    kind : {"superiority", "equivalence", "at-most"}
    percent : bool
        The scores are percentages (the margin is then in points).
    aggregate : bool
        Whether the scope groups several table rows.

    Returns
    -------
    ClaimDecision or None
        None when there are no pairs or no treatments.
    """
    if not pairs or not treatments:
        return None
    rules = {
        "superiority": "beats {c} by more than {m}",
        "equivalence": "stays within ±{m} of {c}",
        "at-most": "gains at most {m} over {c}",
    }
    comparisons = {}
    for treatment in treatments:
        scores = np.array([[p.scores[treatment], p.scores[control]] for p in pairs])
        comparisons[f"{treatment} − {control}"] = compare(
            scores[:, 0], scores[:, 1], margin, kind=kind
        )
    unit = " points" if percent else ""
    rule = f"each of {', '.join(treatments)} {rules[kind].format(c=control, m=f'{margin:g}{unit}')}"
    control_scores = np.array([p.scores[control] for p in pairs], dtype=np.float64)
    return ClaimDecision(
        claim,
        scope,
        rule,
        comparisons,
        control,
        float(control_scores.mean()),
        float(np.median(control_scores)),
        percent,
        aggregate,
    )


Scope = tuple[str, Callable[[PairScores], bool], bool]


def _scopes(pairs: Sequence[PairScores], per_row: bool) -> list[Scope]:
    """Scopes as (name, membership test, aggregate?).

    All real pairs, real non-isometric, synthetic (aggregates), then the real pairs of
    each row when ``per_row``.
    """
    scopes: list[Scope] = [
        ("real shapes, all pairs", lambda p: not p.synthetic, True),
        (
            "real shapes, non-isometric deformations",
            lambda p: not p.synthetic and p.kind not in ISOMETRIC_KINDS,
            True,
        ),
        ("SYNTHETIC deformations, all pairs", lambda p: p.synthetic, True),
    ]
    if per_row:
        for row in dict.fromkeys(p.row for p in pairs if not p.synthetic):
            scopes.append((row, lambda p, row=row: p.row == row, False))
    return scopes


def repeatability_decisions(
    pairs: Sequence[PairScores], control: str = "LB", *, per_row: bool = True
) -> list[ClaimDecision]:
    """The §3.1 claims: every anisotropic operator beats LB; ALB and Kim are close.

    Parameters
    ----------
    pairs : sequence of PairScores
        Repeatability at overlap 0.5 in %, scored for LB and the anisotropic operators
        (every other label is a treatment).
    control : str
        Label of the LB operator.
    per_row : bool
        Also decide the first claim on the real pairs of each table row.

    Returns
    -------
    list of ClaimDecision
        Empty scopes are left out.
    """
    decisions = []
    for scope, member, aggregate in _scopes(pairs, per_row):
        chosen = [p for p in pairs if member(p)]
        if not chosen:
            continue
        treatments = [label for label in chosen[0].scores if label != control]
        decisions.append(
            decide_claim(
                REPEATABILITY_CLAIM,
                scope,
                chosen,
                control,
                treatments,
                REPEATABILITY_MARGIN,
                aggregate=aggregate,
            )
        )
        if len(treatments) == 2 and aggregate:
            decisions.append(
                decide_claim(
                    MINOR_CLAIM,
                    scope,
                    chosen,
                    treatments[1],
                    treatments[:1],
                    MINOR_MARGIN,
                    kind="equivalence",
                )
            )
    return [d for d in decisions if d is not None]


def hit_ratio_decisions(
    pairs: Sequence[PairScores], control: str = "isotropic HKS"
) -> list[ClaimDecision]:
    """The §3.2 claim over all pairs and over the pairs of each row.

    Parameters
    ----------
    pairs : sequence of PairScores
        Mean hit ratio in % (over 0.25 %, 0.5 %, 1 %) per descriptor label.
    control : str
        Label of the isotropic HKS.

    Returns
    -------
    list of ClaimDecision
    """
    rows = list(dict.fromkeys(p.row for p in pairs))
    scopes = [("all pairs", list(pairs), True)] if len(rows) > 1 else []
    scopes += [(row, [p for p in pairs if p.row == row], len(rows) == 1) for row in rows]
    decisions = []
    for scope, chosen, aggregate in scopes:
        treatments = [label for label in chosen[0].scores if label != control]
        decisions.append(
            decide_claim(
                HIT_RATIO_CLAIM,
                scope,
                chosen,
                control,
                treatments,
                HIT_RATIO_MARGIN,
                kind="at-most",
                aggregate=aggregate,
            )
        )
    return [d for d in decisions if d is not None]


def pose_decisions(
    agreement: Sequence[PairScores],
    correlation: Sequence[PairScores],
    *,
    lb: str = "LB",
    alb: str = "ALB α=10",
) -> list[ClaimDecision]:
    """The claims of Fig. 1 (ALB's segments agree more) and Fig. 4 (LB's φ₁₀ correlates more).

    Parameters
    ----------
    agreement : sequence of PairScores
        Fig. 1: area share of the second pose in the same segment as its correspondent.
    correlation : sequence of PairScores
        Fig. 4: |correlation| of φ₁₀ across the poses.
    lb, alb : str
        Labels of the two operators.

    Returns
    -------
    list of ClaimDecision
    """
    decisions = [
        decide_claim(FIG1_CLAIM, _pose_scope(agreement), agreement, lb, [alb], 0.0, percent=False),
        decide_claim(
            FIG4_CLAIM, _pose_scope(correlation), correlation, alb, [lb], 0.0, percent=False
        ),
    ]
    return [d for d in decisions if d is not None]


def _pose_scope(pairs: Sequence[PairScores]) -> str:
    rows = ", ".join(dict.fromkeys(p.row for p in pairs))
    return f"near-isometric real pairs ({rows})"
