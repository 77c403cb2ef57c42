"""Arguments and steps shared by several subcommands."""

from __future__ import annotations

import argparse
import inspect
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from albo.curvature import CURVATURE_METHODS
from albo.mesh import Mesh, MeshError
from albo.operators import MASS_TYPES
from albo.points import PointCloud
from albo.tensor import MAX_ALPHA, PAIRINGS, PSI_FUNCTIONS

__all__ = [
    "OPERATOR_OPTIONS",
    "add_mesh_argument",
    "add_operator_arguments",
    "add_points_arguments",
    "alpha_value",
    "warn_ignored",
    "build_operator",
    "finite_float",
    "non_negative_float",
    "positive_int",
    "given_options",
    "library_default",
    "mesh_path",
    "read_mesh",
    "read_shape",
]


def add_mesh_argument(parser: argparse.ArgumentParser) -> None:
    """Add the positional MESH argument (a file, or ``sample:NAME`` for a bundled shape).

    Also ``--repair``, and for point clouds ``--as-points`` and ``--neighbors K``.
    """
    parser.add_argument(
        "mesh",
        metavar="MESH",
        help="mesh file (OFF incl. SHREC'10 variant, OBJ, PLY, STL), point cloud (PLY without "
        "faces, XYZ/PTS/TXT columns, NPY) or sample:horse / sample:wolf",
    )
    parser.add_argument(
        "--repair",
        action="store_true",
        help="drop unreferenced vertices, zero-area and duplicate faces, fix face orientation",
    )
    add_points_arguments(parser)


def add_points_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--as-points``, ``--neighbors K``, ``--smooth N`` (point clouds, docs/operator.md)."""
    from albo.points import DEFAULT_NEIGHBORS

    parser.add_argument(
        "--as-points",
        action="store_true",
        help="read a mesh file's vertices as a point cloud (faces ignored)",
    )
    parser.add_argument(
        "--neighbors",
        type=int,
        default=DEFAULT_NEIGHBORS,
        metavar="K",
        help="nearest neighbours of a point cloud's local triangulations and curvature fits "
        f"(default {DEFAULT_NEIGHBORS})",
    )
    parser.add_argument(
        "--smooth",
        type=int,
        default=0,
        metavar="N",
        help="passes of jet smoothing of a point cloud before its normals, curvature and "
        "local triangles are estimated (default 0: none; docs/operator.md)",
    )


def mesh_path(spec: str) -> Path:
    """The file a MESH argument names: a path, or ``sample:NAME`` for a bundled shape."""
    from albo.io import mesh_file

    return mesh_file(spec)


def read_mesh(args: argparse.Namespace) -> Mesh | PointCloud:
    """Load the shape named by ``args.mesh`` (raises :class:`albo.MeshError` if unusable).

    A point-cloud file, or any file with ``--as-points``, gives a :class:`albo.PointCloud`
    with ``--neighbors`` neighbours; every command reads it where it reads a mesh.
    """
    return read_shape(args.mesh, args)


def read_shape(spec: str, args: argparse.Namespace) -> Mesh | PointCloud:
    """The mesh or point cloud a MESH argument names, with the options of ``args``."""
    from albo.io import is_point_file, load_mesh, load_points, load_repaired

    path = mesh_path(spec)
    if getattr(args, "as_points", False) or is_point_file(path):
        if getattr(args, "repair", False):
            raise MeshError(f"{path.name}: --repair applies to meshes, not to point clouds")
        return load_points(
            path,
            neighbors=args.neighbors,
            as_points=args.as_points,
            smooth=getattr(args, "smooth", 0),
        )
    return load_repaired(path).mesh if getattr(args, "repair", False) else load_mesh(path)


def library_default(function: Callable[..., Any], name: str) -> Any:
    """The default of parameter ``name`` of a library function, as its signature states it."""
    return inspect.signature(function).parameters[name].default


def given_options(args: argparse.Namespace, names: tuple[str, ...]) -> dict[str, Any]:
    """The options among ``names`` that the user gave (their defaults are ``SUPPRESS``)."""
    return {name: getattr(args, name) for name in names if hasattr(args, name)}


OPERATOR_OPTIONS = (
    "alpha",
    "psi",
    "pairing",
    "angle",
    "mass",
    "curvature_method",
    "curvature_scale",
    "normalize_area",
)
"""The operator options :func:`add_operator_arguments` adds (library keyword names)."""


def add_operator_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that choose and parametrize the Laplace-Beltrami operator.

    Options left out are not passed on, so the operator function's own defaults apply;
    the help texts show those defaults, read from the function's signature.
    """
    from albo.operators import OPERATOR_KINDS, anisotropic_laplacian

    def default(name: str) -> Any:
        return library_default(anisotropic_laplacian, name)

    group = parser.add_argument_group("operator (options left out take the library's defaults)")
    group.add_argument(
        "--operator",
        choices=list(OPERATOR_KINDS),
        default="alb",
        help="anisotropic (alb, default), isotropic cotangent (lb) or Kim et al. (kim)",
    )
    suppress = argparse.SUPPRESS
    group.add_argument(
        "--alpha",
        type=alpha_value,
        default=suppress,
        help=f"anisotropy strength α, 0 = isotropic (default {default('alpha'):g})",
    )
    group.add_argument(
        "--psi",
        choices=list(PSI_FUNCTIONS),
        default=suppress,
        help=f"damping ψ_α(κ): 1/(1+α|κ|) (rational) or exp(−α|κ|) (default {default('psi')})",
    )
    group.add_argument(
        "--pairing",
        choices=list(PAIRINGS),
        default=suppress,
        help="own: each direction damped by its own curvature (authors' code); cross: Eq. (3) "
        f"(default {default('pairing')})",
    )
    group.add_argument(
        "--angle",
        type=finite_float,
        default=suppress,
        help="rotate the principal frame by this angle in degrees, for anisotropic descriptors "
        f"(default {math.degrees(default('angle')):g})",
    )
    group.add_argument(
        "--mass",
        choices=list(MASS_TYPES),
        default=suppress,
        help=f"mass matrix type (default {default('mass')})",
    )
    group.add_argument(
        "--curvature-method",
        choices=list(CURVATURE_METHODS),
        default=suppress,
        help="principal curvature estimator, reference = the toolbox the paper used "
        f"(default {default('curvature_method')})",
    )
    group.add_argument(
        "--curvature-scale",
        default=suppress,
        help="length multiplying κ before ψ: auto, mean_edge, sqrt_area, none or a number "
        f"(default {default('curvature_scale')})",
    )
    group.add_argument(
        "--normalize-area",
        action="store_true",
        default=suppress,
        help="scale the mesh to unit total area first",
    )


