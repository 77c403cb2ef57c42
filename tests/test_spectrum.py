"""Eigenpairs: analytic sphere spectrum, residuals, SciPy agreement, components, boundaries."""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse.linalg as sla
from threadpoolctl import threadpool_info, threadpool_limits

import albo
from albo.factorization import available_backends
from albo.spectrum import Spectrum, SpectrumWarning, eigen
from albo.validation import MeshWarning
from shapes import icosphere, two_spheres


def _m_orthonormality_error(spectrum: Spectrum, mass) -> float:
    gram = spectrum.vectors.T @ (mass @ spectrum.vectors)
    return float(np.abs(gram - np.eye(spectrum.k)).max())


def _scipy_residuals(op, values, vectors) -> np.ndarray:
    """Independent recomputation of the relative residual, ‖Sφ − λMφ‖ / (‖Sφ‖ + |λ|‖Mφ‖)."""
    s_phi = op.stiffness @ vectors
    m_phi = op.mass @ vectors
    numerator = np.linalg.norm(s_phi - m_phi * values, axis=0)
    return numerator / (
        np.linalg.norm(s_phi, axis=0) + np.abs(values) * np.linalg.norm(m_phi, axis=0)
    )


@pytest.fixture(scope="module")
def wolf_operators(wolf):
    return {0.0: albo.laplacian(wolf), 10.0: albo.anisotropic_laplacian(wolf, alpha=10.0)}


@pytest.fixture(scope="module")
def wolf_spectra(wolf_operators):
    return {alpha: eigen(op, k=60) for alpha, op in wolf_operators.items()}


@pytest.mark.parametrize("radius", [1.0, 1e3])
def test_icosphere_spectrum_is_spherical_harmonics(radius):
    mesh = icosphere(subdivisions=5, radius=radius)
    op = albo.laplacian(mesh)
    spectrum = eigen(op, k=36)
    degree = np.repeat(np.arange(6), 2 * np.arange(6) + 1)
    exact = degree * (degree + 1) / radius**2
    assert abs(spectrum.values[0]) <= 1e-8 * spectrum.values[1]
    # every group l = 1..5 has exactly 2l+1 eigenvalues within 1 % of l(l+1)/R²
    np.testing.assert_allclose(spectrum.values[1:], exact[1:], rtol=1e-2)
    assert spectrum.residuals.max() <= 1e-8
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10
    assert spectrum.params["n_zero"] == 1


@pytest.mark.parametrize("alpha", [0.0, 10.0])
def test_matches_scipy_eigsh_on_wolf(wolf_operators, wolf_spectra, alpha):
    op, spectrum = wolf_operators[alpha], wolf_spectra[alpha]
    reference = sla.eigsh(op.stiffness, k=spectrum.k, M=op.mass, sigma=-0.01)[0]
    reference.sort()
    np.testing.assert_allclose(spectrum.values[1:], reference[1:], rtol=1e-8)
    assert abs(spectrum.values[0]) <= 1e-8 * reference[1]
    assert spectrum.residuals.max() <= 1e-8
    assert _scipy_residuals(op, spectrum.values[1:], spectrum.vectors[:, 1:]).max() <= 1e-8
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10


@pytest.mark.parametrize("build", ["fem_mass", "kim"])
def test_consistent_mass_and_kim_operator_match_scipy(wolf, build):
    """Non-diagonal (consistent FEM) mass and the Kim et al. operator go through the same path."""
    if build == "fem_mass":
        op = albo.laplacian(wolf, mass="fem")
    else:
        op = albo.kim_laplacian(wolf, alpha=10.0)
    spectrum = eigen(op, k=20)
    reference = np.sort(sla.eigsh(op.stiffness, k=20, M=op.mass, sigma=-0.01)[0])
    np.testing.assert_allclose(spectrum.values[1:], reference[1:], rtol=1e-8)
    assert spectrum.residuals.max() <= 1e-8
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10


@pytest.mark.parametrize(("mesh_name", "k"), [("wolf", 3), ("horse", 8)])
def test_few_pairs_on_a_fine_mesh_meet_the_residual_tolerance(request, mesh_name, k):
    """At small k the Krylov residual of a Ritz pair understates its true residual (S − σM
    amplifies the residual direction): the solver must check the true one (it returned 4e-8
    for wolf0, k = 3, and 5e-8 for horse0, k = 8, with the Krylov test alone)."""
    op = albo.laplacian(request.getfixturevalue(mesh_name))
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpectrumWarning)
        spectrum = eigen(op, k=k)
    assert spectrum.params["solver"] == "block"
    assert _scipy_residuals(op, spectrum.values[1:], spectrum.vectors[:, 1:]).max() <= 1e-8
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10


