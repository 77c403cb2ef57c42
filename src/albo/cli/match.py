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
from albo.mesh import as_mesh

__all__ = ["AREA_RATIO", "orientation_report", "register", "run", "zoomout_samples_option"]

AREA_RATIO = 1.3
"""Area ratio above which ``albo match`` says that the pair looks partial (issue 19)."""

DESCRIPTION = """\
Match every vertex of TARGET to a vertex of SOURCE, from the eigenpairs of the chosen
operator on both shapes.

--method nearest (default): the SOURCE vertex with the nearest spectral descriptor (HKS
with log-L2 distance, or WKS with L2) on SOURCE's times/energies.
--method fmap: a functional map (Ovsjanikov et al. 2012) from WKS descriptors with
Laplacian commutativity, descriptor commutativity and orientation terms, refined by
ZoomOut (Melzi et al. 2019), then nearest neighbours in the aligned spectral embedding
(docs/matching.md); the map is also written as an .npz file.

Without --operator or --landmarks, --method fmap computes the map on the LB and the ALB
basis and keeps the one whose point map tears fewer of TARGET's edges apart (the stretch, a
truth-free criterion, printed with every map; above 1.5 the map is flagged as doubtful;
docs/matching.md). Both shapes are scaled to unit area and centred first (--no-normalize
keeps their units). --partial matches a part TARGET to its whole SOURCE (partial
functional maps; both scaled by SOURCE's area). --landmarks adds known pairs: their wave
kernels as descriptors, their rows fixed in ZoomOut; with landmarks the defaults are the
setting measured on TOSCA gorilla → human (5 landmarks: 0.093 √area, docs/matching.md):
the ALB basis only, the map fitted at --size 20 and refined over --steps 60 (to k = 80);
--operator, --size and --steps given still win.

Writes a CSV with one row per TARGET vertex (target_vertex, source_vertex, 0-based).
With --truth, measures on the same ground-truth points (the truth rows at --error-samples
farthest-point samples of SOURCE, the count is printed): the share matched exactly, the
mean Euclidean and geodesic errors over √area(SOURCE) (heat-method geodesics, Kim et al.
2011), with a .sym.vts beside SOURCE's .vts also the symmetric-aware error, and for
--method nearest the hit ratios at 0.25 %, 0.5 % and 1 % of the ranks (paper Fig. 7);
writes the cumulative geodesic error curve (CSV). A bad truth or landmark file is refused
with its line before any eigenpairs are computed.
"""

EXAMPLES = """\
examples:
  albo match sample:wolf wolf2.off --method fmap --truth identity --png map.png
      LB and ALB maps, the better kept; writes matches.csv, matches.npz,
      matches_errors.csv, map.png and map_errors.png (existing files are overwritten)
  albo match tr_reg_000.off tr_reg_010.off --method fmap \\
      --truth tr_reg_000.vts:tr_reg_010.vts --landmarks landmarks.txt -o map.csv
      FAUST_r pair with its .vts ground truth and five clicked landmarks
      (ALB basis, k = 20 → 80 by default with landmarks)
  albo match horse.off cuts_horse_shape_1.off --method fmap --partial \\
      --truth cuts_horse_shape_1.baryc_gt -o map.csv --curve c.csv --png m.png
      a part (TARGET) matched to its whole (SOURCE), SHREC'16 partial ground truth
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``match`` subcommand."""
    parser = subparsers.add_parser(
        "match",
        help="correspondence TARGET → SOURCE by nearest descriptors or a functional map",
        description=DESCRIPTION,
        epilog=EXAMPLES,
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
        "file, a SHREC'16 partial .baryc_gt file (indexes SOURCE's faces), a pair "
        "SOURCE.vts:TARGET.vts (FAUST_r, TOSCA non-isometric; a SOURCE.sym.vts beside it adds "
        "the symmetric-aware error), or 'identity' for shapes with one vertex order",
    )
    nearest = parser.add_argument_group("--method nearest")
    unset = argparse.SUPPRESS  # only the options given are passed on: the library's defaults
    nearest.add_argument(
        "--kind", choices=["hks", "wks"], default=unset, help="descriptor (default hks)"
    )
    nearest.add_argument(
        "--samples", type=int, metavar="N", dest="n_scales", default=unset,
        help="HKS times / WKS energies (100)",
    )  # fmt: skip
    fmap = parser.add_argument_group("--method fmap")
    fmap.add_argument(
        "--size", type=int, metavar="K", dest="k_x", default=unset,
        help="functional map size k (35; 20 with --landmarks)",
    )  # fmt: skip
    fmap.add_argument(
        "--refine", choices=["zoomout", "none"], default=unset,
        help="refinement (default zoomout)",
    )  # fmt: skip
    fmap.add_argument(
        "--steps", type=int, metavar="N", default=unset,
        help="ZoomOut iterations (15; 60 with --landmarks)",
    )  # fmt: skip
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
    fmap.add_argument(
        "--landmarks", metavar="FILE", default=None,
        help="known pairs: two columns of 0-based vertex indices 'source target' per line, "
        "or SOURCE.vts:TARGET.vts",
    )  # fmt: skip
    fmap.add_argument(
        "--partial", action="store_true",
        help="TARGET is a part of SOURCE (a scan with holes, a cut): partial functional maps",
    )  # fmt: skip
    fmap.add_argument(
        "--no-normalize", dest="normalize", action="store_false",
        help="keep the files' units (default: both shapes to unit area and centred; with "
        "--partial both scaled by SOURCE's area)",
    )  # fmt: skip
    add_operator_arguments(parser)
    for action in parser._actions:  # fmap's default is the better of LB and ALB
        if action.dest == "operator":
            action.default = None
            action.help = (
                "alb, lb or kim (default: alb for --method nearest and for --method fmap "
                "with --landmarks; otherwise for --method fmap both lb and alb, the map with "
                "the lower stretch kept)"
            )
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


