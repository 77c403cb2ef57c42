"""The viewer page in a real browser: headless Chromium over the DevTools protocol (issue 23,
must-hold 1). Skipped, with the reason, where no Chromium is installed."""

from __future__ import annotations

import re

import numpy as np
import pytest

from albo import viz
from albo.mesh import Mesh
from browser import Browser, find_chromium
from shapes import icosphere

pytest.importorskip("websocket", reason="the browser tests need websocket-client")
pytest.importorskip("matplotlib")

# Share of a view's pixels that are not the white background.
COVERAGE = """((i) => {
  const canvas = document.querySelectorAll('#views canvas.gl')[i];
  const out = alboViewer.readPixels(i, 0, 0, canvas.width, canvas.height);
  let drawn = 0;
  for (let p = 0; p < out.length; p += 4) if (out[p] + out[p + 1] + out[p + 2] < 750) drawn++;
  return drawn / (canvas.width * canvas.height);
})"""

TOLERANCE = 14  # per 8-bit channel: a pixel centre lies up to 0.7 px from the vertex


@pytest.fixture(scope="module")
def browser():
    executable = find_chromium()
    if executable is None:
        pytest.skip("no Chromium found (install Debian's chromium, or set ALBO_CHROMIUM)")
    with Browser(executable) as opened:
        yield opened


@pytest.fixture(scope="module")
def shapes() -> list[Mesh]:
    sphere = icosphere(4)
    # a second, larger shape elsewhere: linked views must not assume equal shapes
    moved = Mesh(2.0 * sphere.vertices + [5.0, -3.0, 1.0], sphere.faces, name="moved")
    return [sphere, moved]


@pytest.fixture(scope="module")
def page(browser, shapes, tmp_path_factory):
    sphere, moved = shapes
    height = [m.vertices[:, 2] for m in shapes]
    across = [m.vertices[:, 0] - m.vertices[:, 0].mean() for m in shapes]
    waves = [np.stack([np.sin(k * m.vertices[:, 1]) for k in (1, 2, 3)]) for m in shapes]
    fields = [
        viz.Field("height", height, units="length", cmap="viridis"),
        viz.Field("across", across, units="length", cmap="turbo"),
        viz.Field("waves", waves, steps=["k=1", "k=2", "k=3"], cmap="coolwarm", symmetric=True),
    ]
    path = tmp_path_factory.mktemp("viewer") / "view.html"
    viz.view(shapes, fields, path=path)
    browser.open(path)
    browser.evaluate("alboViewer.setShading(false)")
    return fields


