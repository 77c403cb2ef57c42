"""Block Lanczos internals: deflated null vectors, partial re-orthogonalization, finalization."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse.linalg as sla

import albo
import albo.lanczos as lanczos
from albo.spectrum import _finalize, eigen
from shapes import two_spheres


@pytest.fixture(scope="module")
def wolf_lb(wolf):
    return albo.laplacian(wolf)


def _m_normalized(vectors: np.ndarray, mass) -> np.ndarray:
    return vectors / np.sqrt(np.einsum("ij,ij->j", vectors, mass @ vectors))


def test_the_constant_is_deflated_and_returned_exactly(wolf_lb):
    spectrum = eigen(wolf_lb, k=20, solver="block")
    constant = _m_normalized(np.ones((wolf_lb.mass.shape[0], 1)), wolf_lb.mass)[:, 0]
    assert np.abs(spectrum.vectors[:, 0] - constant).max() <= 1e-15 * np.abs(constant).max()
    assert abs(spectrum.values[0]) <= 1e-12 * spectrum.values[1]
    # every other pair is M-orthogonal to it
    assert np.abs(constant @ (wolf_lb.mass @ spectrum.vectors[:, 1:])).max() <= 1e-12


def test_two_components_deflate_both_indicators():
    mesh = two_spheres(subdivisions=3)
    op = albo.laplacian(mesh)
    with pytest.warns(albo.spectrum.SpectrumWarning, match="2 connected components"):
        spectrum = eigen(op, k=10, solver="block")
    indicators = np.stack([mesh.component_labels == c for c in (0, 1)], axis=1).astype(float)
    indicators = _m_normalized(indicators, op.mass)
    assert np.abs(spectrum.vectors[:, :2] - indicators).max() <= 1e-15
    assert spectrum.params["n_zero"] == 2
    assert spectrum.values[2] == pytest.approx(2.0, rel=2e-2)  # l = 1 on a unit sphere


def test_a_pencil_without_null_vectors_is_solved_without_deflation(wolf_lb):
    # S + 0.05·M annihilates no constant: nothing is deflated, and the pairs are still SciPy's
    shifted = wolf_lb.stiffness + 0.05 * wolf_lb.mass
    with pytest.warns(albo.spectrum.SpectrumWarning, match="found 0 zero eigenvalue"):
        spectrum = eigen((shifted, wolf_lb.mass), k=12, solver="block")
    reference = np.sort(sla.eigsh(shifted.tocsc(), k=12, M=wolf_lb.mass.tocsc(), sigma=0.0)[0])
    assert spectrum.params["n_zero"] == 0
    np.testing.assert_allclose(spectrum.values, reference, rtol=1e-10)


@pytest.mark.parametrize("alpha", [0.0, 10.0])
def test_partial_reorthogonalization_keeps_the_basis_semi_orthogonal(wolf, monkeypatch, alpha):
    """Every new block's largest true M-inner product with the basis stays below OMEGA_TOL,
    its ω-recurrence estimate never falls below the truth, and some blocks skip the full
    pass (otherwise this would be full re-orthogonalization)."""
    op = albo.laplacian(wolf) if alpha == 0 else albo.anisotropic_laplacian(wolf, alpha=alpha)
    extend = lanczos._Semiorthogonality.extend
    blocks: list[tuple[float, float, bool]] = []

    def recording(self, expanded, times_mass, basis, projected, filled, recent, rng, *, final):
        before = self.full_passes
        coefficients, q, r = extend(
            self, expanded, times_mass, basis, projected, filled, recent, rng, final=final
        )
        true = float(np.abs(basis[:, :filled].T @ times_mass(q)).max())
        estimate = float(np.abs(self.omega[:filled, filled : filled + q.shape[1]]).max())
        blocks.append((true, estimate, bool(recent) and self.full_passes == before))
        return coefficients, q, r

    monkeypatch.setattr(lanczos._Semiorthogonality, "extend", recording)
    spectrum = eigen(op, k=40, solver="block")
    assert spectrum.residuals.max() <= 1e-8
    true, estimate, skipped = (np.array(column) for column in zip(*blocks, strict=True))
    assert true.max() <= lanczos.OMEGA_TOL
    assert np.all(true[skipped] <= estimate[skipped])
    assert skipped.sum() >= len(blocks) // 3


def test_finalize_mends_a_slightly_mixed_basis_and_rotates_a_mixed_one(wolf_lb):
    spectrum = eigen(wolf_lb, k=20, solver="block")
    sigma = spectrum.params["sigma"]
    rng = np.random.default_rng(0)
    for size in (1e-11, 1e-6):
        mixing = rng.standard_normal((20, 20))
        vectors = spectrum.vectors @ (np.eye(20) + size * (mixing + mixing.T))
        values, _, residuals = _finalize(
            wolf_lb.stiffness, wolf_lb.mass, np.array(vectors), sigma, 1e-8
        )
        assert residuals[1:].max() <= 1e-8, size
        np.testing.assert_allclose(values[1:], spectrum.values[1:], rtol=1e-10)
