"""Point clouds and triangle soups: loading, checks, curvature, operators (issue 20)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

import albo
from albo.cloud_curvature import point_curvature
from albo.io import load_points, parse_mesh
from albo.local_triangulation import local_triangulation
from albo.operators import OPERATOR_KINDS, build
from albo.point_normals import oriented_normals
from albo.point_validation import validate_points
from albo.points import PointCloud
from albo.spectrum import SpectrumWarning
from albo.validation import MeshWarning
from points_shapes import (
    ELLIPSOID_AXES,
    TORUS_RADII,
    ellipsoid_curvature,
    ellipsoid_points,
    sphere_points,
    torus_curvature,
    torus_points,
)
from shapes import torus

CAT = Path(__file__).resolve().parents[1] / "../shared/data/shrec16_partial/null/cat.off"


def _relative_max_abs(a, b) -> float:
    return float(abs(a - b).max() / abs(b).max())


@pytest.fixture(scope="module")
def ellipsoid() -> PointCloud:
    return PointCloud(ellipsoid_points(600))


# -- loading ------------------------------------------------------------------------------


def test_load_points_reads_every_format_in_order(tmp_path):
    points = sphere_points(200)
    normals = points.copy()
    text = tmp_path / "cloud.xyz"
    np.savetxt(text, np.hstack([points, normals]), header="x y z nx ny nz")
    pts = tmp_path / "cloud.pts"
    pts.write_text(f"{len(points)}\n" + "\n".join(" ".join(map(repr, p)) for p in points.tolist()))
    npy = tmp_path / "cloud.npy"
    np.save(npy, points)
    ply = tmp_path / "cloud.ply"
    ply.write_bytes(trimesh.exchange.ply.export_ply(trimesh.PointCloud(points)))
    for path in (text, pts, npy):
        cloud = load_points(path, neighbors=12)
        np.testing.assert_array_equal(cloud.points, points)
        assert cloud.neighbors == 12 and cloud.name == "cloud"
    np.testing.assert_array_equal(load_points(text).normals, normals)
    np.testing.assert_allclose(load_points(ply).points, points, atol=1e-6)  # float32 in PLY
    mesh_file = tmp_path / "ico.off"
    albo.save_mesh(mesh_file, albo.Mesh(*_ico()))
    np.testing.assert_array_equal(load_points(mesh_file, as_points=True).points, _ico()[0])
    with pytest.raises(albo.MeshError, match="as_points"):
        load_points(mesh_file)


def _ico():
    sphere = trimesh.creation.icosphere(2)
    return np.asarray(sphere.vertices), np.asarray(sphere.faces)


def test_load_points_names_the_file_and_line(tmp_path):
    bad = tmp_path / "scan.xyz"
    bad.write_text("0 0 0\n1 0 0\n1 x 0\n")
    with pytest.raises(albo.MeshError, match=r"scan\.xyz, line 3: not a number"):
        load_points(bad)
    bad.write_text("0 0 0\n1 0 0 5\n")
    with pytest.raises(albo.MeshError, match=r"scan\.xyz, line 2: 4 columns"):
        load_points(bad)
    bad.write_text("5\n0 0 0\n")
    with pytest.raises(albo.MeshError, match="declares 5 points but 1 follow"):
        load_points(bad)


# -- bad clouds (must-hold 5) -------------------------------------------------------------


@pytest.mark.parametrize(
    ("points", "match"),
    [
        (np.zeros((1, 3)), "1 point"),
        (np.outer(np.arange(50.0), [1.0, 2.0, 3.0]), "one line"),
        (np.ones((50, 3)), "repeat the coordinates"),
        (np.vstack([sphere_points(60), [[np.nan, 0, 0]]]), "NaN"),
        (sphere_points(20), "needs 30 neighbours"),
    ],
    ids=["one point", "collinear", "coincident", "nan", "fewer than neighbours"],
)
def test_bad_clouds_are_refused_by_name(points, match):
    cloud = PointCloud(points)
    for kind in OPERATOR_KINDS:
        with pytest.raises(albo.MeshError, match=match):
            build(kind, cloud)
    assert not validate_points(cloud).usable


def test_two_far_apart_clusters_give_two_zero_eigenvalues():
    points = np.vstack([sphere_points(400), sphere_points(400, seed=1) + [50.0, 0, 0]])
    cloud = PointCloud(points)
    report = validate_points(cloud)
    assert report.usable and report.finding("components").count == 2
    with pytest.warns(MeshWarning, match="2 components"):
        albo.point_validation.check_points(cloud)
    for kind in OPERATOR_KINDS:
        op = build(kind, cloud)
        assert np.all(np.isfinite(op.stiffness.data))
        with pytest.warns(SpectrumWarning, match="2 connected components"):  # the answer, said
            values = albo.eigen(op, 4).values
        assert np.all(np.abs(values[:2]) < 1e-8) and values[2] > 0.5


# -- must-hold 1: α = 0 is the robust Laplacian -------------------------------------------


def test_isotropic_operator_is_robust_laplacians_on_a_cloud():
    robust_laplacian = pytest.importorskip("robust_laplacian")
    points = ellipsoid_points(1500)
    for neighbors, mollify in ((30, 1e-5), (16, 1e-3)):
        op = albo.laplacian(PointCloud(points, neighbors=neighbors), mollify_factor=mollify)
        stiffness, mass = robust_laplacian.point_cloud_laplacian(points, mollify, neighbors)
        assert _relative_max_abs(op.stiffness, stiffness) <= 1e-10
        assert _relative_max_abs(op.mass, mass) <= 1e-10
        assert op.params["tufted"] and op.params["neighbors"] == neighbors


@pytest.mark.skipif(not CAT.exists(), reason="../shared (SHREC'16 partial cat) is absent")
def test_cat_null_mesh_every_operator_builds_without_repair():
    robust_laplacian = pytest.importorskip("robust_laplacian")
    cat = parse_mesh(CAT)
    assert np.count_nonzero(cat.edge_face_count > 2) == 12  # non-manifold edges kept
    op = albo.laplacian(cat, tufted=True)
    stiffness, mass = robust_laplacian.mesh_laplacian(
        np.asarray(cat.vertices), np.asarray(cat.faces), 1e-5
    )
    assert _relative_max_abs(op.stiffness, stiffness) <= 1e-10
    assert _relative_max_abs(op.mass, mass) <= 1e-10
    for kind in OPERATOR_KINDS:
        for alpha in (0.0, 10.0):
            options = {} if kind == "lb" else {"alpha": alpha}
            built = build(kind, cat, **options)
            _assert_operator_properties(built)


def test_own_triangulation_is_closer_to_the_sphere_than_robust_laplacian():
    """Why albo's α = 0 differs from robust-laplacian's (docs/operator.md, "Point clouds")."""
    pytest.importorskip("robust_laplacian")
    cloud = PointCloud(sphere_points(4000))
    exact = np.repeat([2.0, 6.0], [3, 5])  # l(l + 1), multiplicity 2l + 1
    ours = albo.eigen(albo.laplacian(cloud, tufted=False), 9).values[1:]
    robust = albo.eigen(albo.laplacian(cloud), 9).values[1:]
    assert np.abs(ours / exact - 1).max() < 0.01
    assert np.abs(robust / exact - 1).min() > 0.03  # intrinsic flips on the tufted cover
    np.testing.assert_array_equal(
        albo.anisotropic_laplacian(cloud, 0.0).stiffness.toarray(),
        albo.laplacian(cloud, tufted=False).stiffness.toarray(),
    )


def test_local_triangulation_weights_and_orientation(ellipsoid):
    triangulation = local_triangulation(ellipsoid)
    assert set(np.round(triangulation.weights * 3).astype(int)) <= {1, 2, 3}
    assert triangulation.open_fans == 0  # a closed surface
    mesh = triangulation.mesh
    # weighted area ≈ the ellipsoid's (Knud Thomsen's formula, ±1 %)
    a, b, c = ELLIPSOID_AXES
    p = 1.6075
    area = 4 * np.pi * (((a * b) ** p + (a * c) ** p + (b * c) ** p) / 3) ** (1 / p)
    assert abs(triangulation.weights @ mesh.face_areas / area - 1) < 0.02
    outward = np.einsum("ij,ij->i", mesh.face_normals, mesh.vertices[mesh.faces].mean(1))
    assert np.all(outward > 0)
    assert np.all(np.einsum("ij,ij->i", oriented_normals(ellipsoid), ellipsoid.points) > 0)


def test_fans_do_not_join_two_close_sheets():
    """Two parallel grids 0.8 spacings apart, offset by half a cell: the points across project
    nearer than the grid neighbours, so every fan would join the sheets; steeper than 30°
    above the tangent plane they stay out (docs/operator.md, "Point clouds")."""
    grid = np.stack(np.meshgrid(np.arange(14.0), np.arange(14.0)), -1).reshape(-1, 2)
    top = np.column_stack([grid, np.zeros(len(grid))])
    bottom = np.column_stack([grid + 0.5, np.full(len(grid), -0.8)])
    cloud = PointCloud(np.vstack([top, bottom]))
    faces = local_triangulation(cloud).mesh.faces
    lower = np.arange(cloud.n_points) >= len(grid)
    joining = lower[faces].any(axis=1) & ~lower[faces].all(axis=1)
    # away from the borders, where the normals tilt towards the other sheet
    inner = np.all((cloud.points[:, :2] > 2.5) & (cloud.points[:, :2] < 10.5), axis=1)
    assert len(faces) > 1000 and not np.any(joining & inner[faces].all(axis=1))


# -- must-hold 3: operator properties -----------------------------------------------------


def _assert_operator_properties(op) -> None:
    stiffness = op.stiffness
    assert np.all(np.isfinite(stiffness.data)) and np.all(np.isfinite(op.mass.data))
    assert abs(stiffness - stiffness.T).max() == 0.0
    assert abs(stiffness @ np.ones(op.n)).max() <= 1e-10 * abs(stiffness).max()
    assert op.mass.diagonal().min() >= 0
    lowest = albo.eigen(op, 2).values[0]
    assert lowest > -1e-8 * abs(stiffness).max()


@pytest.mark.parametrize("kind", ["alb", "kim"])
@pytest.mark.parametrize("alpha", [0.0, 1.0, 10.0, 100.0])
def test_cloud_operators_are_symmetric_psd_and_finite(ellipsoid, kind, alpha):
    _assert_operator_properties(build(kind, ellipsoid, alpha=alpha))


@settings(max_examples=6, deadline=None)
@given(
    seed=st.integers(0, 2**16),
    kind=st.sampled_from(["alb", "kim", "lb"]),
    scale=st.sampled_from([1e-3, 0.5, 40.0]),
)
def test_cloud_operators_follow_point_order_rigid_motions_and_scale(seed, kind, scale):
    rng = np.random.default_rng(seed)
    points = ellipsoid_points(400)
    order = rng.permutation(len(points))
    rotation, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    moved = scale * points[order] @ rotation.T + rng.normal(size=3)
    # "lb" here is albo's own triangulation; robust-laplacian's (the tufted default) is
    # not invariant to a rigid motion of a small cloud far from the origin (docs/operator.md)
    options = {"alpha": 10.0} if kind != "lb" else {"tufted": False}
    base = build(kind, PointCloud(points), **options)
    other = build(kind, PointCloud(moved), **options)
    for attribute, power in (("stiffness", 0), ("mass", 2)):
        expected = getattr(base, attribute)[order][:, order] * scale**power
        assert _relative_max_abs(getattr(other, attribute), expected) <= 1e-8


# -- must-hold 2: convergence -------------------------------------------------------------

# a fixed length multiplying κ before ψ, so that α = 10 is the same operator at every density
_CONVERGENCE = {"alpha": 10.0, "curvature_scale": 0.1}
_DENSITIES = (1000, 2000, 4000)


def _fine_mesh(surface: str) -> albo.Mesh:
    if surface == "ellipsoid":
        sphere = trimesh.creation.icosphere(5)
        return albo.Mesh(sphere.vertices * ELLIPSOID_AXES, sphere.faces)
    return torus(*TORUS_RADII, nu=250, nv=100)


def _sample(surface: str, n: int):
    if surface == "ellipsoid":
        points = ellipsoid_points(n)
        return points, ellipsoid_curvature(points)
    points, tube_angle = torus_points(n)
    return points, torus_curvature(tube_angle)


@pytest.mark.parametrize("surface", ["ellipsoid", "torus"])
def test_curvature_and_alb_spectrum_converge_with_density(surface):
    reference = albo.eigen(albo.anisotropic_laplacian(_fine_mesh(surface), **_CONVERGENCE), 21)
    curvature_errors, spectrum_errors = [], []
    for n in _DENSITIES:
        points, (kmin, kmax) = _sample(surface, n)
        cloud = PointCloud(points)
        estimate = point_curvature(cloud)
        curvature_errors.append(
            np.median(np.abs(estimate.kmin - kmin) + np.abs(estimate.kmax - kmax))
        )
        values = albo.eigen(albo.anisotropic_laplacian(cloud, **_CONVERGENCE), 21).values
        spectrum_errors.append(np.abs(values[1:] / reference.values[1:] - 1).max())
    assert np.all(np.diff(curvature_errors) < 0), curvature_errors
    assert curvature_errors[-1] < 0.1, curvature_errors
    assert np.all(np.diff(spectrum_errors) < 0), spectrum_errors
    assert spectrum_errors[-1] < 0.03, spectrum_errors


def test_jet_curvature_of_a_sphere_is_one_over_the_radius():
    for radius in (1e-3, 1.0, 1e3):
        curvature = point_curvature(PointCloud(sphere_points(3000, radius=radius)))
        np.testing.assert_allclose(curvature.kmin * radius, 1.0, atol=0.02)
        np.testing.assert_allclose(curvature.kmax * radius, 1.0, atol=0.02)
        assert curvature.method == "jet"


def test_jet_directions_match_the_mesh_estimator():
    sphere = trimesh.creation.icosphere(4)
    mesh = albo.Mesh(sphere.vertices * ELLIPSOID_AXES, sphere.faces)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MeshWarning)
        jet = point_curvature(PointCloud(mesh.vertices))
    cycle = albo.principal_curvature(mesh)
    assert np.median(np.abs(np.einsum("ij,ij->i", jet.dmax, cycle.dmax))) > 0.99
    assert np.median(np.abs(jet.kmax - cycle.kmax) / cycle.kmax) < 0.03


# -- downstream -----------------------------------------------------------------------------


def test_a_cloud_is_a_mesh_for_everything_downstream(ellipsoid):
    mesh = albo.as_mesh(ellipsoid)
    assert mesh is local_triangulation(ellipsoid).mesh
    np.testing.assert_array_equal(mesh.vertices, ellipsoid.points)
    spectrum = albo.eigen(albo.anisotropic_laplacian(ellipsoid), 10)
    regions = albo.regions.mser(ellipsoid, albo.hks(spectrum)[:, 3])
    assert all(len(region) for region in regions.regions)


def test_cli_reads_point_clouds(tmp_path, capsys):
    from albo.cli import main

    scan = tmp_path / "scan.xyz"
    np.savetxt(scan, ellipsoid_points(800))
    assert (
        main(["spectrum", str(scan), "-k", "6", "--neighbors", "20", "-o", str(tmp_path / "s.npz")])
        == 0
    )
    spectrum = albo.Spectrum.load(tmp_path / "s.npz")
    assert spectrum.k == 6 and spectrum.values[0] < 1e-8 < spectrum.values[1]
    assert spectrum.params["operator"]["neighbors"] == 20
    mesh_file = tmp_path / "ico.off"
    albo.save_mesh(mesh_file, albo.Mesh(*_ico()))
    assert main(["curvature", str(mesh_file), "--as-points", "-o", str(tmp_path / "c.npz")]) == 0
    assert albo.load_curvature(tmp_path / "c.npz").method == "jet"
    assert "jet" in capsys.readouterr().out


def test_lb_operator_file_of_a_cloud_carries_the_normalized_curvature(tmp_path):
    """``albo operator CLOUD --operator lb --normalize-area`` stores alb's curvature."""
    from albo.cli import main
    from albo.operators import load_operator

    scan = tmp_path / "scan.xyz"
    np.savetxt(scan, 3.0 * ellipsoid_points(400))
    saved = {}
    for kind in ("lb", "alb"):
        output = tmp_path / f"{kind}.npz"
        command = ["operator", str(scan), "--operator", kind, "--normalize-area", "-o"]
        assert main([*command, str(output)]) == 0
        saved[kind] = load_operator(output).curvature
    np.testing.assert_allclose(saved["lb"].kmax, saved["alb"].kmax, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(saved["lb"].kmin, saved["alb"].kmin, rtol=1e-9, atol=1e-12)


def test_every_cloud_array_is_read_only():
    from test_read_only import _assert_every_array_refuses_writes

    points = ellipsoid_points(300)
    cloud = PointCloud(points, normals=points)
    _assert_every_array_refuses_writes(
        cloud,
        "cloud",
        {
            "cloud.points",
            "cloud.normals",
            "cloud.vertices",
            "cloud.neighbourhoods[0]",
            "cloud.neighbourhoods[1]",
            "cloud.surface_mesh.faces",
        },
    )
    triangulation = local_triangulation(cloud)
    assert not triangulation.weights.flags.writeable
    assert not point_curvature(cloud).kmax.flags.writeable
    assert not oriented_normals(cloud).flags.writeable
    assert points.flags.writeable  # the caller's array is copied, not frozen