def facing_vertices(browser, mesh: Mesh, view: int, values: np.ndarray) -> np.ndarray:
    """Three vertices well inside the visible side, with low, middle and high values."""
    towards = -np.asarray(browser.evaluate(f"alboViewer.cameraOf({view}).direction"))
    normals = mesh.vertices - mesh.vertices.mean(axis=0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    visible = np.flatnonzero(normals @ towards > 0.75)
    ordered = visible[np.argsort(values[visible])]
    return ordered[[len(ordered) // 10, len(ordered) // 2, 9 * len(ordered) // 10]]


def colours_at(browser, view: int, vertices) -> np.ndarray:
    found = []
    for vertex in vertices:
        point = browser.evaluate(f"alboViewer.project({view}, {int(vertex)})")
        pixel = (
            f"Array.from(alboViewer.readPixels({view}, {int(point['x'])}, {int(point['y'])}, 1, 1))"
        )
        found.append(browser.evaluate(pixel)[:3])
    return np.array(found, dtype=float)


def expected_colours(cmap: str, values: np.ndarray, low: float, high: float) -> np.ndarray:
    from matplotlib import colormaps

    return 255 * colormaps[cmap](np.clip((values - low) / (high - low), 0, 1))[:, :3]


def field_range(field: viz.Field, step: int = 0) -> tuple[float, float]:
    values = np.concatenate([np.atleast_2d(v)[step] for v in field.values])
    if field.symmetric:
        return -np.abs(values).max(), np.abs(values).max()
    return values.min(), values.max()


def test_the_page_loads_without_console_errors_and_draws_both_views(browser, page):
    assert browser.errors == []
    assert browser.evaluate("alboViewer.fields") == ["height", "across", "waves"]
    for view in (0, 1):
        assert 0.05 < browser.evaluate(f"{COVERAGE}({view})") < 0.9


@pytest.mark.parametrize("view", [0, 1])
def test_vertex_pixels_have_the_colour_map_of_their_values(browser, page, shapes, view):
    browser.evaluate("alboViewer.setField(0)")
    mesh, field = shapes[view], page[0]
    values = field.values[view]
    vertices = facing_vertices(browser, mesh, view, values)
    found = colours_at(browser, view, vertices)
    expected = expected_colours("viridis", values[vertices], *field_range(field))
    assert np.abs(found - expected).max() <= TOLERANCE, (found, expected)
    # and the three colours differ from each other: the test can tell values apart
    assert np.abs(expected[2] - expected[0]).max() > 3 * TOLERANCE


def test_switching_the_field_changes_those_pixels_to_the_new_map(browser, page, shapes):
    browser.evaluate("alboViewer.setField(0)")
    mesh = shapes[0]
    vertices = facing_vertices(browser, mesh, 0, page[0].values[0])
    before = colours_at(browser, 0, vertices)
    browser.evaluate("alboViewer.setField(1)")
    after = colours_at(browser, 0, vertices)
    field = page[1]
    expected = expected_colours("turbo", field.values[0][vertices], *field_range(field))
    assert np.abs(after - before).max() > 3 * TOLERANCE
    assert np.abs(after - expected).max() <= TOLERANCE, (after, expected)
    assert browser.errors == []


def test_the_slider_steps_through_a_field(browser, page, shapes):
    browser.evaluate("alboViewer.setField(2)")
    field, mesh = page[2], shapes[0]
    vertices = facing_vertices(browser, mesh, 0, field.values[0][2])
    for step in (0, 2):
        browser.evaluate(f"alboViewer.setStep({step})")
        found = colours_at(browser, 0, vertices)
        values = field.values[0][step][vertices]
        expected = expected_colours("coolwarm", values, *field_range(field, step))
        assert np.abs(found - expected).max() <= TOLERANCE, (step, found, expected)


def test_a_click_names_the_vertex_under_the_pointer(browser, page, shapes):
    browser.evaluate("alboViewer.setField(0)")
    vertices = facing_vertices(browser, shapes[1], 1, page[0].values[1])
    for vertex in vertices:
        point = browser.evaluate(f"alboViewer.project(1, {int(vertex)})")
        assert browser.evaluate(f"alboViewer.pick(1, {point['x']}, {point['y']})") == vertex
    left, top = browser.evaluate(
        "(() => { const r = document.querySelectorAll('#views canvas.gl')[1]"
        ".getBoundingClientRect(); return [r.left, r.top]; })()"
    )
    point = browser.evaluate(f"alboViewer.project(1, {int(vertices[1])})")
    x, y = left + point["x"], top + point["y"]
    browser.drag(x, y, x, y, steps=1)
    shown = browser.evaluate("document.getElementById('picked').textContent")
    found = re.fullmatch(r"moved: vertex (\d+), height = (\S+)", shown)
    assert found and int(found.group(1)) == vertices[1], shown
    assert float(found.group(2)) == pytest.approx(page[0].values[1][vertices[1]], rel=5e-3)


def test_dragging_one_view_turns_both(browser, page):
    browser.evaluate("alboViewer.setField(0)")
    box = browser.evaluate(
        "Array.from(document.querySelectorAll('#views canvas.gl')).map(c => {"
        " const r = c.getBoundingClientRect(); return [r.left, r.top, r.width, r.height]; })"
    )
    for dragged, other in ((0, 1), (1, 0)):
        left, top, width, height = box[dragged]
        start = [browser.evaluate(f"alboViewer.cameraOf({i}).direction") for i in (0, 1)]
        other_before = browser.evaluate(f"{COVERAGE}({other})"), colours_at(browser, other, [0])
        x, y = left + width / 2, top + height / 2
        browser.drag(x, y, x + width / 4, y + height / 8)
        browser.evaluate("new Promise(done => requestAnimationFrame(() => done(true)))")
        end = [np.array(browser.evaluate(f"alboViewer.cameraOf({i}).direction")) for i in (0, 1)]
        turned = np.degrees(np.arccos(np.clip(end[0] @ np.array(start[0]), -1, 1)))
        assert turned > 20, "the drag did not turn the dragged view"
        np.testing.assert_allclose(end[0], end[1], atol=1e-9)  # both look the same way
        up = [np.array(browser.evaluate(f"alboViewer.cameraOf({i}).up")) for i in (0, 1)]
        np.testing.assert_allclose(up[0], up[1], atol=1e-9)
        other_after = browser.evaluate(f"{COVERAGE}({other})"), colours_at(browser, other, [0])
        assert other_after[0] != other_before[0] or not np.array_equal(
            other_after[1], other_before[1]
        ), "the other view was not redrawn"
    assert browser.errors == []


def test_a_regions_field_lists_and_highlights_regions(browser, shapes, tmp_path):
    from albo.regions.regionset import RegionSet

    sphere = shapes[0]
    front = np.flatnonzero(sphere.vertices[:, 1] < -0.8)  # the camera looks at the front (−y)
    right = np.flatnonzero((sphere.vertices[:, 0] > 0.3) & (sphere.vertices[:, 1] > -0.8))
    regions = RegionSet((front, right), {"level": np.array([0.1, 0.2])}, detector="test")
    path = viz.view(sphere, [viz.Field("regions", [regions], kind="regions")]).save(
        tmp_path / "regions.html"
    )
    browser.open(path)
    assert browser.evaluate("document.querySelectorAll('#regions li').length") == 2
    towards = -np.asarray(browser.evaluate("alboViewer.cameraOf(0).direction"))
    facing = sphere.vertices @ towards
    inside, outside = (r[np.argmax(facing[r])] for r in (front, right))
    assert facing[outside] > 0.5
    browser.evaluate("alboViewer.setShading(false)")
    before = colours_at(browser, 0, [inside, outside])
    browser.evaluate("document.querySelectorAll('#regions li')[0].click()")
    after = colours_at(browser, 0, [inside, outside])
    np.testing.assert_allclose(after[0], before[0], atol=2)  # the chosen region keeps its colour
    assert np.all(255 - after[1] < (255 - before[1]) / 3 + 2)  # the others fade to white
    assert browser.errors == []


def test_the_report_page_runs_a_viewer_per_figure(browser, wolf, tmp_path):
    from test_viewer import report_with_figures

    path = report_with_figures(wolf, tmp_path)
    frames = "Array.from(document.querySelectorAll('iframe'))"
    ready = f"{frames}.every(f => f.contentWindow.alboViewer && f.contentWindow.alboViewer.ready)"
    browser.open(path, ready=f"document.readyState === 'complete' && {ready}")
    assert browser.evaluate(f"{frames}.length") == 2
    assert browser.evaluate(f"{frames}.map(f => f.contentWindow.alboViewer.fields[0])") == [
        "figa",
        "figb",
    ]
    assert browser.errors == []


def test_a_double_click_on_eigenfunctions_shows_the_heat_from_that_vertex(browser, tmp_path):
    from albo.diffusion import heat_kernel
    from albo.operators import laplacian
    from albo.spectrum import eigen
    from albo.viz.fields import eigenfunction_field

    sphere = icosphere(3)
    spectrum = eigen(laplacian(sphere), 10)
    field = eigenfunction_field(spectrum, sphere)
    browser.open(viz.view(sphere, [field]).save(tmp_path / "eigen.html"))
    towards = -np.asarray(browser.evaluate("alboViewer.cameraOf(0).direction"))
    source = int(np.argmax(sphere.vertices @ towards))
    point = browser.evaluate(f"alboViewer.project(0, {source})")
    x, y = point["x"], point["y"]
    browser.evaluate(
        "(() => { const c = document.querySelectorAll('#views canvas.gl')[0];"
        " const r = c.getBoundingClientRect(); c.dispatchEvent(new MouseEvent('dblclick',"
        f" {{clientX: r.left + {x}, clientY: r.top + {y}, bubbles: true}})); }})()"
    )
    assert browser.evaluate("alboViewer.fields")[-1] == f"heat from icosphere vertex {source}"
    times = field.heat_times[0]
    for step in (0, len(times) - 1):
        browser.evaluate(f"alboViewer.setStep({step})")
        shown = [browser.evaluate(f"alboViewer.value(0, {x})") for x in range(0, 642, 40)]
        expected = heat_kernel(spectrum, times[step], source)[::40]
        np.testing.assert_allclose(shown, expected, rtol=1e-4, atol=1e-5 * expected.max())
    assert browser.errors == []
