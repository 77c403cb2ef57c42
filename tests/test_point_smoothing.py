"""Jet smoothing of point clouds (albo.point_smoothing; docs/operator.md, "Point clouds")."""

from __future__ import annotations

import numpy as np
import pytest

from albo.cloud_curvature import point_curvature
from albo.mesh import MeshError
from albo.operators import anisotropic_laplacian
from albo.points import PointCloud
from points_shapes import ellipsoid_curvature, ellipsoid_points

N_POINTS = 3000
NEIGHBORS = 16


def _spacing(points: np.ndarray) -> float:
    """Mean distance of each point to its nearest neighbour (length units)."""
    return float(PointCloud(points, neighbors=3).neighbourhoods.distances[:, 0].mean())


def _jittered(points: np.ndarray, size: float, seed: int = 0) -> np.ndarray:
    """Each point moved by ``size`` in a random direction."""
    directions = np.random.default_rng(seed).normal(size=points.shape)
    return points + size * directions / np.linalg.norm(directions, axis=1)[:, None]


def _curvature_error(cloud: PointCloud, exact: tuple[np.ndarray, np.ndarray]) -> float:
    """Median relative error of both principal curvatures against the exact ones."""
    curvature = point_curvature(cloud)
    errors = [np.abs(curvature.kmin / exact[0] - 1), np.abs(curvature.kmax / exact[1] - 1)]
    return float(np.median(np.concatenate(errors)))


@pytest.fixture(scope="module")
def ellipsoid() -> np.ndarray:
    return ellipsoid_points(N_POINTS)


def _smoothed(points: np.ndarray, passes: int) -> np.ndarray:
    return PointCloud(points, neighbors=NEIGHBORS, smooth=passes).fitted_cloud.points


def test_smoothing_brings_jittered_curvature_closer_to_the_analytic(ellipsoid):
    exact = ellipsoid_curvature(ellipsoid)  # the points the jittered ones came from
    noisy = _jittered(ellipsoid, 0.2 * _spacing(ellipsoid))
    errors = [
        _curvature_error(PointCloud(noisy, neighbors=NEIGHBORS, smooth=s), exact) for s in (0, 1, 2)
    ]
    assert errors[1] < 0.8 * errors[0]
    assert errors[2] < errors[1]

    # and the points come back towards the surface
    def off_surface(points: np.ndarray) -> float:
        return float(np.abs(np.linalg.norm(points / ellipsoid.max(axis=0), axis=1) - 1).mean())

    smoothed = _smoothed(noisy, 2)
    assert off_surface(smoothed) < 0.6 * off_surface(noisy)


def test_smoothing_leaves_a_clean_cloud_nearly_unchanged(ellipsoid):
    spacing = _spacing(ellipsoid)
    moved = _smoothed(ellipsoid, 2) - ellipsoid
    assert np.linalg.norm(moved, axis=1).max() < 0.01 * spacing
    exact = ellipsoid_curvature(ellipsoid)
    plain = _curvature_error(PointCloud(ellipsoid, neighbors=NEIGHBORS), exact)
    smoothed = _curvature_error(PointCloud(ellipsoid, neighbors=NEIGHBORS, smooth=2), exact)
    assert abs(smoothed - plain) < 0.002


def test_smoothing_follows_point_order(ellipsoid):
    noisy = _jittered(ellipsoid[:800], 0.2 * _spacing(ellipsoid[:800]), seed=1)
    order = np.random.default_rng(2).permutation(len(noisy))
    smoothed = _smoothed(noisy, 2)
    permuted = _smoothed(noisy[order], 2)
    np.testing.assert_allclose(permuted, smoothed[order], rtol=0, atol=1e-12)


def test_a_smoothed_cloud_builds_on_the_given_points(ellipsoid):
    noisy = _jittered(ellipsoid[:800], 0.2 * _spacing(ellipsoid[:800]), seed=3)
    cloud = PointCloud(noisy, neighbors=NEIGHBORS, smooth=1)
    np.testing.assert_array_equal(cloud.surface_mesh.vertices, noisy)
    assert not np.array_equal(cloud.fitted_cloud.points, noisy)
    operator = anisotropic_laplacian(cloud, 10.0)
    stiffness = operator.stiffness.toarray()
    assert np.isfinite(stiffness).all()
    np.testing.assert_allclose(stiffness, stiffness.T, atol=1e-12 * np.abs(stiffness).max())
    np.testing.assert_allclose(stiffness.sum(axis=1), 0, atol=1e-9 * np.abs(stiffness).max())


@pytest.mark.parametrize("smooth", [-1, 1.5, True])
def test_bad_smooth_is_refused_by_name(smooth):
    with pytest.raises(MeshError, match="smooth"):
        PointCloud(np.eye(3), smooth=smooth)


def test_cli_smooth_reaches_the_operator(tmp_path, ellipsoid):
    import albo
    from albo.cli import main

    scan = tmp_path / "scan.xyz"
    np.savetxt(scan, ellipsoid[:600])
    output = tmp_path / "s.npz"
    arguments = ["spectrum", str(scan), "-k", "4", "--neighbors", "16", "--smooth", "1"]
    assert main([*arguments, "-o", str(output)]) == 0
    assert albo.Spectrum.load(output).params["operator"]["smooth"] == 1
