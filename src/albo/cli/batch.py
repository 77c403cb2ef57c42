"""``albo batch``: operators, spectra and signatures of many shapes, on Dask."""

from __future__ import annotations

import argparse
import math
from typing import Any

from albo.cli import EXIT_FAILURE, EXIT_OK
from albo.cli._common import given_options, library_default, positive_int
from albo.operators import MASS_TYPES
from albo.tensor import PAIRINGS, PSI_FUNCTIONS

__all__ = [
    "DESCRIPTION",
    "parameter_sets",
    "register",
    "run",
]


DESCRIPTION = """\
Run one task per (shape, parameter set): load, operator, spectrum, descriptors and
optionally stable regions. The parameter sets are every combination of the
--alpha and --angle values (each option repeatable or a comma list). Tasks run on a
new local Dask cluster (--workers processes, one thread each), on a running scheduler
(--scheduler), or in this process (--workers 0). Results go to OUT/<key>.npz and
OUT/<key>.json, where the key hashes the file's content, the parameters and the albo
version; a rerun skips finished tasks (--force recomputes). Failed tasks are recorded,
never stop the others, and are listed with their cause in the summary and in
OUT/summary.csv. A task whose eigenpairs fail their residual check (what albo
spectrum refuses) is "unconverged", stores nothing and counts as failed. The exit
status is 1 when some task failed or did not converge.
"""


def _numbers(text: str) -> list[float]:
    try:
        values = [float(item) for item in text.split(",") if item.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected numbers separated by commas: {text!r}") from exc
    if not all(math.isfinite(value) for value in values):
        raise argparse.ArgumentTypeError(f"expected finite numbers: {text!r}")
    return values


def _alphas(text: str) -> list[float]:
    values = _numbers(text)
    if any(value < 0 for value in values):
        raise argparse.ArgumentTypeError(f"α must be ≥ 0, got {text!r}")
    return values


def _names(choices: tuple[str, ...]):
    def parse(text: str) -> list[str]:
        names = [item.strip() for item in text.split(",") if item.strip()]
        unknown = [name for name in names if name not in choices]
        if unknown:
            raise argparse.ArgumentTypeError(
                f"unknown {', '.join(unknown)}; choose from {', '.join(choices)}"
            )
        return names

    return parse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``batch`` subcommand."""
    from albo.batch import DESCRIPTOR_STEPS, REGION_FUNCTIONS
    from albo.operators import OPERATOR_KINDS, anisotropic_laplacian
    from albo.spectrum import eigen

    parser = subparsers.add_parser(
        "batch",
        help="process a collection of shapes on Dask, cached and resumable",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="mesh files, directories, or quoted glob patterns such as 'data/**/*.off'",
    )
    parser.add_argument(
        "--repair",
        action="store_true",
        help="drop unreferenced vertices, zero-area and duplicate faces, fix orientation",
    )
    operator = parser.add_argument_group("operator (one parameter set per --alpha × --angle)")
    operator.add_argument(
        "--operator",
        choices=list(OPERATOR_KINDS),
        default="alb",
        help="anisotropic (alb), isotropic cotangent (lb) or Kim et al. (kim)",
    )
    operator.add_argument(
        "--alpha",
        type=_alphas,
        action="extend",
        metavar="A[,A...]",
        help="anisotropy strength α, repeatable "
        f"(default {library_default(anisotropic_laplacian, 'alpha'):g})",
    )
    operator.add_argument(
        "--angle",
        type=_numbers,
        action="extend",
        metavar="DEG[,DEG...]",
        help="rotation of the principal frame in degrees, repeatable "
        f"(default {math.degrees(library_default(anisotropic_laplacian, 'angle')):g})",
    )
    for flag, choices in (
        ("--psi", PSI_FUNCTIONS),
        ("--pairing", PAIRINGS),
        ("--mass", MASS_TYPES),
    ):
        name = flag[2:]
        operator.add_argument(
            flag,
            choices=list(choices),
            default=argparse.SUPPRESS,
            help=f"(default {library_default(anisotropic_laplacian, name)})",
        )
    outputs = parser.add_argument_group("outputs")
    outputs.add_argument(
        "-k",
        type=positive_int,
        default=argparse.SUPPRESS,
        help=f"number of eigenpairs (default {library_default(eigen, 'k')})",
    )
    outputs.add_argument(
        "--descriptors",
        type=_names(DESCRIPTOR_STEPS),
        default=["hks"],
        metavar="NAMES",
        help=f"comma list from {','.join(DESCRIPTOR_STEPS)} (default hks; '' for none)",
    )
    outputs.add_argument(
        "--regions",
        type=_names(tuple(REGION_FUNCTIONS)),
        default=[],
        metavar="NAMES",
        help="comma list from mser (diffusion-geometric MSER), consensus (default none)",
    )
    execution = parser.add_argument_group("execution")
    execution.add_argument("--out", default="results", help="output directory (default results)")
    execution.add_argument(
        "--scheduler", metavar="ADDRESS", help="running Dask scheduler, e.g. tcp://10.0.0.5:8786"
    )
    execution.add_argument(
        "--workers",
        type=int,
        help="local worker processes (default: number of CPUs; 0 = serial, no Dask)",
    )
    execution.add_argument("--force", action="store_true", help="recompute finished tasks")
    execution.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def parameter_sets(args: argparse.Namespace) -> list[tuple]:
    """The pipelines chosen by the options: one per (α, angle), a single one for ``lb``.

    Options left out are not passed on (the library's defaults apply; the pipeline then
    writes them into the records explicitly).
    """
    from albo.batch import pipeline

    outputs = {
        **given_options(args, ("k",)),
        "descriptors": args.descriptors,
        "regions": args.regions,
        "repair": args.repair,
    }
    chosen = given_options(args, ("psi", "pairing", "mass"))
    if args.operator == "lb":
        if args.alpha or args.angle:
            raise ValueError("--alpha and --angle do not apply to --operator lb")
        return [pipeline("lb", **outputs, **given_options(args, ("mass",)))]
    alphas: list[dict[str, Any]] = [{"alpha": a} for a in args.alpha] if args.alpha else [{}]
    angles: list[dict[str, Any]] = (
        [{"angle": math.radians(angle)} for angle in args.angle] if args.angle else [{}]
    )
    return [
        pipeline(args.operator, **outputs, **alpha, **angle, **chosen)
        for alpha in alphas
        for angle in angles
    ]


def run(args: argparse.Namespace) -> int:
    """Run the batch, print the summary, return 1 if some task failed."""
    from albo import batch

    summary = batch.run(
        args.inputs,
        parameter_sets(args),
        args.out,
        scheduler=args.scheduler,
        workers=args.workers,
        force=args.force,
        progress=not (args.no_progress or args.quiet) and args.console.is_terminal(),
    )
    print(summary)
    return EXIT_FAILURE if summary.n_failed else EXIT_OK
