"""Evaluation protocols: overlap (Eq. 18), repeatability, farthest point sampling, hit ratio."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp

from albo.evaluation import (
    best_overlaps,
    correspondence_ranks,
    farthest_point_sampling,
    hit_ratio,
    match_descriptors,
    overlap,
    overlap_matrix,
    rank_cutoffs,
    repeatability,
)
from shapes import icosphere


@pytest.fixture(scope="module")
def sphere():
    return icosphere(3)


# -- overlap -------------------------------------------------------------------------------


def test_identical_regions_overlap_one(sphere):
    n = sphere.n_vertices
    region = np.flatnonzero(sphere.vertices[:, 2] > 0.3)
    assert overlap(region, region, np.arange(n), sphere.vertex_areas) == pytest.approx(1.0)


def test_disjoint_regions_overlap_zero(sphere):
    n = sphere.n_vertices
    top = np.flatnonzero(sphere.vertices[:, 2] > 0.3)
    bottom = np.flatnonzero(sphere.vertices[:, 2] < -0.3)
    assert overlap(top, bottom, np.arange(n), sphere.vertex_areas) == 0.0


def test_region_and_its_half_by_area():
    # vertex 2 carries half of the region's area although it is one vertex of three
    areas = np.array([1.0, 1.0, 2.0, 5.0])
    truth = np.arange(4)
    assert overlap([0, 1, 2], [2], truth, areas) == pytest.approx(0.5)
    assert overlap([2], [0, 1, 2], truth, areas) == pytest.approx(0.5)
    assert overlap([0, 1, 2], [0, 1], truth, areas) == pytest.approx(0.5)
    # with uniform areas the same regions give the vertex-count ratio instead
    assert overlap([0, 1, 2], [2], truth, np.ones(4)) == pytest.approx(1 / 3)


def test_hemisphere_and_quarter_on_mesh(sphere):
    areas = sphere.vertex_areas
    x, z = sphere.vertices[:, 0], sphere.vertices[:, 2]
    half = np.flatnonzero(z > 0)
    quarter = np.flatnonzero((z > 0) & (x > 0))
    expected = areas[quarter].sum() / areas[half].sum()
    value = overlap(half, quarter, np.arange(sphere.n_vertices), areas)
    assert value == pytest.approx(expected)
    assert value == pytest.approx(0.5, abs=0.05)


def test_permutation_labels_pull_regions_through_the_map(sphere):
    rng = np.random.default_rng(1)
    n = sphere.n_vertices
    perm = rng.permutation(n)  # deformed vertex i is null vertex perm[i]
    areas_null = sphere.vertex_areas
    areas_deformed = areas_null[perm]
    region_null = np.flatnonzero(sphere.vertices[:, 2] > 0.2)
    region_deformed = np.flatnonzero(np.isin(perm, region_null))
    assert overlap(region_null, region_deformed, perm, areas_deformed) == pytest.approx(1.0)
    # ignoring the permutation (identity labels) must not give a perfect overlap
    assert overlap(region_null, region_deformed, np.arange(n), areas_deformed) < 0.9


def test_non_bijective_labels():
    # deformed vertices 0..5; vertices 0,1 both map to null 0 (re-sampled), 5 has no match
    truth = np.array([0, 0, 1, 2, 3, -1])
    areas = np.array([1.0, 1.0, 2.0, 1.0, 1.0, 3.0])
    # g({0,1}) = {0,1,2}; B = {0,1,2,5}: ∩ = 4, ∪ = 7
    assert overlap([0, 1], [0, 1, 2, 5], truth, areas) == pytest.approx(4 / 7)
    # null vertex 4 (a hole) has no deformed vertex: its pulled region is empty
    assert overlap([4], [3], truth, areas) == 0.0
    assert overlap([4], [], truth, areas) == 0.0


def test_overlap_matrix_matches_pairwise_overlaps(sphere):
    rng = np.random.default_rng(2)
    n = sphere.n_vertices
    truth = rng.integers(-1, n, size=n)
    areas = sphere.vertex_areas
    null = [rng.choice(n, size=rng.integers(1, 80), replace=False) for _ in range(7)]
    deformed = [rng.choice(n, size=rng.integers(1, 80), replace=False) for _ in range(5)]
    matrix = overlap_matrix(null, deformed, truth, areas)
    assert matrix.shape == (5, 7)
    for b, region_b in enumerate(deformed):
        pulled = [set(np.flatnonzero(np.isin(truth, a))) for a in null]
        for a in range(len(null)):
            inter = list(set(region_b) & pulled[a])
            union = list(set(region_b) | pulled[a])
            assert matrix[b, a] == pytest.approx(areas[inter].sum() / areas[union].sum())


def test_region_formats_agree(sphere):
    n = sphere.n_vertices
    areas = sphere.vertex_areas
    regions = [np.flatnonzero(sphere.vertices[:, k] > 0.4) for k in range(3)]
    masks = [np.isin(np.arange(n), r) for r in regions]
    dense = np.array(masks)
    reference = overlap_matrix(regions, regions, np.arange(n), areas)
    np.testing.assert_allclose(overlap_matrix(masks, dense, np.arange(n), areas), reference)
    np.testing.assert_allclose(
        overlap_matrix(sp.csr_matrix(dense), regions, np.arange(n), sp.diags(areas)), reference
    )
    np.testing.assert_allclose(np.diag(reference), 1.0)


def test_region_containers_from_albo_regions(sphere):
    n = sphere.n_vertices
    regions = [np.flatnonzero(sphere.vertices[:, k] > 0.4) for k in range(3)]
    segmentation = SimpleNamespace(labels=np.zeros(n, int), regions=regions)  # Segmentation
    mser = SimpleNamespace(vertices=regions, level=np.zeros(3))  # Regions
    reference = overlap_matrix(regions, regions, np.arange(n), sphere.vertex_areas)
    np.testing.assert_allclose(
        overlap_matrix(segmentation, mser, np.arange(n), sphere.vertex_areas), reference
    )
    with pytest.raises(TypeError, match="ambiguous"):
        overlap_matrix(regions[0], regions, np.arange(n), sphere.vertex_areas)
    with pytest.raises(TypeError, match="not a Mesh"):
        overlap_matrix(sphere, regions, np.arange(n), sphere.vertex_areas)


# -- repeatability -----------------------------------------------------------------------


def test_repeatability_of_identical_regions_is_full(sphere):
    n = sphere.n_vertices
    regions = [np.flatnonzero(sphere.vertices[:, k] > 0.4) for k in range(3)]
    curve = repeatability(regions, regions, np.arange(n), sphere.vertex_areas)
    assert curve.shape == (101,)
    np.testing.assert_allclose(curve[:-1], 100.0)
    assert curve[-1] == 0.0  # strictly greater than ν = 1 is impossible


def test_repeatability_counts_best_overlaps():
    areas = np.ones(10)
    truth = np.arange(10)
    null = [np.arange(0, 4), np.arange(4, 10)]
    # overlaps: {0,1,2,3} exact (1.0); {4,5,6} vs {4..9} = 0.5; {0,1,4,5} best = 2/6
    deformed = [np.arange(0, 4), np.arange(4, 7), np.array([0, 1, 4, 5])]
    np.testing.assert_allclose(best_overlaps(null, deformed, truth, areas), [1.0, 0.5, 2 / 6])
    curve = repeatability(null, deformed, truth, areas, thresholds=[0.0, 0.3, 0.5, 0.75])
    np.testing.assert_allclose(curve, [100.0, 100.0, 100 / 3, 100 / 3])


def test_repeatability_without_regions_is_zero_not_nan(sphere):
    n = sphere.n_vertices
    region = [np.arange(10)]
    for null, deformed in [([], region), (region, []), ([], [])]:
        curve = repeatability(null, deformed, np.arange(n), sphere.vertex_areas)
        assert np.all(curve == 0.0)


def test_bad_inputs_raise_clear_errors(sphere):
    n = sphere.n_vertices
    with pytest.raises(ValueError, match="vector of 642 vertex areas"):
        overlap([0], [0], np.arange(n), np.ones(n + 1))
    with pytest.raises(ValueError, match="one entry per deformed vertex"):
        hit_ratio(np.ones((n, 2)), np.ones((n, 2)), [0], np.arange(n + 1))
    with pytest.raises(ValueError, match="integer"):
        overlap([0], [0], np.arange(n) * 1.0, np.ones(n))
    with pytest.raises(ValueError, match="finite"):
        overlap([0], [0], np.arange(n), np.full(n, np.nan))
    with pytest.raises(ValueError, match="out of range"):
        overlap([0], [n + 5], np.arange(n), np.ones(n))


# -- farthest point sampling --------------------------------------------------------------


def test_farthest_point_sampling_properties(sphere):
    samples = farthest_point_sampling(sphere, 50, seed=3)
    assert samples.shape == (50,) and len(np.unique(samples)) == 50
    np.testing.assert_array_equal(samples, farthest_point_sampling(sphere, 50, seed=3))
    points = sphere.vertices
    # each new sample is the vertex farthest from the previous ones: covering radii decrease
    radii = [
        np.min(np.linalg.norm(points[samples[:k]] - points[samples[k]], axis=1))
        for k in range(1, 50)
    ]
    assert np.all(np.diff(radii) <= 1e-12)
    for k in (1, 10, 30):
        distance_to_set = np.min(
            np.linalg.norm(points[:, None] - points[samples[:k]][None], axis=2), axis=1
        )
        assert distance_to_set[samples[k]] == pytest.approx(distance_to_set.max())


def test_farthest_point_sampling_seed_and_errors(sphere):
    firsts = {int(farthest_point_sampling(sphere, 1, seed=s)[0]) for s in range(10)}
    assert len(firsts) > 1
    with pytest.raises(ValueError, match="n must be"):
        farthest_point_sampling(sphere, sphere.n_vertices + 1)


# -- hit ratio ---------------------------------------------------------------------------


def test_perfect_descriptors_hit_at_first_rank():
    rng = np.random.default_rng(5)
    n_null = 300
    desc_null = rng.random((n_null, 8)) + 0.1
    truth = rng.permutation(np.concatenate([np.arange(n_null), rng.integers(0, n_null, 100)]))
    desc_deformed = desc_null[truth]
    samples = rng.choice(n_null, 60, replace=False)
    for metric in ("l2", "log-l2", "l1"):
        curve = hit_ratio(desc_null, desc_deformed, samples, truth, metric=metric)
        np.testing.assert_allclose(curve, 1.0)
        np.testing.assert_array_equal(
            correspondence_ranks(desc_null, desc_deformed, samples, truth, metric=metric), 1.0
        )


def test_permutation_labels_in_hit_ratio():
    rng = np.random.default_rng(6)
    n = 500
    desc_null = rng.normal(size=(n, 5))
    perm = rng.permutation(n)
    samples = np.arange(0, n, 7)
    assert hit_ratio(desc_null, desc_null[perm], samples, perm, fractions=[0.0])[0] == 1.0
    # the identity would be wrong for a permuted shape
    assert hit_ratio(desc_null, desc_null[perm], samples, np.arange(n), fractions=[0.0])[0] < 0.1


def test_ranks_by_hand():
    desc_null = np.array([[0.0], [10.0], [4.0]])
    desc_deformed = np.array([[0.1], [5.0], [9.0], [0.05], [10.5]])
    truth = np.array([0, -1, 1, -1, 1])
    # sample 0: true = {0} at 0.1; closer wrong: vertex 3 (0.05) → rank 2
    # sample 1: true = {2, 4} at distances 1, 0.5 → best 0.5; no wrong point closer → rank 1
    # sample 2: no deformed vertex maps to it → miss (inf)
    ranks = correspondence_ranks(desc_null, desc_deformed, [0, 1, 2], truth)
    np.testing.assert_array_equal(ranks, [2.0, 1.0, np.inf])
    curve = hit_ratio(desc_null, desc_deformed, [0, 1, 2], truth, fractions=[0.0, 0.2, 0.4])
    np.testing.assert_allclose(curve, [1 / 3, 1 / 3, 2 / 3])


def test_ties_count_against_the_sample():
    desc = np.ones((20, 3))
    ranks = correspondence_ranks(desc, desc, np.arange(20), np.arange(20))
    np.testing.assert_array_equal(ranks, 20.0)


def test_chunking_does_not_change_ranks():
    rng = np.random.default_rng(7)
    desc_null, desc_deformed = rng.random((200, 4)), rng.random((300, 4))
    truth = rng.integers(-1, 200, 300)
    samples = rng.choice(200, 50, replace=False)
    full = correspondence_ranks(desc_null, desc_deformed, samples, truth)
    small = correspondence_ranks(desc_null, desc_deformed, samples, truth, chunk_size=301)
    np.testing.assert_array_equal(full, small)
    # brute force oracle
    for k, x in enumerate(samples):
        d = np.linalg.norm(desc_deformed - desc_null[x], axis=1)
        true = truth == x
        if not true.any():
            assert full[k] == np.inf
        else:
            assert full[k] == 1 + np.count_nonzero(d[~true] <= d[true].min())


def test_near_ties_are_decided_exactly():
    # large descriptor values and decoys closer than the rounding of |a|² + |b|² − 2ab
    rng = np.random.default_rng(9)
    n = 300
    desc_null = 1e3 + rng.random((n, 50))
    samples = np.arange(0, n, 3)
    truth = np.concatenate([np.arange(n), samples, samples])
    desc_deformed = np.concatenate(
        [
            desc_null + 1e-10 * rng.standard_normal((n, 50)),  # true correspondents
            desc_null[samples] + 1e-7,  # decoys: close, but farther than the true points
            desc_null[samples] + 1e-12,  # correspondents too (the truth says so)
        ]
    )
    truth[n : n + len(samples)] = -1  # the 1e-7 decoys are wrong points
    ranks = correspondence_ranks(desc_null, desc_deformed, samples, truth)
    for k, x in enumerate(samples):
        d = np.sum((desc_deformed - desc_null[x]) ** 2, axis=1)
        true = truth == x
        assert ranks[k] == 1 + np.count_nonzero(d[~true] <= d[true].min())
    np.testing.assert_array_equal(ranks, 1.0)
    # an exact copy of the best true descriptor among the wrong points is a tie: rank 2
    twin = np.vstack([desc_deformed, desc_deformed[n + len(samples) :]])
    twin_truth = np.concatenate([truth, np.full(len(samples), -1)])
    np.testing.assert_array_equal(correspondence_ranks(desc_null, twin, samples, twin_truth), 2.0)


def test_single_precision_ranks_decide_ties_below_float32_resolution(monkeypatch):
    # smooth positive descriptors (like log-HKS) and, per sample, a wrong decoy whose
    # distance differs from the true correspondent's by far less than float32 resolves:
    # the ranks come from float32 distances here, and must still equal the exact ones
    from albo.matching import nearest

    rng = np.random.default_rng(11)
    n, d = 3000, 40
    t = np.linspace(0.0, 1.0, d)
    desc_null = np.exp(rng.normal(size=(n, 5)) @ np.cos(np.pi * np.outer(np.arange(5), t)))
    samples = rng.choice(n, 200, replace=False)
    noisy = desc_null * np.exp(0.01 * rng.normal(size=(n, d)))
    closer = noisy[samples] ** (1 - 1e-9)  # log-distance to the sample slightly smaller
    farther = noisy[samples] ** (1 + 1e-9)  # or slightly larger (mostly)
    desc_deformed = np.vstack([noisy, closer, farther])
    truth = np.concatenate([np.arange(n), np.full(2 * len(samples), -1)])
    used = []
    original = nearest._ranking_rows
    monkeypatch.setattr(
        nearest, "_ranking_rows", lambda *a: used.append(original(*a)[0].dtype) or original(*a)
    )
    ranks = correspondence_ranks(desc_null, desc_deformed, samples, truth, metric="log-l2")
    assert used == [np.float32]
    log_null, log_deformed = np.log(desc_null), np.log(desc_deformed)
    for k, x in enumerate(samples):
        distance = np.sum((log_deformed - log_null[x]) ** 2, axis=1)
        true = truth == x
        assert ranks[k] == 1 + np.count_nonzero(distance[~true] <= distance[true].min())
    np.testing.assert_array_equal(ranks, 2.0)  # the closer decoys count, the farther ones not


def test_rank_cutoffs():
    np.testing.assert_array_equal(
        rank_cutoffs([0.0, 0.0025, 0.005, 0.01], 40000), [1, 100, 200, 400]
    )
    np.testing.assert_array_equal(rank_cutoffs([0.0, 0.001], 52565), [1, 53])
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        rank_cutoffs([1.5], 10)


def test_log_metric_needs_positive_descriptors():
    with pytest.raises(ValueError, match="strictly positive"):
        hit_ratio(np.zeros((3, 2)), np.ones((3, 2)), [0], np.arange(3), metric="log-l2")
    with pytest.raises(ValueError, match="unknown descriptor metric"):
        hit_ratio(np.ones((3, 2)), np.ones((3, 2)), [0], np.arange(3), metric="cosine")


def test_match_descriptors_is_nearest_neighbour():
    rng = np.random.default_rng(8)
    a, b = rng.random((40, 3)), rng.random((70, 3))
    expected = np.argmin(np.linalg.norm(a[:, None] - b[None], axis=2), axis=1)
    np.testing.assert_array_equal(match_descriptors(a, b, chunk_size=100), expected)


def test_protocols_on_synthetic_non_bijective_deformations(wolf):
    from albo.evaluation.deformations import holes, sampling

    rng = np.random.default_rng(10)
    desc_null = rng.random((wolf.n_vertices, 6)) + 0.1
    samples = farthest_point_sampling(wolf, 200, seed=1)
    for deformed in (holes(wolf, 5, seed=2), sampling(wolf, 3)):
        truth = deformed.truth
        # perfect descriptors carried by the ground truth: every sample that still has a
        # correspondent on the deformed shape is found first; the others are misses
        curve = hit_ratio(desc_null, desc_null[truth], samples, truth, fractions=[0.0, 0.01])
        surviving = np.isin(samples, truth).mean()
        np.testing.assert_allclose(curve, surviving)
        # a null region pulled through the truth overlaps its own pull-back perfectly
        region = np.flatnonzero(wolf.vertices[:, 2] > np.median(wolf.vertices[:, 2]))
        pulled = np.flatnonzero(np.isin(truth, region))
        areas = deformed.deformed.vertex_areas
        assert overlap(region, pulled, truth, areas) == pytest.approx(1.0)
    assert surviving < 1.0  # decimation removed some sampled null vertices


def test_segment_agreement_is_an_area_share():
    from albo.evaluation import segment_agreement

    # B's segments (0, 1, 1) against A's (0, 0, 1) through the identity: vertex 1 disagrees;
    # with areas (1, 1, 10) the agreeing area is 11 of 12 (a vertex count would say 2/3)
    relabelled, share = segment_agreement(
        np.array([0, 0, 1]), np.array([0, 1, 1]), np.arange(3), np.array([1.0, 1.0, 10.0])
    )
    np.testing.assert_array_equal(relabelled, [0, 1, 1])
    assert share == pytest.approx(11.0 / 12.0)
