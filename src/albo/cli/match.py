"""``albo match``: dense correspondence TARGET → SOURCE by nearest descriptors or functional map."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from albo.atomic import atomic_open
from albo.cli._common import (
    add_operator_arguments,
    add_points_arguments,
    build_operator,
    given_options,
    mesh_path,
    read_shape,
)
from albo.cli.spectrum import Stages, add_eigen_arguments, eigenpairs

__all__ = ["read_truth", "register", "run", "zoomout_samples_option"]

DESCRIPTION = """\
Match every vertex of TARGET to a vertex of SOURCE, from the eigenpairs of the chosen
operator on both shapes.

--method nearest (default): the SOURCE vertex with the nearest spectral descriptor (HKS
with log-L2 distance, or WKS with L2) on SOURCE's times/energies.
--method fmap: a functional map (Ovsjanikov et al. 2012) from WKS descriptors with
Laplacian commutativity, descriptor commutativity and orientation terms, refined by
ZoomOut (Melzi et al. 2019), then nearest neighbours in the aligned spectral embedding
(docs/matching.md); the map is also written as an .npz file.

Writes a CSV with one row per TARGET vertex (target_vertex, source_vertex, 0-based).
With --truth, prints the share of exactly matched vertices, the mean Euclidean and
geodesic errors over √area(SOURCE) (heat-method geodesics on --error-samples farthest-point
samples of SOURCE, Kim et al. 2011) and for --method nearest the hit ratios at 0.25 %, 0.5 % and
1 % of the ranks (paper Fig. 7), and writes the cumulative geodesic error curve (CSV).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``match`` subcommand."""
    parser = subparsers.add_parser(
        "match",
        help="correspondence TARGET → SOURCE by nearest descriptors or a functional map",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("source", metavar="SOURCE", help="shape matched to (the null shape X)")
    parser.add_argument("target", metavar="TARGET", help="shape whose vertices are matched (Y)")
    parser.add_argument(
        "--repair",
        action="store_true",
        help="repair both meshes (see albo info --help); the outputs then index the "
        "repaired vertices, and --truth (which indexes the files' vertices) is carried over",
    )
    add_points_arguments(parser)
    parser.add_argument(
        "--method", choices=["nearest", "fmap"], default="nearest", help="(default nearest)"
    )
    parser.add_argument(
        "--truth",
        metavar="FILE",
        help="ground truth TARGET → SOURCE: a SHREC'10 .labels file, a SHREC'16 _ref.txt "
        "file, or 'identity' for shapes with one vertex order (TOSCA poses, KIDS)",
    )
    nearest = parser.add_argument_group("--method nearest")
    unset = argparse.SUPPRESS  # only the options given are passed on: the library's defaults
    nearest.add_argument(
        "--kind", choices=["hks", "wks"], default=unset, help="descriptor (default hks)"
    )
    nearest.add_argument(
        "--samples", type=int, metavar="N", dest="n_samples", default=unset,
        help="HKS times / WKS energies (100)",
    )  # fmt: skip
    fmap = parser.add_argument_group("--method fmap")
    fmap.add_argument(
        "--size", type=int, metavar="K", dest="k_x", default=unset,
        help="functional map size k (35)",
    )  # fmt: skip
    fmap.add_argument(
        "--refine", choices=["zoomout", "none"], default=unset,
        help="refinement (default zoomout)",
    )  # fmt: skip
    fmap.add_argument(
        "--steps", type=int, metavar="N", default=unset, help="ZoomOut iterations (15)"
    )
    fmap.add_argument(
        "--zoomout-samples", type=zoomout_samples_option, metavar="N|auto|all",
        dest="samples_zoomout", default=unset,
        help="farthest-point samples per shape for ZoomOut's iterations, 'all' for every "
        "vertex (default auto: all up to 15,000² vertex pairs, 2000 above; docs/matching.md)",
    )  # fmt: skip
    fmap.add_argument(
        "--orientation-weight", type=float, metavar="W", default=unset,
        help="weight of the orientation term (1; 0 lets symmetric shapes flip)",
    )  # fmt: skip
    add_operator_arguments(parser)
    add_eigen_arguments(parser)
    parser.add_argument(
        "--error-samples",
        type=int,
        metavar="N",
        dest="samples",
        default=argparse.SUPPRESS,
        help="with --truth: farthest-point samples of SOURCE for the geodesic error (1000)",
    )
    outputs = parser.add_argument_group("outputs")
    outputs.add_argument(
        "-o", "--output", default="matches.csv", metavar="CSV", help="vertex map (.csv)"
    )
    outputs.add_argument(
        "--fmap", metavar="NPZ", help="functional map file (default: the CSV's name, .npz)"
    )
    outputs.add_argument(
        "--ply",
        metavar="PLY",
        help="also write TARGET with the colors of its matched SOURCE positions (a visual "
        "check of the map) and the matched vertex as the 'match' property",
    )
    outputs.add_argument(
        "--png",
        metavar="PNG",
        help="render SOURCE coloured by position and TARGET by its matched positions "
        "(needs albo[viz]); with --truth also the error curve as PNG_errors.png",
    )
    outputs.add_argument(
        "--curve",
        metavar="CSV",
        help="with --truth: the error curve (default: the CSV's name + _errors.csv)",
    )
    parser.set_defaults(
        func=run,
        outputs={
            "output": {".csv": "text table"},
            "fmap": {".npz": "NumPy archive"},
            "ply": {".ply": "colored mesh"},
            "png": {".png": "image"},
            "curve": {".csv": "text table"},
        },
    )


def zoomout_samples_option(text: str) -> int | str | None:
    """``--zoomout-samples``: a positive count, 'auto' or 'all' (None: every vertex)."""
    if text in ("auto", "all"):
        return None if text == "all" else text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(
            f"expected a positive integer, 'auto' or 'all', got {text!r}"
        )
    return value


def read_truth(spec: str, n_target: int, n_source: int) -> np.ndarray:
    """Ground-truth labels TARGET → SOURCE, shape (n_target,), −1 = no correspondent.

    ``n_target`` and ``n_source`` are the vertex counts of the files, as the truth
    file refers to them.
    """
    from albo.io import read_correspondence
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


NEAREST_OPTIONS = {"kind": "--kind", "n_samples": "--samples"}
FMAP_OPTIONS = {
    "k_x": "--size",
    "refine": "--refine",
    "steps": "--steps",
    "samples_zoomout": "--zoomout-samples",
    "orientation_weight": "--orientation-weight",
}


def _check_options(args: argparse.Namespace) -> None:
    other = FMAP_OPTIONS if args.method == "nearest" else NEAREST_OPTIONS
    given = [flag for name, flag in other.items() if hasattr(args, name)]
    if given:
        raise ValueError(f"{', '.join(given)} do(es) not apply to --method {args.method}")
    if args.method == "nearest" and args.fmap is not None:
        raise ValueError("--fmap needs --method fmap")


def _correspondence(args: argparse.Namespace, meshes: list, spectra: list, operators: list):
    from albo.matching import SpectralShape, match_fmap, match_nearest

    if args.method == "nearest":
        return match_nearest(*spectra, **given_options(args, tuple(NEAREST_OPTIONS)))
    shapes = [
        SpectralShape(mesh, spectrum, op.mass)
        for mesh, spectrum, op in zip(meshes, spectra, operators, strict=True)
    ]
    options = given_options(args, tuple(FMAP_OPTIONS))
    if "samples_zoomout" in options:
        options["samples"] = options.pop("samples_zoomout")
    return match_fmap(*shapes, **options)


def _sibling(path: str, suffix: str) -> Path:
    output = Path(path)
    return output.with_name(output.stem + suffix)


def run(args: argparse.Namespace) -> int:
    """Compute both spectra, match, write the outputs, report."""
    from albo.io import load_repaired, remap_labels

    _check_options(args)
    stages = Stages(
        ["loading meshes", "source spectrum", "target spectrum", "matching", "saving"],
        "albo match",
        console=args.console,
    )
    try:
        with stages.stage("loading meshes"):
            (source, source_map), (target, target_map) = (
                load_repaired(mesh_path(spec)) if args.repair else (read_shape(spec, args), None)
                for spec in (args.source, args.target)
            )
            truth = None
            if args.truth is not None:
                if source_map is not None and target_map is not None:  # --repair: the truth
                    # refers to the files' vertices
                    file_truth = read_truth(args.truth, len(target_map), len(source_map))
                    truth = remap_labels(file_truth, source_map, target_map)
                else:
                    truth = read_truth(args.truth, target.n_vertices, source.n_vertices)
        spectra, operators = [], []
        for name, mesh in (("source", source), ("target", target)):
            with stages.stage(f"{name} spectrum"):
                operators.append(build_operator(mesh, args))
                spectra.append(eigenpairs(mesh, operators[-1], args))
        with stages.stage("matching"):
            correspondence = _correspondence(args, [source, target], spectra, operators)
            summary = curve = None
            if truth is not None:
                from albo.evaluation.geodesic import correspondence_summary

                samples = given_options(args, ("samples",))
                summary, curve = correspondence_summary(source, correspondence, truth, **samples)
        with stages.stage("saving"):
            written = _save(args, source, target, correspondence, curve)
    finally:
        stages.close()
    operator = spectra[0].params["operator"].get("kind", "?")
    print(
        f"{target.name or args.target} → {source.name or args.source}: "
        f"{target.n_vertices} vertices matched by {args.method} "
        f"({args.k} eigenpairs, {operator})"
    )
    if summary is not None:
        print(json.dumps(summary, indent=2))
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def _save(args: argparse.Namespace, source, target, correspondence, curve) -> list:
    """Write the CSV and the requested files; return their paths."""
    from albo.colors import position_colors
    from albo.io import save_mesh

    matches = correspondence.p2p
    table = np.column_stack([np.arange(target.n_vertices), matches])
    with atomic_open(args.output, "w") as handle:
        np.savetxt(
            handle, table, fmt="%d", delimiter=",",
            header="target_vertex,source_vertex", comments="",
        )  # fmt: skip
    written = [args.output]
    if correspondence.fmap is not None:
        path = args.fmap or _sibling(args.output, ".npz")
        correspondence.fmap.save(path)
        written.append(path)
    colors = position_colors(source.vertices)
    if args.ply:
        save_mesh(args.ply, target, vertex_colors=colors[matches], vertex_data={"match": matches})
        written.append(args.ply)
    if curve is not None:
        from albo.evaluation.geodesic import ERROR_THRESHOLDS

        path = args.curve or _sibling(args.output, "_errors.csv")
        with atomic_open(path, "w") as handle:
            np.savetxt(
                handle, np.column_stack([ERROR_THRESHOLDS, curve]), delimiter=",",
                header="geodesic_error_over_sqrt_area,share_of_vertices", comments="",
            )  # fmt: skip
        written.append(path)
    if args.png:
        from albo import viz

        titles = [source.name or "SOURCE", f"{target.name or 'TARGET'} (matched colours)"]
        viz.render_panels([source, target], [colors, colors[matches]], args.png, titles, kind="rgb")
        written.append(args.png)
        if curve is not None:
            path = _sibling(args.png, "_errors.png")
            viz.plot_curves(
                ERROR_THRESHOLDS, {args.method: curve}, path,
                "geodesic error / √area", "share of vertices",
            )  # fmt: skip
            written.append(path)
    return written
