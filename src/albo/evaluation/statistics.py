"""Paired statistics that decide a claim of the paper over several shape pairs.

A claim compares a *treatment* (e.g. an anisotropic operator) with a *control* (the
Laplace–Beltrami operator, LB) on the same pairs, one number per pair and method (e.g.
repeatability at overlap 0.5, in %). The evidence is

- the per-pair paired differences d_i = treatment_i − control_i;
- their mean with a 95 % percentile-bootstrap confidence interval over pairs (pairs are
  resampled with replacement, :data:`N_RESAMPLES` times, fixed seed, all resamples drawn
  in one array);
- a two-sided paired test of "no difference": ``scipy.stats.wilcoxon`` (signed ranks) from
  :data:`SIGN_TEST_BELOW` pairs on, an exact sign test (``scipy.stats.binomtest`` on the
  non-zero differences) below that.

The verdict against the paper's margin m ≥ 0 (in the units of d) is one of four words
(:data:`VERDICTS`, defined once here and stated in every report):

``"superiority"`` claims ("the treatment beats the control by at least m"):
    **reproduced** when the whole interval lies above +m *and* the test rejects "no
    difference" at level :data:`TEST_LEVEL`; **contradicted** when the whole interval lies
    below −m (the control beats the treatment by the margin: better the other way) and the
    test rejects; **smaller than claimed** (the claim as stated is not reproduced) when
    the whole interval lies below +m otherwise: the data exclude an effect as large as m,
    and the interval's upper end bounds the effect; **inconclusive** when the interval
    contains +m (or touches it).
``"equivalence"`` claims ("the treatment differs from the control by at most m"):
    **reproduced** when the whole interval lies inside (−m, +m); **contradicted** when it
    lies entirely outside (above +m or below −m); **inconclusive** otherwise.
``"at-most"`` claims ("the treatment's advantage is at most m", a worse treatment
    agreeing with the claim): **reproduced** when the whole interval lies below +m;
    **contradicted** when it lies above +m and the test rejects; **inconclusive** otherwise.

With fewer than :data:`MIN_PAIRS` pairs every verdict is inconclusive: below six pairs no
two-sided sign test can reach p < 0.05 and a bootstrap over so few values is far too
narrow. The rule is fixed before looking at data and does not depend on which way a result
goes.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "CONFIDENCE",
    "CONTRADICTED",
    "INCONCLUSIVE",
    "KINDS",
    "MIN_PAIRS",
    "N_RESAMPLES",
    "REPRODUCED",
    "SEED",
    "SMALLER",
    "SIGN_TEST_BELOW",
    "TEST_LEVEL",
    "VERDICTS",
    "Comparison",
    "PairedTest",
    "all_of",
    "bootstrap_mean_ci",
    "compare",
    "decide",
    "paired_differences",
    "paired_test",
]

Kind = Literal["superiority", "equivalence", "at-most"]
KINDS: tuple[str, ...] = ("superiority", "equivalence", "at-most")
REPRODUCED = "reproduced"
SMALLER = "smaller than claimed"
CONTRADICTED = "contradicted"
INCONCLUSIVE = "inconclusive"
VERDICTS: tuple[str, ...] = (REPRODUCED, SMALLER, CONTRADICTED, INCONCLUSIVE)
"""The four verdicts (see the module notes); :data:`SMALLER` exists for superiority only."""
CONFIDENCE = 0.95
"""Coverage of the bootstrap confidence interval."""
N_RESAMPLES = 10_000
"""Bootstrap resamples of the pairs."""
SEED = 0
"""Seed of the bootstrap resampling (results are reproducible)."""
SIGN_TEST_BELOW = 10
"""Below this many pairs the paired test is the exact sign test, else Wilcoxon's."""
TEST_LEVEL = 0.05
"""Level at which the paired test must reject "no difference" where the rule needs it."""
MIN_PAIRS = 6
"""Fewest pairs for a verdict other than inconclusive (the two-sided sign test's minimum)."""


