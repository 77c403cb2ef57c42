"""``albo demo``: the quick path on the bundled shapes (Figs. 2, 3, 4, 6 and a summary)."""

from __future__ import annotations

import argparse
import time
from datetime import UTC, datetime
from pathlib import Path

from albo import __version__
from albo.console import Console, progress
from albo_paper.cli.common import write_figures_report

__all__ = [
    "DEMO_K",
    "register",
    "run",
    "run_demo",
]


DEMO_K = 50
"""Eigenpairs per spectrum in the demo."""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    parser = subparsers.add_parser(
        "demo",
        help="figures 2, 3, 4, 6 of the paper on the bundled horse, with a short report",
        description=(
            "Compute and render, on the bundled TOSCA horse0 (and wolf0 for the second "
            "shape of Figs. 2 and 4): Fig. 2 (maximal curvature), Fig. 3 (heat diffusion, "
            "isotropic vs anisotropic with both tensor pairings), Fig. 4 (10th "
            "eigenfunction, LB vs ALB) and Fig. 6 (MSER for α = 0, 5, 10), then write "
            "OUT/report.md, and OUT/report.html: the report with an interactive 3D viewer "
            "beside each figure (docs/viewer.md). Needs the viz extra; no data download. "
            "For the quantitative "
            "experiments on real benchmarks use 'albo reproduce'."
        ),
    )
    parser.add_argument("--out", metavar="DIR", default="out", help="output folder (default: out)")
    parser.set_defaults(func=run)


def run_demo(out: Path, *, console: Console | None = None) -> Path:
    """Compute and render the demo figures into ``out``; write ``report.md`` and ``report.html``.

    Parameters
    ----------
    out : Path
        Output folder (created).
    console : albo.console.Console, optional
        Where the progress bar goes (only on a terminal, never when quiet).

    Returns
    -------
    Path
        The report written.
    """
    from albo import viz
    from albo.datasets import sample
    from albo.viz.report_page import write_report_html
    from albo_paper.figures import fig2_curvature, fig3_heat, fig4_eigenfunction, fig6_mser
    from albo_paper.report import write_report
    from albo_paper.reproduction import render_figure
    from albo_paper.spectra import SpectrumCache

    viz.require_renderer()  # before the figures are computed, not after
    start = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    horse, wolf = sample("horse"), sample("wolf")
    cache = SpectrumCache(DEMO_K)
    steps = [
        ("Fig. 2", lambda: fig2_curvature([horse, wolf], cache)),
        ("Fig. 3", lambda: fig3_heat(horse, cache)),
        ("Fig. 4", lambda: fig4_eigenfunction(horse, wolf, cache)),
        ("Fig. 6", lambda: fig6_mser(horse, cache)),
    ]
    figures = []
    bar = progress(steps, desc="albo demo", unit="figure", console=console or Console())
    with bar:
        for name, compute in bar:
            bar.set_postfix_str(name)
            panels = compute()
            figures.append((panels, render_figure(panels, out)))
    seconds = time.perf_counter() - start
    run_info = {
        "mode": "demo (bundled shapes only; no Fig. 7, see `albo reproduce`)",
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "albo": __version__,
        "shapes": f"TOSCA horse0 ({horse.n_vertices} vertices), wolf0 ({wolf.n_vertices})",
        "eigenpairs": f"k = {DEMO_K}",
        "wall time": f"{seconds:.0f} s ({cache.eigen_count} eigendecompositions, "
        f"{cache.eigen_seconds:.0f} s)",
    }
    notes = [
        "Fig. 4 shows two different bundled shapes (horse0, wolf0), not two poses of one "
        "shape: the pose comparison of the paper needs the TOSCA data (`albo reproduce`).",
        "Fig. 3 time: the paper's t = 3·10⁻³ assumes unit area; the demo uses t · area.",
    ]
    report = write_report(out / "report.md", "albo demo", run_info, figures=figures, notes=notes)
    write_report_html(report, figures)
    return report


def run(args: argparse.Namespace) -> int:
    """Entry point of ``albo demo``."""
    return write_figures_report(
        args.command, lambda: run_demo(Path(args.out), console=args.console)
    )
