"""Multi-angle ALB descriptors (Boscaini et al. 2016) for functional maps."""

from __future__ import annotations

import numpy as np
import pytest

import albo
from albo.descriptors import multi_angle


def test_multi_angle_stacks_the_signatures_of_the_rotated_operators(wolf):
    angles = (0.0, np.pi / 2)
    stacked = multi_angle(wolf, angles, k=20, n_scales=8, alpha=10.0)
    assert stacked.shape == (wolf.n_vertices, 16)
    for block, angle in enumerate(angles):
        spectrum = albo.eigen(albo.anisotropic_laplacian(wolf, alpha=10.0, angle=angle), 20)
        expected = albo.wks(spectrum, albo.descriptors.default_energies(spectrum, 8))
        np.testing.assert_allclose(stacked[:, 8 * block : 8 * block + 8], expected, rtol=1e-6)
    # a quarter turn swaps the principal directions: a different operator, other signatures
    assert not np.allclose(stacked[:, :8], stacked[:, 8:], rtol=1e-2)


def test_multi_angle_half_turn_is_the_same_tensor(wolf):
    both = multi_angle(wolf, (0.0, np.pi), kind="hks", k=15, n_scales=5)
    np.testing.assert_allclose(both[:, :5], both[:, 5:], rtol=1e-6)


def test_multi_angle_refuses_bad_options(wolf):
    with pytest.raises(ValueError, match="kind"):
        multi_angle(wolf, kind="sihks")
    with pytest.raises(ValueError, match="angle"):
        multi_angle(wolf, (), k=10)
    with pytest.raises(ValueError, match="angles="):
        multi_angle(wolf, angle=0.3)
