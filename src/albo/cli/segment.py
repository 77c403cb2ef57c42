"""``albo segment``: stable regions of a mesh (consensus segmentation or diffusion MSER)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from albo.cli._common import add_mesh_argument, add_operator_arguments, build_operator, read_mesh
from albo.cli.spectrum import add_eigen_arguments, eigenpairs
from albo.regions.mser import STABILITIES

__all__ = [
    "register",
    "run",
]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``segment`` subcommand."""
    parser = subparsers.add_parser(
        "segment",
        help="stable regions: consensus segmentation or diffusion-geometric MSER",
        description=(
            "Detect stable regions with any Laplace-Beltrami operator (paper Sec. 3.1): "
            "consensus segmentation of k-means runs on the GPS embedding (Fig. 1) or "
            "maximally stable components of the heat diffusion (Figs. 6, 7). Writes the "
            "regions to an .npz file and a PLY with one color per region (vertices in no "
            "region gray; where MSER regions nest, the smallest one shows). The .npz is "
            "albo.regions.RegionSet's layout, read back with RegionSet.load: "
            "region_vertices and region_offsets (region i is "
            "region_vertices[region_offsets[i]:region_offsets[i + 1]]), region_params "
            "(JSON), region_detector, and region_labels and region_objective (consensus) or "
            "region_level, region_area_fraction, region_variation and region_polarity "
            "(mser)."
        ),
    )
    add_mesh_argument(parser)
    parser.add_argument(
        "--method", choices=["consensus", "mser"], default="consensus", help="region detector"
    )
    add_operator_arguments(parser)
    add_eigen_arguments(parser)
    parser.add_argument(
        "-o", "--output", default="regions.npz", metavar="NPZ", help="regions file (.npz)"
    )
    parser.add_argument(
        "--ply", metavar="PLY", help="colored mesh output (default: the .npz path with .ply)"
    )
    consensus = parser.add_argument_group("consensus")
    consensus.add_argument("--clusters", type=int, default=10, help="k-means clusters (10)")
    consensus.add_argument("--runs", type=int, default=20, help="k-means runs (20)")
    consensus.add_argument("--dims", type=int, default=10, help="GPS dimensions (10)")
    consensus.add_argument("--seed", type=int, default=0, help="k-means seed (0)")
    mser = parser.add_argument_group("mser")
    mser.add_argument(
        "--time", type=float, default=None, help="diffusion time t (default: mid HKS scale)"
    )
    mser.add_argument(
        "--weighting",
        choices=["vertex", "edge"],
        default="vertex",
        help="vertex: level sets of a diffusion function; edge: edges sorted by a distance",
    )
    mser.add_argument(
        "--kind",
        choices=["hks", "commute", "diffusion", "heat"],
        default=None,
        help="hks (vertex weighting); diffusion, commute or heat (edge weighting)",
    )
    mser.add_argument("--delta", type=float, default=0.02, help="level step, fraction of range")
    mser.add_argument("--max-area", type=float, default=0.75, help="largest area fraction")
    mser.add_argument(
        "--stability",
        choices=STABILITIES,
        default="one-sided",
        help="area change over +delta (VLFeat, default) or across ±delta (Matas et al.)",
    )
    parser.add_argument(
        "--min-area",
        type=float,
        default=None,
        help="smallest area fraction (default 0.01 consensus, 0.005 mser)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute the regions and write the .npz and .ply files."""
    from dataclasses import replace

    from albo.colors import label_colors
    from albo.io import save_mesh
    from albo.regions import consensus_segmentation, diffusion_mser
    from albo.regions.mser import resolve_kind

    if args.method == "mser":
        resolve_kind(args.weighting, args.kind)  # reject a bad pair before the long work
    output = Path(args.output)
    ply = Path(args.ply) if args.ply else output.with_suffix(".ply")
    mesh = read_mesh(args)
    print(f"albo segment: {mesh.n_vertices} vertices; building the operator", file=sys.stderr)
    op = build_operator(mesh, args)
    print(f"albo segment: computing {args.k} eigenpairs", file=sys.stderr)
    spectrum = eigenpairs(mesh, op, args)
    if args.method == "consensus":
        result = consensus_segmentation(
            spectrum,
            mesh,
            n_runs=args.runs,
            n_clusters=args.clusters,
            dims=args.dims,
            seed=args.seed,
            min_area=0.01 if args.min_area is None else args.min_area,
            areas=op.mass,
        )
    else:
        result = diffusion_mser(
            spectrum,
            mesh,
            t=args.time,
            weighting=args.weighting,
            kind=args.kind,
            delta=args.delta,
            min_area=0.005 if args.min_area is None else args.min_area,
            max_area=args.max_area,
            areas=op.mass,
            stability=args.stability,
        )
    params = {"method": args.method, "operator": op.params, **result.params}
    result = replace(result, params=params)
    output.parent.mkdir(parents=True, exist_ok=True)
    result.save(output)
    per_vertex = result.to_labels(mesh.n_vertices)
    save_mesh(ply, mesh, vertex_colors=label_colors(per_vertex), vertex_data={"region": per_vertex})
    print(f"{len(result)} regions -> {output}, {ply}")
    return 0
