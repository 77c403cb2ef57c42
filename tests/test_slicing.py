"""Spectrum slicing: inertia counts, the merge of overlapping slices, agreement with SciPy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from threadpoolctl import threadpool_limits

import albo
from albo.linalg import shift_for
from albo.slicing import (
    AUTO_MIN_PAIRS,
    OVERLAP,
    SliceResult,
    SlicingError,
    can_fork,
    inertia_factor,
    merge_slices,
    plan_ranges,
    slice_plan,
    solve_sliced,
)
from albo.threads import usable_cpus
from shapes import icosphere

cholesky = pytest.importorskip("sksparse.cholmod").cholesky


def _jittered_icosphere(subdivisions: int, scale: float = 0.1) -> albo.Mesh:
    """An icosphere whose vertices moved by ``scale`` × the mean edge length (seeded)."""
    mesh = icosphere(subdivisions=subdivisions)
    edge = np.linalg.norm(mesh.vertices[mesh.faces[:, 0]] - mesh.vertices[mesh.faces[:, 1]], axis=1)
    noise = np.random.default_rng(7).standard_normal(mesh.vertices.shape)
    return albo.Mesh(mesh.vertices + scale * edge.mean() * noise, mesh.faces, name="jittered")


def _scipy_values(op, k: int) -> np.ndarray:
    """SciPy's ARPACK in shift-invert mode (σ = −0.01) with a CHOLMOD factor as OPinv."""
    n = op.stiffness.shape[0]
    solve = cholesky(sp.csc_matrix(op.stiffness + 0.01 * op.mass)).solve_A
    inverse = sla.LinearOperator((n, n), matvec=solve, matmat=solve, dtype=np.float64)
    with threadpool_limits(limits=1, user_api="blas"):
        values = sla.eigsh(
            op.stiffness, k=k, M=op.mass, sigma=-0.01, OPinv=inverse, return_eigenvectors=False
        )
    return np.sort(values)


