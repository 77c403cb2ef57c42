"""``albo segment``: stable regions of a mesh (consensus segmentation or diffusion MSER)."""

from __future__ import annotations

import argparse
from pathlib import Path

from albo.cli._common import (
    add_mesh_argument,
    add_operator_arguments,
    given_options,
    library_default,
    warn_ignored,
)
from albo.cli.spectrum import Stages, add_eigen_arguments, compute_spectrum
from albo.regions.mser import STABILITIES

__all__ = [
    "register",
    "run",
]


CONSENSUS_OPTIONS = (
    ("--clusters", "n_clusters", "k-means clusters"),
    ("--runs", "n_runs", "k-means runs"),
    ("--dims", "dims", "GPS dimensions"),
    ("--seed", "seed", "k-means seed"),
)
"""Consensus options: flag, keyword of :func:`albo.regions.consensus_segmentation`, help."""

MSER_OPTIONS = ("t", "kind", "delta", "max_area", "stability")
"""Keywords of :func:`albo.regions.diffusion_mser` forwarded when given."""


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
    from albo.regions import consensus_segmentation, diffusion_mser

    suppress = argparse.SUPPRESS

    def default(function, name: str) -> str:
        return f"(default {library_default(function, name)})"

    consensus = parser.add_argument_group(
        "consensus (defaults: albo.regions.consensus_segmentation)"
    )
    for flag, name, text in CONSENSUS_OPTIONS:
        consensus.add_argument(
            flag,
            dest=name,
            type=int,
            metavar="N",
            default=suppress,
            help=f"{text} {default(consensus_segmentation, name)}",
        )
    mser = parser.add_argument_group("mser (defaults: albo.regions.diffusion_mser)")
    mser.add_argument(
        "--time",
        dest="t",
        type=float,
        default=suppress,
        help="diffusion time t (default: the middle of the HKS time scale)",
    )
    mser.add_argument(
        "--weighting",
        choices=["vertex", "edge"],
        default=library_default(diffusion_mser, "weighting"),
        help="vertex: level sets of a diffusion function; edge: edges sorted by a distance "
        "(default %(default)s)",
    )
    mser.add_argument(
        "--kind",
        choices=["hks", "commute", "diffusion", "heat"],
        default=suppress,
        help="hks (vertex weighting, default there); diffusion (default for edge weighting), "
        "commute or heat",
    )
    mser.add_argument(
        "--delta",
        type=float,
        default=suppress,
        help=f"level step, fraction of the range {default(diffusion_mser, 'delta')}",
    )
    mser.add_argument(
        "--max-area",
        type=float,
        default=suppress,
        help=f"largest area fraction {default(diffusion_mser, 'max_area')}",
    )
    mser.add_argument(
        "--stability",
        choices=STABILITIES,
        default=suppress,
        help="area change over +delta (VLFeat) or across ±delta (Matas et al.) "
        f"{default(diffusion_mser, 'stability')}",
    )
    parser.add_argument(
        "--min-area",
        type=float,
        default=suppress,
        help="smallest area fraction (default "
        f"{library_default(consensus_segmentation, 'min_area')} consensus, "
        f"{library_default(diffusion_mser, 'min_area')} mser)",
    )
    parser.set_defaults(
        func=run, outputs={"output": {".npz": "NumPy archive"}, "ply": {".ply": "colored mesh"}}
    )


def _check_consensus_options(args: argparse.Namespace) -> None:
    """Refuse consensus options that cannot work with ``-k``, before any work.

    GPS uses the non-zero eigenpairs, so ``--dims`` needs ``-k`` ≥ dims + 1 (one zero
    pair per connected component: more components need more).
    """
    from albo.regions import consensus_segmentation

    def value(name: str) -> int:
        return getattr(args, name, library_default(consensus_segmentation, name))

    for flag, name in (("--clusters", "n_clusters"), ("--runs", "n_runs"), ("--dims", "dims")):
        if value(name) < 1:
            raise ValueError(f"{flag} must be at least 1, got {value(name)}")
    if value("dims") > args.k - 1:
        raise ValueError(
            f"--dims {value('dims')} GPS dimensions need -k ≥ {value('dims') + 1} eigenpairs "
            f"(the zero pair is skipped), got -k {args.k}: raise -k or lower --dims"
        )


def _check_clusters(mesh, args: argparse.Namespace) -> None:
    """Refuse more consensus clusters than vertices (once the mesh is read, before solving)."""
    from albo.regions import consensus_segmentation

    if args.method != "consensus":
        return
    clusters = getattr(args, "n_clusters", library_default(consensus_segmentation, "n_clusters"))
    if clusters > mesh.n_vertices:
        raise ValueError(f"--clusters {clusters} exceeds the {mesh.n_vertices} vertices")


def run(args: argparse.Namespace) -> int:
    """Compute the regions and write the .npz and .ply files."""
    from dataclasses import replace

    from albo.colors import label_colors
    from albo.io import save_mesh
    from albo.regions import consensus_segmentation, diffusion_mser
    from albo.regions.mser import resolve_kind

    consensus_names = tuple(name for _, name, _ in CONSENSUS_OPTIONS)
    if args.method == "mser":  # reject a bad pair before the long work
        resolve_kind(args.weighting, getattr(args, "kind", None))
        given = [flag for flag, name, _ in CONSENSUS_OPTIONS if hasattr(args, name)]
        warn_ignored(args, given, "--method mser")
    else:
        _check_consensus_options(args)
        ignored = [name for name in MSER_OPTIONS if hasattr(args, name)]
        warn_ignored(args, ["time" if n == "t" else n for n in ignored], "--method consensus")
    output = Path(args.output)
    ply = Path(args.ply) if args.ply else output.with_suffix(".ply")
    stages = Stages(
        ["loading mesh", "building operator", "eigenpairs", args.method, "saving"],
        "albo segment",
        console=args.console,
    )
    try:
        mesh, op, spectrum = compute_spectrum(args, stages, check=_check_clusters)
        with stages.stage(args.method):
            if args.method == "consensus":
                options = given_options(args, consensus_names)
                options.update(given_options(args, ("min_area",)))
                result = consensus_segmentation(spectrum, mesh, areas=op.mass, **options)
            else:
                options = given_options(args, (*MSER_OPTIONS, "min_area"))
                result = diffusion_mser(
                    spectrum, mesh, weighting=args.weighting, areas=op.mass, **options
                )
        params = {"method": args.method, "operator": op.params, **result.params}
        result = replace(result, params=params)
        with stages.stage("saving"):
            result.save(output)
            per_vertex = result.to_labels(mesh.n_vertices)
            save_mesh(
                ply,
                mesh,
                vertex_colors=label_colors(per_vertex),
                vertex_data={"region": per_vertex},
            )
    finally:
        stages.close()
    print(f"{len(result)} regions -> {output}, {ply}")
    return 0
