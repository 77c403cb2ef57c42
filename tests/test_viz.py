"""Off-screen renders and plots: not blank, deterministic camera, clear errors."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

pytest.importorskip("pyvista")
matplotlib_image = pytest.importorskip("matplotlib.image")

import albo  # noqa: E402
from albo import viz  # noqa: E402


def _pixels(path):
    image = matplotlib_image.imread(str(path))
    assert image.ndim == 3
    return image[..., :3]


def _shape_share(rgb: np.ndarray) -> float:
    """Share of pixels that are not the white background."""
    return float(np.mean(np.any(rgb < 0.97, axis=-1)))


def test_render_scalar_is_not_blank(wolf, tmp_path):
    path = viz.render_scalar(wolf, wolf.vertices[:, 2], tmp_path / "wolf.png", scalar_bar=False)
    rgb = _pixels(path)
    assert rgb.shape[:2] == (560, 640)
    share = _shape_share(rgb)
    assert 0.08 < share < 0.9, f"shape covers {share:.1%} of the image"
    shape_pixels = rgb[np.any(rgb < 0.97, axis=-1)]
    n_colors = len(np.unique(np.round(shape_pixels * 255).astype(int), axis=0))
    assert n_colors > 50


def test_render_labels_draws_unlabelled_gray(wolf, tmp_path):
    labels = np.where(wolf.vertices[:, 1] > np.median(wolf.vertices[:, 1]), 3, -1)
    rgb = _pixels(viz.render_labels(wolf, labels, tmp_path / "labels.png"))
    shape = np.any(rgb < 0.97, axis=-1)
    achromatic = np.ptp(rgb, axis=-1) < 0.04  # the shaded gray of unlabelled vertices
    assert (shape & achromatic).mean() > 0.03
    assert (shape & ~achromatic).mean() > 0.03  # the labelled half is coloured
    assert _shape_share(rgb) > 0.08


def test_render_panels_side_by_side(wolf, tmp_path):
    path = viz.render_panels(
        [wolf, wolf],
        [wolf.vertices[:, 0], wolf.vertices[:, 1]],
        tmp_path / "p.png",
        ["x", "y"],
        panel_size=(300, 320),
    )
    rgb = _pixels(path)
    assert rgb.shape[:2] == (320, 600)
    left, right = rgb[:, :300], rgb[:, 300:]
    assert _shape_share(left) > 0.05 and _shape_share(right) > 0.05
    assert not np.allclose(left, right)  # different fields, same camera


def test_camera_sees_every_vertex_and_follows_translation(wolf):
    aspect = 4 / 3
    camera = viz.shape_camera(wolf, aspect=aspect)
    position = np.array(camera.position)
    forward = np.array(camera.focal_point) - position
    forward /= np.linalg.norm(forward)
    up = np.array(camera.view_up)
    assert abs(up @ forward) < 1e-12
    right = np.cross(forward, up)
    rays = wolf.vertices - position
    depth = rays @ forward
    assert np.all(depth > 0)
    half = math.tan(math.radians(viz.VIEW_ANGLE_DEG) / 2)
    assert np.all(np.abs(rays @ up) / depth <= half)
    assert np.all(np.abs(rays @ right) / depth <= half * aspect)
    # the shape fills the view: some vertex reaches beyond 80 % of the frame edge
    fill = max(
        np.max(np.abs(rays @ up) / depth) / half,
        np.max(np.abs(rays @ right) / depth) / (half * aspect),
    )
    assert fill > 0.8

    shift = np.array([10.0, -5.0, 3.0])
    moved = viz.shape_camera(wolf.with_vertices(wolf.vertices + shift), aspect=aspect)
    np.testing.assert_allclose(np.array(moved.position), position + shift, atol=1e-9)
    assert moved.view_up == camera.view_up


def test_camera_sees_a_z_up_quadruped_from_its_side(wolf):
    """wolf0 faces −y and is longer front to back than side to side, so it is seen from
    its left side, along x, which is also its thinnest axis."""
    camera = viz.shape_camera(wolf, elevation=0.0)
    extent = np.ptp(wolf.vertices, axis=0)
    direction = np.array(camera.position) - np.array(camera.focal_point)
    assert int(np.argmax(np.abs(direction))) == int(np.argmin(extent))
    np.testing.assert_allclose(camera.view_up, [0.0, 0.0, 1.0], atol=1e-12)


def _figure(body_extents, head_extents, head_centre):
    """A z-up box body with a box head (TOSCA convention: it faces −y), as a Mesh.

    Returns the mesh and a per-vertex field: 1 on the head and on the body's −y face
    (its front), 0 elsewhere.
    """
    import trimesh

    body = trimesh.creation.box(extents=body_extents)
    head = trimesh.creation.box(extents=head_extents)
    head.apply_translation(head_centre)
    both = trimesh.util.concatenate([body, head])
    mesh = albo.Mesh(both.vertices, both.faces)
    front = mesh.vertices[:, 1] < -body_extents[1] / 2 + 1e-9
    on_head = np.arange(mesh.n_vertices) >= len(body.vertices)
    return mesh, (front | on_head).astype(float)


def _camera_frame(camera):
    position, focal = np.array(camera.position), np.array(camera.focal_point)
    toward_camera = (position - focal) / np.linalg.norm(position - focal)
    up = np.array(camera.view_up)
    return position, toward_camera, up, np.cross(up, toward_camera)  # right = image +x


def test_camera_sees_a_standing_figure_from_the_front(tmp_path):
    # wide, shallow, tall: a standing human of TOSCA/KIDS, facing −y
    figure, front_field = _figure((4.0, 1.0, 6.0), (1.0, 1.0, 1.0), (0.0, -0.6, 3.4))
    _, toward_camera, up, _ = _camera_frame(viz.shape_camera(figure, elevation=0.0))
    np.testing.assert_allclose(toward_camera, [0.0, -1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(up, [0.0, 0.0, 1.0], atol=1e-12)
    raised = _camera_frame(viz.shape_camera(figure))[1]
    assert raised[1] < 0 and raised[2] > 0  # in front, raised by the elevation
    # a dataset whose shapes face +y is seen from +y
    behind = _camera_frame(viz.shape_camera(figure, elevation=0.0, front="+y"))[1]
    np.testing.assert_allclose(behind, [0.0, 1.0, 0.0], atol=1e-12)
    # what the picture shows is the front face (red), not the back (blue)
    rgb = _pixels(
        viz.render_scalar(
            figure, front_field, tmp_path / "f.png", cmap="coolwarm", clim=(0, 1), scalar_bar=False
        )
    )
    shape = np.any(rgb < 0.97, axis=-1)
    red = rgb[..., 0] > rgb[..., 2] + 0.2
    assert red[shape].mean() > 0.7


def test_camera_sees_a_long_figure_from_its_left_with_the_head_on_the_left(tmp_path):
    # narrow, long, head at −y: a TOSCA animal
    animal, head_field = _figure((1.0, 5.0, 2.0), (0.8, 1.0, 0.8), (0.0, -2.9, 1.0))
    head_field[: len(head_field) - 8] = 0.0  # only the head (the last box) is marked
    position, toward_camera, up, right = _camera_frame(viz.shape_camera(animal, elevation=0.0))
    np.testing.assert_allclose(toward_camera, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(up, [0.0, 0.0, 1.0], atol=1e-12)
    head_centre = animal.vertices[head_field > 0].mean(axis=0)
    assert (head_centre - position) @ right < 0  # left half of the image
    rgb = _pixels(
        viz.render_scalar(
            animal, head_field, tmp_path / "a.png", cmap="coolwarm", clim=(0, 1), scalar_bar=False
        )
    )
    red_columns = np.flatnonzero(np.any(rgb[..., 0] > rgb[..., 2] + 0.2, axis=0))
    assert red_columns.size and red_columns.max() < rgb.shape[1] / 2


def test_camera_of_a_shape_flat_in_z_looks_down_with_y_up():
    flat, _ = _figure((4.0, 3.0, 0.5), (1.0, 1.0, 0.4), (0.0, -1.6, 0.0))
    _, toward_camera, up, _ = _camera_frame(viz.shape_camera(flat, elevation=0.0))
    np.testing.assert_allclose(toward_camera, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(up, [0.0, 1.0, 0.0], atol=1e-12)


def test_camera_axes_are_checked(wolf):
    with pytest.raises(ValueError, match="different axes"):
        viz.shape_camera(wolf, up="+z", front="-z")
    with pytest.raises(ValueError, match="signed axis"):
        viz.shape_camera(wolf, front="y")


def test_plot_curves(tmp_path):
    x = np.linspace(0, 1, 11)
    path = viz.plot_curves(x, {"a": x, "b": 1 - x}, tmp_path / "c.png", "overlap", "%")
    assert _shape_share(_pixels(path)) > 0.02
    with pytest.raises(ValueError, match="shape"):
        viz.plot_curves(x, {"a": x[:3]}, tmp_path / "bad.png", "x", "y")


def test_bad_fields_are_refused(wolf, tmp_path):
    with pytest.raises(ValueError, match="one value per vertex"):
        viz.render_scalar(wolf, np.zeros(3), tmp_path / "a.png")
    values = np.zeros(wolf.n_vertices)
    values[7] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        viz.render_scalar(wolf, values, tmp_path / "a.png")
    with pytest.raises(ValueError, match="integers"):
        viz.render_labels(wolf, values, tmp_path / "a.png")


def _read_ply_vertices(path) -> np.ndarray:
    """The vertex records of a binary little-endian PLY, parsed from its header."""
    types = {"double": "<f8", "float": "<f4", "uchar": "u1", "int": "<i4"}
    data = path.read_bytes()
    header, body = data.split(b"end_header\n", 1)
    lines = header.decode("ascii").splitlines()
    assert "format binary_little_endian 1.0" in lines
    fields, count, in_vertex = [], 0, False
    for line in lines:
        words = line.split()
        if words[:2] == ["element", "vertex"]:
            count, in_vertex = int(words[2]), True
        elif words[:1] == ["element"]:
            in_vertex = False
        elif in_vertex and words[0] == "property":
            fields.append((words[2], types[words[1]]))
    return np.frombuffer(body, dtype=np.dtype(fields), count=count)


def _ply_rgb(records: np.ndarray) -> np.ndarray:
    names = ("red", "green", "blue") if "red" in records.dtype.names else ("r", "g", "b")
    return np.column_stack([records[name] for name in names])


def test_export_ply_keeps_colors_and_values(wolf, tmp_path):
    values = wolf.vertices[:, 1]
    records = _read_ply_vertices(viz.export_ply(wolf, tmp_path / "v.ply", values, name="height"))
    assert len(records) == wolf.n_vertices
    np.testing.assert_array_equal(records["height"], values)
    rgb = _ply_rgb(records)
    assert len(np.unique(rgb, axis=0)) > 20
    # colour order follows value order: the lowest and highest vertices differ in colour
    assert not np.array_equal(rgb[np.argmin(values)], rgb[np.argmax(values)])
    labels = (wolf.vertices[:, 0] > 0).astype(int) - 1
    records = _read_ply_vertices(viz.export_ply(wolf, tmp_path / "l.ply", labels=labels))
    np.testing.assert_array_equal(records["label"], labels)
    rgb = _ply_rgb(records)
    assert np.all(rgb[labels < 0] == viz.UNLABELLED_GRAY[:3])
    assert not np.any(np.all(rgb[labels >= 0] == viz.UNLABELLED_GRAY[:3], axis=1))


def test_missing_extra_names_the_install_command(monkeypatch, wolf, tmp_path):
    monkeypatch.setitem(sys.modules, "pyvista", None)
    with pytest.raises(ImportError, match=r"pip install 'albo\[viz\]'"):
        viz.render_scalar(wolf, wolf.vertices[:, 0], tmp_path / "a.png")
