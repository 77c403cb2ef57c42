"""The examples at the end of each subcommand's ``--help`` and the help's shared rules.

:func:`finish_help` gives every subcommand parser its examples (:data:`EXAMPLES`),
the sentence on what it overwrites, and ``(default X)`` on every option whose help
does not state its default yet, so no option is without its default.
"""

from __future__ import annotations

import argparse
import textwrap

__all__ = ["BATCH_OVERWRITE", "EXAMPLES", "OVERWRITE", "ExamplesFormatter", "finish_help"]

OVERWRITE = (
    "Output files that exist are replaced, each atomically: the previous file stays "
    "until the new one is complete (a symbolic link is written through, never replaced)."
)

BATCH_OVERWRITE = (
    "OUT/summary.csv is replaced by every run; the results of finished tasks are kept "
    "and reused (--force recomputes and replaces them)."
)

EXAMPLES: dict[str, tuple[str, ...]] = {
    "info": (
        "albo info sample:horse",
        "albo info scan.ply --repair        # what --repair would change",
    ),
    "curvature": (
        "albo curvature sample:wolf                  # writes curvature.npz",
        "albo curvature scan.off -o curv.ply         # per-vertex kmin, kmax as PLY",
    ),
    "operator": (
        "albo operator sample:horse                  # ALB α=10, writes operator.npz",
        "albo operator mesh.off --operator lb -o lb.npz",
        "albo operator mesh.off --alpha 20 --psi exp -o alb20.npz",
    ),
    "spectrum": (
        "albo spectrum sample:horse                  # 100 eigenpairs, writes spectrum.npz",
        "albo spectrum mesh.off -k 300 --operator lb -o lb300.npz",
        "albo spectrum scan.ply --repair --boundary dirichlet -o spec.npz",
    ),
    "heat": (
        "albo heat sample:horse --source 0 --time 1   # writes heat.ply",
        "albo heat mesh.off --source 42 --time 0.01 --method implicit -o heat42.ply",
    ),
    "descriptors": (
        "albo descriptors sample:horse               # HKS, writes descriptors.npz",
        "albo descriptors mesh.off --kind wks -k 100 -o wks.csv",
        "albo descriptors mesh.off --kind hks --scaled -o shks.npz",
    ),
    "segment": (
        "albo segment sample:horse                   # consensus, regions.npz + regions.ply",
        "albo segment mesh.off --method mser -o mser.npz   # and mser.ply",
        "albo segment mesh.off --clusters 6 -k 50 -o parts.npz --ply parts.ply",
    ),
    "batch": (
        "albo batch 'data/**/*.off' --out results/   # one task per mesh, on Dask",
        "albo batch data/ --alpha 5,10,20 -k 100 --descriptors hks,wks --out results/",
        "albo batch a.off b.ply --workers 0 --regions mser   # serially, into results/",
    ),
    # the commands of the paper's reproduction (albo_paper, a plugin of this command line)
    "demo": (
        "albo demo                     # bundled shapes -> out/report.md, out/report.html",
        "albo demo --out figures/ -q   # no progress bar",
    ),
    "reproduce": (
        "albo reproduce --data ../shared/data            # -> out/reproduce/report.md",
        "albo reproduce --data ../shared/data --quick    # one pair per dataset, k = 30",
        "albo reproduce --data ../shared/data --sensitivity --out out/grid",
    ),
}
"""Real invocations per subcommand (``sample:horse`` is the bundled shape)."""


class ExamplesFormatter(argparse.HelpFormatter):
    """argparse's formatter, but an epilog starting with ``examples:`` keeps its lines."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("examples:"):
            return "".join(indent + line for line in text.splitlines(keepends=True))
        return super()._fill_text(text, width, indent)


def _with_default(action: argparse.Action) -> None:
    """Append ``(default X)`` to an option's help when it does not state its default."""
    default = action.default
    if (
        not action.option_strings
        or not action.help
        or action.help == argparse.SUPPRESS
        or "default" in action.help.lower()
        or default in (None, argparse.SUPPRESS)
        or isinstance(default, bool)
        or isinstance(action, argparse._StoreConstAction)
    ):
        return
    shown = ",".join(map(str, default)) if isinstance(default, list) else str(default)
    action.help = f"{action.help} (default {shown.replace('%', '%%') or 'none'})"


def finish_help(name: str, parser: argparse.ArgumentParser) -> None:
    """Give subcommand ``name``'s parser its examples, the overwrite rule and defaults."""
    for action in parser._actions:
        _with_default(action)
    if name not in EXAMPLES:
        return
    lines = "\n".join(f"  {example}" for example in EXAMPLES[name])
    text = {"info": "", "batch": BATCH_OVERWRITE}.get(name, OVERWRITE)
    rule = "\n\n" + textwrap.fill(text, 79) if text else ""
    parser.epilog = f"examples:\n{lines}{rule}"
    if parser.formatter_class is argparse.HelpFormatter:
        parser.formatter_class = ExamplesFormatter
