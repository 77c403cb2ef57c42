"""``albo heat``: heat diffused from one vertex, written as a colored PLY."""

from __future__ import annotations

import argparse

import numpy as np

from albo.cli._common import (
    add_mesh_argument,
    add_operator_arguments,
    build_operator,
    library_default,
    read_mesh,
)
from albo.cli.spectrum import Stages

__all__ = [
    "NEGATIVE_HEAT",
    "register",
    "run",
]


#: A spectral solution below −NEGATIVE_HEAT · max is a truncation artefact worth a warning.
NEGATIVE_HEAT = 1e-3


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``heat`` subcommand."""
    parser = subparsers.add_parser(
        "heat",
        help="heat diffusion from a source vertex (paper Fig. 3), saved as a colored PLY",
        description=(
            "Place a unit amount of heat at one vertex, let it diffuse for time T (mesh "
            "length units squared) under the chosen operator, and write a PLY with "
            "per-vertex colors and the temperature as the float property 'heat'. The "
            "implicit method takes --steps backward-Euler steps; the spectral method uses "
            "the K smallest eigenpairs."
        ),
    )
    add_mesh_argument(parser)
    parser.add_argument("--source", type=int, required=True, metavar="VERTEX", help="0-based")
    parser.add_argument(
        "--time", type=float, required=True, metavar="T", help="diffusion time (length²)"
    )
    from albo.diffusion import heat_diffusion

    method, steps = (
        library_default(heat_diffusion, "method"),
        library_default(heat_diffusion, "steps"),
    )
    parser.add_argument(
        "--method", choices=["implicit", "spectral"], default=method, help=f"({method})"
    )
    parser.add_argument("--steps", type=int, default=steps, help=f"implicit Euler steps ({steps})")
    k = library_default(heat_diffusion, "k")
    parser.add_argument(
        "-k", type=int, default=k, metavar="K", help=f"eigenpairs of the spectral method ({k})"
    )
    add_operator_arguments(parser)
    parser.add_argument("-o", "--output", default="heat.ply", metavar="PLY", help="output .ply")
    parser.add_argument(
        "--png", metavar="PNG", help="also render the heat with a colour bar (needs albo[viz])"
    )
    parser.set_defaults(
        func=run,
        outputs={
            "output": {".ply": "colored mesh with the heat property"},
            "png": {".png": "image"},
        },
    )


def run(args: argparse.Namespace) -> int:
    """Diffuse and write the PLY."""
    from albo.colors import scalar_colors
    from albo.diffusion import heat_diffusion
    from albo.io import save_mesh

    stages = Stages(
        ["loading mesh", "building operator", "diffusing", "saving"],
        "albo heat",
        console=args.console,
    )
    try:
        with stages.stage("loading mesh"):
            mesh = read_mesh(args)
        if not 0 <= args.source < mesh.n_vertices:
            raise ValueError(f"--source must be in [0, {mesh.n_vertices - 1}], got {args.source}")
        if args.method == "spectral" and not 1 <= args.k <= mesh.n_vertices:
            raise ValueError(
                f"-k must be in [1, {mesh.n_vertices}] (the mesh's vertices), got {args.k}"
            )
        with stages.stage("building operator"):
            op = build_operator(mesh, args)
        with stages.stage("diffusing"):
            initial = np.zeros(mesh.n_vertices)
            initial[args.source] = 1.0 / op.mass.diagonal()[args.source]
            heat = heat_diffusion(
                op, initial, args.time, method=args.method, steps=args.steps, k=args.k
            )
        with stages.stage("saving"):
            save_mesh(
                args.output, mesh, vertex_colors=scalar_colors(heat), vertex_data={"heat": heat}
            )
            if args.png:
                from albo import viz

                viz.render_scalar(
                    mesh, heat, args.png, cmap="turbo",
                    title=f"heat from vertex {args.source}, t = {args.time:g} ({args.method})",
                    bar_title="heat u(t) [1/length²]",
                )  # fmt: skip
    finally:
        stages.close()
    if args.method == "spectral" and heat.min() < -NEGATIVE_HEAT * heat.max():
        args.console.warning(
            f"the spectral solution with {args.k} eigenpairs has negative temperatures "
            f"(down to {heat.min():.3g}, max {heat.max():.3g}): too few eigenpairs for "
            f"t = {args.time:g}; use a larger -k or --method implicit"
        )
    total = float(np.sum(op.mass @ heat))
    print(
        f"{mesh.name or args.mesh}: heat from vertex {args.source} after t = {args.time:g} "
        f"({args.method})\nmax {heat.max():.6g} at vertex {int(heat.argmax())}, "
        f"total {total:.12g}\nwrote {args.output}" + (f", {args.png}" if args.png else "")
    )
    return 0