NEAREST_OPTIONS = {"kind": "--kind", "n_scales": "--samples"}
FMAP_OPTIONS = {
    "k_x": "--size",
    "refine": "--refine",
    "steps": "--steps",
    "samples_zoomout": "--zoomout-samples",
    "orientation_weight": "--orientation-weight",
}


def _check_options(args: argparse.Namespace) -> None:
    """Refuse option combinations and values before any work, in the options' own terms."""
    from albo.matching.pipeline import fmap_schedule

    other = FMAP_OPTIONS if args.method == "nearest" else NEAREST_OPTIONS
    given = [flag for name, flag in other.items() if hasattr(args, name)]
    if args.method == "nearest":
        given += [
            flag
            for flag, value in (
                ("--landmarks", args.landmarks),
                ("--partial", args.partial),
                ("--no-normalize", not args.normalize),
            )
            if value
        ]
    if given:
        raise ValueError(f"{', '.join(given)} do(es) not apply to --method {args.method}")
    if args.method == "nearest":
        if args.fmap is not None:
            raise ValueError("--fmap needs --method fmap")
        return
    if args.partial:  # the partial method sets its own basis sizes and refinement
        given = [f for n, f in FMAP_OPTIONS.items() if hasattr(args, n) and n != "samples_zoomout"]
        if given:
            raise ValueError(f"{', '.join(given)} do(es) not apply to --partial")
        return
    size, steps = fmap_schedule(
        landmarks=args.landmarks is not None,
        k_x=getattr(args, "k_x", None),
        steps=getattr(args, "steps", None),
    )
    if size < 2:
        raise ValueError(
            f"--size must be ≥ 2 (the constant function and at least one more), got {size}"
        )
    if steps < 0:
        raise ValueError(f"--steps must be ≥ 0 ZoomOut iterations, got {steps}")
    refine = getattr(args, "refine", "zoomout")
    needed = size + steps if refine == "zoomout" else size
    if args.k < needed:
        grown = f"--size {size} + --steps {steps}" if refine == "zoomout" else f"--size {size}"
        with_landmarks = ""
        if args.landmarks is not None and not (hasattr(args, "k_x") and hasattr(args, "steps")):
            with_landmarks = " (with --landmarks the defaults are --size 20, --steps 60)"
        raise ValueError(
            f"--method fmap needs at least {grown} = {needed} eigenpairs (ZoomOut grows the "
            f"basis from --size by one function per step), got -k {args.k}: raise -k to "
            f"{needed} or lower --size / --steps{with_landmarks}"
        )


def _operator_kinds(args: argparse.Namespace) -> list[str]:
    """The operators to run: the one asked for, else the default of the method.

    LB and ALB for fmap without landmarks or with --partial (the lower stretch is kept); ALB
    for nearest and for fmap with landmarks (the basis measured with them, docs/matching.md).
    """
    if args.operator is not None:
        return [args.operator]
    both = args.method == "fmap" and (args.landmarks is None or args.partial)
    return ["lb", "alb"] if both else ["alb"]


