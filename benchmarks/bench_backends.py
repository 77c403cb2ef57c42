"""Factorization backends on one large mesh: factor, solve and eigen(k) times.

The matrix is the shift-invert one of ``albo.eigen``, A = S − σM, of the isotropic
operator ``albo.laplacian`` on trimesh's ``icosphere(subdivisions=7)`` (163,842
vertices) in trimesh's own vertex order (``--shuffle`` permutes the vertices first),
σ = ``albo.linalg.shift_for(S, M)``. Contenders:

- ``cholmod``: scikit-sparse CHOLMOD, simplicial LDLᵀ (``albo.factorization``).
- ``cholespy``: cholespy's CHOLMOD, supernodal LLᵀ with METIS (``albo.factorization``).
- ``superlu``: albo's SciPy path, reverse Cuthill–McKee then SuperLU MMD_AT_PLUS_A.
- ``superlu-colamd``: ``splu(A, permc_spec="COLAMD")`` in symmetric mode, no pivoting.
- ``factorized``: ``scipy.sparse.linalg.factorized(A)`` (SuperLU, its default options).

Per contender: the factorization time, the time of one solve with a (n, 6) block (the
block Lanczos width at k = 20), the whole ``albo.eigen(op, k)`` with that factorization
driving the block Lanczos iteration (the residual check is the same for all), and the
share of the factorization during which a second Python thread could run (≈ 1 when the
backend releases the GIL, ≈ 0 when it holds it: then a Ctrl-C handler cannot run until
it returns). Rounds are interleaved (every contender once, then again), median reported.

``--mmd`` also runs SciPy SuperLU with ``MMD_AT_PLUS_A`` on the unpermuted matrix (what
albo did before) in a subprocess killed after ``--mmd-timeout`` seconds.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
import trimesh

import albo
import albo.lanczos
from albo.factorization import available_backends, factor_spd
from albo.linalg import shift_for

Solve = Callable[[np.ndarray], np.ndarray]


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--subdivisions", type=int, default=7)
    parser.add_argument("--shuffle", action="store_true", help="permute the vertices first")
    parser.add_argument("-k", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--methods", default="cholmod,cholespy,superlu,superlu-colamd,factorized")
    parser.add_argument("--mmd", action="store_true", help="also try splu MMD_AT_PLUS_A")
    parser.add_argument("--mmd-timeout", type=float, default=150.0)
    return parser.parse_args()


def _colamd(matrix: sp.csc_matrix) -> Solve:
    lu = sla.splu(
        matrix, permc_spec="COLAMD", diag_pivot_thresh=0.0, options={"SymmetricMode": True}
    )
    return lu.solve


FACTORS: dict[str, Callable[[sp.csc_matrix], Solve]] = {
    "superlu-colamd": _colamd,
    "factorized": lambda matrix: sla.factorized(matrix),
}


def _factor(method: str, matrix: sp.csc_matrix) -> Solve:
    if method in FACTORS:
        return FACTORS[method](matrix)
    return factor_spd(matrix, backend=method).solve


def _free_share(call: Callable[[], object]) -> tuple[object, float, float]:
    """Run ``call``; return its result, wall time, and the other thread's share of it.

    A spinner thread counts loop turns: its rate while the main thread sleeps is the
    reference, its rate during ``call`` over that is the share the call left it.
    """
    counts = [0]
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            counts[0] += 1

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    time.sleep(0.1)
    before = counts[0]
    time.sleep(0.5)
    idle_rate = (counts[0] - before) / 0.5
    before = counts[0]
    start = time.perf_counter()
    result = call()
    wall = time.perf_counter() - start
    during = counts[0] - before
    stop.set()
    spinner.join()
    return result, wall, min(1.0, during / wall / idle_rate)


def _eigen_with(method: str, op: albo.operators.Operator, k: int) -> albo.Spectrum:
    """``albo.eigen(op, k)`` with ``method``'s factorization driving the block Lanczos."""
    if method not in FACTORS:
        return albo.eigen(op, k=k, factorization=method)
    original = albo.lanczos.factorize
    albo.lanczos.factorize = lambda matrix, _choice="auto": (
        _factor(method, sp.csc_matrix(matrix)),
        method,
    )
    try:
        return albo.eigen(op, k=k)
    finally:
        albo.lanczos.factorize = original


