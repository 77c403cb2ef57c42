"""Spectral signatures against pyFM, published definitions and real TOSCA pairs."""

from __future__ import annotations

import numpy as np
import pytest
from pyFM.signatures import HKS as pyfm_hks
from pyFM.signatures import WKS as pyfm_wks
from pyFM.signatures import auto_HKS as pyfm_auto_hks

import albo
from albo.descriptors import default_times, gps, hks, sihks, wks
from albo.diffusion import heat_kernel
from albo.spectrum import Spectrum, eigen
from shapes import two_spheres


@pytest.fixture(scope="module")
def wolf_spectra(wolf):
    return {
        0.0: eigen(albo.laplacian(wolf), k=60),
        10.0: eigen(albo.anisotropic_laplacian(wolf, alpha=10.0), k=60),
    }


@pytest.fixture(scope="module")
def wolf_mass(wolf):
    return albo.laplacian(wolf).mass


def _close(actual: np.ndarray, expected: np.ndarray, rtol: float = 1e-10) -> None:
    np.testing.assert_allclose(actual, expected, rtol=rtol, atol=rtol * np.abs(expected).max())


@pytest.mark.parametrize("alpha", [0.0, 10.0])
@pytest.mark.parametrize("scaled", [False, True])
def test_hks_matches_pyfm(wolf_spectra, alpha, scaled):
    spectrum = wolf_spectra[alpha]
    times = default_times(spectrum)
    expected = pyfm_hks(spectrum.values, spectrum.vectors, times, scaled=scaled)
    _close(hks(spectrum, scaled=scaled), expected)


def test_default_hks_times_match_pyfm_auto_hks(wolf_spectra):
    """pyFM's auto_HKS uses the same 4 ln10/λ range (Sun et al. 2009)."""
    spectrum = wolf_spectra[0.0]
    _close(hks(spectrum, scaled=True), pyfm_auto_hks(spectrum.values, spectrum.vectors, 100))
    times = default_times(spectrum)
    assert times[0] == pytest.approx(4 * np.log(10) / spectrum.values[-1])
    assert times[-1] == pytest.approx(4 * np.log(10) / spectrum.values[1])


@pytest.mark.parametrize("alpha", [0.0, 10.0])
def test_wks_matches_pyfm(wolf_spectra, alpha):
    spectrum = wolf_spectra[alpha]
    log_values = np.log(spectrum.values[1:])
    energies = np.linspace(log_values[0], log_values[-1], 100)
    sigma = 7.0 * (energies[1] - energies[0])
    expected = pyfm_wks(spectrum.values, spectrum.vectors, energies, sigma, scaled=True)
    _close(wks(spectrum), expected)
    _close(
        wks(spectrum, energies=energies[::7], sigma=0.3),
        pyfm_wks(spectrum.values, spectrum.vectors, energies[::7], 0.3, scaled=True),
    )


def test_hks_is_the_heat_kernel_diagonal(wolf_spectra):
    spectrum = wolf_spectra[10.0]
    times = default_times(spectrum, 5)
    signature = hks(spectrum, times)
    sources = np.arange(0, spectrum.n, 37)
    kernel = heat_kernel(spectrum, times, sources)  # (T, n, s)
    diagonal = kernel[:, sources, np.arange(len(sources))].T
    _close(signature[sources], diagonal, rtol=1e-12)


def test_signatures_integrate_to_one(wolf_spectra, wolf_mass):
    """∫φ² = 1 makes the area integral of scaled HKS and of WKS exactly 1 per column."""
    spectrum = wolf_spectra[10.0]
    area = wolf_mass.diagonal()
    np.testing.assert_allclose(area @ hks(spectrum, scaled=True), 1.0, rtol=1e-10)
    np.testing.assert_allclose(area @ wks(spectrum), 1.0, rtol=1e-10)


def test_hks_of_wolf0_and_wolf1_correlate(shared_data, wolf_spectra):
    """TOSCA wolf0/wolf1 are near-isometric with identity correspondence."""
    wolf1 = albo.load_mesh(shared_data / "tosca" / "wolf1.off")
    spectrum0 = wolf_spectra[0.0]
    spectrum1 = eigen(albo.laplacian(wolf1), k=spectrum0.k)
    times = default_times(spectrum0)
    h0, h1 = hks(spectrum0, times), hks(spectrum1, times)
    correlation = np.array([np.corrcoef(h0[:, i], h1[:, i])[0, 1] for i in range(len(times))])
    assert correlation.min() >= 0.95


