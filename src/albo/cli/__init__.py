"""The ``albo`` command.

Every subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int`` (the exit code), and ``outputs``: for each output option
(the attribute name, e.g. ``"output"``), the formats it accepts by extension
(:func:`albo.output_format.check_output`). Modules whose name starts with ``_``
are helpers, not subcommands.

:func:`main` gives every command the same conduct (:mod:`albo.console`): output
names checked before any work, warnings as one line each, ``--quiet``, a quiet
end on a closed stdout, and Ctrl-C ending a long computation at once
(:func:`albo.interrupt.sigint_terminates`; files are written atomically, so an
interrupt leaves the previous file, see :mod:`albo.atomic`).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import pkgutil

from albo import __version__
from albo.console import Console, clean_warnings, quiet_broken_pipe
from albo.interrupt import sigint_terminates
from albo.io import CorrespondenceError
from albo.mesh import MeshError
from albo.output_format import check_output

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_UNUSABLE",
    "build_parser",
    "main",
]


EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNUSABLE = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="albo",
        description=(
            "Anisotropic Laplace-Beltrami operators for 3D shape analysis: curvature, "
            "operators, spectra, signatures, stable regions and the experiments of "
            "Andreux et al. (2014). Run 'albo COMMAND --help' for each command."
        ),
    )
    parser.add_argument("--version", action="version", version=f"albo {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}").register(subparsers)
    for command in subparsers.choices.values():
        command.add_argument(
            "-q", "--quiet", action="store_true", help="no warnings, notes or progress bars"
        )
    return parser


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse output names the command cannot write, before it does any work."""
    for name, formats in getattr(args, "outputs", {}).items():
        value = getattr(args, name, None)
        if value is not None:
            option = "-o/--output" if name == "output" else f"--{name.replace('_', '-')}"
            check_output(value, formats, what=option)


def main(argv: list[str] | None = None) -> int:
    """Run the ``albo`` command line and return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_FAILURE
    console = Console(quiet=args.quiet)
    args.console = console
    # Dask's workers take Ctrl-C themselves; batch keeps Python's handler.
    interrupts = contextlib.nullcontext() if args.command == "batch" else sigint_terminates()
    with quiet_broken_pipe(), clean_warnings(console):
        try:
            _check_outputs(args)
            with interrupts:
                return int(args.func(args) or EXIT_OK)
        except CorrespondenceError as exc:  # a MeshError, but about a .labels/_ref file
            console.error(args.command, f"error: {exc}")
            return EXIT_FAILURE
        except MeshError as exc:
            console.error(args.command, f"unusable mesh: {exc}")
            return EXIT_UNUSABLE
        except BrokenPipeError:
            raise  # stdout's reader is gone: quiet_broken_pipe ends the process
        except (OSError, ValueError) as exc:
            console.error(args.command, f"error: {exc}")
            return EXIT_FAILURE
        except KeyboardInterrupt:
            console.error(args.command, "interrupted")
            return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