def _correspondence(
    args: argparse.Namespace, meshes: list, spectra: list, operators: list, landmarks
):
    """One map from the spectra of one operator; fmap maps carry ``params["quality"]``."""
    from albo.matching import SpectralShape, match_fmap, match_nearest, normalize_pair
    from albo.matching.quality import DOUBTFUL_STRETCH, map_coverage, map_stretch

    if args.method == "nearest":
        return match_nearest(*spectra, **given_options(args, tuple(NEAREST_OPTIONS)))
    shapes = [
        SpectralShape(mesh, spectrum, op.mass)
        for mesh, spectrum, op in zip(meshes, spectra, operators, strict=True)
    ]
    options = given_options(args, tuple(FMAP_OPTIONS))
    if "samples_zoomout" in options:
        options["samples"] = options.pop("samples_zoomout")
    if not args.partial:
        normalize = "each" if args.normalize else "none"
        return match_fmap(*shapes, landmarks=landmarks, normalize=normalize, **options)
    from albo.matching.partial import match_partial

    full, part = normalize_pair(shapes[0], shapes[1], "source" if args.normalize else "none")
    result = match_partial(full, part, landmarks=landmarks, **options)  # only --zoomout-samples
    if "quality" not in result.params:
        stretch = map_stretch(result.p2p, full.mesh, part.mesh)
        result.params["quality"] = {
            "stretch": stretch,
            "coverage": map_coverage(result.p2p, full.mesh),
            "doubtful": bool(stretch > DOUBTFUL_STRETCH),
        }
    return result


def _read_inputs(args: argparse.Namespace):
    """Meshes, ground truth and landmarks, all checked before any eigenpair is computed."""
    from albo.io import load_repaired, parse_mesh, read_landmarks, read_truth

    (source, source_map), (target, target_map) = (
        load_repaired(mesh_path(spec)) if args.repair else (read_shape(spec, args), None)
        for spec in (args.source, args.target)
    )
    # the files' vertex counts: truth and landmarks index the files' vertices
    n_source = source.n_vertices if source_map is None else len(source_map)
    n_target = target.n_vertices if target_map is None else len(target_map)
    truth = landmarks = None
    if args.truth is not None:
        faces = None
        if str(args.truth).endswith(".baryc_gt"):
            faces = parse_mesh(mesh_path(args.source)).faces  # the file's faces, no repair
        truth = read_truth(args.truth, n_source, n_target, source_faces=faces)
        if args.repair:
            assert source_map is not None and target_map is not None  # --repair gives both
            truth = truth.remap(source_map, target_map).check(target.n_vertices, source.n_vertices)
    if args.landmarks is not None:
        landmarks = read_landmarks(args.landmarks, n_source, n_target)
        if args.repair:
            assert source_map is not None and target_map is not None  # --repair gives both
            pairs = np.column_stack([source_map[landmarks[:, 0]], target_map[landmarks[:, 1]]])
            if np.any(pairs < 0):
                raise ValueError(f"{args.landmarks}: a landmark vertex was removed by --repair")
            landmarks = pairs
    return source, target, truth, landmarks


def _boundary_share(mesh) -> float:
    """Boundary length over √area: 0 for a closed surface, large for a cut or a scan."""
    edges = mesh.boundary_edges
    length = np.linalg.norm(mesh.vertices[edges[:, 0]] - mesh.vertices[edges[:, 1]], axis=1)
    return float(length.sum() / np.sqrt(mesh.area))


def _area_notice(args: argparse.Namespace, source, target) -> None:
    """Say when the pair looks partial: areas differ by > AREA_RATIO and the smaller is open.

    The boundary condition keeps complete pairs quiet: FAUST_r and TOSCA non-isometric pairs
    differ in area by up to 1.37× and 1.46× but are closed (docs/matching.md).
    """
    if args.method != "fmap" or args.partial:
        return
    source, target = as_mesh(source), as_mesh(target)  # a point cloud: its triangulation
    ratio = max(source.area, target.area) / min(source.area, target.area)
    small, large = (target, source) if target.area < source.area else (source, target)
    if ratio > AREA_RATIO and _boundary_share(small) > _boundary_share(large):
        smaller = "TARGET" if small is target else "SOURCE"
        args.console.note(
            f"the pair looks partial: the areas differ by {ratio:.3g}× and {smaller}, the "
            "smaller, has more boundary; if it is a part of the other shape, match WHOLE PART "
            "with --partial (WHOLE as SOURCE; both then scaled by the whole's area); "
            "otherwise this map stands (both were scaled to unit area)"
        )


def _sibling(path: str, suffix: str) -> Path:
    output = Path(path)
    return output.with_name(output.stem + suffix)


