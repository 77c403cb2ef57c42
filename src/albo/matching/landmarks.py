"""Landmarks for functional maps: checked index pairs and descriptors centred at them.

A landmark is a pair (i_x, i_y): vertex i_x of the source X and vertex i_y of the target Y
are known to correspond. They enter a functional map twice, as in pyFM and Ovsjanikov et
al. 2012: as descriptors (the wave kernel of each landmark, one column per landmark and
energy, the same columns on both shapes) and as point-map constraints in ZoomOut (the
landmark rows of the point map are fixed, :func:`albo.matching.zoomout`).
"""

from __future__ import annotations

import numpy as np

from albo.spectrum import Spectrum

__all__ = ["check_landmarks", "landmark_wks", "wks_energies"]


def check_landmarks(landmarks: np.ndarray | list, n_x: int, n_y: int) -> np.ndarray:
    """Landmark pairs as an (L, 2) int64 array, checked against the vertex counts.

    Parameters
    ----------
    landmarks : array_like of int, shape (L, 2)
        Rows (i_x, i_y) of 0-based vertices of X and Y.
    n_x, n_y : int
        Vertex counts of X and Y.

    Returns
    -------
    ndarray of int64, shape (L, 2)
    """
    array = np.asarray(landmarks)
    if array.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if array.ndim != 2 or array.shape[1] != 2 or not np.issubdtype(array.dtype, np.integer):
        raise ValueError(
            f"landmarks are integer pairs (i_x, i_y), shape (L, 2); got {array.dtype} of "
            f"shape {array.shape}"
        )
    for column, name, n in ((0, "source", n_x), (1, "target", n_y)):
        bad = np.flatnonzero((array[:, column] < 0) | (array[:, column] >= n))
        if bad.size:
            raise ValueError(
                f"landmark {bad[0]}: {name} vertex {array[bad[0], column]} is not in "
                f"[0, {n}) (landmarks are 0-based)"
            )
    if len(np.unique(array[:, 1])) != len(array):
        raise ValueError("two landmarks share a target vertex: each target vertex has one match")
    return array.astype(np.int64)


def wks_energies(spectrum: Spectrum, n_energies: int = 100) -> tuple[np.ndarray, float]:
    """The WKS energies of pyFM 1.3: σ = 7 (e_max − e_min) / n_energies, 2σ in from each end.

    Log-energies are evenly spaced in [log λ₁ + 2σ, log λ_max − 2σ] over the non-zero
    eigenvalues of the spectrum.

    Returns
    -------
    energies : ndarray, shape (n_energies,)
    sigma : float
    """
    if n_energies < 2:
        raise ValueError(f"need n_energies ≥ 2, got {n_energies}")
    values = spectrum.values[~spectrum.zero_mask]
    if len(values) < 2:
        raise ValueError("the WKS needs at least two non-zero eigenvalues")
    low, high = np.log(values[0]), np.log(values[-1])
    sigma = 7 * (high - low) / n_energies
    return np.linspace(low + 2 * sigma, high - 2 * sigma, n_energies), float(sigma)


def landmark_wks(
    spectrum: Spectrum, vertices: np.ndarray, n_energies: int = 100, every: int = 5
) -> np.ndarray:
    """Wave kernels centred at landmark vertices, on the energies of :func:`wks_energies`.

    Column (l, e) is K_e(v_l, x) = Σ_k c_ek φ_k(v_l) φ_k(x) / Σ_k c_ek with
    c_ek = exp(−(e − log λ_k)² / 2σ²) over the non-zero eigenpairs: the spectral
    wave packet at energy e emitted from landmark l. Every ``every``-th energy is kept.

    Parameters
    ----------
    spectrum : Spectrum
        Eigenpairs (n vertices).
    vertices : array_like of int, shape (L,)
        The landmarks on this shape, in the order shared with the other shape.
    n_energies : int, default 100
    every : int, default 5

    Returns
    -------
    ndarray, shape (n, L · ⌈n_energies / every⌉)
        Landmark-major columns.
    """
    vertices = np.asarray(vertices, dtype=np.int64)
    energies, sigma = wks_energies(spectrum, n_energies)
    energies = energies[::every]
    keep = ~spectrum.zero_mask
    log_values = np.log(spectrum.values[keep])
    vectors = spectrum.vectors[:, keep]
    coefficients = np.exp(-((energies[:, None] - log_values[None]) ** 2) / (2 * sigma**2))
    coefficients /= coefficients.sum(axis=1, keepdims=True)  # (E, K)
    weights = vectors[vertices][:, None, :] * coefficients[None]  # (L, E, K)
    return vectors @ weights.reshape(-1, len(log_values)).T
