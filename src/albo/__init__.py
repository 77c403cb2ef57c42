"""albo: anisotropic Laplace-Beltrami operators for 3D shape analysis.

The public API is flat, in the style of libigl::

    import albo
    mesh = albo.load_mesh("horse0.off")  # albo.load_repaired: (mesh, index_map)
    op = albo.anisotropic_laplacian(mesh, alpha=10.0)
    spec = albo.eigen(op, k=100)
    h = albo.hks(spec)

Names are imported lazily from their modules so that ``import albo`` stays fast.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"

_PUBLIC = {
    # mesh and input
    "Mesh": "mesh",
    "MeshError": "mesh",
    "ReindexedMesh": "mesh",
    "as_mesh": "mesh",
    "load_mesh": "io",
    "load_repaired": "io",
    "save_mesh": "io",
    "load_labels": "io",
    "load_ref": "io",
    "validate": "validation",
    "repair": "validation",
    "PointCloud": "points",
    "load_points": "io",
    "validate_points": "point_validation",
    # geometry and operators
    "Curvature": "curvature",
    "CurvatureSettings": "curvature",
    "principal_curvature": "curvature",
    "load_curvature": "curvature",
    "Anisotropy": "tensor",
    "point_curvature": "cloud_curvature",
    "shape_curvature": "cloud_curvature",
    "anisotropy_tensor": "tensor",
    "Operator": "operators",
    "anisotropic_laplacian": "operators",
    "laplacian": "operators",
    "kim_laplacian": "operators",
    "load_operator": "operators",
    "as_operator": "operators",
    # spectral analysis
    "Spectrum": "spectrum",
    "eigen": "spectrum",
    "heat_diffusion": "diffusion",
    "heat_kernel": "diffusion",
    "hks": "descriptors",
    "sihks": "descriptors",
    "wks": "descriptors",
    "gps": "descriptors",
}

__all__ = ["__version__", *_PUBLIC]


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        module = importlib.import_module(f"albo.{_PUBLIC[name]}")
        return getattr(module, name)
    if name in {"regions", "evaluation", "datasets", "viz", "batch", "matching"}:
        return importlib.import_module(f"albo.{name}")
    raise AttributeError(f"module 'albo' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
