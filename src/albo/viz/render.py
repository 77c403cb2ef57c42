"""Off-screen pictures of functions and regions on meshes, and evaluation plots.

Renders use PyVista (VTK) off screen, so they work on machines without a display
(VTK falls back to EGL or OSMesa); plots use Matplotlib's Agg backend. Both come
with the optional extra ``viz``::

    pip install 'albo[viz]'

Every render of a shape uses a camera computed from the shape's bounding box and
the orientation convention of the benchmark data (see :func:`shape_camera`), so
two poses of one shape are shown from comparable viewpoints, humans from the
front, and the same call always produces the same picture.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np

from albo.atomic import atomic_path
from albo.colors import NO_LABEL_GRAY, label_colors, scalar_colors
from albo.mesh import Mesh, MeshLike, as_mesh

__all__ = [
    "BACKGROUND",
    "FRONT",
    "UNLABELLED_GRAY",
    "UP",
    "VIEW_ANGLE_DEG",
    "Camera",
    "export_ply",
    "plot_curves",
    "render_labels",
    "render_panels",
    "render_scalar",
    "require_renderer",
    "shape_camera",
]


VIEW_ANGLE_DEG = 30.0
"""Vertical field of view of every render (VTK's default), in degrees."""

BACKGROUND = "white"
UNLABELLED_GRAY = NO_LABEL_GRAY
"""RGBA color of vertices labelled −1 (in no region)."""

UP = "+z"
"""Up direction of the shapes: TOSCA, SHREC'10, KIDS and SHREC'16 are z-up."""

FRONT = "-y"
"""Direction the shapes face: the TOSCA, KIDS and SHREC'16 humans and the TOSCA and
SHREC'10 animals all face −y (the animals' heads are at −y)."""

_AXES = {"x": 0, "y": 1, "z": 2}

_INSTALL_HINT = "albo.viz needs pyvista and matplotlib; install them with: pip install 'albo[viz]'"


def _pyvista() -> Any:
    """Import PyVista configured for off-screen rendering, or explain how to get it."""
    try:
        import pyvista
        import vtk
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    # VTK first tries an X display and logs a warning before falling back to EGL/OSMesa.
    vtk.vtkLogger.SetStderrVerbosity(vtk.vtkLogger.VERBOSITY_ERROR)
    pyvista.OFF_SCREEN = True
    return pyvista


def require_renderer() -> None:
    """Raise the ImportError naming the ``viz`` extra if PyVista, VTK or Matplotlib is missing.

    A command that renders at its end checks this before its long work.
    """
    _pyvista()
    _figure(1.0, 1.0)


def _figure(width_in: float, height_in: float) -> Any:
    """A Matplotlib figure on the Agg canvas, independent of pyplot's global state."""
    try:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    figure = Figure(figsize=(width_in, height_in), dpi=120)
    FigureCanvasAgg(figure)
    return figure


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: where it is, what it looks at, which way is up (model units)."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float]
    view_up: tuple[float, float, float]

    def as_pyvista(self) -> list[tuple[float, float, float]]:
        """The ``[position, focal_point, view_up]`` list PyVista's ``camera_position`` takes."""
        return [self.position, self.focal_point, self.view_up]


def shape_camera(
    mesh: Mesh,
    aspect: float = 1.0,
    elevation: float = 10.0,
    up: str = UP,
    front: str = FRONT,
) -> Camera:
    """The fixed camera albo uses for a shape.

    The rule uses the axis-aligned bounding box and the data's orientation
    convention (``up``, and ``front``, the direction the shape faces), so it is
    deterministic and gives comparable views of two poses of one shape:

    - a shape thinner front-to-back than side-to-side (a standing human) is seen
      from the front, looking against ``front``;
    - a shape longer front-to-back (a four-legged animal) is seen from its left
      side, so that its head is on the left of the image;
    - a shape whose up extent is the smallest does not follow the convention: it is
      taken to be stored in the graphics convention of the classic meshes (Stanford
      bunny, knight: y up, facing +z), i.e. seen along the ``up`` axis from its
      positive side with ``−front`` (+y) up in the image.

    The viewpoint is raised by ``elevation`` towards the image's up direction, and
    the distance fits the whole shape in a view of the given aspect ratio.

    Parameters
    ----------
    mesh : Mesh or (V, F)
        The shape.
    aspect : float
        Width / height of the image the camera will fill.
    elevation : float
        Rotation of the viewpoint towards the image's up direction, in degrees.
    up, front : str
        Signed coordinate axes (``"+z"``, ``"-y"``, ...) on two different axes: the
        shape's up direction and the direction it faces. The defaults :data:`UP` and
        :data:`FRONT` are those of TOSCA, SHREC'10, KIDS and SHREC'16.

    Returns
    -------
    Camera

    Raises
    ------
    ValueError
        For a non-positive ``aspect``, or ``up``/``front`` that are not signed axes
        or lie on the same axis.
    """
    mesh = as_mesh(mesh)
    if aspect <= 0:
        raise ValueError(f"aspect must be positive, got {aspect}")
    up_direction, front_direction = _signed_axis(up, "up"), _signed_axis(front, "front")
    if abs(up_direction @ front_direction) > 0:
        raise ValueError(f"up and front must lie on different axes, got {up!r} and {front!r}")
    shapes_right = np.cross(front_direction, up_direction)
    low, high = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    centre = (low + high) / 2
    extent = high - low
    up_extent, depth, width = (
        float(np.abs(direction) @ extent)
        for direction in (up_direction, front_direction, shapes_right)
    )
    if up_extent < min(depth, width):  # a y-up graphics mesh (defaults): from +z, +y up
        toward_camera, screen_up = up_direction, -front_direction
    elif depth <= width:  # standing, facing the camera
        toward_camera, screen_up = front_direction, up_direction
    else:  # long front-to-back: from its left side
        toward_camera, screen_up = -shapes_right, up_direction
    lift = math.radians(elevation)
    toward_camera = math.cos(lift) * toward_camera + math.sin(lift) * screen_up
    screen_up = screen_up - (screen_up @ toward_camera) * toward_camera
    screen_up /= np.linalg.norm(screen_up)
    right = np.cross(screen_up, toward_camera)
    offsets = mesh.vertices - centre
    half_width = np.abs(offsets @ right).max()
    half_height = np.abs(offsets @ screen_up).max()
    half_depth = np.abs(offsets @ toward_camera).max()
    fit_half_height = 1.12 * max(half_height, half_width / aspect, 1e-12)
    distance = fit_half_height / math.tan(math.radians(VIEW_ANGLE_DEG) / 2) + half_depth
    position = centre + distance * toward_camera
    return Camera(tuple(position.tolist()), tuple(centre.tolist()), tuple(screen_up.tolist()))


def _signed_axis(text: str, what: str) -> np.ndarray:
    """The unit vector (3,) of a signed axis name such as ``"+z"`` or ``"-y"``."""
    if not (isinstance(text, str) and len(text) == 2 and text[0] in "+-" and text[1] in _AXES):
        raise ValueError(f"{what} must be a signed axis such as '+z' or '-y', got {text!r}")
    return (1.0 if text[0] == "+" else -1.0) * np.eye(3)[_AXES[text[1]]]


def _unicode_font() -> str | None:
    """A TrueType font with Greek letters (Matplotlib's DejaVu Sans); VTK's own has none."""
    try:
        from matplotlib import font_manager
    except ImportError:
        return None
    return font_manager.findfont("DejaVu Sans", fallback_to_default=True)


def _polydata(pv: Any, mesh: Mesh) -> Any:
    return pv.PolyData.from_regular_faces(mesh.vertices, mesh.faces)


def _checked_field(mesh: Mesh, values: Any, kind: str) -> np.ndarray:
    values = np.asarray(values)
    if kind != "rgb" and values.shape != (mesh.n_vertices,):
        raise ValueError(
            f"a {kind} field needs one value per vertex: shape ({mesh.n_vertices},), "
            f"got {values.shape}"
        )
    if kind == "rgb":
        if values.shape[1:] not in {(3,), (4,)} or len(values) != mesh.n_vertices:
            raise ValueError(
                f"rgb colours need shape ({mesh.n_vertices}, 3 or 4), got {values.shape}"
            )
        return values
    if kind == "labels":
        if not np.issubdtype(values.dtype, np.integer):
            raise ValueError("labels must be integers (−1 for unlabelled vertices)")
        return values.astype(np.int64)
    values = values.astype(np.float64)
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{np.count_nonzero(~np.isfinite(values))} value(s) are NaN or infinite")
    return values


def render_panels(
    meshes: Sequence[Mesh],
    fields: Sequence[Any],
    path: str | Path,
    titles: Sequence[str] | None = None,
    *,
    kind: str = "scalar",
    cmap: str = "viridis",
    clim: tuple[float, float] | Sequence[tuple[float, float] | None] | None = None,
    cameras: Sequence[Camera | None] | None = None,
    panel_size: tuple[int, int] = (420, 480),
    scalar_bar: bool = True,
    bar_title: str | Sequence[str] = "",
) -> Path:
    """Render meshes side by side, each coloured by its per-vertex field, to a PNG.

    Parameters
    ----------
    meshes : sequence of Mesh, length P
        One shape per panel, left to right.
    fields : sequence of ndarray, each shape (n_p,)
        Per-vertex values (``kind="scalar"``) or integer labels, −1 for none
        (``kind="labels"``), one array per mesh.
    path : str or Path
        Output PNG file (parent folders are created).
    titles : sequence of str, optional
        A caption per panel.
    kind : {"scalar", "labels", "rgb"}
        How to colour the fields (``"rgb"``: fields are (n_p, 3 or 4) uint8 colours).
    cmap : str
        Matplotlib colormap name for scalar fields.
    clim : (low, high), or a sequence of them (None = own range), optional
        Color limits for scalar fields; one pair for all panels, or one per panel.
        By default each panel uses its own min and max.
    cameras : sequence of Camera or None, optional
        Per-panel camera; by default :func:`shape_camera` of each mesh.
    panel_size : (width, height)
        Pixels per panel.
    scalar_bar : bool
        Draw a colour bar under each scalar panel (with its range and ``bar_title``).
    bar_title : str or sequence of str
        What the bar measures, with its units (``"κ_max [1/length]"``): one for all
        panels or one per panel.

    Returns
    -------
    Path
        The PNG written.
    """
    if kind not in {"scalar", "labels", "rgb"}:
        raise ValueError(f"kind must be 'scalar', 'labels' or 'rgb', got {kind!r}")
    meshes = [as_mesh(m) for m in meshes]
    if not meshes or len(fields) != len(meshes):
        raise ValueError(f"need one field per mesh, got {len(meshes)} meshes, {len(fields)} fields")
    n_panels = len(meshes)
    titles = list(titles) if titles is not None else [""] * n_panels
    cameras = list(cameras) if cameras is not None else [None] * n_panels
    clims: list[tuple[float, float] | None]
    if clim is None or (len(clim) == 2 and np.isscalar(clim[0])):
        clims = [cast("tuple[float, float] | None", clim)] * n_panels
    else:
        clims = list(cast("Sequence[tuple[float, float] | None]", clim))
    bar_titles = [bar_title] * n_panels if isinstance(bar_title, str) else list(bar_title)
    if not len(titles) == len(cameras) == len(clims) == len(bar_titles) == n_panels:
        raise ValueError(
            "titles, cameras, clim and bar_title (when per panel) need one entry per mesh"
        )

    pv = _pyvista()
    font = _unicode_font()
    width, height = panel_size
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    plotter = pv.Plotter(
        off_screen=True, shape=(1, n_panels), window_size=(width * n_panels, height), border=False
    )
    try:
        plotter.set_background(BACKGROUND)
        for column, (mesh, field, title, camera, panel_clim, panel_bar) in enumerate(
            zip(meshes, fields, titles, cameras, clims, bar_titles, strict=True)
        ):
            plotter.subplot(0, column)
            values = _checked_field(mesh, field, kind)
            polydata = _polydata(pv, mesh)
            if kind in {"labels", "rgb"}:
                colors = label_colors(values) if kind == "labels" else values
                polydata.point_data["rgba"] = colors
                plotter.add_mesh(polydata, scalars="rgba", rgba=True, smooth_shading=True)
            else:
                polydata.point_data["value"] = values
                low, high = panel_clim if panel_clim is not None else (values.min(), values.max())
                if high <= low:
                    high = low + 1.0
                plotter.add_mesh(
                    polydata,
                    scalars="value",
                    cmap=cmap,
                    clim=(float(low), float(high)),
                    smooth_shading=True,
                    show_scalar_bar=False,
                )
                if scalar_bar:
                    _add_bar(plotter, panel_bar, column, font)
            if title:
                plotter.add_text(
                    title, position="upper_edge", font_size=10, color="black", font_file=font
                )
            camera = camera or shape_camera(mesh, aspect=width / height)
            plotter.camera_position = camera.as_pyvista()
            plotter.camera.view_angle = VIEW_ANGLE_DEG
            plotter.reset_camera_clipping_range()
        with atomic_path(path) as temporary:
            plotter.screenshot(str(temporary))
    finally:
        plotter.close()
    return path


def _add_bar(plotter: Any, title: str, column: int, font: str | None) -> None:
    """A horizontal colour bar under the current panel, its title in a Unicode font."""
    import vtk

    # PyVista keys bars by title: trailing spaces keep each panel's bar its own
    bar = plotter.add_scalar_bar(
        title=title + " " * column,
        color="black",
        n_labels=3,
        fmt="%.3g",
        vertical=False,
        position_x=0.12,
        position_y=0.03,
        width=0.76,
        height=0.09,
        title_font_size=13,
        label_font_size=11,
    )
    if font is not None:
        for text in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
            text.SetFontFamily(vtk.VTK_FONT_FILE)
            text.SetFontFile(font)


def render_scalar(
    mesh: MeshLike,
    values: Any,
    path: str | Path,
    camera: Camera | None = None,
    cmap: str = "viridis",
    clim: tuple[float, float] | None = None,
    title: str = "",
    window_size: tuple[int, int] = (640, 560),
    scalar_bar: bool = True,
    bar_title: str = "",
) -> Path:
    """Render a per-vertex scalar on a mesh to a PNG.

    Parameters
    ----------
    mesh : Mesh, (V, F), trimesh.Trimesh or PointCloud
        The shape, n vertices (a cloud is drawn as its local triangulation).
    values : ndarray, shape (n,)
        The function to show (finite).
    path : str or Path
        Output PNG.
    camera : Camera, optional
        Defaults to :func:`shape_camera`.
    cmap : str
        Matplotlib colormap name.
    clim : (low, high), optional
        Color limits; default the values' range.
    title : str
        Caption.
    window_size : (width, height)
        Image size in pixels.
    scalar_bar : bool
        Draw a colour bar.
    bar_title : str
        What the bar measures, with its units.

    Returns
    -------
    Path
    """
    return render_panels(
        [as_mesh(mesh)],
        [values],
        path,
        [title],
        kind="scalar",
        cmap=cmap,
        clim=clim,
        cameras=[camera],
        panel_size=window_size,
        scalar_bar=scalar_bar,
        bar_title=bar_title,
    )


def render_labels(
    mesh: Mesh,
    labels: Any,
    path: str | Path,
    camera: Camera | None = None,
    title: str = "",
    window_size: tuple[int, int] = (640, 560),
) -> Path:
    """Render a per-vertex labelling (regions) on a mesh to a PNG.

    Parameters
    ----------
    mesh : Mesh or (V, F)
        The shape, n vertices.
    labels : ndarray of int, shape (n,)
        Region index per vertex; −1 (in no region) is drawn gray.
    path : str or Path
        Output PNG.
    camera : Camera, optional
        Defaults to :func:`shape_camera`.
    title : str
        Caption.
    window_size : (width, height)
        Image size in pixels.

    Returns
    -------
    Path
    """
    return render_panels(
        [as_mesh(mesh)],
        [labels],
        path,
        [title],
        kind="labels",
        cameras=[camera],
        panel_size=window_size,
    )


def plot_curves(
    x: Any,
    curves: Mapping[str, Any],
    path: str | Path,
    xlabel: str,
    ylabel: str,
    title: str = "",
    colors: Mapping[str, Any] | None = None,
    percent_x: bool = False,
    dashed: Sequence[str] = (),
) -> Path:
    """Plot named curves over a common x axis (repeatability, hit ratio) to a PNG.

    Parameters
    ----------
    x : ndarray, shape (T,)
        Abscissae shared by all curves.
    curves : mapping of str to ndarray, shape (T,)
        Legend name → y values.
    path : str or Path
        Output PNG.
    xlabel, ylabel, title : str
        Axis labels and title.
    colors : mapping of str to colour, optional
        Matplotlib colour (name or RGB tuple) per curve name (default: the ``tab10``
        cycle, ``tab20`` beyond 10 curves).
    percent_x : bool
        Label x ticks as percentages of the values (x given as fractions).
    dashed : sequence of str
        Names of the curves drawn dashed (e.g. synthetic data).

    Returns
    -------
    Path
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or not curves:
        raise ValueError("plot_curves needs a 1-D x and at least one curve")
    from matplotlib import colormaps

    figure = _figure(5.5, 4.0)
    axes = figure.add_subplot()
    # tab10/tab20 are ListedColormaps, which have .colors
    cycle = colormaps["tab10" if len(curves) <= 10 else "tab20"].colors  # type: ignore[attr-defined]
    for index, (name, y) in enumerate(curves.items()):
        y = np.asarray(y, dtype=np.float64)
        if y.shape != x.shape:
            raise ValueError(f"curve {name!r} has shape {y.shape}, x has {x.shape}")
        color = (colors or {}).get(name, cycle[index % len(cycle)])
        axes.plot(
            100 * x if percent_x else x,
            y,
            label=name,
            color=color,
            linewidth=1.8,
            linestyle="--" if name in dashed else "-",
        )
    axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    if title:
        axes.set_title(title, fontsize=10)
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    figure.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as temporary:
        figure.savefig(temporary)
    return path


def export_ply(
    mesh: Mesh,
    path: str | Path,
    values: Any | None = None,
    labels: Any | None = None,
    name: str = "value",
) -> Path:
    """Write a mesh to PLY coloured by a scalar or a labelling, keeping the raw data.

    Parameters
    ----------
    mesh : Mesh or (V, F)
        The shape, n vertices.
    path : str or Path
        Output ``.ply`` file.
    values : ndarray, shape (n,), optional
        Scalar field: colours from :func:`albo.colors.scalar_colors`, and the
        values themselves as a float property called ``name``.
    labels : ndarray of int, shape (n,), optional
        Labelling (−1 = none, gray), stored as colours and as a ``label`` property.
    name : str
        Property name for ``values``.

    Returns
    -------
    Path
    """
    from albo.io import save_mesh

    mesh = as_mesh(mesh)
    if (values is None) == (labels is None):
        raise ValueError("give exactly one of values or labels")
    if Path(path).suffix.lower() != ".ply":
        raise ValueError(f"export_ply writes .ply files, got {Path(path).name!r}")
    if labels is not None:
        labels = _checked_field(mesh, labels, "labels")
        return save_mesh(
            path, mesh, vertex_colors=label_colors(labels), vertex_data={"label": labels}
        )
    values = _checked_field(mesh, values, "scalar")
    return save_mesh(path, mesh, vertex_colors=scalar_colors(values), vertex_data={name: values})