@pytest.mark.parametrize("alpha", [0.0, 10.0])
def test_zero_pair_is_as_accurate_as_the_exact_constant_vector(horse, alpha):
    """The zero pair's residual is measured against |σ|‖Mφ‖, so ε-sized traces of high
    eigenvectors count λ_max/|σ| times over; the solver refines it to within a small factor
    of the floor set by the exact null vector 1/√(1ᵀM1) in floating point (without the
    refinement, horse0: 5–7× the floor)."""
    op = albo.laplacian(horse) if alpha == 0 else albo.anisotropic_laplacian(horse, alpha=alpha)
    constant = np.full(horse.n_vertices, 1.0 / np.sqrt(op.mass.sum()))
    spectrum = eigen(op, k=20)
    sigma = spectrum.params["sigma"]
    s_constant = op.stiffness @ constant
    floor = np.linalg.norm(s_constant) / (
        np.linalg.norm(s_constant) + abs(sigma) * np.linalg.norm(op.mass @ constant)
    )
    assert spectrum.params["n_zero"] == 1
    assert spectrum.residuals[0] <= 4.0 * floor
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10


def test_zero_pair_at_its_floating_point_floor_is_not_reported(horse, monkeypatch):
    """With tol below what the exact null vector reaches in floating point (horse0: its
    residual is 1.4e-10), the zero pair cannot meet tol; it is reported only when it is
    more than ZERO_FLOOR_FACTOR times that floor (on a 164k-vertex mesh the floor is
    1.8e-9, so a fine enough mesh would otherwise warn at the default tol)."""
    op = albo.laplacian(horse)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpectrumWarning)
        spectrum = eigen(op, k=20, tol=1e-10)
    floor = spectrum.params["zero_residual_floor"]
    assert spectrum.residuals[0] > 1e-10, "the case must be one where the zero pair misses tol"
    assert floor > 0 and spectrum.residuals[0] <= albo.spectrum.ZERO_FLOOR_FACTOR * floor
    assert spectrum.residuals[1:].max() <= 1e-10
    monkeypatch.setattr(albo.spectrum, "ZERO_FLOOR_FACTOR", 1.0)
    with pytest.warns(SpectrumWarning, match="1 eigenpair.*at index 0"):
        eigen(op, k=20, tol=1e-10)


def test_null_vector_floor_is_only_taken_from_true_null_vectors(wolf_operators):
    from albo.spectrum import _null_space

    op = wolf_operators[0.0]
    labels, components = np.zeros(op.stiffness.shape[0], dtype=int), np.array([0])
    sigma = albo.spectrum.shift_for(op.stiffness, op.mass)
    null, floor = _null_space(op.stiffness, op.mass, labels, components, sigma)
    assert 0 < floor < 1e-9  # wolf0: 3.5e-11
    assert null.shape == (op.stiffness.shape[0], 1)
    shifted = op.stiffness + 1e-3 * op.mass  # constants are no longer in the null space
    assert _null_space(shifted, op.mass, labels, components, sigma) == (None, 0.0)
    assert _null_space(op.stiffness, op.mass, labels, components[:0], sigma) == (None, 0.0)


def test_many_pairs_use_a_wider_block_and_match_scipy(wolf_operators):
    """k = 200 runs the block solver with 12-column blocks (more pairs, wider blocks)."""
    from albo.lanczos import BLOCK_SIZE, block_width

    assert block_width(200) > BLOCK_SIZE
    op = wolf_operators[0.0]
    spectrum = eigen(op, k=200)
    assert spectrum.params["solver"] == "block"
    reference = np.sort(sla.eigsh(op.stiffness, k=200, M=op.mass, sigma=-0.01)[0])
    np.testing.assert_allclose(spectrum.values[1:], reference[1:], rtol=1e-8)
    assert _scipy_residuals(op, spectrum.values[1:], spectrum.vectors[:, 1:]).max() <= 1e-8
    assert _m_orthonormality_error(spectrum, op.mass) <= 1e-10


