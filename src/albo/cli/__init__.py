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
import ast
import contextlib
import importlib
import importlib.util
import pkgutil
import sys
import textwrap
from pathlib import Path

from albo import __version__
from albo.console import Console, clean_warnings, quiet_broken_pipe
from albo.interrupt import sigint_terminates
from albo.output_format import check_output

__all__ = [
    "EXIT_FAILURE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_UNUSABLE",
    "EXTRA_FORMATS",
    "PLUGIN_PREFIX",
    "build_parser",
    "command_modules",
    "command_summaries",
    "main",
]


EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_UNUSABLE = 2
EXIT_INTERRUPTED = 130

PLUGIN_PREFIX = "albo_"
"""Top-level packages named so may add commands (their ``ALBO_COMMANDS``)."""


DESCRIPTION = (
    "Anisotropic Laplace-Beltrami operators for 3D shape analysis: curvature, "
    "operators, spectra, signatures, stable regions and the experiments of "
    "Andreux et al. (2014). Run 'albo COMMAND --help' for each command."
)


def command_modules() -> dict[str, str]:
    """The module of every subcommand, this package's and the plugins', by command name.

    No subcommand is imported (a folder listing, and each plugin's light ``__init__``).

    Returns
    -------
    dict of str to str
        Command name → importable module name, sorted by command.
    """
    modules = {
        info.name: f"{__name__}.{info.name}"
        for info in pkgutil.iter_modules(__path__)
        if not info.name.startswith("_")
    }
    plugins = sorted(
        {
            info.name
            for info in pkgutil.iter_modules()
            if info.ispkg and info.name.startswith(PLUGIN_PREFIX)
        }
    )
    for name in plugins:
        for module in getattr(importlib.import_module(name), "ALBO_COMMANDS", ()):
            modules[module.rpartition(".")[2]] = module
    return dict(sorted(modules.items()))


def command_summaries() -> dict[str, str]:
    """Each subcommand's one-line summary, read from its module docstring without importing it.

    Returns
    -------
    dict of str to str
        Command name → the first line of its module's docstring after its ``albo NAME:``
        prefix.
    """
    summaries = {}
    for name, module in command_modules().items():
        spec = importlib.util.find_spec(module)
        source = Path(spec.origin).read_text(encoding="utf-8") if spec and spec.origin else ""
        first = ((ast.get_docstring(ast.parse(source)) or "").splitlines() or [""])[0]
        summary = first.split(":", 1)[1] if ":" in first else first
        summaries[name] = summary.replace("``", "").strip().rstrip(".")
    return summaries


def _top_level_help() -> str:
    """``albo --help`` without importing any subcommand (numpy, SciPy): it answers at once."""
    summaries = command_summaries()
    width = max(map(len, summaries))
    lines = [
        "usage: albo [-h] [--version] COMMAND ...",
        "",
        *textwrap.wrap(DESCRIPTION, 79),
        "",
        "commands:",
        *(f"  {name:<{width}}  {summary}" for name, summary in summaries.items()),
        "",
        "options:",
        "  -h, --help  show this help message and exit",
        "  --version   show program's version number and exit",
    ]
    return "\n".join(lines)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """Build the top-level parser with every subcommand registered (or just ``only``).

    :func:`main` registers only the command it runs: the other modules (and what they
    import) are not loaded, and the parse is the same.
    """
    parser = argparse.ArgumentParser(prog="albo", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"albo {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in command_modules().items():
        if only is None or name == only:
            importlib.import_module(module).register(subparsers)
    from albo.cli._examples import finish_help

    for name, command in subparsers.choices.items():
        command.add_argument(
            "-q", "--quiet", action="store_true", help="no warnings, notes or progress bars"
        )
        finish_help(name, command)
    return parser


#: Output formats written by an optional extra: suffix → (modules, the install line).
EXTRA_FORMATS = {".png": (("pyvista", "matplotlib"), "pip install 'albo[viz]'")}


def _check_outputs(args: argparse.Namespace) -> None:
    """Refuse output names the command cannot write, before it does any work.

    Also imports what an output's format needs (:data:`EXTRA_FORMATS`: PNGs need the
    ``viz`` extra), so a missing package is named with its install line at once.
    """
    for name, formats in getattr(args, "outputs", {}).items():
        value = getattr(args, name, None)
        if value is not None:
            option = "-o/--output" if name == "output" else f"--{name.replace('_', '-')}"
            suffix = check_output(value, formats, what=option)
            modules, install = EXTRA_FORMATS.get(suffix, ((), ""))
            for module in modules:
                try:
                    importlib.import_module(module)
                except ImportError as exc:
                    raise ImportError(
                        f"{option} {value!r} needs {', '.join(modules)}, and {module} is not "
                        f"installed: {install}"
                    ) from exc


def main(argv: list[str] | None = None) -> int:
    """Run the ``albo`` command line and return its exit code.

    ``albo --version`` and ``albo --help`` answer before numpy and the subcommands
    are imported.
    """
    words = sys.argv[1:] if argv is None else list(argv)
    if words in (["--version"], ["-h"], ["--help"]):  # exit as argparse's actions do
        print(f"albo {__version__}" if words == ["--version"] else _top_level_help())
        raise SystemExit(EXIT_OK)
    if not words:
        print(_top_level_help())
        return EXIT_FAILURE
    from albo.io import CorrespondenceError
    from albo.mesh import MeshError

    parser = build_parser(words[0] if words[0] in command_modules() else None)
    args = parser.parse_args(words)
    if not getattr(args, "func", None):
        print(_top_level_help())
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
        except ImportError as exc:  # a missing package: its message names the install line
            console.error(args.command, f"error: {exc}")
            return EXIT_FAILURE
        except BrokenPipeError:
            raise  # stdout's reader is gone: quiet_broken_pipe ends the process
        except (OSError, ValueError) as exc:
            console.error(args.command, f"error: {exc}")
            return EXIT_FAILURE
        except KeyboardInterrupt:
            console.error(args.command, "interrupted")
            return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
