"""The ``albo`` command.

Every subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int`` (the exit code), and ``outputs``: for each output option
(the attribute name, e.g. ``"output"``), the formats it accepts by extension
(:func:`albo.output_format.check_output`). Modules whose name starts with ``_``
are helpers, not subcommands.

Plugins add commands without this package naming them: every top-level package whose
name starts with :data:`PLUGIN_PREFIX` and that defines ``ALBO_COMMANDS`` (module names
with the same ``register``) contributes those commands (:func:`command_modules`). The
paper's reproduction, ``albo_paper``, adds ``reproduce`` and ``demo`` this way, so the
library never imports it (docs/design.md, "Two houses"). A naming convention rather than
installed entry points: it works from a source tree on ``PYTHONPATH`` and in an editable
install made before the plugin existed, and costs one listing of ``sys.path``.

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
    "PLUGIN_PREFIX",
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_UNUSABLE",
    "build_parser",
    "command_modules",
    "main",
]


EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNUSABLE = 2
EXIT_INTERRUPTED = 130

PLUGIN_PREFIX = "albo_"
"""Top-level packages named so may add commands (their ``ALBO_COMMANDS``)."""


def command_modules() -> list[str]:
    """The modules of every subcommand: this package's and the plugins', by command name.

    Returns
    -------
    list of str
        Importable module names, sorted by their last component (the command's name).
    """
    modules = [
        f"{__name__}.{info.name}"
        for info in pkgutil.iter_modules(__path__)
        if not info.name.startswith("_")
    ]
    plugins = sorted(
        {
            info.name
            for info in pkgutil.iter_modules()
            if info.ispkg and info.name.startswith(PLUGIN_PREFIX)
        }
    )
    for name in plugins:
        modules += getattr(importlib.import_module(name), "ALBO_COMMANDS", ())
    return sorted(modules, key=lambda module: module.rpartition(".")[2])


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
    for module in command_modules():
        importlib.import_module(module).register(subparsers)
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
