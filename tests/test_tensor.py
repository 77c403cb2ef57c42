"""Anisotropy tensors: identity at α = 0, eigen-structure, pairing, rotation, ψ choices."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import albo
from albo.tensor import anisotropy_tensor, curvature_length_scale, face_curvature, face_tensors
from shapes import cylinder, icosphere


@pytest.fixture(scope="module")
def wolf_curvature(wolf):
    return albo.principal_curvature(wolf)


def _plane(mesh):
    n = mesh.face_normals
    return np.eye(3)[None] - n[:, :, None] * n[:, None, :]


def _quadratic(tensors, directions):
    return np.einsum("fi,fij,fj->f", directions, tensors, directions)


@pytest.mark.parametrize("psi", ["rational", "exp"])
@pytest.mark.parametrize("pairing", ["own", "cross"])
@pytest.mark.parametrize("angle", [0.0, 0.7])
def test_alpha_zero_is_exactly_the_face_plane_identity(wolf, wolf_curvature, psi, pairing, angle):
    tensors = anisotropy_tensor(wolf, wolf_curvature, 0.0, psi=psi, pairing=pairing, angle=angle)
    np.testing.assert_array_equal(tensors, _plane(wolf))


def test_tensors_are_symmetric_psd_in_plane_with_psi_eigenvalues(wolf, wolf_curvature):
    alpha = 10.0
    tensors = anisotropy_tensor(wolf, wolf_curvature, alpha)
    assert tensors.shape == (wolf.n_faces, 3, 3)
    np.testing.assert_allclose(tensors, tensors.transpose(0, 2, 1), atol=1e-15)
    np.testing.assert_allclose(np.einsum("fij,fj->fi", tensors, wolf.face_normals), 0, atol=1e-14)
    face = face_curvature(wolf, wolf_curvature)
    scale = curvature_length_scale(wolf, "mean_edge")
    expected_m = 1 / (1 + alpha * np.abs(face.kappa_m) * scale)
    expected_M = 1 / (1 + alpha * np.abs(face.kappa_M) * scale)
    np.testing.assert_allclose(_quadratic(tensors, face.u_m), expected_m, atol=1e-13)
    np.testing.assert_allclose(_quadratic(tensors, face.u_M), expected_M, atol=1e-13)
    np.testing.assert_allclose(
        np.einsum("fi,fij,fj->f", face.u_m, tensors, face.u_M), 0, atol=1e-13
    )


def test_face_directions_are_orthonormal_in_plane(wolf, wolf_curvature):
    face = face_curvature(wolf, wolf_curvature)
    assert np.all(face.kappa_m <= face.kappa_M)
    np.testing.assert_allclose(np.linalg.norm(face.u_m, axis=1), 1, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", face.u_m, face.u_M), 0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("ij,ij->i", face.u_m, wolf.face_normals), 0, atol=1e-12)


def test_face_curvature_on_cylinder():
    mesh = cylinder(radius=2.0)
    face = face_curvature(mesh, albo.principal_curvature(mesh))
    centroid_z = mesh.vertices[mesh.faces, 2].mean(axis=1)
    inner = (centroid_z > 0.5) & (centroid_z < 3.5)
    np.testing.assert_allclose(face.kappa_M[inner], 0.5, rtol=0.02)
    assert np.abs(face.kappa_m[inner]).max() < 1e-3
    # u_m runs along the axis, u_M around it
    assert np.abs(face.u_m[inner, 2]).min() > 0.999


def test_horse_convention_slower_across_ridges(horse):
    """Must-hold 4: own pairing damps the high-curvature direction, cross the other one."""
    curvature = albo.principal_curvature(horse)
    face = face_curvature(horse, curvature)
    ridge = np.abs(face.kappa_M) >= 4 * np.abs(face.kappa_m)
    ridge &= np.abs(face.kappa_M) > 0
    assert ridge.sum() > 1000
    for pairing, sign in (("own", 1), ("cross", -1)):
        tensors = anisotropy_tensor(horse, curvature, 10.0, pairing=pairing)[ridge]
        across = _quadratic(tensors, face.u_M[ridge])
        along = _quadratic(tensors, face.u_m[ridge])
        assert np.all(sign * (along - across) > 0), pairing


def test_quarter_turn_swaps_pairings(wolf, wolf_curvature):
    own_turned = anisotropy_tensor(wolf, wolf_curvature, 10.0, pairing="own", angle=np.pi / 2)
    cross = anisotropy_tensor(wolf, wolf_curvature, 10.0, pairing="cross")
    np.testing.assert_allclose(own_turned, cross, atol=1e-13)
    half_turn = anisotropy_tensor(wolf, wolf_curvature, 10.0, angle=np.pi + 0.3)
    np.testing.assert_allclose(
        half_turn, anisotropy_tensor(wolf, wolf_curvature, 10.0, angle=0.3), atol=1e-13
    )


def test_rotation_turns_the_principal_axis(wolf, wolf_curvature):
    theta = 0.4
    tensors = anisotropy_tensor(wolf, wolf_curvature, 10.0, angle=theta)
    face = face_curvature(wolf, wolf_curvature)
    turned = np.cos(theta) * face.u_m + np.sin(theta) * face.u_M
    scale = curvature_length_scale(wolf, "mean_edge")
    np.testing.assert_allclose(
        _quadratic(tensors, turned), 1 / (1 + 10.0 * np.abs(face.kappa_m) * scale), atol=1e-13
    )


def test_normalize_tensor_gives_unit_determinant(wolf, wolf_curvature):
    tensors = anisotropy_tensor(wolf, wolf_curvature, 20.0, normalize_tensor=True)
    face = face_curvature(wolf, wolf_curvature)
    det = _quadratic(tensors, face.u_m) * _quadratic(tensors, face.u_M)
    np.testing.assert_allclose(det, 1.0, rtol=1e-12)


def test_psi_choices(wolf, wolf_curvature):
    face = face_curvature(wolf, wolf_curvature)
    exp_tensors = anisotropy_tensor(wolf, wolf_curvature, 3.0, psi="exp", curvature_scale="none")
    np.testing.assert_allclose(
        _quadratic(exp_tensors, face.u_M), np.exp(-3.0 * np.abs(face.kappa_M)), atol=1e-13
    )

    def gaussian(kappa, alpha):
        return np.exp(-alpha * kappa**2)

    custom = anisotropy_tensor(wolf, wolf_curvature, 2.0, psi=gaussian, curvature_scale=1.5)
    np.testing.assert_allclose(
        _quadratic(custom, face.u_m), np.exp(-2.0 * (1.5 * face.kappa_m) ** 2), atol=1e-13
    )
    with pytest.raises(ValueError, match="non-negative"):
        anisotropy_tensor(wolf, wolf_curvature, 1.0, psi=lambda k, a: -np.ones_like(k))
    with pytest.raises(ValueError, match="psi"):
        anisotropy_tensor(wolf, wolf_curvature, 1.0, psi="cubic")


def test_curvature_scale_is_a_factor_on_alpha(wolf, wolf_curvature):
    length = curvature_length_scale(wolf, "mean_edge")
    by_name = anisotropy_tensor(wolf, wolf_curvature, 10.0)
    by_alpha = anisotropy_tensor(wolf, wolf_curvature, 10.0 * length, curvature_scale="none")
    np.testing.assert_allclose(by_name, by_alpha, atol=1e-13)
    np.testing.assert_allclose(curvature_length_scale(wolf, "sqrt_area"), np.sqrt(wolf.area))
    with pytest.raises(ValueError, match="curvature_scale"):
        curvature_length_scale(wolf, -1.0)
    with pytest.raises(ValueError, match="curvature_scale"):
        curvature_length_scale(wolf, "diameter")


def test_sqrt_area_scale_is_resolution_independent():
    coarse, fine = icosphere(3, radius=2.0), icosphere(5, radius=2.0)
    values = {}
    for name, mesh in (("coarse", coarse), ("fine", fine)):
        face = face_curvature(mesh, albo.principal_curvature(mesh))
        values[name] = {
            scale: np.median(face.kappa_M) * curvature_length_scale(mesh, scale)
            for scale in ("sqrt_area", "mean_edge")
        }
    # κ·√A = √(4π) on any sphere; κ·mean|e| quarters over two subdivisions
    np.testing.assert_allclose(values["fine"]["sqrt_area"], np.sqrt(4 * np.pi), rtol=0.01)
    np.testing.assert_allclose(
        values["coarse"]["sqrt_area"], values["fine"]["sqrt_area"], rtol=0.02
    )
    ratio = values["coarse"]["mean_edge"] / values["fine"]["mean_edge"]
    np.testing.assert_allclose(ratio, 4.0, rtol=0.05)


def test_degenerate_faces_get_zero_tensors():
    mesh = icosphere(2)
    vertices = np.vstack([mesh.vertices, [[2.0, 0, 0], [3.0, 0, 0], [4.0, 0, 0]]])
    n = len(mesh.vertices)
    faces = np.vstack([mesh.faces, [[n, n + 1, n + 2]]])  # collinear: zero area
    degenerate = albo.Mesh(vertices, faces)
    curvature = albo.principal_curvature(degenerate)
    tensors = anisotropy_tensor(degenerate, curvature, 10.0)
    assert np.all(np.isfinite(tensors))
    np.testing.assert_array_equal(tensors[-1], 0.0)


def test_bad_arguments(wolf, wolf_curvature):
    with pytest.raises(ValueError, match="alpha"):
        anisotropy_tensor(wolf, wolf_curvature, -1.0)
    with pytest.raises(ValueError, match="pairing"):
        anisotropy_tensor(wolf, wolf_curvature, 1.0, pairing="both")
    with pytest.raises(ValueError, match="vertices"):
        anisotropy_tensor(icosphere(1), wolf_curvature, 1.0)


def test_auto_scale_follows_the_curvature_units(wolf, wolf_curvature):
    # normal cycle (1/length) → mean edge length; reference (dimensionless) → no scale
    auto = anisotropy_tensor(wolf, wolf_curvature, 10.0)
    np.testing.assert_array_equal(
        auto, anisotropy_tensor(wolf, wolf_curvature, 10.0, curvature_scale="mean_edge")
    )
    reference = albo.principal_curvature(wolf, method="reference", smoothing=10)
    np.testing.assert_array_equal(
        anisotropy_tensor(wolf, reference, 10.0),
        anisotropy_tensor(wolf, reference, 10.0, curvature_scale="none"),
    )
    op = albo.anisotropic_laplacian(wolf, curvature_method="reference", smoothing=10)
    assert op.params["curvature_scale"] == "none"
    assert op.params["curvature_method"] == "reference"
    assert albo.anisotropic_laplacian(wolf).params["curvature_scale"] == "mean_edge"


def test_warns_about_vertices_that_strong_exp_damping_decouples(wolf, wolf_curvature):
    message = r"^\d+ vertices .*\(psi='exp', alpha=100\)"
    with pytest.warns(albo.tensor.TensorWarning, match=message) as caught:
        damped = albo.anisotropic_laplacian(wolf, alpha=100.0, psi="exp", curvature=wolf_curvature)
    words = str(caught[0].message).split()
    count, example = int(words[0]), int(words[4].rstrip(")"))
    # the same definition by another route: the largest diffusivity around each vertex
    with pytest.warns(albo.tensor.TensorWarning):
        tensors = face_tensors(wolf, wolf_curvature, 100.0, psi="exp")
    largest = tensors.mean + np.abs(tensors.half_gap)
    around = np.zeros(wolf.n_vertices)
    np.maximum.at(around, wolf.faces, largest[:, None])
    assert count == np.count_nonzero(around < albo.tensor.INSULATING * largest.max()) > 0
    # and the stiffness row of such a vertex all but vanishes
    lb = albo.laplacian(wolf)
    assert damped.stiffness[example, example] < 1e-8 * lb.stiffness[example, example]
    with warnings.catch_warnings():
        warnings.simplefilter("error", albo.tensor.TensorWarning)
        albo.anisotropic_laplacian(wolf, alpha=100.0, psi="rational", curvature=wolf_curvature)
        albo.anisotropic_laplacian(wolf, alpha=5.0, psi="exp", curvature=wolf_curvature)
        # unit-determinant tensors keep every vertex coupled: no warning, no vanishing row
        normalized = albo.anisotropic_laplacian(
            wolf, alpha=100.0, psi="exp", curvature=wolf_curvature, normalize_tensor=True
        )
    assert normalized.stiffness[example, example] > 1e-3 * lb.stiffness[example, example]
