"""The ``albo`` command.

Every subcommand lives in its own module of this package and exposes
``register(subparsers)``, which adds its parser and sets ``func`` to a callable
``func(args) -> int`` (the exit code). Modules whose name starts with ``_`` are
helpers, not subcommands.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import warnings

from albo import __version__
from albo.mesh import MeshError

__all__ = [
    "EXIT_FAILURE",
    "EXIT_OK",
    "EXIT_UNUSABLE",
    "build_parser",
    "main",
]


EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNUSABLE = 2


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
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``albo`` command line and return its exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_FAILURE
    warnings.simplefilter("default")
    try:
        return int(args.func(args) or EXIT_OK)
    except MeshError as exc:
        print(f"albo {args.command}: unusable mesh: {exc}", file=sys.stderr)
        return EXIT_UNUSABLE
    except (OSError, ValueError) as exc:
        print(f"albo {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"albo {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