def test_eigenvectors_are_eigenvectors_of_the_pencil(wolf_operators, wolf_spectra):
    """Φ diagonalizes both S and M: ΦᵀSΦ = Λ (independent of the residual definition)."""
    op, spectrum = wolf_operators[10.0], wolf_spectra[10.0]
    projected = spectrum.vectors.T @ (op.stiffness @ spectrum.vectors)
    scale = spectrum.values.max()
    assert np.abs(projected - np.diag(spectrum.values)).max() <= 1e-9 * scale


def test_solvers_and_factorizations_agree(wolf_operators, wolf_spectra):
    op, spectrum = wolf_operators[10.0], wolf_spectra[10.0]
    for kwargs in ({"solver": "arpack"}, {"factorization": "scipy"}):
        other = eigen(op, k=spectrum.k, **kwargs)
        np.testing.assert_allclose(other.values[1:], spectrum.values[1:], rtol=1e-9)
    assert spectrum.params["solver"] == "block"


def test_block_solver_matches_dense_lapack(shared_data):
    mesh = albo.load_mesh(shared_data / "classic" / "decimated-knight.off")
    op = albo.laplacian(mesh)
    block = eigen(op, k=40, solver="block")
    dense = scipy.linalg.eigh(op.stiffness.toarray(), op.mass.toarray(), subset_by_index=[0, 39])[0]
    np.testing.assert_allclose(block.values[1:], dense[1:], rtol=1e-9)
    assert eigen(op, k=40, solver="dense").params["solver"] == "dense"


def test_large_residuals_are_reported(shared_data):
    mesh = albo.load_mesh(shared_data / "classic" / "decimated-knight.off")
    with pytest.warns(SpectrumWarning, match="relative residual above tol"):
        spectrum = eigen(albo.laplacian(mesh), k=10, tol=1e-18)
    assert spectrum.residuals.max() > 1e-18


def test_solver_runs_on_one_blas_thread_and_restores_the_setting(monkeypatch, wolf_operators):
    import albo.spectrum as spectrum_module

    def blas_threads() -> list[int]:
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen: list[int] = []
    finalize = spectrum_module._finalize

    def recording_finalize(*args):
        seen.extend(blas_threads())
        return finalize(*args)

    monkeypatch.setattr(spectrum_module, "_finalize", recording_finalize)
    with threadpool_limits(limits=2, user_api="blas"):
        before = blas_threads()
        eigen(wolf_operators[0.0], k=5)
        assert blas_threads() == before
    assert seen and set(seen) == {1}


def test_deterministic(wolf_operators, wolf_spectra):
    again = eigen(wolf_operators[10.0], k=60)
    assert np.array_equal(again.values, wolf_spectra[10.0].values)
    assert np.array_equal(again.vectors, wolf_spectra[10.0].vectors)


def test_largest_magnitude_entry_of_every_eigenvector_is_positive(wolf_spectra):
    for spectrum in wolf_spectra.values():
        vectors = spectrum.vectors
        assert np.array_equal(np.abs(vectors).max(axis=0), vectors.max(axis=0))


def test_two_components_give_two_zero_eigenvalues_and_a_warning():
    mesh = two_spheres(subdivisions=3)
    with pytest.warns(SpectrumWarning, match=r"2 connected components.*component 1: 642 vertices"):
        spectrum = eigen(albo.laplacian(mesh), k=10)
    assert spectrum.params["n_zero"] == 2
    assert np.all(np.abs(spectrum.values[:2]) <= 1e-8 * spectrum.values[2])
    assert spectrum.values[2] == pytest.approx(2.0, rel=2e-2)
    # each zero eigenvector is constant on each component: it lies in span(1_A, 1_B)
    labels = mesh.component_labels
    indicator = np.stack([labels == 0, labels == 1], axis=1).astype(float)
    coefficients = np.linalg.lstsq(indicator, spectrum.vectors[:, :2], rcond=None)[0]
    assert np.abs(indicator @ coefficients - spectrum.vectors[:, :2]).max() <= 1e-8


def test_single_component_does_not_warn(wolf_operators):
    with warnings.catch_warnings():
        warnings.simplefilter("error", SpectrumWarning)
        eigen(wolf_operators[0.0], k=10)


