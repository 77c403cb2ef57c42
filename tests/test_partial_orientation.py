"""The orientation term of the partial ZoomOut and the orientation score of a partial map."""

from __future__ import annotations

import numpy as np
import pytest

import albo
from albo.cli.match import orientation_report
from albo.matching import map_orientation, match_partial, oriented_refit, spectral_shape


def refit_energy(c, fit, ox, oy, weight):
    """E(C) of oriented_refit's docstring, written out independently."""
    tau = sum(np.sum((fit @ x) ** 2) + np.sum((y @ fit) ** 2) for x, y in zip(ox, oy, strict=True))
    strength = weight * np.sum(fit**2) / tau
    commutators = sum(np.sum((c @ x - y @ c) ** 2) for x, y in zip(ox, oy, strict=True))
    return 0.5 * np.sum((c - fit) ** 2) + 0.5 * strength * commutators


def test_oriented_refit_minimizes_its_energy():
    rng = np.random.default_rng(3)
    k_y, k_x, big_y, big_x, p = 4, 7, 6, 9, 3
    fit = rng.normal(size=(k_y, k_x))
    ox, oy = rng.normal(size=(p, big_x, big_x)), rng.normal(size=(p, big_y, big_y))
    small_x, small_y = ox[:, :k_x, :k_x], oy[:, :k_y, :k_y]
    matrix = oriented_refit(fit, ox, oy, weight=2.0)
    assert matrix.shape == (k_y, k_x)
    assert np.array_equal(matrix[:, 0], fit[:, 0])  # the constant's image is kept
    energy = refit_energy(matrix, fit, small_x, small_y, 2.0)
    # stationary in every free coefficient (central differences, exact for a quadratic)
    step = 1e-4
    for i in range(k_y):
        for j in range(1, k_x):
            bump = np.zeros_like(fit)
            bump[i, j] = step
            slope = (
                refit_energy(matrix + bump, fit, small_x, small_y, 2.0)
                - refit_energy(matrix - bump, fit, small_x, small_y, 2.0)
            ) / (2 * step)
            assert abs(slope) < 1e-8 * max(1.0, energy)
    assert energy < refit_energy(fit, fit, small_x, small_y, 2.0)
    assert np.array_equal(oriented_refit(fit, ox, oy, weight=0.0), fit)


def test_a_commuting_fit_is_left_alone():
    rng = np.random.default_rng(4)
    k = 6
    basis_change = np.eye(k)  # orthogonal, the constant kept: diag(1, Q)
    basis_change[1:, 1:] = np.linalg.qr(rng.normal(size=(k - 1, k - 1)))[0]
    ox = rng.normal(size=(2, k, k))
    oy = np.stack([basis_change @ x @ basis_change.T for x in ox])  # C Gx = Gy C exactly
    assert np.allclose(oriented_refit(basis_change, ox, oy, weight=5.0), basis_change)


@pytest.fixture(scope="module")
def wolf_and_cut():
    wolf = albo.datasets.sample("wolf")
    along = wolf.vertices[:, 1]
    keep = np.all(wolf.vertices[wolf.faces][:, :, 1] < np.quantile(along, 0.7), axis=1)
    return wolf, wolf.submesh(keep)


def mirrored(mesh: albo.Mesh) -> albo.Mesh:
    """The mirror image through the plane x = 0, faces reversed (normals still outward)."""
    return albo.Mesh(mesh.vertices * [-1.0, 1.0, 1.0], mesh.faces[:, ::-1], name="mirror")


def test_a_map_onto_the_mirror_image_scores_negative(wolf_and_cut):
    wolf, cut = wolf_and_cut
    assert map_orientation(cut.kept, wolf, cut.mesh) > 0.95
    # the same vertex correspondence, the part now a mirror image: orientation reversed
    assert map_orientation(cut.kept, wolf, mirrored(cut.mesh)) < -0.95


def test_a_mirrored_part_is_turned_the_right_way_round_by_the_term(wolf_and_cut):
    # the cut's mirror image: the curvature start cannot tell it from the cut (curvatures
    # are mirror-invariant) and, without the term, matches it onto the same vertices, a map
    # that reverses the orientation; the term turns it towards the other side of the wolf
    wolf, cut = wolf_and_cut
    image = mirrored(cut.mesh)
    full = spectral_shape(wolf, albo.laplacian(wolf), 40)
    part = spectral_shape(image, albo.laplacian(image), 20)
    plain, oriented = (
        match_partial(full, part, k_final=16, rounds=1, zoom_orientation=weight)
        for weight in (0.0, 1.0)
    )
    for result in (plain, oriented):
        assert result.params["orientation"] == map_orientation(result.p2p, wolf, image)
    assert plain.params["orientation"] < -0.5
    assert np.mean(plain.p2p == cut.kept) > 0.3  # the mirror's own vertices
    assert oriented.params["orientation"] > 0.1
    assert np.mean(oriented.p2p == cut.kept) < 0.15
    assert oriented.params["zoom_orientation"] == 1.0
    with pytest.raises(ValueError, match="zoom_orientation"):
        match_partial(full, part, k_final=16, zoom_orientation=-1.0)


def test_albo_match_warns_about_a_mirror_image():
    kept, mirror = orientation_report(0.93), orientation_report(-0.8)
    assert len(kept) == 1 and "0.93" in kept[0]
    assert len(mirror) == 2 and "-0.8" in mirror[0] and "mirror image" in mirror[1]
