"""Heat diffusion: conservation, spectral vs implicit Euler, kernel, anisotropic spreading."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import trimesh
from scipy.sparse.csgraph import dijkstra

import albo
from albo.diffusion import heat_diffusion, heat_kernel
from albo.spectrum import eigen


@pytest.fixture(scope="module")
def wolf_op(wolf):
    return albo.laplacian(wolf)


@pytest.fixture(scope="module")
def wolf_spectrum(wolf_op):
    return eigen(wolf_op, k=200)


def _point_source(op, vertex: int) -> np.ndarray:
    """Unit total heat at one vertex: u₀ = e_v / M_vv."""
    u0 = np.zeros(op.n)
    u0[vertex] = 1.0 / op.mass.diagonal()[vertex]
    return u0


def _m_norm(op, u: np.ndarray) -> float:
    return float(np.sqrt(u @ (op.mass @ u)))


@pytest.mark.filterwarnings("ignore::albo.diffusion.DiffusionWarning")  # few steps on purpose
@pytest.mark.parametrize("method", ["spectral", "implicit"])
def test_total_heat_is_conserved(wolf_op, wolf_spectrum, method):
    u0 = np.random.default_rng(1).random((wolf_op.n, 2))
    times = wolf_spectrum.params["k"] / wolf_spectrum.values[-1] * np.array([0.5, 5.0, 50.0])
    u = heat_diffusion(wolf_op, u0, times, method=method, spectrum=wolf_spectrum, steps=4)
    assert u.shape == (3, wolf_op.n, 2)
    area = np.asarray(wolf_op.mass.sum(axis=0)).ravel()  # 1ᵀM
    totals = np.einsum("n,tnc->tc", area, u)
    np.testing.assert_allclose(totals, np.tile(area @ u0, (3, 1)), rtol=1e-10)


def test_heat_decays_towards_the_mean(wolf_op, wolf_spectrum):
    """At t ≫ 1/λ₁ the temperature is the area-weighted mean of u₀ everywhere."""
    u0 = np.random.default_rng(2).random(wolf_op.n)
    mean = (wolf_op.mass @ u0).sum() / wolf_op.mass.sum()
    late = 40.0 / wolf_spectrum.values[1]
    for method in ("spectral", "implicit"):
        u = heat_diffusion(wolf_op, u0, late, method=method, spectrum=wolf_spectrum, steps=20)
        np.testing.assert_allclose(u, mean, rtol=1e-6)


def test_spectral_and_implicit_euler_agree_at_small_time(wolf_op, wolf_spectrum):
    u0 = _point_source(wolf_op, 100)
    small = 10.0 / wolf_spectrum.values[-1]
    spectral = heat_diffusion(wolf_op, u0, small, spectrum=wolf_spectrum)
    implicit = heat_diffusion(wolf_op, u0, small, method="implicit", steps=1000)
    assert _m_norm(wolf_op, spectral - implicit) <= 0.02 * _m_norm(wolf_op, implicit)
    # the heat has moved: it is no longer a point source, and it stays positive
    assert implicit[100] < 0.5 * u0[100]
    assert implicit.min() >= 0.0


def test_heat_kernel_is_diffusion_of_a_point_source(wolf_op, wolf_spectrum):
    t = 3.0 / wolf_spectrum.values[20]
    kernel = heat_kernel(wolf_spectrum, t, np.array([7, 100]))
    assert kernel.shape == (wolf_op.n, 2)
    for column, source in enumerate((7, 100)):
        u = heat_diffusion(wolf_op, _point_source(wolf_op, source), t, spectrum=wolf_spectrum)
        np.testing.assert_allclose(kernel[:, column], u, rtol=1e-10, atol=1e-14 * u.max())
    # symmetry k_t(x, y) = k_t(y, x)
    assert kernel[100, 0] == pytest.approx(kernel[7, 1], rel=1e-12)
    several = heat_kernel(wolf_spectrum, [t, 2 * t], 7)
    assert several.shape == (2, wolf_op.n)
    np.testing.assert_allclose(several[0], kernel[:, 0], rtol=1e-12)


def _leg_source(mesh: albo.Mesh) -> int:
    """A vertex 25 units (≈ 13 % of the height) above the lowest hoof, on the same leg.

    The hoof is the vertex of minimum z (z is up in TOSCA horse0); among vertices
    at height 20-30 above it we take the one geodesically nearest to the hoof
    (Dijkstra along edges), which is on the same leg.
    """
    hoof = int(np.argmin(mesh.vertices[:, 2]))
    edges = mesh.edges
    graph = sp.csr_matrix(
        (mesh.edge_lengths, (edges[:, 0], edges[:, 1])), shape=(mesh.n_vertices,) * 2
    )
    distance = dijkstra(graph, directed=False, indices=hoof)
    height = mesh.vertices[:, 2] - mesh.vertices[hoof, 2]
    band = np.flatnonzero((height > 20.0) & (height < 30.0))
    return int(band[np.argmin(distance[band])])


def _principal_moments(mesh: albo.Mesh, op, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (descending) and axes of the covariance of positions weighted by heat."""
    weights = np.clip(u, 0.0, None) * op.mass.diagonal()
    weights /= weights.sum()
    centred = mesh.vertices - weights @ mesh.vertices
    covariance = (centred * weights[:, None]).T @ centred
    moments, axes = np.linalg.eigh(covariance)
    return moments[::-1], axes[:, ::-1]


