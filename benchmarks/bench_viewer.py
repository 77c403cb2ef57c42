"""Size and first frame of the viewer page for TOSCA michael0 (52565 vertices), issue 23.

Usage::

    .venv/bin/python benchmarks/bench_viewer.py [--mesh PATH] [-k 20] [--browsers 3]

Computes k eigenfunctions of the LB operator (not timed), builds the page with them and
writes it, then opens it in headless Chromium (software WebGL, SwiftShader) through
tests/browser.py: each of ``--browsers`` fresh browser processes loads the page twice,
a cold load (first page of the process) and a warm one. The first frame is the page's
own clock (``performance.now()`` from the start of navigation to the end of the first
draw, after ``gl.finish()``), and the Python side's wall time from ``Page.navigate`` to
``alboViewer.ready``, and the CPU seconds all of the browser's processes spent meanwhile
(psutil; on a shared machine the wall times grow with the load, the CPU time much less).
Medians and maxima are printed.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import psutil

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from albo import viz  # noqa: E402
from albo.io import load_mesh  # noqa: E402
from albo.operators import laplacian  # noqa: E402
from albo.spectrum import eigen  # noqa: E402
from albo.viz.fields import eigenfunction_field  # noqa: E402
from browser import Browser, find_chromium  # noqa: E402

DEFAULT_MESH = Path(__file__).resolve().parents[2] / "shared" / "data" / "tosca" / "michael0.off"


def browser_cpu_seconds(browser: Browser) -> float:
    """User + system CPU seconds of the browser process and all its children so far."""
    root = psutil.Process(browser.process.pid)
    total = 0.0
    for process in [root, *root.children(recursive=True)]:
        try:
            times = process.cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += times.user + times.system + times.children_user + times.children_system
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mesh", type=Path, default=DEFAULT_MESH)
    parser.add_argument("-k", type=int, default=20)
    parser.add_argument("--browsers", type=int, default=3)
    args = parser.parse_args()
    executable = find_chromium()
    if executable is None:
        sys.exit("no Chromium found (apt-get install chromium, or set ALBO_CHROMIUM)")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = load_mesh(args.mesh)
    spectrum = eigen(laplacian(mesh), args.k)
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "view.html"
        start = time.perf_counter()
        viz.view(mesh, [eigenfunction_field(spectrum, mesh)], path=path)
        build = time.perf_counter() - start
        size = path.stat().st_size
        print(f"{mesh.name}: {mesh.n_vertices} vertices, {mesh.n_faces} faces, k = {args.k}")
        print(f"page: {size / 1e6:.2f} MB (limit 15 MB), built and written in {build:.2f} s")
        print(f"load average at start: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")
        frames = {"cold": [], "warm": []}
        walls = {"cold": [], "warm": []}
        cpus = {"cold": [], "warm": []}
        for _ in range(args.browsers):
            with Browser(executable, timeout=120) as browser:
                for kind in ("cold", "warm"):
                    before = browser_cpu_seconds(browser)
                    walls[kind].append(browser.open(path))
                    cpus[kind].append(browser_cpu_seconds(browser) - before)
                    frames[kind].append(browser.evaluate("alboViewer.firstFrameMs") / 1000)
                    if browser.errors:
                        sys.exit(f"console errors: {browser.errors}")
        for kind in ("cold", "warm"):
            print(
                f"{kind} load: first frame median {statistics.median(frames[kind]):.2f} s, "
                f"max {max(frames[kind]):.2f} s (page clock); navigate→ready median "
                f"{statistics.median(walls[kind]):.2f} s, max {max(walls[kind]):.2f} s; "
                f"browser CPU median {statistics.median(cpus[kind]):.2f} s"
            )
        print(f"load average at end: {' '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
