"""Hierarchical subspace iteration: the same pairs as the block Lanczos, and its hierarchy."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

import albo
from albo.hierarchy import build_hierarchy
from albo.spectrum import SpectrumWarning, eigen
from shapes import cylinder, icosphere, two_spheres

#: Consecutive eigenvalues closer than this (relative) form one cluster.
CLUSTER_RTOL = 1e-6


def _clusters(values: np.ndarray) -> list[slice]:
    """Index ranges of the clusters of ascending ``values``, the one cut at the end dropped."""
    breaks = np.flatnonzero(np.diff(values) > CLUSTER_RTOL * np.abs(values[1:])) + 1
    edges = [0, *breaks.tolist(), len(values)]
    return [slice(a, b) for a, b in zip(edges[:-2], edges[1:-1], strict=True)]


def _largest_sine(mass: sp.spmatrix, first: np.ndarray, second: np.ndarray) -> float:
    """Sine of the largest principal angle between two M-orthonormal bases (n, c)."""
    remainder = second - first @ (first.T @ (mass @ second))
    return float(np.sqrt(max(np.linalg.eigvalsh(remainder.T @ (mass @ remainder)).max(), 0.0)))


def _same_answer(op, k: int, **options) -> albo.Spectrum:
    """Solve with both solvers, without any warning, and compare values and spaces."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpectrumWarning)
        reference = eigen(op, k=k, solver="block", **options)
        spectrum = eigen(op, k=k, solver="hierarchical", **options)
    assert spectrum.params["solver"] == "hierarchical"
    json.dumps(spectrum.params)  # the per-level record is saved with the spectrum
    assert spectrum.params["n_unconverged"] == 0
    assert spectrum.residuals.max() <= spectrum.params["tol"]
    zero = spectrum.params["n_zero"]
    assert zero == reference.params["n_zero"]
    np.testing.assert_allclose(
        spectrum.values[zero:], reference.values[zero:], rtol=1e-10, atol=0.0
    )
    mass = albo.as_operator(op).mass
    if options.get("boundary") != "dirichlet":  # the active rows are the whole mesh
        gram = spectrum.vectors.T @ (mass @ spectrum.vectors)
        assert np.abs(gram - np.eye(k)).max() <= 1e-12
    for cluster in _clusters(reference.values):
        sine = _largest_sine(mass, reference.vectors[:, cluster], spectrum.vectors[:, cluster])
        assert sine <= 1e-8, (cluster, sine)
    return spectrum


@pytest.mark.parametrize("shape", ["wolf", "horse"])
def test_the_bundled_shapes_have_the_block_solvers_pairs(request, shape):
    spectrum = _same_answer(albo.laplacian(request.getfixturevalue(shape)), 30)
    levels = spectrum.params["levels"]
    assert len(levels) >= 2 and levels[0]["size"] == spectrum.n
    assert levels[0]["iterations"] >= 1 and levels[-1]["iterations"] == 0
    assert {"solves", "rayleigh_ritz", "factorization"} <= levels[0]["seconds"].keys()


def test_the_anisotropic_operator_at_alpha_100(wolf):
    _same_answer(albo.anisotropic_laplacian(wolf, alpha=100.0), 30)


def test_kim_and_dirichlet(wolf):
    _same_answer(albo.kim_laplacian(wolf, alpha=10.0), 20)
    mesh = cylinder(nu=60, nh=40)
    spectrum = _same_answer(albo.laplacian(mesh), 20, boundary="dirichlet", mesh=mesh)
    assert spectrum.params["n_zero"] == 0
    assert np.all(spectrum.vectors[mesh.boundary_edges.reshape(-1)] == 0.0)


def test_the_icosphere_multiplicities_are_exact():
    """The icosahedral symmetry's multiple eigenvalues come out multiple to rounding.

    l = 1 and l = 2 keep their 3 and 5 (the symmetry group's irreducible representations
    of those sizes); l = 3 splits into 3 + 4, l = 4 into 4 + 5 (k = 36 covers l ≤ 5).
    """
    mesh = icosphere(subdivisions=4)
    spectrum = _same_answer(albo.laplacian(mesh), 36)
    clusters = _clusters(spectrum.values)
    sizes = [cluster.stop - cluster.start for cluster in clusters]
    assert sizes[:3] == [1, 3, 5] and max(sizes) >= 4
    for cluster in clusters:
        values = spectrum.values[cluster]
        assert np.ptp(values) <= 1e-10 * values.mean()


def test_two_components_keep_both_null_vectors():
    mesh = two_spheres(subdivisions=4)
    op = albo.laplacian(mesh)
    with pytest.warns(SpectrumWarning, match="2 connected components"):
        spectrum = eigen(op, k=12, solver="hierarchical")
    with pytest.warns(SpectrumWarning, match="2 connected components"):
        reference = eigen(op, k=12, solver="block")
    assert spectrum.params["n_zero"] == 2 and spectrum.params["n_unconverged"] == 0
    np.testing.assert_allclose(spectrum.values[2:], reference.values[2:], rtol=1e-10)


def test_prolongations_are_partitions_of_unity_and_keep_the_null_space(horse):
    op = albo.laplacian(horse)
    levels = build_hierarchy(op.stiffness, op.mass, keep=60)
    assert len(levels) >= 2
    for fine, coarse in zip(levels[:-1], levels[1:], strict=True):
        prolongation = fine.prolongation
        assert prolongation.shape == (fine.size, coarse.size)
        assert prolongation.data.min() >= 0.0
        np.testing.assert_allclose(np.asarray(prolongation.sum(axis=1)).ravel(), 1.0, atol=1e-14)
        ones = np.ones(coarse.size)
        np.testing.assert_allclose(prolongation @ ones, 1.0, atol=1e-14)
        # the Galerkin S annihilates the coarse constant as the fine S does the fine one
        scale = abs(coarse.stiffness).sum(axis=1).max()
        assert np.abs(coarse.stiffness @ ones).max() <= 1e-12 * scale
        # PᵀMP is the coarse mass: symmetric, with the fine total mass
        assert abs(coarse.mass - coarse.mass.T).max() == 0.0
        assert ones @ coarse.mass @ ones == pytest.approx(op.mass.sum(), rel=1e-12)
    assert levels[-1].prolongation is None


def test_unknown_solver_names_the_choices(wolf):
    with pytest.raises(ValueError, match="'hierarchical'"):
        eigen(albo.laplacian(wolf), k=5, solver="multigrid")


def test_the_filter_degree_is_capped_by_its_gain():
    """Degree 3 near the cutoff; lower where T_3 would amplify the lowest pair past 1e8."""
    from albo.subspace import FILTER_DEGREE, FILTER_GAIN, _filter_degree

    assert _filter_degree(2.0) == FILTER_DEGREE
    for top in (300.0, 3e3, 3e5):
        degree = _filter_degree(top)
        assert np.cosh(degree * np.arccosh(top)) <= FILTER_GAIN or degree == 1
        assert degree == 1 or np.cosh((degree + 1) * np.arccosh(top)) > FILTER_GAIN
    assert _filter_degree(3e5) == 1