@pytest.mark.filterwarnings("ignore::albo.diffusion.DiffusionWarning")  # few steps on purpose
def test_anisotropic_heat_spreads_along_the_horse_leg(horse):
    source = _leg_source(horse)
    ratios = {}
    for alpha in (0.0, 10.0):
        op = albo.laplacian(horse) if alpha == 0 else albo.anisotropic_laplacian(horse, alpha=alpha)
        u = heat_diffusion(op, _point_source(op, source), 20.0, method="implicit", steps=10)
        moments, axes = _principal_moments(horse, op, u)
        # the main axis of the heat blob is the leg (roughly vertical)
        assert abs(axes[2, 0]) > 0.8
        ratios[alpha] = moments[0] / moments[1]
    assert ratios[0.0] > 1.5
    assert ratios[10.0] > 1.2 * ratios[0.0]


def test_bad_input_is_rejected(wolf_op, wolf_spectrum):
    u0 = np.ones(wolf_op.n)
    with pytest.raises(ValueError, match="u0 must have shape"):
        heat_diffusion(wolf_op, u0[:-1], 1.0, spectrum=wolf_spectrum)
    with pytest.raises(ValueError, match="non-negative"):
        heat_diffusion(wolf_op, u0, -1.0, spectrum=wolf_spectrum)
    with pytest.raises(ValueError, match="NaN"):
        heat_diffusion(wolf_op, np.full(wolf_op.n, np.nan), 1.0, spectrum=wolf_spectrum)
    with pytest.raises(ValueError, match="method must be"):
        heat_diffusion(wolf_op, u0, 1.0, method="explicit")
    with pytest.raises(ValueError, match="steps must be"):
        heat_diffusion(wolf_op, u0, 1.0, method="implicit", steps=0)
    with pytest.raises(ValueError, match="sources must lie"):
        heat_kernel(wolf_spectrum, 1.0, wolf_op.n)
    with pytest.raises(TypeError, match="Operator"):
        heat_diffusion(u0, u0, 1.0)


@pytest.mark.filterwarnings("ignore::albo.diffusion.DiffusionWarning")  # few steps on purpose
def test_cli_heat_writes_colored_ply_with_the_temperature(tmp_path, wolf, wolf_op):
    from albo.cli import main

    output = tmp_path / "heat.ply"
    argv = ["heat", "sample:wolf", "--source", "100", "--time", "5", "--operator", "lb"]
    argv += ["--method", "implicit"]
    assert main([*argv, "--steps", "4", "-o", str(output)]) == 0
    header = output.read_bytes()[:400].decode("latin-1")
    assert "property uchar red" in header and "property double heat" in header
    expected = heat_diffusion(wolf_op, _point_source(wolf_op, 100), 5.0, method="implicit", steps=4)
    loaded = trimesh.load(output, process=False)
    heat = np.asarray(loaded.metadata["_ply_raw"]["vertex"]["data"]["heat"])
    np.testing.assert_allclose(heat, expected, rtol=1e-12)
    assert main([*argv[:3], str(wolf.n_vertices), *argv[4:], "-o", str(output)]) == 1
