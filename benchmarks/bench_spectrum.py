"""Eigensolver benchmark: albo.eigen against SciPy's and LaPy's shift-invert eigsh.

All methods solve the same generalized problem S φ = λ M φ (isotropic cotangent
stiffness, Voronoi mass, from ``albo.laplacian``) in one process:

- ``albo``: ``albo.eigen`` defaults (block Lanczos; ``slices="auto"``: spectrum slicing,
  two slices on two processes from k = 64 when two CPUs are usable).
- ``albo-1``: ``albo.eigen(slices=1)``: one block Lanczos run on one CHOLMOD factorization
  (the solver before spectrum slicing, bit for bit).
- ``albo-2``, ``albo-3``, …: ``albo.eigen(slices=s)`` (processes: min(s, usable CPUs)).
- ``albo-hierarchical``: ``albo.eigen(solver="hierarchical")``: the hierarchical subspace
  iteration (``albo.subspace``); its per-level record (sizes, iterations, solved columns,
  seconds by phase) is printed after each timed run.
- ``albo-block``: ``albo.eigen(solver="block")`` (what ``auto`` picks on these meshes).
- ``albo-arpack``: ``albo.eigen(solver="arpack")``: SciPy's ARPACK driven by the same
  CHOLMOD factor (shows what the block solver adds on top of the factorization).
- ``scipy``: ``scipy.sparse.linalg.eigsh(S, k, M, sigma=-0.01)``, SuperLU shift-invert
  (what pyFM does).
- ``eigsh-cholmod``: the same ``eigsh`` call with a CHOLMOD factor of S + 0.01 M
  (scikit-sparse, simplicial) as ``OPinv``: the best a SciPy user gets with one line more.
- ``lapy``: ``lapy.Solver(...).eigs(k)`` (its default SuperLU path, sigma=-0.01) with
  its matrices replaced by the same S and M.

Repeats are interleaved (every method once, then every method again, ...), so a burst
of load on the shared machine hits all methods alike. Reported per (mesh, k, method):
median wall and CPU time over the repeats, the ratios of both medians to those of the
first method (albo by default), the largest relative difference of the non-zero
eigenvalues from the first method's, the largest relative residual ‖Sφ − λMφ‖/(‖Sφ‖ + |λ|‖Mφ‖) over
non-zero pairs, and the peak resident memory above the pre-call baseline (sampled every
5 ms by a psutil thread, so native CHOLMOD/SuperLU allocations are seen), measured in one
extra, untimed run per method: the sampling thread competes for the GIL and made albo's
timed runs ≈ 15 % slower (michael0, k = 100: 4.1 vs 3.5 s wall). The forked slice
processes are included: memory is the proportional set size (PSS) of this process and
its children, so pages shared between them after the fork are counted once in all.

Meshes are paths under ``--data``, or ``icosphere:S`` for a jittered icosphere (see
``benchmarks/meshes.py``).

BLAS threads are fixed (default 1, ``--threads``) before NumPy loads, for every method;
``--threads default`` leaves the environment alone (what a user gets: OpenBLAS uses every
core). CHOLMOD's simplicial solves and SuperLU are single-threaded either way.
"""

from __future__ import annotations

import argparse
import os
import sys


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", default=os.path.join(os.path.dirname(__file__), "../../shared/data")
    )
    parser.add_argument(
        "--meshes", default="tosca/michael0.off,kids/0001.null.0.off,classic/armadillo.obj"
    )
    parser.add_argument("-k", default="100,300", help="comma-separated eigenpair counts")
    parser.add_argument("--methods", default="albo,albo-1,eigsh-cholmod,albo-arpack,scipy,lapy")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument(
        "--threads", default="1", help="OPENBLAS/OMP/MKL threads, or 'default' to leave them"
    )
    return parser.parse_args()


ARGS = _parse()
if ARGS.threads != "default":
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[variable] = ARGS.threads

import statistics  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import psutil  # noqa: E402
import scipy.sparse as sp  # noqa: E402
import scipy.sparse.linalg as sla  # noqa: E402

import albo  # noqa: E402
import meshes  # noqa: E402


class PeakMemory:
    """Peak PSS (with forked children) above the starting PSS while ``with`` runs (bytes)."""

    def __enter__(self) -> PeakMemory:
        self._process = psutil.Process()
        self.baseline = self._resident()
        self.peak = self.baseline
        self._running = True
        self._thread = threading.Thread(target=self._sample, daemon=True)
        self._thread.start()
        return self

    def _sample(self) -> None:
        while self._running:
            self.peak = max(self.peak, self._resident())
            time.sleep(0.005)

    def _resident(self) -> int:
        total = self._process.memory_full_info().pss
        for child in self._process.children(recursive=True):
            try:
                total += child.memory_full_info().pss
            except psutil.Error:  # ended meanwhile
                pass
        return total

    def __exit__(self, *exc) -> None:
        self._running = False
        self._thread.join()
        self.peak = max(self.peak, self._resident())

    @property
    def extra(self) -> int:
        return self.peak - self.baseline


def _albo(op, k, solver="auto", slices="auto"):
    spectrum = albo.eigen(op, k=k, solver=solver, slices=slices)
    for level in spectrum.params.get("levels", []):
        print(f"    level {level}", file=sys.stderr, flush=True)
    return spectrum.values, spectrum.vectors