def _scaled_spectrum(spectrum: Spectrum, factor: float) -> Spectrum:
    """The exact spectrum of the mesh scaled by ``factor`` (λ/f², φ/f)."""
    return Spectrum(
        spectrum.values / factor**2, spectrum.vectors / factor, spectrum.residuals, spectrum.params
    )


def test_sihks_is_the_fft_magnitude_of_the_log_hks_difference(wolf_spectra):
    """Bronstein & Kokkinos' definition, with NumPy's FFT of every frequency as the oracle."""
    spectrum = wolf_spectra[10.0]
    taus = np.arange(-6.0, 10.0, 1.0 / 8.0)
    reference = np.abs(np.fft.fft(np.diff(np.log(hks(spectrum, 2.0**taus)), axis=1), axis=1))
    _close(sihks(spectrum, taus=taus, n_frequencies=9), reference[:, 1:10], rtol=1e-10)


def test_sihks_is_scale_invariant_and_hks_is_not(wolf, wolf_spectra):
    spectrum = wolf_spectra[0.0]
    scaled_mesh = wolf.with_vertices(2.0 * wolf.vertices)
    scaled = eigen(albo.laplacian(scaled_mesh), k=spectrum.k)
    np.testing.assert_allclose(scaled.values, spectrum.values / 4.0, rtol=1e-9, atol=1e-14)
    descriptor = sihks(spectrum)
    assert descriptor.shape == (spectrum.n, 6)
    _close(sihks(scaled), descriptor, rtol=1e-6)
    # on a fixed absolute τ grid the scaling is a shift by 2 log2(2) = 2 (32 samples)
    taus = np.arange(-12.0, 24.0, 1.0 / 16.0)
    fixed = sihks(spectrum, taus=taus)
    _close(sihks(_scaled_spectrum(spectrum, 2.0), taus=taus), fixed, rtol=1e-6)
    times = default_times(spectrum)
    assert (
        np.abs(hks(scaled, times) - hks(spectrum, times)).max() > 0.1 * hks(spectrum, times).max()
    )


def test_gps_is_eigenvectors_over_root_eigenvalues(wolf_spectra, wolf_mass):
    spectrum = wolf_spectra[10.0]
    embedding = gps(spectrum, dims=10)
    assert embedding.shape == (spectrum.n, 10)
    _close(embedding, spectrum.vectors[:, 1:11] / np.sqrt(spectrum.values[1:11]), rtol=1e-14)
    gram = embedding.T @ (wolf_mass @ embedding)
    np.testing.assert_allclose(gram, np.diag(1.0 / spectrum.values[1:11]), atol=1e-10 * gram.max())
    assert gps(spectrum).shape == (spectrum.n, spectrum.k - 1)


def test_gps_and_wks_skip_every_zero_eigenvalue():
    with pytest.warns(albo.spectrum.SpectrumWarning):
        spectrum = eigen(albo.laplacian(two_spheres(subdivisions=2)), k=12)
    embedding = gps(spectrum)
    assert embedding.shape == (spectrum.n, 10)
    assert np.all(np.isfinite(embedding))
    assert np.all(np.isfinite(wks(spectrum)))
    assert np.all(np.isfinite(sihks(spectrum)))


def test_bad_input_is_rejected(wolf_spectra):
    spectrum = wolf_spectra[0.0]
    with pytest.raises(ValueError, match="dims must be"):
        gps(spectrum, dims=spectrum.k)
    with pytest.raises(ValueError, match="times must be"):
        hks(spectrum, times=[-1.0])
    with pytest.raises(ValueError, match="give sigma"):
        wks(spectrum, energies=[0.0])
    with pytest.raises(ValueError, match="base must be"):
        sihks(spectrum, base=1.0)
    with pytest.raises(ValueError, match="no non-zero eigenvalue"):
        hks(spectrum.head(1))


@pytest.mark.parametrize("kind", ["hks", "wks", "sihks", "gps"])
def test_cli_descriptors(tmp_path, kind, wolf_spectra):
    from albo.cli import main

    output = tmp_path / f"{kind}.npz"
    argv = ["descriptors", "sample:wolf", "--kind", kind, "--operator", "lb", "-k", "60"]
    assert main([*argv, "-o", str(output)]) == 0
    with np.load(output) as data:
        descriptor = data["descriptor"]
    spectrum = wolf_spectra[0.0]
    expected = {"hks": hks, "wks": wks, "sihks": sihks, "gps": gps}[kind](spectrum)
    assert descriptor.shape == expected.shape
    _close(np.abs(descriptor), np.abs(expected), rtol=1e-6)