def build_operator(mesh: Mesh | PointCloud, args: argparse.Namespace):
    """Build the operator chosen by :func:`add_operator_arguments` options.

    Only the options given, and among them those the operator kind takes, are passed to
    :func:`albo.operators.build` (``lb`` takes ``--mass`` and ``--normalize-area``; the
    curvature options still choose the curvature ``albo operator`` stores with it).
    """
    from albo.operators import OPERATOR_KINDS, build

    accepted = inspect.signature(OPERATOR_KINDS[args.operator]).parameters
    given = given_options(args, OPERATOR_OPTIONS)
    used_anyway = (
        ("curvature_method", "normalize_area") if getattr(args, "command", "") == "operator" else ()
    )
    warn_ignored(
        args,
        [name for name in given if name not in accepted and name not in used_anyway],
        f"--operator {args.operator}",
    )
    options = {name: value for name, value in given.items() if name in accepted}
    if "angle" in options:
        options["angle"] = math.radians(options["angle"])
    if "curvature_scale" in options:
        options["curvature_scale"] = _scale(options["curvature_scale"])
    return build(args.operator, mesh, **options)


def finite_float(text: str) -> float:
    """An argparse type: a finite number (``nan`` and ``inf`` are refused by name)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def warn_ignored(args: argparse.Namespace, names: list[str], context: str) -> None:
    """Warn once that options given on the command line do nothing in ``context``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``console`` (:class:`albo.console.Console`).
    names : list of str
        Option destinations (``"alpha"``, shown as ``--alpha``) or flags (``"--clusters"``).
    context : str
        What makes them void, e.g. ``"--operator lb"``.
    """
    if names and getattr(args, "console", None) is not None:
        flags = ", ".join(
            name if name.startswith("-") else "--" + name.replace("_", "-") for name in names
        )
        verb = "does" if len(names) == 1 else "do"
        args.console.warning(f"{flags} {verb} nothing with {context} (ignored)")


def alpha_value(text: str) -> float:
    """An argparse type: the anisotropy strength α, a number in [0, MAX_ALPHA]."""
    value = non_negative_float(text)
    if value > MAX_ALPHA:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_ALPHA:g} (ψ_α vanishes on every curved face above), got {text!r}"
        )
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number ≥ 0 (α, times, widths)."""
    value = finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be ≥ 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An argparse type: a whole number ≥ 1 (``-k``, counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {text!r}")
    return value


def _scale(text: str) -> str | float:
    """A curvature scale option: a name, or a positive number of length units."""
    try:
        return float(text)
    except ValueError:
        return text
