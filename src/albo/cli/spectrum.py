"""``albo spectrum``: the k smallest eigenpairs of a mesh's operator, saved as ``.npz``.

Also holds the steps shared by the ``descriptors`` and ``heat`` subcommands:
the eigen-solver options and a staged progress bar.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Iterator
from contextlib import contextmanager

from albo.cli._common import add_mesh_argument, add_operator_arguments, build_operator, read_mesh
from albo.console import Console, progress

__all__ = [
    "Stages",
    "add_eigen_arguments",
    "compute_spectrum",
    "eigenpairs",
    "register",
    "run",
]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``spectrum`` subcommand."""
    parser = subparsers.add_parser(
        "spectrum",
        help="eigenpairs S φ = λ M φ of the (anisotropic) Laplace-Beltrami operator",
        description=(
            "Compute the K smallest eigenpairs of the chosen operator by shift-invert "
            "block Lanczos on one sparse Cholesky factorization and write them to an .npz "
            "file (values, vectors, residuals, params as JSON) readable with "
            "albo.Spectrum.load. Prints the eigenvalue range, the worst relative residual "
            "and the time taken."
        ),
    )
    add_mesh_argument(parser)
    add_operator_arguments(parser)
    add_eigen_arguments(parser)
    parser.add_argument(
        "-o", "--output", default="spectrum.npz", metavar="NPZ", help="output file (.npz)"
    )
    parser.set_defaults(
        func=run, outputs={"output": {".npz": "NumPy archive for albo.Spectrum.load"}}
    )


def add_eigen_arguments(parser: argparse.ArgumentParser, default_k: int | None = None) -> None:
    """Add ``-k``, ``--boundary``, ``--solver``.

    Defaults are :func:`albo.eigen`'s, read from its signature (``default_k`` overrides k).
    """
    from albo.cli._common import library_default, positive_int
    from albo.spectrum import SOLVERS, eigen

    k = library_default(eigen, "k") if default_k is None else default_k
    group = parser.add_argument_group("eigenpairs")
    group.add_argument(
        "-k",
        type=positive_int,
        default=k,
        metavar="K",
        help=f"number of eigenpairs (default {k})",
    )
    group.add_argument(
        "--boundary",
        choices=["neumann", "dirichlet"],
        default=library_default(eigen, "boundary"),
        help="boundary condition on open meshes (default %(default)s)",
    )
    group.add_argument(
        "--solver",
        choices=list(SOLVERS),
        default=library_default(eigen, "solver"),
        help="eigensolver (default %(default)s: block Lanczos, dense LAPACK for small meshes)",
    )
    group.add_argument(
        "--allow-unconverged",
        action="store_true",
        help="keep eigenpairs whose residual is above the tolerance (an error otherwise)",
    )


class Stages:
    """A progress bar through named stages, on stderr and only when it is a terminal.

    Parameters
    ----------
    names : list of str
        The stages, in order.
    desc : str
        The bar's title.
    console : albo.console.Console
        Quiet, or stderr not a terminal: no bar (:func:`albo.console.progress`).
    """

    def __init__(self, names: list[str], desc: str, *, console: Console) -> None:
        self._bar = progress(
            total=len(names), desc=desc, unit="stage", leave=False, console=console
        )

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Show ``name`` while the block runs, then advance the bar."""
        self._bar.set_postfix_str(name)
        yield
        self._bar.update(1)

    def close(self) -> None:
        """Remove the bar."""
        self._bar.close()


def eigenpairs(mesh, op, args: argparse.Namespace):
    """The eigenpairs of ``op`` (built on ``mesh``) chosen by :func:`add_eigen_arguments`.

    Says once which sparse factorization runs (and how to get a faster one); pairs
    that fail their residual check are an error unless ``--allow-unconverged``.
    """
    from albo.factorization import describe_backend, resolve_backend
    from albo.spectrum import eigen

    if args.solver != "dense":
        args.console.note_once(describe_backend(resolve_backend("auto")))
    spectrum = eigen(op, k=args.k, boundary=args.boundary, mesh=mesh, solver=args.solver)
    failed = int(spectrum.params.get("n_unconverged", 0))
    if failed and not args.allow_unconverged:
        operator = spectrum.params.get("operator", {})
        if operator.get("psi") == "exp" and operator.get("alpha", 0) > 0:
            cause = "strong damping that decouples vertices does this: lower --alpha"
        elif operator.get("alpha", 0) > 0:
            cause = "strong damping or near-degenerate faces do this: lower --alpha or remesh"
        else:
            cause = "near-degenerate (sliver or needle) faces do this: remesh them"
        raise ValueError(
            f"{failed} of {spectrum.k} eigenpairs did not converge (worst relative residual "
            f"{spectrum.residuals.max():.2e}, tol {spectrum.params['tol']:.0e}); nothing was "
            f"written ({cause}); --allow-unconverged keeps the pairs anyway"
        )
    return spectrum


def compute_spectrum(args: argparse.Namespace, stages: Stages, *, check=None):
    """Load the mesh, build the operator and solve for the eigenpairs; return (mesh, op, spec).

    ``check(mesh, args)``, when given, runs once the mesh is read, before any other work
    (options that depend on the mesh size).
    """
    with stages.stage("loading mesh"):
        mesh = read_mesh(args)
        if check is not None:
            check(mesh, args)
    with stages.stage("building operator"):
        op = build_operator(mesh, args)
    with stages.stage(f"{args.k} eigenpairs"):
        spectrum = eigenpairs(mesh, op, args)
    return mesh, op, spectrum


def run(args: argparse.Namespace) -> int:
    """Compute and save the spectrum; print a one-screen summary."""
    start = time.perf_counter()
    stages = Stages(
        ["loading mesh", "building operator", "eigenpairs", "saving"],
        "albo spectrum",
        console=args.console,
    )
    try:
        mesh, _, spectrum = compute_spectrum(args, stages)
        with stages.stage("saving"):
            spectrum.save(args.output)
    finally:
        stages.close()
    values = spectrum.values
    print(
        f"{mesh.name or args.mesh}: {spectrum.k} eigenpairs of {spectrum.n} vertices "
        f"({spectrum.params['operator'].get('kind', '?')}, {args.boundary}, "
        f"{spectrum.params['solver']}/{spectrum.params['factorization']})\n"
        f"eigenvalues   {values[0]:.6g} .. {values[-1]:.6g} "
        f"({spectrum.params['n_zero']} zero)\n"
        f"max residual  {spectrum.residuals.max():.2e}\n"
        f"time          {time.perf_counter() - start:.2f} s\n"
        f"wrote         {args.output}"
    )
    return 0
