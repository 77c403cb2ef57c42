"""Before/after: ``albo.eigen`` from two source trees, interleaved in fresh processes.

Make the "before" tree with ``git worktree add /tmp/albo-before <commit>`` and pass its
``src`` folder; "after" defaults to this checkout's. Every round runs one fresh process
per tree, in turn (before, after, before, after, …), so a burst of load from elsewhere hits
both alike; each process loads the mesh, builds the operator, solves once untimed, then
``--repeats`` timed solves, and reports the median wall and CPU time. The table gives the
median over the rounds, the before/after ratio, and the largest relative difference of the
non-zero eigenvalues between the trees.

    python benchmarks/bench_versions.py --before /tmp/albo-before/src \\
        --meshes tosca/michael0.off,icosphere:7 -k 100,300 --rounds 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))


def _worker(argv: list[str]) -> None:
    """Run in a fresh process: time albo.eigen and print one JSON line."""
    import time

    import numpy as np

    import albo
    import meshes

    relative, data, k, slices, repeats, values_path = argv
    op = albo.laplacian(meshes.load(relative, data))
    options = {"k": int(k), "slices": slices if slices == "auto" else int(slices)}
    albo.eigen(op, **options)
    walls, cpus = [], []
    for _ in range(int(repeats)):
        wall, cpu = time.perf_counter(), time.process_time()
        spectrum = albo.eigen(op, **options)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    np.save(values_path, spectrum.values)
    print(
        json.dumps(
            {
                "wall": statistics.median(walls),
                "cpu": statistics.median(cpus),
                "residual": float(spectrum.residuals.max()),
                "file": albo.__file__,
            }
        )
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="src folder of the 'before' tree")
    parser.add_argument("--after", default=os.path.join(HERE, "..", "src"))
    parser.add_argument("--data", default=os.path.join(HERE, "../../shared/data"))
    parser.add_argument("--meshes", default="tosca/michael0.off")
    parser.add_argument("-k", default="100", help="comma-separated eigenpair counts")
    parser.add_argument("--slices", default="auto", help="passed to eigen: 'auto' or a number")
    parser.add_argument("--repeats", type=int, default=3, help="timed solves per process")
    parser.add_argument("--rounds", type=int, default=3, help="processes per tree")
    args = parser.parse_args()
    import numpy as np

    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for relative in args.meshes.split(","):
            for k in args.k.split(","):
                runs: dict[str, list[dict]] = {"before": [], "after": []}
                for _ in range(args.rounds):
                    for name, source in (("before", args.before), ("after", args.after)):
                        values = os.path.join(scratch, f"{name}.npy")
                        environment = dict(os.environ, PYTHONPATH=f"{source}{os.pathsep}{HERE}")
                        command = [sys.executable, "-W", "ignore", __file__, "--worker"]
                        command += [relative, args.data, k, args.slices, str(args.repeats), values]
                        done = subprocess.run(
                            command, env=environment, capture_output=True, text=True, check=True
                        )
                        runs[name].append(json.loads(done.stdout.splitlines()[-1]))
                        print(name, relative, k, runs[name][-1], file=sys.stderr, flush=True)
                before = np.load(os.path.join(scratch, "before.npy"))
                after = np.load(os.path.join(scratch, "after.npy"))
                nonzero = np.abs(before) > 1e-8 * np.abs(before).max()
                difference = float(
                    np.max(np.abs(after - before)[nonzero] / np.abs(before[nonzero]))
                )
                wall = {name: statistics.median(r["wall"] for r in runs[name]) for name in runs}
                cpu = {name: statistics.median(r["cpu"] for r in runs[name]) for name in runs}
                rows.append(
                    f"| {relative} | {k} | {wall['before']:.2f} s | {wall['after']:.2f} s "
                    f"| {wall['before'] / wall['after']:.2f} | {cpu['before']:.2f} s "
                    f"| {cpu['after']:.2f} s | {difference:.1e} "
                    f"| {max(r['residual'] for r in runs['after']):.1e} |"
                )
    load = os.getloadavg()[0]
    print(f"slices={args.slices}, {args.rounds} rounds × {args.repeats} solves, load {load:.1f}")
    print(
        "| mesh | k | before (wall) | after (wall) | before / after | before (CPU) "
        "| after (CPU) | max rel. Δλ | max residual after |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker"]:
        _worker(sys.argv[2:])
    else:
        sys.exit(main())
