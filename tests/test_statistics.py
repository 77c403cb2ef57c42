"""Paired statistics and the three-way verdict (albo.evaluation.statistics)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from albo.evaluation.statistics import (
    MIN_PAIRS,
    all_of,
    bootstrap_mean_ci,
    compare,
    decide,
    paired_differences,
    paired_test,
)

MARGIN = 10.0  # percentage points, the repeatability margin of the report
OVERLAPS = np.linspace(0, 1, 21)


def _lb_curves(n_pairs: int, seed: int = 1) -> np.ndarray:
    """Decreasing repeatability curves (%) over the overlap levels, one per pair."""
    rng = np.random.default_rng(seed)
    start = rng.uniform(70, 85, n_pairs)[:, None]
    return start * (1 - OVERLAPS[None, :] ** rng.uniform(1.5, 3, n_pairs)[:, None])


def _at_half(curves: np.ndarray) -> np.ndarray:
    return np.array([np.interp(0.5, OVERLAPS, curve) for curve in curves])


def test_known_answers_reproduced_smaller_contradicted():
    """Anisotropic curves built above LB by more than the margin give "reproduced",
    identical curves "smaller than claimed" (the interval [0, 0] excludes the margin), the
    reversed margin "contradicted"."""
    lb = _lb_curves(12)
    gap = MARGIN + np.random.default_rng(2).uniform(0.5, 3.0, 12)[:, None]  # > margin
    above = compare(_at_half(lb + gap), _at_half(lb), MARGIN)
    assert above.verdict == "reproduced"
    assert above.interval[0] > MARGIN and above.test.name == "wilcoxon"
    assert above.test.p_value < 0.01

    same = compare(_at_half(lb), _at_half(lb), MARGIN)
    assert same.verdict == "smaller than claimed"
    assert same.interval == (0.0, 0.0) and same.test.p_value == 1.0
    assert same.margin_excluded  # no effect as large as the paper's

    reversed_ = compare(_at_half(lb), _at_half(lb + gap), MARGIN)
    assert reversed_.verdict == "contradicted"
    assert reversed_.interval[1] < -MARGIN


def test_exactly_the_margin_or_a_noisy_gain_does_not_clear_it():
    lb = _at_half(_lb_curves(12))
    assert compare(lb + MARGIN, lb, MARGIN).verdict == "inconclusive"  # must clear, not touch
    noise = np.random.default_rng(3).normal(0, 15, 12)
    noisy = compare(lb + MARGIN + 2 + noise, lb, MARGIN)
    low, high = noisy.interval
    assert low < MARGIN < high and noisy.verdict == "inconclusive"


@pytest.mark.parametrize(
    ("interval", "p_value", "verdict"),
    [
        # the issue's real-data row: ALB − LB on 75 SHREC'16 partial pairs, margin 10
        ((-1.4, 1.2), 0.8, "smaller than claimed"),
        ((2.0, 9.9), 1e-4, "smaller than claimed"),  # a real gain, smaller than claimed
        ((-9.0, -0.5), 0.01, "smaller than claimed"),  # worse, but not by the margin
        ((-15.0, -11.0), 0.2, "smaller than claimed"),  # below −m without a rejecting test
        ((-15.0, -11.0), 0.01, "contradicted"),  # better the other way
        ((-1.4, 10.0), 0.8, "inconclusive"),  # touches +m
        ((5.0, 12.0), 0.01, "inconclusive"),  # contains +m
        ((10.0, 12.0), 0.01, "inconclusive"),  # touches +m from above: must clear it
        ((10.5, 12.0), 0.2, "inconclusive"),  # above +m, the test does not reject
        ((10.5, 12.0), 0.01, "reproduced"),
    ],
)
def test_superiority_verdict_of_a_constructed_interval(interval, p_value, verdict):
    assert decide(interval, MARGIN, p_value=p_value, n_pairs=75) == verdict
    # with too few pairs no interval decides anything
    assert decide(interval, MARGIN, p_value=p_value, n_pairs=MIN_PAIRS - 1) == "inconclusive"


def test_at_most_is_contradicted_only_with_a_rejecting_test():
    above = (6.0, 8.0)  # the advantage exceeds m = 5 over the whole interval
    assert decide(above, 5.0, kind="at-most", p_value=0.01, n_pairs=75) == "contradicted"
    assert decide(above, 5.0, kind="at-most", p_value=0.2, n_pairs=75) == "inconclusive"


def test_equivalence_needs_the_interval_strictly_inside_the_margins():
    for touching in ((-5.0, 4.0), (-4.0, 5.0)):
        assert decide(touching, 5.0, kind="equivalence", p_value=0.5, n_pairs=75) == (
            "inconclusive"
        )
    assert decide((-4.9, 4.9), 5.0, kind="equivalence", p_value=0.5, n_pairs=75) == "reproduced"


def test_smaller_than_claimed_is_for_superiority_only():
    interval = (-1.4, 1.2)  # below +m: agrees with "at most m", inside ±m for equivalence
    assert decide(interval, MARGIN, kind="at-most", p_value=0.8, n_pairs=75) == "reproduced"
    assert decide(interval, MARGIN, kind="equivalence", p_value=0.8, n_pairs=75) == "reproduced"
    assert decide((-12.0, -11.0), MARGIN, kind="equivalence", p_value=0.8, n_pairs=75) == (
        "contradicted"
    )


def test_few_pairs_are_inconclusive_however_large_the_gain():
    lb = _at_half(_lb_curves(MIN_PAIRS))
    few = compare(lb[:-1] + 40, lb[:-1], MARGIN)
    assert few.test.name == "sign" and few.verdict == "inconclusive"
    assert few.test.p_value == pytest.approx(2 * 0.5**5)  # cannot reach 0.05
    enough = compare(lb + 40, lb, MARGIN)
    assert enough.test.p_value == pytest.approx(2 * 0.5**6) and enough.verdict == "reproduced"


def test_equivalence_claims():
    """Hit ratio: "the advantage is only minimal" holds when the interval is inside ±m."""
    rng = np.random.default_rng(4)
    control = rng.uniform(30, 60, 15)
    close = compare(control + rng.normal(0.5, 1.0, 15), control, 5.0, kind="equivalence")
    assert close.verdict == "reproduced" and close.margin_excluded
    far = compare(control + rng.normal(9.0, 1.0, 15), control, 5.0, kind="equivalence")
    assert far.verdict == "contradicted"
    spread = compare(control + rng.normal(3.0, 8.0, 15), control, 5.0, kind="equivalence")
    assert spread.verdict == "inconclusive"


def test_at_most_claims():
    """ "The advantage is only minimal": a clearly worse treatment agrees with it."""
    rng = np.random.default_rng(8)
    control = rng.uniform(30, 60, 12)
    worse = compare(control - 20 + rng.normal(0, 1, 12), control, 5.0, kind="at-most")
    assert worse.verdict == "reproduced"
    much_better = compare(control + 12 + rng.normal(0, 1, 12), control, 5.0, kind="at-most")
    assert much_better.verdict == "contradicted"
    around = compare(control + 5 + rng.normal(0, 3, 12), control, 5.0, kind="at-most")
    assert around.verdict == "inconclusive"
    few = compare(control[:5] - 20, control[:5], 5.0, kind="at-most")
    assert few.verdict == "inconclusive" and few.margin_excluded


def test_bootstrap_interval_agrees_with_scipy_and_is_seeded():
    values = np.random.default_rng(5).gamma(2.0, 3.0, 25)
    ours = bootstrap_mean_ci(values, seed=11)
    assert ours == bootstrap_mean_ci(values, seed=11)
    reference = stats.bootstrap(
        (values,), np.mean, method="percentile", n_resamples=10_000, random_state=12
    ).confidence_interval
    standard_error = values.std(ddof=1) / np.sqrt(values.size)
    assert ours[0] == pytest.approx(reference.low, abs=0.1 * standard_error)
    assert ours[1] == pytest.approx(reference.high, abs=0.1 * standard_error)


def test_bootstrap_interval_covers_the_true_mean_about_95_percent():
    rng = np.random.default_rng(6)
    hits = [
        low <= 1.0 <= high
        for low, high in (
            bootstrap_mean_ci(rng.normal(1.0, 2.0, 30), n_resamples=2000, seed=s)
            for s in range(300)
        )
    ]
    assert 0.89 <= np.mean(hits) <= 0.99


def test_paired_test_switches_from_sign_to_wilcoxon():
    small = np.array([3.0, 1.0, -0.5, 2.0, 4.0, 0.0, 2.5])
    result = paired_test(small)
    assert (result.name, result.statistic, result.n_nonzero) == ("sign", 5.0, 6)
    assert result.p_value == pytest.approx(stats.binomtest(5, 6).pvalue)
    large = np.random.default_rng(7).normal(1.0, 2.0, 14)
    result = paired_test(large)
    assert result.name == "wilcoxon"
    assert result.p_value == pytest.approx(stats.wilcoxon(large).pvalue)


def test_all_of():
    assert all_of(["reproduced", "reproduced"]) == "reproduced"
    assert all_of(["reproduced", "inconclusive"]) == "inconclusive"
    assert all_of(["inconclusive", "contradicted"]) == "contradicted"
    # "both beat LB by m" is rejected as stated when one of them is smaller than claimed
    assert all_of(["reproduced", "smaller than claimed"]) == "smaller than claimed"
    assert all_of(["inconclusive", "smaller than claimed"]) == "smaller than claimed"
    assert all_of(["smaller than claimed", "contradicted"]) == "contradicted"
    with pytest.raises(ValueError, match="all_of needs verdicts"):
        all_of(["maybe"])


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="one value per pair"):
        paired_differences([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="finite"):
        paired_differences([1.0, np.nan], [1.0, 2.0])
    with pytest.raises(ValueError, match="no pairs"):
        paired_differences([], [])
    with pytest.raises(ValueError, match="margin must be"):
        decide((0.0, 1.0), -1.0, p_value=0.01, n_pairs=10)
    with pytest.raises(ValueError, match="unknown claim kind"):
        decide((0.0, 1.0), 1.0, kind="better", p_value=0.01, n_pairs=10)


def test_the_switch_to_wilcoxon_is_at_sign_test_below_pairs():
    from albo.evaluation.statistics import SIGN_TEST_BELOW

    below = np.arange(1.0, SIGN_TEST_BELOW)  # SIGN_TEST_BELOW − 1 pairs
    assert paired_test(below).name == "sign"
    assert paired_test(np.append(below, 10.0)).name == "wilcoxon"