def _mmd(subdivisions: int, timeout: float) -> str:
    code = (
        "import time, scipy.sparse as sp, scipy.sparse.linalg as sla, trimesh, albo\n"
        "from albo.linalg import shift_for\n"
        f"m = trimesh.creation.icosphere(subdivisions={subdivisions})\n"
        "op = albo.laplacian(albo.Mesh(m.vertices, m.faces))\n"
        "A = sp.csc_matrix(op.stiffness - shift_for(op.stiffness, op.mass) * op.mass)\n"
        "t = time.perf_counter()\n"
        "sla.splu(A, permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,"
        " options={'SymmetricMode': True})\n"
        "print(f'{time.perf_counter() - t:.1f} s')\n"
    )
    try:
        done = subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired:
        return f"not finished after {timeout:.0f} s (killed)"
    return done.stdout.strip() or done.stderr.strip().splitlines()[-1]


def main() -> None:
    args = _parse()
    sphere = trimesh.creation.icosphere(subdivisions=args.subdivisions)
    vertices, faces = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    if args.shuffle:
        order = np.random.default_rng(0).permutation(len(vertices))
        inverse = np.empty_like(order)
        inverse[order] = np.arange(len(order))
        vertices, faces = vertices[order], inverse[faces]
    op = albo.laplacian(albo.Mesh(vertices, faces))
    stiffness, mass = op.stiffness, op.mass
    matrix = sp.csc_matrix(stiffness - shift_for(stiffness, mass) * mass)
    block = np.random.default_rng(1).standard_normal((matrix.shape[0], 6))
    installed = set(available_backends()) | set(FACTORS)
    methods = [m for m in args.methods.split(",") if m in installed]
    print(
        f"icosphere({args.subdivisions}){' shuffled' if args.shuffle else ''}: "
        f"n = {matrix.shape[0]}, nnz(A) = {matrix.nnz}, k = {args.k}, "
        f"methods {', '.join(methods)}",
        flush=True,
    )
    times: dict[str, dict[str, list[float]]] = {
        m: {"factor": [], "solve": [], "eigen": [], "free": []} for m in methods
    }
    residuals: dict[str, float] = {}
    values: dict[str, np.ndarray] = {}
    for round_ in range(args.repeats):
        for method in methods:
            solve, wall, free = _free_share(lambda method=method: _factor(method, matrix))
            start = time.perf_counter()
            solution = solve(block)
            times[method]["solve"].append(time.perf_counter() - start)
            times[method]["factor"].append(wall)
            times[method]["free"].append(free)
            error = np.abs(matrix @ solution - block).max() / np.abs(block).max()
            start = time.perf_counter()
            spectrum = _eigen_with(method, op, args.k)
            times[method]["eigen"].append(time.perf_counter() - start)
            residuals[method] = float(spectrum.residuals.max())
            values[method] = spectrum.values
            print(
                f"round {round_ + 1} {method:15s} factor {wall:6.2f} s (GIL free {free:4.0%}) "
                f"solve(n,6) {times[method]['solve'][-1]:.3f} s (max |A x − b| {error:.1e}) "
                f"eigen {times[method]['eigen'][-1]:6.2f} s",
                flush=True,
            )
    reference = methods[0]
    ref_eigen = statistics.median(times[reference]["eigen"])
    print(f"\nmedians of {args.repeats} interleaved rounds; ratios to {reference}")
    print("| backend | factor | solve (n, 6) | eigen(k) | eigen / ref | GIL free | max res |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for method in methods:
        med = {key: statistics.median(series) for key, series in times[method].items()}
        print(
            f"| {method} | {med['factor']:.2f} s | {med['solve'] * 1e3:.0f} ms "
            f"| {med['eigen']:.2f} s | {med['eigen'] / ref_eigen:.2f}× | {med['free']:.0%} "
            f"| {residuals[method]:.1e} |"
        )
    spread = max(
        float(np.max(np.abs(values[m][1:] - values[reference][1:]) / values[reference][1:]))
        for m in methods
    )
    print(f"largest relative eigenvalue difference from {reference}: {spread:.1e}")
    if args.mmd:
        print(f"splu MMD_AT_PLUS_A, unpermuted: {_mmd(args.subdivisions, args.mmd_timeout)}")


if __name__ == "__main__":
    main()