def _sliced(op, k: int, slices: int, workers: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (Rayleigh quotients) and eigenvectors from :func:`solve_sliced`."""
    stiffness, mass = op.stiffness.tocsr(), op.mass.tocsr()
    sigma = shift_for(stiffness, mass)
    with threadpool_limits(limits=1, user_api="blas"):
        vectors, _ = solve_sliced(
            stiffness, mass, k, sigma, 1e-8, "auto", slices=slices, workers=workers
        )
    values = np.einsum("ij,ij->j", vectors, stiffness @ vectors)
    return values, np.array(vectors)


def _relative_residuals(op, values, vectors) -> np.ndarray:
    s_phi, m_phi = op.stiffness @ vectors, op.mass @ vectors
    numerator = np.linalg.norm(s_phi - m_phi * values, axis=0)
    return numerator / (
        np.linalg.norm(s_phi, axis=0) + np.abs(values) * np.linalg.norm(m_phi, axis=0)
    )


def test_ranges_cover_every_index_and_overlap_at_the_boundaries():
    assert plan_ranges(100, 1) == [(0, 100)]
    ranges = plan_ranges(100, 3)
    assert ranges == [(0, 33 + OVERLAP), (33 - OVERLAP, 67 + OVERLAP), (67 - OVERLAP, 100)]
    with pytest.raises(ValueError, match="at least"):
        plan_ranges(20, 2)


def test_inertia_counts_the_eigenvalues_below_the_shift():
    op = albo.laplacian(_jittered_icosphere(3))
    exact = scipy.linalg.eigh(op.stiffness.toarray(), op.mass.toarray(), eigvals_only=True)
    for tau in (0.5 * (exact[9] + exact[10]), 0.5 * (exact[40] + exact[41]), exact[100] * 1.001):
        _, negative = inertia_factor(op.stiffness - tau * op.mass)
        assert negative == np.count_nonzero(exact < tau)


def _result(lo: int, hi: int, values: np.ndarray) -> SliceResult:
    width = 2 * OVERLAP
    return SliceResult(lo, hi, 0, values[:width], values[-width:])


def test_merge_splits_at_the_widest_gap_of_the_overlap():
    values = np.arange(1.0, 41.0)
    values[18:22] = 19.0 + 1e-3 * np.arange(4)  # a cluster across the boundary at 20
    values[22:] += 5.0  # widest gap: between indices 21 and 22
    left, right = _result(0, 24, values[:24]), _result(16, 40, values[16:])
    right = SliceResult(16, 40, 24, right.first, right.last)  # right's pairs follow left's
    runs = merge_slices([left, right], 40)
    assert runs == [(0, 22), (24 + 22 - 16, 18)]
    assert sum(count for _, count in runs) == 40


def test_merge_refuses_slices_that_disagree_or_cannot_be_split():
    values = np.arange(1.0, 41.0)
    shifted = values.copy()
    shifted[16:] = values[17:].tolist() + [41.0]  # the right slice missed eigenvalue 16
    with pytest.raises(SlicingError, match="missed"):
        merge_slices([_result(0, 24, values[:24]), _result(16, 40, shifted[16:])], 40)
    flat = np.concatenate([np.arange(1.0, 17.0), np.full(8, 17.0), np.arange(25.0, 41.0)])
    with pytest.raises(SlicingError, match="no gap"):
        merge_slices([_result(0, 24, flat[:24]), _result(16, 40, flat[16:])], 40)


@pytest.mark.parametrize("jitter", [0.0, 0.1])
def test_boundary_inside_a_cluster_returns_each_eigenvalue_once(jitter):
    # Sphere harmonics: degree l has multiplicity 2l + 1 and indices l² … (l + 1)² − 1, so the
    # boundary round(64 / 2) = 32 of two slices falls inside the l = 5 cluster (25 … 35).
    op = albo.laplacian(_jittered_icosphere(4, jitter))
    k = 64
    values, vectors = _sliced(op, k, 2)
    reference = _scipy_values(op, k)
    np.testing.assert_allclose(values[1:], reference[1:], rtol=1e-8)
    assert abs(values[0]) <= 1e-8 * values[-1]
    assert np.all(_relative_residuals(op, values[1:], vectors[:, 1:]) <= 1e-8)
    gram = vectors.T @ (op.mass @ vectors)
    assert np.abs(gram - np.eye(k)).max() <= 1e-8  # no pair twice, none missing
    spectrum = albo.eigen(op, k=k, solver="block", slices=2)
    assert spectrum.params["slices"] == 2
    np.testing.assert_allclose(spectrum.values[1:], reference[1:], rtol=1e-8)
    assert spectrum.residuals.max() <= 1e-8
    degree = np.round((-1 + np.sqrt(1 + 4 * values / values[1] * 2)) / 2).astype(int)
    np.testing.assert_array_equal(np.bincount(degree), 2 * np.arange(8) + 1)


@pytest.mark.parametrize("sample", ["wolf", "horse"])
def test_sliced_eigen_matches_scipy(sample):
    op = albo.laplacian(albo.datasets.sample(sample))
    spectrum = albo.eigen(op, k=100, solver="block", slices=3)
    assert spectrum.params["slices"] == 3  # no fallback to one slice
    np.testing.assert_allclose(spectrum.values[1:], _scipy_values(op, 100)[1:], rtol=1e-8)
    assert spectrum.residuals.max() <= 1e-8
    assert spectrum.params["n_zero"] == 1
    assert _relative_residuals(op, spectrum.values[1:], spectrum.vectors[:, 1:]).max() <= 1e-8


def test_forked_slices_give_the_same_bits_as_slices_in_turn(monkeypatch):
    op = albo.laplacian(albo.datasets.sample("wolf"))
    forked = albo.eigen(op, k=80, solver="block", slices=3)
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # one usable CPU: the slices run in turn
    assert slice_plan(3, 80, zero_pairs=1, factorization="auto") == (3, 1)
    serial = albo.eigen(op, k=80, solver="block", slices=3)
    np.testing.assert_array_equal(serial.vectors, forked.vectors)
    np.testing.assert_array_equal(serial.values, forked.values)


def test_slices_that_do_not_fit_fall_back_to_one_slice(monkeypatch):
    op = albo.laplacian(albo.datasets.sample("wolf"))
    single = albo.eigen(op, k=60, solver="block", slices=1)
    monkeypatch.setattr(albo.slicing, "MATCH_RTOL", -1.0)  # every overlap "disagrees"
    fallback = albo.eigen(op, k=60, solver="block", slices=2)
    assert fallback.params["slices"] == 1
    np.testing.assert_array_equal(fallback.vectors, single.vectors)


def test_slice_plan(monkeypatch):
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    assert slice_plan("auto", AUTO_MIN_PAIRS - 1, zero_pairs=1, factorization="auto") == (1, 1)
    assert slice_plan("auto", AUTO_MIN_PAIRS, zero_pairs=1, factorization="auto") == (1, 1)
    assert slice_plan("auto", 300, zero_pairs=1, factorization="scipy") == (1, 1)
    assert slice_plan(4, 40, zero_pairs=1, factorization="auto") == (2, 1)  # 16 pairs a slice
    assert slice_plan(2, 100, zero_pairs=50, factorization="auto") == (1, 1)  # zeros in slice 0
    for bad in (0, -1, 1.5, True, "two"):
        with pytest.raises(ValueError, match="slices must be"):
            slice_plan(bad, 100, zero_pairs=1, factorization="auto")
    with pytest.raises(ValueError, match="needs CHOLMOD"):
        slice_plan(2, 100, zero_pairs=1, factorization="scipy")
    monkeypatch.delenv("OMP_NUM_THREADS")
    two = (2, 2) if usable_cpus() >= 2 and can_fork() else (1, 1)
    assert slice_plan("auto", 300, zero_pairs=1, factorization="auto") == two
    assert slice_plan("auto", 100, zero_pairs=1, factorization="auto") == (1, 1)


def test_a_wrong_eigenvalue_estimate_only_moves_the_shifts():
    # Weyl's law reads the area from M; S × 6 puts every eigenvalue 6 times above it.
    op = albo.laplacian(albo.datasets.sample("wolf"))
    spectrum = albo.eigen((6.0 * op.stiffness, op.mass), k=60, solver="block", slices=2)
    assert spectrum.params["slices"] == 2
    np.testing.assert_allclose(spectrum.values[1:], 6.0 * _scipy_values(op, 60)[1:], rtol=1e-8)
