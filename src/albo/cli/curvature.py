"""``albo curvature``: principal curvatures and directions per vertex."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from albo.cli._common import add_mesh_argument, read_mesh
from albo.curvature import CURVATURE_METHODS

__all__ = [
    "register",
    "run",
]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``curvature`` subcommand."""
    parser = subparsers.add_parser(
        "curvature",
        help="principal curvatures and directions (normal cycle or reference toolbox)",
        description=(
            "Estimate κ_min ≤ κ_max and their unit directions at every vertex. "
            "'-o FILE.npz' writes kmin, kmax (n,), dmin, dmax, normals (n, 3) "
            "(read with albo.curvature.load_curvature); '-o FILE.ply' writes the mesh "
            "colored by κ_max with kmin and kmax as per-vertex scalar properties."
        ),
    )
    add_mesh_argument(parser)
    parser.add_argument(
        "--method",
        choices=list(CURVATURE_METHODS),
        default="normal_cycle",
        help="normal_cycle (1/length, default) or the paper's reference toolbox (dimensionless)",
    )
    parser.add_argument(
        "--rings", type=int, help="normal_cycle only: neighbourhood size in rings (default 1)"
    )
    parser.add_argument(
        "--smoothing", type=int, help="reference only: smoothing passes (default 3)"
    )
    parser.add_argument(
        "-o", "--output", default="curvature.npz", metavar="FILE", help="output .npz or .ply"
    )
    parser.add_argument(
        "--png",
        metavar="PNG",
        help="also render κ_max with a colour bar (needs albo[viz]; limits at the 5th and "
        "95th percentiles, as Fig. 2)",
    )
    parser.set_defaults(
        func=run,
        outputs={
            "output": {".npz": "NumPy archive", ".ply": "mesh with curvature properties"},
            "png": {".png": "image"},
        },
    )


def run(args: argparse.Namespace) -> int:
    """Compute the curvature and write it; returns the exit code."""
    from albo.cloud_curvature import shape_curvature
    from albo.colors import scalar_colors
    from albo.io import save_mesh

    output = Path(args.output)
    # Each estimator has one option of its own; the other one is refused, not ignored.
    inapplicable = {
        "normal_cycle": ("smoothing", "reference"),
        "reference": ("rings", "normal_cycle"),
    }
    option, owner = inapplicable.get(args.method, (None, None))
    if option is not None and getattr(args, option) is not None:
        raise ValueError(f"--{option} applies to --method {owner} only, not {args.method}")
    options = {name: getattr(args, name) for name in ("rings", "smoothing")}
    mesh = read_mesh(args)
    start = time.perf_counter()
    curvature = shape_curvature(
        mesh,
        method=args.method,
        **{name: value for name, value in options.items() if value is not None},
    )
    elapsed = time.perf_counter() - start
    output.parent.mkdir(parents=True, exist_ok=True)
    if output.suffix.lower() == ".npz":
        curvature.save(output)
    else:
        save_mesh(
            output,
            mesh,
            vertex_colors=scalar_colors(curvature.kmax),
            vertex_data={"kmin": np.asarray(curvature.kmin), "kmax": np.asarray(curvature.kmax)},
        )
    written = str(output)
    if args.png:
        from albo import viz

        units = "1/length" if args.method == "normal_cycle" else "dimensionless"
        low, high = np.percentile(curvature.kmax, [5.0, 95.0])
        viz.render_scalar(
            mesh, curvature.kmax, args.png, cmap="jet", clim=(low, max(high, low + 1e-12)),
            title=f"{mesh.name or 'mesh'}: maximal curvature ({args.method})",
            bar_title=f"κ_max [{units}]",
        )  # fmt: skip
        written = f"{output}, {args.png}"
    print(
        f"{mesh.n_vertices} vertices, {curvature.method}: κ_min in "
        f"[{curvature.kmin.min():.4g}, {curvature.kmin.max():.4g}], κ_max in "
        f"[{curvature.kmax.min():.4g}, {curvature.kmax.max():.4g}] ({elapsed:.2f} s) -> {written}"
    )
    return 0