def run(args: argparse.Namespace) -> int:
    """Compute the spectra, match (choosing the basis for fmap), write the outputs, report."""
    from albo.matching import choose_map

    _check_options(args)
    if args.partial:
        try:
            import albo.matching.partial  # noqa: F401
        except ImportError as exc:
            raise ValueError(
                "--partial needs albo.matching.partial, which this albo does not have"
            ) from exc
    kinds = _operator_kinds(args)
    names = ["loading meshes and truth"]
    for kind in kinds:
        names += [f"source spectrum ({kind})", f"target spectrum ({kind})", f"matching ({kind})"]
    names += ["evaluating", "saving"]
    stages = Stages(names, "albo match", console=args.console)
    try:
        with stages.stage("loading meshes and truth"):
            source, target, truth, landmarks = _read_inputs(args)
        _area_notice(args, source, target)
        candidates, spectra_of = {}, {}
        for kind in kinds:
            spectra, operators = [], []
            options = argparse.Namespace(**{**vars(args), "operator": kind})
            for name, mesh in (("source", source), ("target", target)):
                with stages.stage(f"{name} spectrum ({kind})"):
                    operators.append(build_operator(mesh, options))
                    spectra.append(eigenpairs(mesh, operators[-1], args))
            with stages.stage(f"matching ({kind})"):
                candidates[kind] = _correspondence(
                    args, [source, target], spectra, operators, landmarks
                )
            spectra_of[kind] = spectra
        chosen = choose_map(candidates) if len(candidates) > 1 else kinds[0]
        correspondence = candidates[chosen]
        with stages.stage("evaluating"):
            summary = curve = None
            if truth is not None:
                from albo.evaluation.geodesic import correspondence_summary

                samples = given_options(args, ("samples",))
                summary, curve = correspondence_summary(source, correspondence, truth, **samples)
        with stages.stage("saving"):
            written = _save(args, source, target, correspondence, curve)
    finally:
        stages.close()
    method = "partial functional map" if args.partial else args.method
    print(
        f"{target.name or args.target} → {source.name or args.source}: "
        f"{target.n_vertices} vertices matched by {method} "
        f"({args.k} eigenpairs, {chosen})"
    )
    _print_quality(candidates, chosen, correspondence)
    if summary is not None:
        besides = ""
        if args.method == "nearest":
            besides = " but the hit ratios (ranks of 1,000 farthest-point samples, paper Fig. 7)"
        print(
            f"errors over {summary['evaluated_points']} of {summary['truth_points']} ground-truth "
            "points (those at farthest-point samples of SOURCE), the same points for every "
            f"figure{besides}; lengths over √area(SOURCE):"
        )
        print(json.dumps(summary, indent=2))
    print("wrote " + ", ".join(str(path) for path in written))
    return 0


def _print_quality(candidates: dict, chosen: str, correspondence) -> None:
    """The truth-free criterion of every map computed, and which was kept."""
    quality = {kind: c.params.get("quality") for kind, c in candidates.items()}
    if not any(quality.values()):
        return
    parts = [f"{kind} {q['stretch']:.3g}" for kind, q in quality.items() if q]
    kept = f", {chosen} kept" if len(candidates) > 1 else ""
    print(f"stretch (truth-free; ≈1 for a continuous map): {', '.join(parts)}{kept}")
    if quality[chosen] and quality[chosen]["doubtful"]:
        from albo.matching.quality import DOUBTFUL_STRETCH

        why = (
            f"stretch above {DOUBTFUL_STRETCH:g}: it tears the surface apart somewhere"
            if quality[chosen]["stretch"] > DOUBTFUL_STRETCH
            else f"it reaches only {quality[chosen].get('coverage', 0.0):.0%} of SOURCE's area: it "
            "collapses TARGET onto a small part"
        )
        print(
            f"warning: the map looks doubtful ({why}); try --landmarks, another --operator, "
            "or --partial"
        )
    indicator = getattr(correspondence, "indicator", None)
    if indicator is not None:
        print(
            f"estimated matched part of SOURCE: {float(np.mean(indicator > 0.5)):.1%} of "
            "its vertices"
        )
    orientation = correspondence.params.get("orientation")
    if orientation is not None:
        print("\n".join(orientation_report(orientation)))


def orientation_report(agreement: float) -> list[str]:
    """What ``albo match`` prints about a map's orientation agreement (``map_orientation``).

    Parameters
    ----------
    agreement : float
        In [−1, 1].

    Returns
    -------
    list of str
        The value, and a warning when it is below ``MIRRORED_AGREEMENT``.
    """
    from albo.matching.quality import MIRRORED_AGREEMENT

    lines = [
        f"orientation agreement (truth-free; 1: orientation kept, −1: mirror image): "
        f"{agreement:.3g}"
    ]
    if agreement < MIRRORED_AGREEMENT:
        lines.append(
            "warning: the map reads as a mirror image (left and right swapped) on much of "
            f"TARGET (orientation agreement below {MIRRORED_AGREEMENT:g}); try --landmarks "
            "or the other --operator"
        )
    return lines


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
    if getattr(correspondence.fmap, "save", None) is not None:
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
                header="geodesic_error_over_sqrt_area_of_source,share_of_evaluated_points",
                comments="",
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
                "geodesic error / √area(SOURCE)", "share of evaluated ground-truth points",
                title=f"{target.name or 'TARGET'} → {source.name or 'SOURCE'}",
            )  # fmt: skip
            written.append(path)
    return written
