"""Spectrum slicing: CPU time of every slice, run in turn on one BLAS thread.

For each k and number of slices s, ``albo.eigen(op, k, slices=s)`` runs with
``OMP_NUM_THREADS=1`` (so the slices run one after the other in this process) and
prints the CPU time in all, that of every slice, and the critical path on two processes
(everything outside the slices, plus the longer of the two processes' shares when
process p takes slices p, p + 2, …): what the wall time would be on two idle cores.
The mesh is a path under ``--data``.
"""

from __future__ import annotations

import argparse
import os
import sys

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import time  # noqa: E402
import warnings  # noqa: E402

import albo  # noqa: E402
from albo import slicing  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", default=os.path.join(os.path.dirname(__file__), "../../shared/data")
    )
    parser.add_argument("--mesh", default="tosca/michael0.off")
    parser.add_argument("-k", default="100,300")
    parser.add_argument("--slices", default="1,2,3")
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        op = albo.laplacian(albo.load_mesh(os.path.join(args.data, args.mesh)))
    per_slice: list[float] = []
    run_in_turn = slicing.run_slices

    def timed(tasks, workers):
        results = []
        for task in tasks:
            start = time.process_time()
            results.append(task())
            per_slice.append(time.process_time() - start)
        return results

    slicing.run_slices = timed
    try:
        for k in (int(value) for value in args.k.split(",")):
            for _ in range(args.repeats):
                for slices in (int(value) for value in args.slices.split(",")):
                    per_slice.clear()
                    start = time.process_time()
                    spectrum = albo.eigen(op, k=k, slices=slices)
                    total = time.process_time() - start
                    parts = per_slice or [total]
                    shares = [sum(parts[p::2]) for p in range(min(2, len(parts)))]
                    print(
                        f"k={k} slices={spectrum.params['slices']} cpu {total:.2f} s, slices "
                        f"{', '.join(f'{part:.2f}' for part in parts)} s, critical path on 2 "
                        f"processes {total - sum(parts) + max(shares):.2f} s, max residual "
                        f"{spectrum.residuals.max():.1e}",
                        flush=True,
                    )
    finally:
        slicing.run_slices = run_in_turn
    print(f"load average at end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