def _eigsh_cholmod(op, k):
    from sksparse.cholmod import cholesky

    n = op.stiffness.shape[0]
    solve = cholesky(sp.csc_matrix(op.stiffness + 0.01 * op.mass), mode="simplicial").solve_A
    inverse = sla.LinearOperator((n, n), matvec=solve, matmat=solve, dtype=np.float64)
    values, vectors = sla.eigsh(op.stiffness, k=k, M=op.mass, sigma=-0.01, OPinv=inverse)
    order = np.argsort(values)
    return values[order], vectors[:, order]


def _scipy(op, k):
    values, vectors = sla.eigsh(op.stiffness, k=k, M=op.mass, sigma=-0.01)
    order = np.argsort(values)
    return values[order], vectors[:, order]


def _lapy(op, k, mesh):
    from lapy import Solver, TriaMesh

    solver = Solver(TriaMesh(mesh.vertices, mesh.faces.astype(np.int64)), lump=True)
    solver.stiffness, solver.mass = op.stiffness.tocsc(), op.mass.tocsc()
    return solver.eigs(k=k)


def _residual(op, values, vectors) -> float:
    s_phi = op.stiffness @ vectors[:, 1:]
    m_phi = op.mass @ vectors[:, 1:]
    lam = values[1:]
    numerator = np.linalg.norm(s_phi - m_phi * lam, axis=0)
    scale = np.linalg.norm(s_phi, axis=0) + np.abs(lam) * np.linalg.norm(m_phi, axis=0)
    return float((numerator / scale).max())


LOAD_AT_START = os.getloadavg()[0]


def main() -> int:
    methods = ARGS.methods.split(",")
    sizes = [int(k) for k in ARGS.k.split(",")]
    rows = []
    for relative in ARGS.meshes.split(","):
        mesh = meshes.load(relative, ARGS.data)
        op = albo.laplacian(mesh)
        runners = {
            "albo": lambda k, op=op: _albo(op, k),
            "albo-arpack": lambda k, op=op: _albo(op, k, solver="arpack"),
            "albo-block": lambda k, op=op: _albo(op, k, solver="block"),
            "albo-hierarchical": lambda k, op=op: _albo(op, k, solver="hierarchical"),
            "eigsh-cholmod": lambda k, op=op: _eigsh_cholmod(op, k),
            "scipy": lambda k, op=op: _scipy(op, k),
            "lapy": lambda k, op=op, mesh=mesh: _lapy(op, k, mesh),
        }
        for method in methods:
            if method.startswith("albo-") and method[5:].isdigit():
                runners[method] = lambda k, op=op, s=int(method[5:]): _albo(op, k, slices=s)
        for k in sizes:
            runs = {method: [] for method in methods}  # (wall, cpu) per repeat
            results = {}  # method -> (values, vectors) of its last repeat
            for _ in range(ARGS.repeats):
                for method in methods:
                    results.pop(method, None)
                    wall, cpu = time.perf_counter(), time.process_time()
                    results[method] = runners[method](k)
                    runs[method].append((time.perf_counter() - wall, time.process_time() - cpu))
            peaks = {}
            for method in methods:
                with PeakMemory() as memory:
                    runners[method](k)
                peaks[method] = memory.extra
            reference_values = results[methods[0]][0]
            reference_wall = statistics.median(run[0] for run in runs[methods[0]])
            reference_cpu = statistics.median(run[1] for run in runs[methods[0]])
            for method in methods:
                walls = [run[0] for run in runs[method]]
                cpus = [run[1] for run in runs[method]]
                values, vectors = results[method]
                row = {
                    "mesh": f"{os.path.basename(relative)} ({mesh.n_vertices} v)",
                    "k": k,
                    "method": method,
                    "wall": statistics.median(walls),
                    "cpu": statistics.median(cpus),
                    "ratio": statistics.median(walls) / reference_wall,
                    "cpu_ratio": statistics.median(cpus) / reference_cpu,
                    "diff": float(
                        np.max(np.abs(values[1:] - reference_values[1:]) / reference_values[1:])
                    ),
                    "residual": _residual(op, values, vectors),
                    "memory": peaks[method] / 2**20,
                    "spread": f"{min(walls):.2f}–{max(walls):.2f}",
                }
                rows.append(row)
                print(
                    f"{row['mesh']} k={k} {method}: wall {row['wall']:.2f} s ({row['spread']}) "
                    f"cpu {row['cpu']:.2f} s x{row['ratio']:.2f} cpu x{row['cpu_ratio']:.2f} "
                    f"diff {row['diff']:.1e} res {row['residual']:.1e} mem {row['memory']:.0f} MiB",
                    file=sys.stderr,
                    flush=True,
                )
    print(
        f"\nload average at start {LOAD_AT_START:.1f}, at end {os.getloadavg()[0]:.1f}; "
        f"BLAS threads: {ARGS.threads}; repeats: {ARGS.repeats}\n"
    )
    print(
        f"| mesh | k | method | wall (median) | wall range | CPU (median) | wall / {methods[0]} "
        f"| CPU / {methods[0]} | max rel. Δλ vs {methods[0]} | max residual | peak extra RSS |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['mesh']} | {row['k']} | {row['method']} | {row['wall']:.2f} s | "
            f"{row['spread']} s | {row['cpu']:.2f} s | {row['ratio']:.2f} | "
            f"{row['cpu_ratio']:.2f} | {row['diff']:.1e} | {row['residual']:.1e} | "
            f"{row['memory']:.0f} MiB |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
