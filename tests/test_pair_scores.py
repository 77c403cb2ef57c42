"""Per-pair scores of the experiments, the input of the paired statistics of the claims."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import albo
from albo.matching import farthest_point_sampling
from albo.pairs import ShapePair
from albo_paper import fig7, figures, spectra

K = 20


@pytest.fixture(scope="module")
def cache() -> spectra.SpectrumCache:
    return spectra.SpectrumCache(K)


def _shifted_detector(shifts: dict[str, int]):
    """Two fixed index blocks, shifted per mesh name (0 for names not listed)."""

    def detect(mesh, cache, spec):
        shift = shifts.get(mesh.name, 0)
        blocks = [np.arange(0, 400) + shift, np.arange(1000, 1600) + shift]
        return SimpleNamespace(regions=blocks, vertices=blocks)

    return detect


def test_repeatability_keeps_each_pairs_own_score(wolf, cache):
    same = albo.Mesh(wolf.vertices, wolf.faces, name="same")
    moved = albo.Mesh(wolf.vertices, wolf.faces, name="moved")
    identity = np.arange(wolf.n_vertices)
    pairs = [
        ShapePair(wolf, same, identity, "holes", 0, False, "SHREC'16"),
        ShapePair(wolf, moved, identity, "holes", 0, False, "SHREC'16"),
    ]
    seen = []
    result = fig7.fig7_repeatability(
        pairs,
        cache,
        specs=(spectra.LB,),
        detector=_shifted_detector({"moved": 300}),  # overlaps 100/700 and 300/900 < 0.5
        on_pair=seen.append,
    )
    assert seen == pairs
    scores = result.pairs
    assert [s.name for s in scores] == ["same", "moved"]
    assert [s.scores["LB"] for s in scores] == [100.0, 0.0]
    assert {s.row for s in scores} == {"holes (SHREC'16)"} and not scores[0].synthetic
    pooled = result.rows["holes (SHREC'16)"].curves["LB"]
    assert fig7.value_at(result.thresholds, pooled, fig7.CLAIM_OVERLAP) == 50.0


def test_covered_samples_stay_where_the_ground_truth_reaches(wolf):
    labels = np.flatnonzero(wolf.vertices[:, 0] < np.median(wolf.vertices[:, 0]))
    samples = fig7.covered_samples(wolf, labels, 200, seed=1)
    assert len(samples) == 200 and np.isin(samples, labels).all()
    full = fig7.covered_samples(wolf, np.arange(wolf.n_vertices), 200, seed=1)
    np.testing.assert_array_equal(full, farthest_point_sampling(wolf, 200, seed=1))
    with pytest.raises(ValueError, match="covers no face"):
        fig7.covered_samples(wolf, np.array([0, -1]), 10)


def test_pose_scores_on_copies_are_perfect(wolf, cache):
    twin = albo.Mesh(wolf.vertices, wolf.faces, name="twin")
    identity = np.arange(wolf.n_vertices)
    scores = figures.pose_scores(ShapePair(wolf, twin, identity, "pose", 0, False, "TOSCA"), cache)
    assert scores.agreement is not None
    for measure in (scores.correlation, scores.agreement):
        assert set(measure) == {"LB", "ALB α=10"}
        for value in measure.values():
            assert value == pytest.approx(1.0, abs=1e-9)
    # the eigenfunction survives a vertex permutation (the k-means runs of Fig. 1 do not:
    # they depend on the vertex order, so only Fig. 4 is checked here)
    order = np.random.default_rng(4).permutation(wolf.n_vertices)
    permuted = albo.Mesh(wolf.vertices[order], np.argsort(order)[wolf.faces], name="permuted")
    pair = ShapePair(wolf, permuted, order, "pose", 0, False, "TOSCA")
    scores = figures.pose_scores(pair, cache, consensus=False)
    assert scores.agreement is None
    assert min(scores.correlation.values()) == pytest.approx(1.0, abs=1e-6)
    # a wrong correspondence (reversed order) decorrelates φ10
    wrong = ShapePair(wolf, permuted, order[::-1], "pose", 0, False, "TOSCA")
    assert max(figures.pose_scores(wrong, cache, consensus=False).correlation.values()) < 0.5


def test_hit_ratio_scores_average_the_reported_fractions(wolf, cache):
    pytest.importorskip("albo.descriptors")
    twin = albo.Mesh(wolf.vertices, wolf.faces, name="twin")
    pair = ShapePair(wolf, twin, np.arange(wolf.n_vertices), "pose")
    hit = fig7.fig7_hit_ratio(pair, cache, alphas=(5.0,), n_samples=40)
    assert hit.scores == {"isotropic HKS": 100.0, "anisotropic HKS α=5": 100.0}


def test_eigenfunction_correlation_is_area_weighted():
    # φ_a = (1, 1, −1), φ_b = (1, −1, −1), vertex areas (10, 1, 1), identity truth:
    # ⟨a, b⟩_M = 10 − 1 + 1 = 10 and ‖a‖²_M = ‖b‖²_M = 12, so 10/12 (unweighted: 1/3)
    phi_a, phi_b = np.array([1.0, 1.0, -1.0]), np.array([1.0, -1.0, -1.0])
    areas = np.array([10.0, 1.0, 1.0])
    value = figures.eigenfunction_correlation(phi_a, phi_b, np.arange(3), areas)
    assert value == pytest.approx(10.0 / 12.0, abs=1e-12)
    # an unmatched vertex of B is left out of both norms
    assert figures.eigenfunction_correlation(
        phi_a, phi_b, np.array([0, -1, 2]), areas
    ) == pytest.approx(11.0 / 11.0)