@pytest.fixture(scope="module")
def camelhead(shared_data):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        mesh = albo.load_mesh(shared_data / "classic" / "camelhead.off")
    return mesh, albo.laplacian(mesh)


def test_camelhead_neumann_has_a_zero_eigenvalue(camelhead):
    mesh, op = camelhead
    spectrum = eigen(op, k=20)
    assert abs(spectrum.values[0]) <= 1e-8 * spectrum.values[1]
    assert np.ptp(spectrum.vectors[:, 0]) <= 1e-8 * np.abs(spectrum.vectors[:, 0]).max()
    assert spectrum.residuals.max() <= 1e-8


def test_camelhead_dirichlet_has_no_zero_eigenvalue_and_vanishes_on_boundary(camelhead):
    mesh, op = camelhead
    neumann = eigen(op, k=20)
    dirichlet = eigen(op, k=20, boundary="dirichlet", mesh=mesh)
    boundary = np.unique(mesh.boundary_edges)
    assert boundary.size > 0
    assert dirichlet.params["n_zero"] == 0
    assert dirichlet.values[0] > 0.1 * neumann.values[1]
    assert np.all(dirichlet.vectors[boundary] == 0.0)
    assert dirichlet.residuals.max() <= 1e-8
    assert _m_orthonormality_error(dirichlet, op.mass) <= 1e-10
    # Dirichlet eigenvalues interlace above the Neumann ones (min-max on a subspace)
    assert np.all(dirichlet.values >= neumann.values * (1 - 1e-10))
    # same values through explicit boundary indices and against SciPy on the interior block
    explicit = eigen(op, k=8, boundary="dirichlet", boundary_vertices=boundary)
    np.testing.assert_allclose(explicit.values, dirichlet.values[:8], rtol=1e-10)
    interior = np.setdiff1d(np.arange(mesh.n_vertices), boundary)
    reference = sla.eigsh(
        op.stiffness[interior][:, interior], k=20, M=op.mass[interior][:, interior], sigma=-0.01
    )[0]
    np.testing.assert_allclose(dirichlet.values, np.sort(reference), rtol=1e-8)


def test_save_load_roundtrip(tmp_path, wolf_spectra):
    spectrum = wolf_spectra[10.0]
    path = tmp_path / "spec.npz"
    spectrum.save(path)
    loaded = Spectrum.load(path)
    assert np.array_equal(loaded.values, spectrum.values)
    assert np.array_equal(loaded.vectors, spectrum.vectors)
    assert np.array_equal(loaded.residuals, spectrum.residuals)
    assert loaded.params == spectrum.params
    assert loaded.params["operator"]["alpha"] == 10.0


def test_head_keeps_the_first_pairs(wolf_spectra):
    head = wolf_spectra[0.0].head(5)
    assert head.k == 5
    assert np.array_equal(head.vectors, wolf_spectra[0.0].vectors[:, :5])
    with pytest.raises(ValueError, match="k must be in"):
        wolf_spectra[0.0].head(0)


def test_head_recounts_the_unconverged_pairs(wolf_spectra):
    spectrum = wolf_spectra[0.0]
    residuals = np.array(spectrum.residuals)
    residuals[40] = 1.0  # one pair beyond the head misses tol
    params = dict(spectrum.params, n_unconverged=1)
    damaged = Spectrum(spectrum.values, spectrum.vectors, residuals, params)
    assert damaged.head(40).params["n_unconverged"] == 0
    assert damaged.head(41).params["n_unconverged"] == 1
    assert damaged.head(1).params["n_expected_zero"] == 1


def test_pairs_are_the_same_when_the_basis_cannot_shrink_in_place(wolf_operators, wolf_spectra):
    """The solver returns its Ritz vectors by shrinking the basis buffer in place, which
    NumPy refuses while anything else references the buffer (a debugger, a profiler):
    then the vectors are copied out instead, with the same result."""
    held = []

    def hold_the_basis_buffer(frame, event, arg):
        if frame.f_code.co_name == "block_lanczos" and "storage" in frame.f_locals:
            held.append(frame.f_locals["storage"])
        return hold_the_basis_buffer

    sys.settrace(hold_the_basis_buffer)
    try:
        spectrum = eigen(wolf_operators[10.0], k=60)
    finally:
        sys.settrace(None)
    assert held, "the tracer must have seen the solver's buffer"
    expected = wolf_spectra[10.0]
    np.testing.assert_array_equal(spectrum.values, expected.values)
    np.testing.assert_array_equal(spectrum.vectors, expected.vectors)


