"""Arguments and steps shared by several subcommands."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

from albo.curvature import CURVATURE_METHODS
from albo.mesh import Mesh
from albo.operators import MASS_TYPES
from albo.tensor import PAIRINGS, PSI_FUNCTIONS


def add_mesh_argument(parser: argparse.ArgumentParser) -> None:
    """Add the positional MESH argument (a file, or ``sample:NAME`` for a bundled shape)."""
    parser.add_argument(
        "mesh",
        metavar="MESH",
        help="mesh file (OFF incl. SHREC'10 variant, OBJ, PLY, STL) or sample:horse / sample:wolf",
    )
    parser.add_argument(
        "--repair",
        action="store_true",
        help="drop unreferenced vertices, zero-area and duplicate faces, fix face orientation",
    )


def mesh_path(spec: str) -> Path:
    """The file a MESH argument names: a path, or ``sample:NAME`` for a bundled shape."""
    from albo.datasets import sample_path

    return sample_path(spec.split(":", 1)[1]) if spec.startswith("sample:") else Path(spec)


def read_mesh(args: argparse.Namespace) -> Mesh:
    """Load the mesh named by ``args.mesh`` (raises :class:`albo.MeshError` if unusable)."""
    from albo.io import load_mesh, load_repaired

    path = mesh_path(args.mesh)
    return load_repaired(path).mesh if args.repair else load_mesh(path)


def write_figures_report(command: str, make_report: Callable[[], Path]) -> int:
    """Run a figure-rendering command; print the report path, or why the viz extra is needed.

    Parameters
    ----------
    command : str
        The subcommand name, for the message (``"demo"``, ``"reproduce"``).
    make_report : callable () -> Path
        Computes and renders everything and returns the report written.

    Returns
    -------
    int
        0 after printing ``wrote REPORT``; 1 after printing to stderr the
        ImportError raised when the ``viz`` extra (pyvista, matplotlib) is
        missing, whose message says how to install it.
    """
    try:
        report = make_report()
    except ImportError as exc:
        print(f"albo {command}: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {report}")
    return 0


def add_operator_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that choose and parametrize the Laplace-Beltrami operator."""
    group = parser.add_argument_group("operator")
    group.add_argument(
        "--operator",
        choices=["alb", "lb", "kim"],
        default="alb",
        help="anisotropic (alb, default), isotropic cotangent (lb) or Kim et al. (kim)",
    )
    group.add_argument(
        "--alpha", type=float, default=10.0, help="anisotropy strength α (0 = isotropic)"
    )
    group.add_argument(
        "--psi",
        choices=list(PSI_FUNCTIONS),
        default="rational",
        help="damping ψ_α(κ): 1/(1+α|κ|) (rational) or exp(−α|κ|)",
    )
    group.add_argument(
        "--pairing",
        choices=list(PAIRINGS),
        default="own",
        help="own: each direction damped by its own curvature (authors' code); cross: Eq. (3)",
    )
    group.add_argument(
        "--angle",
        type=float,
        default=0.0,
        help="rotate the principal frame by this angle in degrees (anisotropic descriptors)",
    )
    group.add_argument(
        "--mass",
        choices=list(MASS_TYPES),
        default="voronoi",
        help="mass matrix type",
    )
    group.add_argument(
        "--curvature-method",
        choices=list(CURVATURE_METHODS),
        default="normal_cycle",
        help="principal curvature estimator (reference = the toolbox the paper used)",
    )
    group.add_argument(
        "--curvature-scale",
        default="auto",
        help="length multiplying κ before ψ: auto, mean_edge, sqrt_area, none or a number",
    )
    group.add_argument(
        "--normalize-area", action="store_true", help="scale the mesh to unit total area first"
    )


def build_operator(mesh: Mesh, args: argparse.Namespace):
    """Build the operator chosen by :func:`add_operator_arguments` options."""
    from albo import operators

    if args.operator == "lb":
        return operators.laplacian(mesh, mass=args.mass, normalize_area=args.normalize_area)
    build = operators.kim_laplacian if args.operator == "kim" else operators.anisotropic_laplacian
    return build(
        mesh,
        alpha=args.alpha,
        psi=args.psi,
        pairing=args.pairing,
        angle=math.radians(args.angle),
        mass=args.mass,
        curvature_method=args.curvature_method,
        curvature_scale=_scale(args.curvature_scale),
        normalize_area=args.normalize_area,
    )


def _scale(text: str) -> str | float:
    """A curvature scale option: a name, or a positive number of length units."""
    try:
        return float(text)
    except ValueError:
        return text
