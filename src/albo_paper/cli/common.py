"""What the paper's commands share: running a figure-rendering command and its message."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

__all__ = ["write_figures_report"]


def write_figures_report(command: str, make_report: Callable[[], Path]) -> int:
    """Run a figure-rendering command; print the report path, or why the viz extra is needed.

    Parameters
    ----------
    command : str
        The subcommand name, for the message (``"demo"``, ``"reproduce"``).
    make_report : callable () -> Path
        Computes and renders everything and returns the report written.

    Returns
    -------
    int
        0 after printing ``wrote REPORT``; 1 after printing to stderr the
        ImportError raised when the ``viz`` extra (pyvista, matplotlib) is
        missing, whose message says how to install it.
    """
    try:
        report = make_report()
    except ImportError as exc:
        print(f"albo {command}: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {report}")
    return 0
