"""Option objects beside the flat keywords (issue 22): same result, one option given once."""

from __future__ import annotations

import numpy as np
import pytest

import albo
from albo.curvature import CurvatureSettings
from albo.matching import functional_map, map_energy, spectral_shape
from albo.matching.fmap import DEFAULT_WEIGHTS, MapWeights
from albo.operators import build
from albo.tensor import Anisotropy, anisotropy_tensor, face_tensors


def same_operator(a: albo.Operator, b: albo.Operator) -> bool:
    return (
        (a.stiffness != b.stiffness).nnz == 0
        and (a.mass != b.mass).nnz == 0
        and a.params == b.params
    )


@pytest.mark.parametrize("kind", ["alb", "kim"])
def test_builders_give_the_same_operator_from_objects_and_from_keywords(wolf, kind):
    builder = albo.operators.OPERATOR_KINDS[kind]
    flat = builder(wolf, 5.0, pairing="cross", angle=0.4, curvature_scale="sqrt_area", smoothing=2)
    anisotropy = Anisotropy(alpha=5.0, pairing="cross", angle=0.4, curvature_scale="sqrt_area")
    settings = CurvatureSettings(smoothing=2)
    grouped = builder(wolf, anisotropy=anisotropy, curvature_settings=settings)
    assert same_operator(flat, grouped)
    assert grouped.params["alpha"] == 5.0 and grouped.params["smoothing"] == 2
    # the registry takes the objects too
    by_kind = build(kind, wolf, anisotropy=anisotropy, curvature_settings=settings)
    assert same_operator(by_kind, flat)


def test_an_option_given_flat_and_in_its_object_is_refused(wolf):
    with pytest.raises(TypeError, match=r"alpha and anisotropy="):
        albo.anisotropic_laplacian(wolf, 5.0, anisotropy=Anisotropy(alpha=3.0))
    with pytest.raises(TypeError, match=r"psi, angle and anisotropy="):
        albo.kim_laplacian(wolf, psi="exp", angle=1.0, anisotropy=Anisotropy())
    with pytest.raises(TypeError, match=r"curvature_method and curvature_settings="):
        albo.anisotropic_laplacian(
            wolf, curvature_method="reference", curvature_settings=CurvatureSettings()
        )
    with pytest.raises(TypeError, match=r"anisotropy= takes a Anisotropy, got dict"):
        albo.anisotropic_laplacian(wolf, anisotropy={"alpha": 3.0})
    # flat keywords left at their defaults beside the object: the object decides
    op = albo.anisotropic_laplacian(wolf, 10.0, psi="rational", anisotropy=Anisotropy(alpha=2.0))
    assert op.params["alpha"] == 2.0


def test_tensor_functions_take_the_anisotropy_object(wolf):
    curvature = albo.principal_curvature(wolf)
    options = Anisotropy(alpha=3.0, pairing="cross", normalize_tensor=True)
    flat = anisotropy_tensor(wolf, curvature, 3.0, pairing="cross", normalize_tensor=True)
    np.testing.assert_array_equal(anisotropy_tensor(wolf, curvature, anisotropy=options), flat)
    np.testing.assert_array_equal(face_tensors(wolf, curvature, anisotropy=options).full(), flat)
    with pytest.raises(TypeError, match=r"face_tensors\(\) got pairing and anisotropy="):
        face_tensors(wolf, curvature, pairing="cross", anisotropy=Anisotropy())


def test_map_weights_object_equals_the_flat_weights(wolf):
    x = spectral_shape(wolf, albo.laplacian(wolf), 20)
    desc = albo.wks(x.spectrum, n_energies=12)
    flat = functional_map(x, x, desc, desc, k_x=10, laplacian_weight=0.5, orientation_weight=0.0)
    weights = MapWeights(laplacian=0.5, orientation=0.0)
    grouped = functional_map(x, x, desc, desc, k_x=10, weights=weights)
    np.testing.assert_array_equal(flat.matrix, grouped.matrix)
    assert flat.params == grouped.params
    assert MapWeights() == MapWeights(**DEFAULT_WEIGHTS)
    with pytest.raises(TypeError, match=r"functional_map\(\) got laplacian_weight and weights="):
        functional_map(x, x, desc, desc, k_x=10, laplacian_weight=0.5, weights=weights)
    with pytest.raises(TypeError, match=r"map_energy\(\) got descriptor_weight and weights="):
        map_energy(x, x, desc, desc, k_x=10, descriptor_weight=2.0, weights=weights)
