"""``albo match``: a dense correspondence between two shapes by nearest spectral descriptors."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from albo.atomic import atomic_open
from albo.cli._common import add_operator_arguments, build_operator, mesh_path
from albo.cli.spectrum import Stages, add_eigen_arguments, eigenpairs

HIT_FRACTIONS = (0.0025, 0.005, 0.01)
"""Fractions of the target's vertices at which the hit ratio is reported (paper Fig. 7)."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``match`` subcommand."""
    parser = subparsers.add_parser(
        "match",
        help="correspondence TARGET → SOURCE by nearest HKS or WKS descriptors",
        description=(
            "Match every vertex of TARGET to the SOURCE vertex with the nearest spectral "
            "descriptor (HKS with log-L2 distance, or WKS with L2), both computed from the "
            "same operator and on the same time/energy samples (those of SOURCE). Writes a "
            "CSV with one row per TARGET vertex (target_vertex, source_vertex, 0-based). "
            "With --truth, also prints the hit ratio at 0.25 %, 0.5 % and 1 % of the "
            "ranks (paper Fig. 7, 1000 farthest-point samples of SOURCE), the share of "
            "exactly matched vertices and the mean Euclidean error over √area(SOURCE)."
        ),
    )
    parser.add_argument("source", metavar="SOURCE", help="shape matched to (the null shape X)")
    parser.add_argument("target", metavar="TARGET", help="shape whose vertices are matched (Y)")
    parser.add_argument(
        "--repair",
        action="store_true",
        help="repair both meshes (see albo info --help); the CSV and PLY then index the "
        "repaired vertices, and --truth (which indexes the files' vertices) is carried over",
    )
    parser.add_argument("--kind", choices=["hks", "wks"], default="hks", help="descriptor")
    parser.add_argument(
        "--samples", type=int, default=100, metavar="N", help="HKS times / WKS energies (100)"
    )
    parser.add_argument(
        "--truth",
        metavar="FILE",
        help="ground truth TARGET → SOURCE: a SHREC'10 .labels file, a SHREC'16 _ref.txt "
        "file, or 'identity' for shapes with one vertex order (TOSCA poses, KIDS)",
    )
    add_operator_arguments(parser)
    add_eigen_arguments(parser)
    parser.add_argument(
        "-o", "--output", default="matches.csv", metavar="CSV", help="output file (.csv)"
    )
    parser.add_argument(
        "--ply",
        metavar="PLY",
        help="also write TARGET with the colors of its matched SOURCE positions (a visual "
        "check of the map) and the matched vertex as the 'match' property",
    )
    parser.set_defaults(
        func=run, outputs={"output": {".csv": "text table"}, "ply": {".ply": "colored mesh"}}
    )


def read_truth(spec: str, n_target: int, n_source: int) -> np.ndarray:
    """Ground-truth labels TARGET → SOURCE, shape (n_target,), −1 = no correspondent.

    ``n_target`` and ``n_source`` are the vertex counts of the files, as the truth
    file refers to them.
    """
    from albo.datasets import read_correspondence
    from albo.matching import check_labels

    if spec == "identity" and n_target != n_source:
        raise ValueError(
            f"--truth identity needs one vertex order, but TARGET has {n_target} "
            f"vertices and SOURCE {n_source}"
        )
    path = None if spec == "identity" else Path(spec)
    labels = check_labels(
        read_correspondence(path, n_target, n_source), n_deformed=n_target, n_null=n_source
    )
    if not np.any(labels >= 0):
        raise ValueError(f"{spec} gives no TARGET vertex a SOURCE correspondent")
    return labels


def descriptors(kind: str, source_spectrum, target_spectrum, samples: int):
    """Descriptors of both shapes on SOURCE's samples, and the metric to compare them."""
    from albo import descriptors as signatures

    if samples < 1:
        raise ValueError(f"--samples must be positive, got {samples}")
    if kind == "hks":
        times = signatures.default_times(source_spectrum, samples)
        pair = (signatures.hks(spectrum, times) for spectrum in (source_spectrum, target_spectrum))
        return (*pair, "log-l2")
    energies = signatures.default_energies(source_spectrum, samples)
    pair = (signatures.wks(spectrum, energies) for spectrum in (source_spectrum, target_spectrum))
    return (*pair, "l2")


def evaluate(source, desc_source, desc_target, matches, truth, metric) -> dict[str, float]:
    """Hit ratios (paper Fig. 7), exact-match share and mean error of the dense map."""
    from albo.evaluation.protocols import hit_ratio
    from albo.matching import farthest_point_sampling

    samples = farthest_point_sampling(source, min(1000, source.n_vertices))
    hits = hit_ratio(desc_source, desc_target, samples, truth, np.array(HIT_FRACTIONS), metric)
    known = truth >= 0
    error = np.linalg.norm(source.vertices[matches[known]] - source.vertices[truth[known]], axis=1)
    summary = {
        f"hit_ratio_{100 * p:g}%": float(h) for p, h in zip(HIT_FRACTIONS, hits, strict=True)
    }
    summary["exact_share"] = float(np.mean(matches[known] == truth[known]))
    summary["mean_error_over_sqrt_area"] = float(error.mean() / np.sqrt(source.area))
    return summary


def run(args: argparse.Namespace) -> int:
    """Compute both spectra and descriptors, match, write the CSV (and PLY), report."""
    from albo.colors import position_colors
    from albo.datasets import remap_labels
    from albo.io import load_mesh, save_mesh
    from albo.matching import match_descriptors

    stages = Stages(
        ["loading meshes", "source spectrum", "target spectrum", "matching", "saving"],
        "albo match",
        console=args.console,
    )
    try:
        with stages.stage("loading meshes"):
            (source, source_map), (target, target_map) = (
                load_mesh(mesh_path(spec), repair=True)
                if args.repair
                else (load_mesh(mesh_path(spec)), None)
                for spec in (args.source, args.target)
            )
            truth = None
            if args.truth is not None:
                if args.repair:  # the truth refers to the files' vertices
                    file_truth = read_truth(args.truth, len(target_map), len(source_map))
                    truth = remap_labels(file_truth, source_map, target_map)
                else:
                    truth = read_truth(args.truth, target.n_vertices, source.n_vertices)
        spectra = []
        for name, mesh in (("source", source), ("target", target)):
            with stages.stage(f"{name} spectrum"):
                spectra.append(eigenpairs(mesh, build_operator(mesh, args), args))
        with stages.stage("matching"):
            desc_source, desc_target, metric = descriptors(args.kind, *spectra, args.samples)
            matches = match_descriptors(desc_target, desc_source, metric=metric)
            summary = None
            if truth is not None:
                summary = evaluate(source, desc_source, desc_target, matches, truth, metric)
        with stages.stage("saving"):
            table = np.column_stack([np.arange(target.n_vertices), matches])
            with atomic_open(args.output, "w") as handle:
                np.savetxt(
                    handle, table, fmt="%d", delimiter=",",
                    header="target_vertex,source_vertex", comments="",
                )  # fmt: skip
            if args.ply:
                colors = position_colors(source.vertices)[matches]
                save_mesh(args.ply, target, vertex_colors=colors, vertex_data={"match": matches})
    finally:
        stages.close()
    print(
        f"{target.name or args.target} → {source.name or args.source}: "
        f"{target.n_vertices} vertices matched by {args.kind} "
        f"({args.eigenpairs} eigenpairs, {spectra[0].params['operator'].get('kind', '?')})"
    )
    if summary is not None:
        print(json.dumps(summary, indent=2))
    print(f"wrote {args.output}" + (f" and {args.ply}" if args.ply else ""))
    return 0
