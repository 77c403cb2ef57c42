"""Time both region detectors on TOSCA michael0 (52565 vertices).

Usage::

    .venv/bin/python benchmarks/bench_regions.py [--mesh PATH] [-k 100] [--repeat 3]

The operator (ALB, alpha = 10) and its eigen-decomposition are timed separately and are
not part of the detector times; the MSER component trees are also timed alone
(functions precomputed). Each detector runs once to warm up (cached mesh
connectivity, imports), then ``--repeat`` times; the median and minimum are reported,
with the region counts and the checks of issue 5, must-hold 3 (5-200 regions, none above
max_area = 0.75 of the area, every region connected).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import connected_components

from albo.descriptors import default_times, hks
from albo.io import load_mesh
from albo.operators import anisotropic_laplacian
from albo.regions import (
    component_tree,
    consensus_segmentation,
    diffusion_mser,
    edge_component_tree,
)
from albo.spectrum import eigen

DEFAULT_MESH = Path(__file__).resolve().parents[2] / "shared" / "data" / "tosca" / "michael0.off"


def timed(function, repeat: int):
    """Run once to warm up, then ``repeat`` times; return (result, wall seconds, CPU seconds).

    CPU time is the process's (all threads): on a shared machine it shows the work done
    when the wall time is inflated by other processes.
    """
    result = function()
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = function()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return result, wall, cpu


def check(mesh, regions: list[np.ndarray], areas: np.ndarray) -> str:
    """Must-hold 3: region count, largest area fraction, connectivity."""
    fractions = [areas[r].sum() / areas.sum() for r in regions]
    connected = all(
        connected_components(mesh.adjacency[r][:, r], directed=False)[0] == 1 for r in regions
    )
    ok = 5 <= len(regions) <= 200 and max(fractions) <= 0.75 and connected
    return (
        f"{len(regions)} regions, largest {max(fractions):.3f} of the area, "
        f"all connected: {connected} -> {'OK' if ok else 'FAIL'}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", type=Path, default=DEFAULT_MESH)
    parser.add_argument("-k", type=int, default=100, help="eigenpairs")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    mesh = load_mesh(args.mesh)
    print(f"{args.mesh.name}: {mesh.n_vertices} vertices, {mesh.n_faces} faces")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    start = time.perf_counter()
    op = anisotropic_laplacian(mesh, alpha=10.0)
    print(f"operator (ALB, alpha=10): {time.perf_counter() - start:.2f} s")
    start = time.perf_counter()
    spectrum = eigen(op, k=args.k)
    print(f"eigen k={args.k}: {time.perf_counter() - start:.2f} s (not part of the detectors)")
    areas = op.mass.diagonal()

    detectors = {
        "consensus (defaults)": lambda: (
            consensus_segmentation(spectrum, mesh, areas=op.mass).regions
        ),
        "MSER vertex/HKS (defaults)": lambda: diffusion_mser(spectrum, mesh, areas=op.mass).regions,
        "MSER edge/diffusion distance": lambda: (
            diffusion_mser(spectrum, mesh, weighting="edge", areas=op.mass).regions
        ),
    }
    status = 0
    for name, run in detectors.items():
        regions, wall, cpu = timed(run, args.repeat)
        verdict = check(mesh, regions, areas)
        status |= verdict.endswith("FAIL")
        print(
            f"{name}: wall median {statistics.median(wall):.2f} s (min {min(wall):.2f} s), "
            f"CPU median {statistics.median(cpu):.2f} s, over {args.repeat} runs; {verdict}"
        )
    # The MSER component trees alone (one polarity, functions precomputed): the part that
    # was a per-merge Python loop.
    f = hks(spectrum, times=[float(default_times(spectrum, 3)[1])])[:, 0]
    edge_values = np.abs(f[mesh.edges[:, 0]] - f[mesh.edges[:, 1]])
    trees = {
        "MSER component tree, vertex (HKS)": lambda: component_tree(mesh, f, areas=areas),
        "MSER component tree, edge (|HKS difference|)": lambda: edge_component_tree(
            mesh, edge_values, areas=areas
        ),
    }
    for name, run in trees.items():
        tree, wall, cpu = timed(run, args.repeat)
        print(
            f"{name}: wall median {statistics.median(wall):.3f} s (min {min(wall):.3f} s), "
            f"CPU median {statistics.median(cpu):.3f} s; {len(tree)} nodes"
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
