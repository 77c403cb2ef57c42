"""``albo reproduce``: the paper's experiments on real shapes, with figures and a report.

The plan, the data selection and the run are :mod:`albo.evaluation.reproduction`; this
module parses the options and calls :func:`~albo.evaluation.reproduction.run_reproduction`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from albo.cli._common import write_figures_report

__all__ = ["register", "run"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand."""
    parser = subparsers.add_parser(
        "reproduce",
        help="run the paper's experiments (Figs. 1-4, 6, 7) on real shapes and write a report",
        description=(
            "Reproduce Andreux et al. (2014): Fig. 7 left (hit ratio of isotropic vs "
            "anisotropic HKS on TOSCA michael), Fig. 7 middle/right (MSER repeatability of "
            "LB, ALB α=10 and Kim et al. per deformation type, real shapes and synthetic "
            "SHREC'10-style deformations apart), and Figs. 1, 2, 3, 4, 6. Writes PNGs, one "
            "CSV per curve plot and report.md, which states for each of the paper's claims "
            "whether this run reproduces it."
        ),
    )
    parser.add_argument(
        "--data",
        metavar="DIR",
        help="folder of shape collections (default: $ALBO_DATA, else ../shared/data)",
    )
    parser.add_argument(
        "--out", metavar="DIR", default="out/reproduce", help="output folder (default: %(default)s)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="reduced run: one pair per dataset, strengths 2 and 4, α = 10 only, k = 30",
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help=(
            "instead of the figures, rerun the repeatability comparison (LB vs ALB and Kim, "
            "α = 5, 10, 20) on the real non-isometric pairs up to 20000 vertices over a grid "
            "of MSER settings (t default or c/λ_k for c = 10, 30, 100; vertex and edge "
            "weighting; k = 50 and 100) and write sensitivity.md and sensitivity.csv; slow: "
            "16 settings x 7 operators on 29 pairs took 8.4 minutes at load 8-12 on a "
            "2-core machine, as long as the full run"
        ),
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Entry point of ``albo reproduce``."""
    from albo.evaluation.reproduction import PLANS, run_reproduction, run_sensitivity

    progress = not args.console.quiet
    if args.sensitivity:
        return write_figures_report(
            args.command, lambda: run_sensitivity(args.data, Path(args.out), progress=progress)
        )
    plan = PLANS["quick" if args.quick else "full"]
    return write_figures_report(
        args.command,
        lambda: run_reproduction(args.data, Path(args.out), plan, progress=progress),
    )