def test_spectrum_copies_writeable_arrays_and_shares_read_only_ones(wolf_spectra):
    computed = wolf_spectra[0.0]
    assert not computed.vectors.flags.writeable
    vectors = np.array(computed.vectors)
    made = Spectrum(computed.values, vectors, computed.residuals)
    assert vectors.flags.writeable, "the caller's array must not be frozen"
    vectors[0, 0] += 1.0
    assert made.vectors[0, 0] == computed.vectors[0, 0], "a writeable input must be copied"
    assert not made.vectors.flags.writeable
    shared = Spectrum(computed.values, computed.vectors, computed.residuals)
    assert np.shares_memory(shared.vectors, computed.vectors)


def test_bad_input_is_rejected(wolf, wolf_operators):
    op = wolf_operators[0.0]
    with pytest.raises(ValueError, match="k must be an integer"):
        eigen(op, k=wolf.n_vertices + 1)
    with pytest.raises(ValueError, match="sigma must be negative"):
        eigen(op, k=5, sigma=0.0)
    with pytest.raises(ValueError, match="needs the boundary"):
        eigen(op, k=5, boundary="dirichlet")
    with pytest.raises(ValueError, match="no boundary vertex"):
        eigen(op, k=5, boundary="dirichlet", mesh=wolf)
    with pytest.raises(ValueError, match="boundary must be"):
        eigen(op, k=5, boundary="robin")
    broken = op.stiffness.copy()
    broken.data[0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        eigen((broken, op.mass), k=5)
    massless = op.mass.copy()
    massless.data[:] = 0.0
    with pytest.raises(ValueError, match="non-positive diagonal"):
        eigen((op.stiffness, massless), k=5)
    with pytest.raises(TypeError, match="Operator"):
        eigen(op.stiffness, k=5)


def test_indefinite_stiffness_is_reported(wolf_operators):
    op = wolf_operators[0.0]
    with pytest.raises(ValueError, match="cannot choose a shift"):
        eigen((-op.stiffness, op.mass), k=5)
    for factorization in available_backends():  # every one this installation has
        with pytest.raises(ValueError, match="not positive definite"):
            eigen((-op.stiffness, op.mass), k=5, sigma=-0.01, factorization=factorization)


def test_cli_spectrum_writes_a_loadable_file(tmp_path, capsys):
    from albo.cli import main

    output = tmp_path / "spec.npz"
    assert main(["spectrum", "sample:wolf", "--operator", "lb", "-k", "12", "-o", str(output)]) == 0
    assert "max residual" in capsys.readouterr().out
    spectrum = Spectrum.load(output)
    assert spectrum.k == 12 and spectrum.params["operator"]["kind"] == "lb"
    reference = eigen(albo.laplacian(albo.datasets.sample("wolf")), k=12)
    np.testing.assert_allclose(spectrum.values[1:], reference.values[1:], rtol=1e-10)


def test_cli_spectrum_reports_bad_k(tmp_path, capsys):
    from albo.cli import main

    # refused by the option's own check, before the mesh is read (a usage error, exit 2)
    with pytest.raises(SystemExit) as exit_info:
        main(["spectrum", "sample:wolf", "-k", "0", "-o", str(tmp_path / "s.npz")])
    assert exit_info.value.code == 2
    assert "argument -k: must be at least 1, got '0'" in capsys.readouterr().err
    assert not (tmp_path / "s.npz").exists()


def test_factorize_lives_in_linalg_only():
    import albo.linalg

    assert not hasattr(albo.spectrum, "factorize")
    assert albo.spectrum.shift_for is albo.linalg.shift_for
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        albo.spectrum.nothing  # noqa: B018


def test_loading_a_batch_result_as_a_spectrum_points_to_load_result(tmp_path):
    np.savez(tmp_path / "wolf0.npz", values=np.arange(3.0))
    with pytest.raises(ValueError, match=r"missing \['params'.*\]$"):
        Spectrum.load(tmp_path / "wolf0.npz")
    (tmp_path / "wolf0.json").write_text("{}")
    with pytest.raises(ValueError, match="albo.batch.load_result"):
        Spectrum.load(tmp_path / "wolf0.npz")