def paired_differences(treatment: np.ndarray, control: np.ndarray) -> np.ndarray:
    """Per-pair differences treatment − control.

    Parameters
    ----------
    treatment, control : array_like, shape (n,)
        One value per pair and method, in the same pair order.

    Returns
    -------
    ndarray of float64, shape (n,)

    Raises
    ------
    ValueError
        When the shapes differ, there are no pairs, or a value is not finite.
    """
    treatment = np.asarray(treatment, dtype=np.float64)
    control = np.asarray(control, dtype=np.float64)
    if treatment.ndim != 1 or treatment.shape != control.shape:
        raise ValueError(
            f"treatment and control need one value per pair, in the same order; got shapes "
            f"{treatment.shape} and {control.shape}"
        )
    if treatment.size == 0:
        raise ValueError("no pairs to compare")
    if not (np.all(np.isfinite(treatment)) and np.all(np.isfinite(control))):
        raise ValueError("every per-pair value must be finite (a pair without a result?)")
    return treatment - control


def bootstrap_mean_ci(
    values: np.ndarray,
    *,
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = SEED,
) -> tuple[float, float]:
    """Percentile-bootstrap confidence interval of the mean.

    Parameters
    ----------
    values : array_like, shape (n,)
        One value per pair (finite).
    confidence : float, default 0.95
        Coverage in (0, 1).
    n_resamples : int, default 10000
        Resamples of the n values with replacement, drawn as one (n_resamples, n) array.
    seed : int, default 0
        Seed of ``numpy.random.default_rng``.

    Returns
    -------
    (low, high) : tuple of float
        The (1 − confidence)/2 and (1 + confidence)/2 quantiles of the resampled means.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
        raise ValueError("bootstrap_mean_ci needs a non-empty 1-D array of finite values")
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples must be positive, got {n_resamples}")
    rng = np.random.default_rng(seed)
    means = values[rng.integers(0, values.size, size=(n_resamples, values.size))].mean(axis=1)
    tail = (1 - confidence) / 2
    low, high = np.quantile(means, [tail, 1 - tail])
    return float(low), float(high)


@dataclass(frozen=True)
class PairedTest:
    """Result of a two-sided paired test of "no difference".

    Attributes
    ----------
    name : {"wilcoxon", "sign"}
        Wilcoxon signed-rank test or exact sign test.
    statistic : float
        Wilcoxon's smaller signed-rank sum, or the number of positive differences.
    p_value : float
        Two-sided; 1 when every difference is 0.
    n_nonzero : int
        Differences that are not exactly 0 (the sign test and Wilcoxon drop zeros).
    """

    name: str
    statistic: float
    p_value: float
    n_nonzero: int


def paired_test(differences: np.ndarray, *, sign_test_below: int = SIGN_TEST_BELOW) -> PairedTest:
    """Two-sided paired test that the differences are centred on 0.

    Parameters
    ----------
    differences : array_like, shape (n,)
        Per-pair differences (see :func:`paired_differences`).
    sign_test_below : int, default 10
        Use the exact sign test when n is smaller, ``scipy.stats.wilcoxon`` otherwise.

    Returns
    -------
    PairedTest
    """
    from scipy import stats

    differences = np.asarray(differences, dtype=np.float64)
    nonzero = differences[differences != 0]
    name = "sign" if differences.size < sign_test_below else "wilcoxon"
    if nonzero.size == 0:
        return PairedTest(name, 0.0, 1.0, 0)
    if name == "sign":
        positive = int(np.count_nonzero(nonzero > 0))
        result = stats.binomtest(positive, nonzero.size, 0.5, alternative="two-sided")
        return PairedTest(name, float(positive), float(result.pvalue), int(nonzero.size))
    result = stats.wilcoxon(nonzero, alternative="two-sided")
    return PairedTest(name, float(result.statistic), float(result.pvalue), int(nonzero.size))


def decide(
    interval: tuple[float, float],
    margin: float,
    *,
    kind: Kind = "superiority",
    p_value: float,
    n_pairs: int,
) -> str:
    """The verdict of the module's rule.

    Parameters
    ----------
    interval : (low, high)
        Confidence interval of the mean difference treatment − control.
    margin : float
        The paper's margin m ≥ 0, in the units of the differences.
    kind : {"superiority", "equivalence", "at-most"}
        Whether the claim is "better by at least m", "within m" or "better by at most m".
    p_value : float
        Two-sided p-value of the paired test (below :data:`TEST_LEVEL` for the verdicts
        that need it, see the module notes).
    n_pairs : int
        Number of pairs (fewer than :data:`MIN_PAIRS` give "inconclusive").

    Returns
    -------
    {"reproduced", "smaller than claimed", "contradicted", "inconclusive"}
    """
    if kind not in KINDS:
        raise ValueError(f"unknown claim kind {kind!r}; choose one of {KINDS}")
    if margin < 0 or not np.isfinite(margin):
        raise ValueError(f"the margin must be a finite number ≥ 0, got {margin}")
    low, high = interval
    rejects = p_value < TEST_LEVEL
    if n_pairs < MIN_PAIRS:
        return INCONCLUSIVE
    if kind == "equivalence":
        if -margin < low and high < margin:
            return REPRODUCED
        if low > margin or high < -margin:
            return CONTRADICTED
        return INCONCLUSIVE
    if kind == "at-most":
        if high < margin:
            return REPRODUCED
        if low > margin and rejects:
            return CONTRADICTED
        return INCONCLUSIVE
    if low > margin and rejects:
        return REPRODUCED
    if high < -margin and rejects:
        return CONTRADICTED
    if high < margin:
        return SMALLER
    return INCONCLUSIVE


@dataclass(frozen=True)
class Comparison:
    """The evidence for one claim over several pairs, and its verdict.

    Attributes
    ----------
    differences : ndarray of float64, shape (n,)
        Per-pair treatment − control.
    mean : float
        Mean difference.
    interval : (float, float)
        Bootstrap confidence interval of the mean (:data:`CONFIDENCE`).
    test : PairedTest
    margin : float
        The paper's margin the verdict is decided against.
    kind : {"superiority", "equivalence", "at-most"}
    verdict : {"reproduced", "smaller than claimed", "contradicted", "inconclusive"}
    """

    differences: np.ndarray
    mean: float
    interval: tuple[float, float]
    test: PairedTest
    margin: float
    kind: str
    verdict: str

    @property
    def n_pairs(self) -> int:
        """Number of pairs."""
        return int(self.differences.size)

    @property
    def margin_excluded(self) -> bool:
        """Superiority: the interval lies below +m (no effect as large as the paper's).

        Equivalence: the interval lies inside (−m, m); at-most: it lies below +m (the
        same as "reproduced" there, without the few-pairs rule).
        """
        low, high = self.interval
        if self.kind == "equivalence":
            return -self.margin < low and high < self.margin
        return high < self.margin

    def summary(self, unit: str = "", digits: int = 1) -> str:
        """One line: mean, interval, test and verdict, e.g. for a report."""
        low, high = self.interval
        return (
            f"mean Δ {self.mean:+.{digits}f}{unit} [{low:+.{digits}f}, {high:+.{digits}f}] "
            f"over {self.n_pairs} pairs, {self.test.name} p = {self.test.p_value:.3g}: "
            f"{self.verdict}"
        )


def compare(
    treatment: np.ndarray,
    control: np.ndarray,
    margin: float,
    *,
    kind: Kind = "superiority",
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = SEED,
) -> Comparison:
    """Paired differences, bootstrap interval, paired test and verdict for one claim.

    Parameters
    ----------
    treatment, control : array_like, shape (n,)
        One value per pair (same order), e.g. repeatability at overlap 0.5 in %.
    margin : float
        The paper's margin m ≥ 0 in the same units.
    kind : {"superiority", "equivalence", "at-most"}
        See the module notes.
    confidence, n_resamples, seed
        Of :func:`bootstrap_mean_ci`.

    Returns
    -------
    Comparison
    """
    differences = paired_differences(treatment, control)
    interval = bootstrap_mean_ci(
        differences, confidence=confidence, n_resamples=n_resamples, seed=seed
    )
    test = paired_test(differences)
    verdict = decide(interval, margin, kind=kind, p_value=test.p_value, n_pairs=differences.size)
    return Comparison(
        differences=differences,
        mean=float(differences.mean()),
        interval=interval,
        test=test,
        margin=float(margin),
        kind=kind,
        verdict=verdict,
    )


def all_of(verdicts: Iterable[str]) -> str:
    """Verdict of a claim that needs several comparisons to hold at once.

    "Both anisotropic operators beat LB by m" is reproduced when every comparison is,
    contradicted when any one is, smaller than claimed when any one is (and none is
    contradicted), and inconclusive otherwise.

    Parameters
    ----------
    verdicts : iterable of str
        Verdicts of the parts (at least one).

    Returns
    -------
    {"reproduced", "smaller than claimed", "contradicted", "inconclusive"}
    """
    verdicts = list(verdicts)
    unknown = set(verdicts) - set(VERDICTS)
    if not verdicts or unknown:
        raise ValueError(f"all_of needs verdicts among {VERDICTS}, got {verdicts}")
    for decisive in (CONTRADICTED, SMALLER):
        if decisive in verdicts:
            return decisive
    if all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return INCONCLUSIVE
