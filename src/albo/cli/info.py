"""``albo info``: what a mesh file holds and everything wrong with it."""

from __future__ import annotations

import argparse

import numpy as np

from albo.cli import EXIT_UNUSABLE
from albo.cli._common import add_mesh_argument, mesh_path

__all__ = [
    "register",
    "run",
]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``info`` subcommand."""
    parser = subparsers.add_parser(
        "info",
        help="report counts, size, topology and every validation finding of a mesh",
        description=(
            "Print vertex/face/edge counts, bounding box, surface area, connected "
            "components, boundary loops, Euler characteristic and genus, and every "
            "validation finding with its count. Exit code 0 when albo can use the mesh, "
            "2 when it cannot (run with --repair to see the repaired mesh)."
        ),
    )
    add_mesh_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the report; return 0 if the mesh is usable, 2 if not."""
    from albo.io import parse_mesh
    from albo.validation import repair, validate

    path = mesh_path(args.mesh)
    mesh = parse_mesh(path)
    if args.repair:
        mesh, index_map = repair(mesh)
        print(f"repaired      removed {int(np.count_nonzero(index_map < 0))} vertices")
    report = validate(mesh)
    lo, hi = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    lines = [
        f"mesh          {path}",
        f"vertices      {mesh.n_vertices}",
        f"faces         {mesh.n_faces}",
        f"edges         {len(mesh.edges)}",
        f"bounding box  min {_fmt(lo)}  max {_fmt(hi)}  size {_fmt(hi - lo)}",
        f"surface area  {mesh.area:.6g}",
        f"mean edge     {mesh.edge_lengths.mean():.6g}",
        f"components    {report.n_components}",
        f"boundary      {report.n_boundary_loops} loop(s), {len(mesh.boundary_edges)} edges",
        f"euler char.   {report.euler_characteristic}",
        f"genus         {report.genus if report.genus is not None else 'undefined'}",
    ]
    print("\n".join(lines))
    if not report.findings:
        print("findings      none: the mesh is clean")
    for finding in report.findings:
        tag = "FATAL" if finding.fatal else "warn "
        print(f"  {tag} {finding.code}: {finding.message}")
    usable = report.usable
    print(f"usable        {'yes' if usable else 'no (see FATAL findings)'}")
    return 0 if usable else EXIT_UNUSABLE


def _fmt(vector: np.ndarray) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in vector) + ")"
