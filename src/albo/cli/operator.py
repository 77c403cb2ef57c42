"""``albo operator``: build the stiffness and mass matrices and save them."""

from __future__ import annotations

import argparse
import dataclasses
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

from albo.cli._common import add_mesh_argument, add_operator_arguments, build_operator, read_mesh
from albo.mesh import Mesh
from albo.points import PointCloud

__all__ = [
    "register",
    "run",
]


if TYPE_CHECKING:
    from albo.curvature import Curvature


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``operator`` subcommand."""
    parser = subparsers.add_parser(
        "operator",
        help="stiffness S and mass M of the (anisotropic) Laplace-Beltrami operator",
        description=(
            "Assemble S (symmetric PSD, S·1 = 0) and M for the chosen operator and write "
            "them, with the per-vertex curvature (from the --curvature-method and "
            "--normalize-area options, also for lb) and the parameters, to one .npz file. "
            "Load it with albo.operators.load_operator(path), which returns an Operator "
            "with scipy CSR stiffness and mass (keys stiffness_data/indices/indptr/shape, "
            "mass_..., kmin, kmax, dmin, dmax, normals, params as JSON)."
        ),
    )
    add_mesh_argument(parser)
    add_operator_arguments(parser)
    parser.add_argument(
        "-o", "--output", default="operator.npz", metavar="NPZ", help="output file (.npz)"
    )
    parser.set_defaults(
        func=run, outputs={"output": {".npz": "NumPy archive for albo.operators.load_operator"}}
    )


def run(args: argparse.Namespace) -> int:
    """Build the operator and write it; returns the exit code."""
    output = Path(args.output)
    if output.suffix.lower() != ".npz":
        raise ValueError(f"output must end in .npz, got {output.name!r}")
    mesh = read_mesh(args)
    start = time.perf_counter()
    op = build_operator(mesh, args)
    if op.curvature is None:  # the isotropic operator needs none; the file still carries it
        op = dataclasses.replace(op, curvature=_requested_curvature(mesh, args))
    elapsed = time.perf_counter() - start
    output.parent.mkdir(parents=True, exist_ok=True)
    op.save(output)
    params = op.params
    described = ", ".join(
        f"{key}={params[key]}"
        for key in ("kind", "alpha", "psi", "pairing", "mass")
        if key in params
    )
    print(
        f"{op.n} vertices, {op.stiffness.nnz} stiffness entries ({described}) "
        f"built in {elapsed:.2f} s -> {output}"
    )
    return 0


def _requested_curvature(mesh: Mesh | PointCloud, args: argparse.Namespace) -> Curvature:
    """The curvature the curvature options ask for, on the mesh the operator was built on.

    Parameters
    ----------
    mesh : Mesh or PointCloud
        The input mesh (n vertices) or cloud (n points).
    args : argparse.Namespace
        Parsed options: ``curvature_method`` and ``normalize_area`` are honoured
        as by the curvature-based operators, so an ``lb`` file carries the same
        curvature as an ``alb`` file built with the same options.

    Returns
    -------
    Curvature
        kmin, kmax (n,) and frames (n, 3); with ``--normalize-area`` estimated on
        the mesh scaled to unit total area.
    """
    from albo.cli._common import given_options
    from albo.cloud_curvature import shape_curvature
    from albo.local_triangulation import local_triangulation

    options = given_options(args, ("curvature_method", "normalize_area"))
    method = {"method": options["curvature_method"]} if "curvature_method" in options else {}
    if options.get("normalize_area"):
        if isinstance(mesh, PointCloud):
            # as the operators do: estimated on the points, then scaled to the unit area
            # of the (weighted) local triangulation
            triangulation = local_triangulation(mesh)
            area = float(triangulation.weights @ triangulation.mesh.face_areas)
            return shape_curvature(mesh, **method).scaled(math.sqrt(area))
        mesh = mesh.with_vertices(mesh.vertices / math.sqrt(mesh.area))
    return shape_curvature(mesh, **method)
