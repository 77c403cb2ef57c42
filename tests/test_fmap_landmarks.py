"""Scale normalization, landmarks and the truth-free map quality of ``albo.matching``."""

from __future__ import annotations

import numpy as np
import pytest

import albo
from albo.matching import (
    COLLAPSED_COVERAGE,
    LANDMARK_SIZE,
    LANDMARK_STEPS,
    Correspondence,
    choose_map,
    fmap_schedule,
    landmark_wks,
    map_coverage,
    map_quality,
    map_stretch,
    match_fmap,
    normalize_pair,
    spectral_shape,
)
from test_match_cli_truth import lumpy_shape


@pytest.fixture(scope="module")
def lumpy():
    mesh = lumpy_shape()
    return mesh, spectral_shape(mesh, albo.laplacian(mesh), 40)


def test_scaled_shape_equals_the_eigenpairs_of_the_scaled_mesh(lumpy):
    mesh, shape = lumpy
    big = albo.Mesh(2.5 * mesh.vertices + 7.0, mesh.faces)
    direct = spectral_shape(big, albo.laplacian(big), 40)
    scaled = shape.scaled(2.5)
    np.testing.assert_allclose(
        scaled.spectrum.values, direct.spectrum.values, rtol=1e-8, atol=1e-12
    )
    np.testing.assert_allclose(scaled.area, direct.area, rtol=1e-12)
    # the same eigenvectors up to sign (the spectrum's sign rule may differ)
    overlap = np.abs(np.sum(scaled.spectrum.vectors * (direct.mass @ direct.spectrum.vectors), 0))
    assert np.all(overlap[:10] > 1 - 1e-6)
    np.testing.assert_allclose(scaled.vertex_areas @ scaled.mesh.vertices, 0, atol=1e-12)
    unit_x, unit_y = normalize_pair(shape, direct, "each")
    assert unit_x.area == pytest.approx(1) and unit_y.area == pytest.approx(1)
    together_x, together_y = normalize_pair(shape, direct, "source")
    assert together_x.area == pytest.approx(1) and together_y.area == pytest.approx(2.5**2)


def test_landmark_wks_follows_a_vertex_permutation(lumpy):
    mesh, shape = lumpy
    permutation = np.random.default_rng(0).permutation(mesh.n_vertices)
    copy = albo.Mesh(mesh.vertices[permutation], np.argsort(permutation)[mesh.faces])
    other = spectral_shape(copy, albo.laplacian(copy), 40)
    landmarks = np.array([3, 200, 500])
    ours = landmark_wks(shape.spectrum, landmarks)
    theirs = landmark_wks(other.spectrum, np.argsort(permutation)[landmarks])
    assert ours.shape == (mesh.n_vertices, 3 * 20)
    np.testing.assert_allclose(theirs, ours[permutation], rtol=1e-6, atol=1e-9)


def test_landmark_rows_are_fixed_and_the_quality_is_reported(lumpy):
    mesh, shape = lumpy
    exact = match_fmap(shape, shape, k_x=20, steps=10)
    assert np.array_equal(exact.p2p, np.arange(mesh.n_vertices))
    assert exact.params["quality"]["stretch"] == pytest.approx(1.0)
    assert exact.params["quality"]["coverage"] == pytest.approx(1.0)
    assert not exact.params["quality"]["doubtful"] and exact.params["landmarks"] == 0
    wrong = match_fmap(shape, shape, k_x=20, steps=10, landmarks=[(0, 100), (7, 7)])
    assert wrong.p2p[100] == 0 and wrong.p2p[7] == 7  # the rows given are kept
    assert wrong.params["landmarks"] == 2
    noisy = np.random.default_rng(1).integers(0, mesh.n_vertices, mesh.n_vertices)
    assert map_stretch(noisy, mesh, mesh) > 5 and map_coverage(noisy, mesh) < 0.8
    assert choose_map({"exact": exact, "wrong": wrong}) == "exact"
    with pytest.raises(ValueError, match="landmark 0: target vertex 9999 is not in"):
        match_fmap(shape, shape, landmarks=[(0, 9999)])


def test_a_collapsed_map_is_doubtful_and_never_chosen(lumpy):
    mesh, _ = lumpy
    exact = np.arange(mesh.n_vertices)
    collapsed = np.zeros(mesh.n_vertices, dtype=np.int64)  # every vertex onto vertex 0
    quality = map_quality(collapsed, mesh, mesh)
    assert quality["stretch"] == 0.0 and quality["coverage"] < COLLAPSED_COVERAGE
    assert quality["doubtful"]  # the stretch alone would call it perfect
    assert not map_quality(exact, mesh, mesh)["doubtful"]
    none = np.zeros((mesh.n_vertices, 0))
    candidates = {
        name: Correspondence(
            p2p, None, none, none, params={"quality": map_quality(p2p, mesh, mesh)}
        )
        for name, p2p in (("collapsed", collapsed), ("exact", exact))
    }
    assert choose_map(candidates) == "exact"


def test_landmarks_bring_their_own_default_schedule(lumpy):
    """With landmarks k = 20 → 80 over 60 ZoomOut steps; without, 35 → 50 over 15 (unchanged)."""
    assert fmap_schedule(landmarks=False) == (35, 15)
    assert fmap_schedule(landmarks=True) == (LANDMARK_SIZE, LANDMARK_STEPS) == (20, 60)
    assert fmap_schedule(landmarks=True, k_x=30) == (30, 60)  # what is given wins
    assert fmap_schedule(landmarks=True, steps=5) == (20, 5)
    assert fmap_schedule(landmarks=False, k_x=10, steps=3) == (10, 3)
    mesh, shape = lumpy
    with pytest.raises(ValueError, match="needs 80 eigenpairs .* has 40"):
        match_fmap(shape, shape, landmarks=[(3, 3)])  # refused before the map is fitted
    rich = spectral_shape(mesh, albo.laplacian(mesh), 80)
    fast = {"samples": 100}  # a subsampled ZoomOut: the schedule is the same, the test cheap
    pinned = match_fmap(rich, rich, landmarks=[(3, 3), (200, 90)], **fast)
    assert pinned.fmap.matrix.shape == (80, 80)
    assert pinned.params["zoomout"]["steps"] == 60 and pinned.params["landmarks"] == 2
    assert pinned.p2p[3] == 3 and pinned.p2p[90] == 200
    free = match_fmap(rich, rich, **fast)
    assert free.fmap.matrix.shape == (50, 50) and free.params["zoomout"]["steps"] == 15
    empty = match_fmap(rich, rich, landmarks=np.zeros((0, 2), dtype=int), **fast)  # none
    assert empty.fmap.matrix.shape == (50, 50) and empty.params["landmarks"] == 0
