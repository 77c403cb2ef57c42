"""Consensus segmentation and the ℓ2 pairwise consensus solver (albo.regions.consensus)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from scipy.sparse.csgraph import connected_components

from albo.regions import (
    RegionSet,
    consensus_from_labelings,
    consensus_objective,
    consensus_segmentation,
)
from shapes import barbell
from test_mser import horse_spectrum, reference_spectrum


@lru_cache(maxsize=1)
def barbell_spectrum():
    mesh = barbell()
    spectrum, mass = reference_spectrum(mesh, 12)
    return mesh, spectrum, mass


def noisy_labelings(seed: int, n: int = 240, groups: int = 4, runs: int = 12, noise: float = 0.1):
    """Labelings of a known partition: each run renumbers the groups at random, gives a
    random label to a ``noise`` fraction of the elements and, every third run, splits one
    group in two at random."""
    rng = np.random.default_rng(seed)
    truth = np.repeat(np.arange(groups), n // groups)
    columns = []
    for r in range(runs):
        labels = rng.permutation(groups)[truth]
        if r % 3 == 0:
            split = (truth == rng.integers(groups)) & (rng.random(n) < 0.5)
            labels[split] = groups
        flip = rng.random(n) < noise
        labels[flip] = rng.integers(0, groups + 1, int(flip.sum()))
        columns.append(labels)
    return truth, np.stack(columns, axis=1), rng.uniform(0.5, 1.5, n)


def same_partition(a: np.ndarray, b: np.ndarray) -> bool:
    pairs = np.unique(np.stack([a, b], axis=1), axis=0)
    return len(pairs) == len(np.unique(a)) == len(np.unique(b))


# --------------------------------------------------------------------------- solver


def test_consensus_recovers_the_partition_behind_noisy_labelings():
    truth, labelings, weights = noisy_labelings(0)
    result = consensus_from_labelings(labelings, weights, n_clusters=6)
    assert result.converged
    assert same_partition(result.labels, truth)


def test_membership_is_column_stochastic_and_a_stationary_point():
    _, labelings, weights = noisy_labelings(1, n=120)
    result = consensus_from_labelings(labelings, weights, n_clusters=5)
    Y, C, w = result.membership, result.coassociation, result.weights
    assert np.all(Y >= 0)
    assert np.allclose(Y.sum(axis=0), 1.0, atol=1e-12)
    assert w.sum() == pytest.approx(1.0)
    # Stationarity from a central-difference gradient (independent of the solver's
    # incremental one): in every column the best label and every label carrying mass
    # differ by at most the tolerance.
    h = 1e-6
    gradient = np.empty_like(Y)
    for index in np.ndindex(*Y.shape):
        plus, minus = Y.copy(), Y.copy()
        plus[index] += h
        minus[index] -= h
        gradient[index] = (consensus_objective(plus, C, w) - consensus_objective(minus, C, w)) / (
            2 * h
        )
    carrying = np.where(Y > 0, gradient, -np.inf)
    gaps = carrying.max(axis=0) - gradient.min(axis=0)
    assert gaps.max() <= 1e-7 + 1e-8


def test_objective_trace_never_increases_and_matches_the_objective():
    _, labelings, weights = noisy_labelings(2, n=160)
    result = consensus_from_labelings(labelings, weights, n_clusters=6)
    trace = result.objective
    assert len(trace) > 10
    assert np.all(np.diff(trace) <= 0.0)
    assert trace[-1] < trace[0]
    exact = consensus_objective(result.membership, result.coassociation, result.weights)
    assert trace[-1] == pytest.approx(exact, rel=1e-9, abs=1e-15)
    # Every recorded value is the objective of the iterate at that step.
    for stop in (1, 5, len(trace) // 2):
        with pytest.warns(RuntimeWarning, match="raise max_iter"):
            partial = consensus_from_labelings(labelings, weights, n_clusters=6, max_iter=stop)
        assert not partial.converged
        value = consensus_objective(partial.membership, partial.coassociation, partial.weights)
        assert value == pytest.approx(trace[stop], rel=1e-9, abs=1e-15)
        assert np.array_equal(partial.objective, trace[: stop + 1])


def test_result_does_not_depend_on_label_numbering_or_run_order():
    _, labelings, weights = noisy_labelings(3)
    reference = consensus_from_labelings(labelings, weights, n_clusters=6)
    rng = np.random.default_rng(7)
    renumbered = np.stack(
        [
            rng.permutation(1000)[np.unique(column, return_inverse=True)[1]] - 500
            for column in labelings.T
        ],
        axis=1,
    )
    for variant in (renumbered, renumbered[:, rng.permutation(labelings.shape[1])]):
        result = consensus_from_labelings(variant, weights, n_clusters=6)
        assert np.array_equal(result.labels, reference.labels)
        assert np.array_equal(result.super_vertex, reference.super_vertex)
        assert np.array_equal(result.objective, reference.objective)


def test_identical_label_rows_are_merged_with_summed_weights():
    labelings = np.array([[0, 1], [0, 1], [1, 0], [0, 1], [1, 1]])
    weights = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    result = consensus_from_labelings(labelings, weights, n_clusters=2)
    assert np.array_equal(result.super_vertex, [0, 0, 1, 0, 2])
    assert result.weights == pytest.approx(np.array([7.0, 3.0, 5.0]) / 15.0)
    assert result.coassociation == pytest.approx(
        np.array([[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.5, 0.5, 1.0]])
    )


def test_solver_rejects_bad_input(monkeypatch):
    import albo.regions.consensus as consensus_module

    monkeypatch.setattr(consensus_module, "MAX_SUPER_VERTICES", 3)
    with pytest.raises(ValueError, match="super-vertices"):
        consensus_from_labelings(np.arange(8).reshape(4, 2))
    with pytest.raises(ValueError, match="integer"):
        consensus_from_labelings(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="weights"):
        consensus_from_labelings(np.zeros((4, 2), dtype=int), weights=np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        consensus_from_labelings(np.zeros(4, dtype=int))


# --------------------------------------------------------------------------- segmentation


def test_barbell_splits_into_its_two_bulbs():
    mesh, spectrum, mass = barbell_spectrum()
    z = mesh.vertices[:, 2]
    top, bottom = np.flatnonzero(z > 1.0), np.flatnonzero(z < -1.0)
    segmentation = consensus_segmentation(spectrum, mesh, n_clusters=2, areas=mass)
    assert len(segmentation.regions) == 2
    for bulb, other in ((top, bottom), (bottom, top)):
        holders = [r for r in segmentation.regions if np.isin(bulb, r).all()]
        assert len(holders) == 1 and not np.isin(other, holders[0]).any()
    # With more clusters than parts the bulbs are subdivided, but no region crosses the neck.
    finer = consensus_segmentation(spectrum, mesh, n_clusters=4, areas=mass)
    assert len(finer.regions) >= 3
    for region in finer.regions:
        assert not (np.isin(top, region).any() and np.isin(bottom, region).any())


def test_fixed_seed_gives_identical_output_and_seeds_matter():
    mesh, spectrum, mass = barbell_spectrum()
    first = consensus_segmentation(spectrum, mesh, n_clusters=3, seed=3, areas=mass)
    second = consensus_segmentation(spectrum, mesh, n_clusters=3, seed=3, areas=mass)
    assert np.array_equal(first.labels, second.labels)
    assert np.array_equal(first.objective, second.objective)
    assert len(first.regions) == len(second.regions)
    assert all(np.array_equal(a, b) for a, b in zip(first.regions, second.regions, strict=True))
    other = consensus_segmentation(spectrum, mesh, n_clusters=3, seed=4, areas=mass)
    assert not np.array_equal(first.objective, other.objective)


def test_segmentation_rejects_bad_input():
    mesh, spectrum, mass = barbell_spectrum()
    with pytest.raises(ValueError, match="dims"):
        consensus_segmentation(spectrum, mesh, dims=20)
    with pytest.raises(ValueError, match="weights"):
        consensus_segmentation(spectrum, mesh, weights="volume")
    with pytest.raises(ValueError, match="mass"):
        consensus_segmentation(spectrum, mesh, areas=np.ones(3))


def test_horse_segmentation_with_defaults():
    mesh, spectrum, mass = horse_spectrum()
    segmentation = consensus_segmentation(spectrum, mesh, areas=mass)
    areas = mass.diagonal()
    assert 5 <= len(segmentation.regions) <= 200
    assert np.all(np.diff(segmentation.objective) <= 0.0)
    covered = np.zeros(mesh.n_vertices, dtype=int)
    for region in segmentation.regions:
        covered[region] += 1
        fraction = areas[region].sum() / areas.sum()
        assert 0.01 <= fraction <= 0.75
        assert len(np.unique(segmentation.labels[region])) == 1
        sub = mesh.adjacency[region][:, region]
        assert connected_components(sub, directed=False)[0] == 1
    assert covered.max() == 1


def test_cli_segment_consensus_writes_labels_and_regions(tmp_path):
    from albo.cli import main

    output = tmp_path / "wolf.npz"
    args = ["segment", "sample:wolf", "--method", "consensus", "-k", "20", "--operator", "lb"]
    assert main([*args, "-o", str(output), "--clusters", "6"]) == 0
    saved = np.load(output)
    labels, offsets = saved["region_labels"], saved["region_offsets"]
    assert labels.shape == (4344,) and len(np.unique(labels)) <= 6
    regions = np.split(saved["region_vertices"], offsets[1:-1])
    assert len(regions) >= 6
    assert all(len(np.unique(labels[r])) == 1 for r in regions)
    assert np.all(np.diff(saved["region_objective"]) <= 0.0)
    loaded = RegionSet.load(output)
    assert loaded.detector == "consensus" and loaded.params["operator"]["kind"] == "lb"
    assert output.with_suffix(".ply").stat().st_size > 0
