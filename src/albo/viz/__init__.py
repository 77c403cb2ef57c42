"""Pictures of albo's results: PNGs and the interactive viewer page.

Fixed-view PNGs are :mod:`albo.viz.render`; the WebGL viewer page is :mod:`albo.viz.view`
with its fields from albo's results in :mod:`albo.viz.fields` (docs/viewer.md).

Every public name of both is importable from ``albo.viz``.
"""

from albo.viz.render import (
    BACKGROUND,
    FRONT,
    UNLABELLED_GRAY,
    UP,
    VIEW_ANGLE_DEG,
    Camera,
    export_ply,
    plot_curves,
    render_labels,
    render_panels,
    render_scalar,
    require_renderer,
    shape_camera,
)
from albo.viz.view import Field, ViewerPage, view

__all__ = [
    "BACKGROUND",
    "FRONT",
    "UNLABELLED_GRAY",
    "UP",
    "VIEW_ANGLE_DEG",
    "Camera",
    "Field",
    "ViewerPage",
    "export_ply",
    "plot_curves",
    "render_labels",
    "render_panels",
    "render_scalar",
    "require_renderer",
    "shape_camera",
    "view",
]
