"""Point clouds (issue 20, must-hold 4): build time against robust-laplacian, FAUST_r matching.

Timing: a 10,000-point cloud (a Fibonacci spiral on the ellipsoid of the tests, and the
vertices of the FAUST_r shape tr_reg_080, 5,000 points, as a second case), median of
``--repeats`` fresh builds each (a new ``PointCloud`` every time, so the k-NN, normals, local
triangulation and jet curvature are paid for): ``robust_laplacian.point_cloud_laplacian``
(the isotropic build) and ``albo.anisotropic_laplacian(cloud, 10)``, both at albo's default
k = 30 and at the ``--neighbors`` k of the matching (16), then ``albo.laplacian(cloud)`` (the
same call as robust-laplacian's, through albo) and ``albo.laplacian(cloud, tufted=False)``.

Matching: FAUST_r pairs (``../shared/data/faust_r``, ground truth through the template
indices of the ``.vts`` files: A.vts[t] ↔ B.vts[t]) matched by ``albo.match_fmap`` (its
defaults: WKS, 35 eigenfunctions, ZoomOut 15 steps) on the ALB basis (α = 10, 60 eigenpairs)
of each shape given (1) as the mesh, (2) as its vertices without faces (a vertex repeating an
earlier one's position dropped: tr_reg_081 has one), (3) as its vertices jittered by 0.2 mean
edge lengths (each point moved that far in a random direction) and subsampled to 70 % (a
random subset of each shape); the clouds have ``--neighbors`` k (default 16;
benchmarks/README.md says why). Mean geodesic error over √area on 1000
farthest-point samples, always on the *source mesh* the truth refers to (for (3) the matched
points are mapped back to their mesh vertices); "up to symmetry" is the smaller of that and
the error against the left-right mirrored truth (``.sym.vts``), per variant. On the 70 %
subsample the truth rows of the removed target vertices are left out (the evaluated rows are
the kept target points whose true source vertex is a farthest-point sample), and a true
source vertex that was removed still counts: the error is its geodesic distance on the mesh
to the matched (kept) vertex.

``--diagnose`` adds what separates the causes of the jittered clouds' error (same jittered
points): the clouds with the *meshes'* normal-cycle curvature instead of their jet curvature
(``jittered, mesh curvature``), with their normals' signs taken from the meshes' normals
(``jittered, mesh normal signs``: the winding of the local triangles, which only the map's
orientation term reads), with both, and the LB (α = 0) of the jittered clouds and of the
meshes.

``--choose`` also matches every variant on the LB basis (α = 0) and reports the map
``albo match --method fmap`` keeps when no ``--operator`` is given: of the LB and the ALB
map, the one of lower stretch (``albo.matching.choose_map``, truth-free).

Levers on the clouds (all variants of a run): ``--smooth N`` passes of jet smoothing
(``albo.PointCloud(smooth=N)``: normals, orientation, curvature and fans on the smoothed
points, the operator on the given ones); ``--on-smoothed`` builds on the smoothed points
themselves; ``--sign-neighbors K`` gives the clouds the oriented normals of the same points
at k = K (so only their signs change); ``--seed`` seeds the jitter and the subsample;
``--skip-clean`` leaves out the clean-cloud column.

Results are appended to ``--output`` (JSON lines) as they come; ``--skip-done`` skips the
pairs and timing cases already there, so a stopped run resumes.

Run: ``flock /work/bench.lock python benchmarks/bench_points.py`` (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import albo
from albo.curvature import Curvature
from albo.evaluation.geodesic import geodesic_errors
from albo.matching import choose_map, match_fmap, spectral_shape
from albo.point_normals import oriented_normals
from albo.points import DEFAULT_NEIGHBORS

# within person 8 (poses of one body), then across people (pose 0 of person a, any pose of b)
PAIRS = (
    "080-081",
    "082-085",
    "083-088",
    "084-086",
    "087-089",
    "000-010",
    "020-050",
    "030-070",
    "040-082",
)
NEIGHBORS = 16  # k of the matched clouds (benchmarks/README.md: k = 30 against k = 16)
EIGENPAIRS = 60
JITTER = 0.2  # mean edge lengths
KEEP = 0.7


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data", default=os.path.join(os.path.dirname(__file__), "../../shared/data")
    )
    parser.add_argument("--pairs", default=",".join(PAIRS))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument(
        "--neighbors", type=int, default=NEIGHBORS, help="k of the matched point clouds"
    )
    parser.add_argument("--skip-timing", action="store_true")
    parser.add_argument("--skip-matching", action="store_true")
    parser.add_argument("--skip-mesh", action="store_true", help="point-cloud columns only")
    parser.add_argument("--skip-clean", action="store_true", help="no clean-cloud column")
    parser.add_argument(
        "--smooth", type=int, default=0, help="jet-smoothing passes of the clouds (PointCloud)"
    )
    parser.add_argument(
        "--on-smoothed",
        action="store_true",
        help="build on the smoothed positions (a cloud of them) instead of the given points",
    )
    parser.add_argument("--seed", type=int, default=0, help="of the jitter and the subsample")
    parser.add_argument(
        "--sign-neighbors",
        type=int,
        default=0,
        help="orient the clouds' normals by those of a cloud of this k (0: their own)",
    )
    parser.add_argument("--diagnose", action="store_true", help="the oracle columns (above)")
    parser.add_argument(
        "--choose", action="store_true", help="also the LB maps and albo match's pick (above)"
    )
    parser.add_argument("--output", default="bench_points.json", help="results (JSON lines)")
    parser.add_argument("--skip-done", action="store_true", help="skip what --output already holds")
    return parser.parse_args()


def _ellipsoid(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    polar = np.arccos(1 - 2 * i / n)
    azimuth = np.pi * (1 + 5**0.5) * i
    sphere = np.stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], 1
    )
    return sphere * [1.5, 1.0, 0.7]


def _median_time(build, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        build()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def timing(points: np.ndarray, label: str, repeats: int, neighbors: int) -> dict:
    import robust_laplacian

    columns = {}
    for k in sorted({DEFAULT_NEIGHBORS, neighbors}):
        columns[f"robust_laplacian.point_cloud_laplacian k={k}"] = lambda k=k: (
            robust_laplacian.point_cloud_laplacian(points, 1e-5, k)
        )
        columns[f"albo.anisotropic_laplacian α=10 k={k}"] = lambda k=k: albo.anisotropic_laplacian(
            albo.PointCloud(points, neighbors=k), 10.0
        )
    columns["albo.laplacian (tufted)"] = lambda: albo.laplacian(albo.PointCloud(points))
    columns["albo.laplacian tufted=False"] = lambda: albo.laplacian(
        albo.PointCloud(points), tufted=False
    )
    result: dict = {"case": label, "n": len(points)}
    for name, build in columns.items():
        result[name] = _median_time(build, repeats)
    for k in sorted({DEFAULT_NEIGHBORS, neighbors}):
        result[f"ratio alb / robust, k={k}"] = (
            result[f"albo.anisotropic_laplacian α=10 k={k}"]
            / result[f"robust_laplacian.point_cloud_laplacian k={k}"]
        )
    return result


def _read_vts(path: Path) -> np.ndarray:
    # one 1-based vertex index per line; albo.io.correspondence gets a .vts reader from
    # another branch (issue 19): the integrator may replace these lines by it
    return np.loadtxt(path, dtype=np.int64).ravel() - 1


def _dense_truth(vts_source: np.ndarray, vts_target: np.ndarray, n_target: int) -> np.ndarray:
    """Ground truth target → source vertex (−1 where the template has no point)."""
    truth = np.full(n_target, -1, dtype=np.int64)
    truth[vts_target] = vts_source
    return truth


def _correspondence(source, target, alpha: float = 10.0, curvatures=(None, None)):
    shapes = [
        spectral_shape(s, albo.anisotropic_laplacian(s, alpha, curvature=c), EIGENPAIRS)
        for s, c in zip((source, target), curvatures, strict=True)
    ]
    return match_fmap(*shapes)


def _match(source, target, alpha: float = 10.0, curvatures=(None, None)) -> np.ndarray:
    return _correspondence(source, target, alpha, curvatures).p2p


def _curvature_at(mesh: albo.Mesh, vertices: np.ndarray) -> Curvature:
    """The mesh's (normal-cycle) curvature at some of its vertices (a cloud's points)."""
    full = albo.principal_curvature(mesh)
    fields = (full.kmin, full.kmax, full.dmin, full.dmax, full.normals)
    return Curvature(*(field[vertices] for field in fields), full.method)


def _with_mesh_signs(cloud: albo.PointCloud, mesh: albo.Mesh, vertices: np.ndarray):
    """The same points, their normals' signs taken from the mesh's vertex normals."""
    normals = albo.principal_curvature(mesh).normals[vertices]
    return albo.PointCloud(cloud.points, normals, cloud.neighbors, cloud.name, cloud.smooth)


def _distinct(mesh: albo.Mesh) -> np.ndarray:
    """The vertices whose position no earlier vertex has (a cloud refuses repeated points)."""
    return np.sort(np.unique(mesh.vertices, axis=0, return_index=True)[1])


def _cloud(
    points: np.ndarray,
    neighbors: int,
    smooth: int,
    on_smoothed: bool,
    sign_neighbors: int,
    name: str,
):
    """A cloud of ``smooth`` jet-smoothing passes, or (``on_smoothed``) of the smoothed points;
    with ``sign_neighbors``, its normals' signs are those of the oriented normals at that k."""
    cloud = albo.PointCloud(points, neighbors=neighbors, name=name, smooth=smooth)
    if on_smoothed:
        cloud = albo.PointCloud(cloud.fitted_cloud.points, neighbors=neighbors, name=name)
    if sign_neighbors:
        signs = oriented_normals(albo.PointCloud(cloud.points, neighbors=sign_neighbors))
        cloud = albo.PointCloud(cloud.points, signs, neighbors, name, cloud.smooth)
    return cloud


def _as_points(mesh: albo.Mesh, neighbors: int, **smoothing) -> tuple[albo.PointCloud, np.ndarray]:
    """The mesh's distinct vertices as a cloud, and the vertex each point is."""
    kept = _distinct(mesh)
    return _cloud(mesh.vertices[kept], neighbors, name=mesh.name, **smoothing), kept


def _perturbed(
    mesh: albo.Mesh, rng: np.random.Generator, neighbors: int, **smoothing
) -> tuple[albo.PointCloud, np.ndarray]:
    """The mesh's vertices jittered and subsampled, and the vertex each point comes from."""
    distinct = _distinct(mesh)
    kept = np.sort(rng.choice(distinct, int(KEEP * mesh.n_vertices), replace=False))
    directions = rng.normal(size=(len(kept), 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = mesh.vertices[kept] + JITTER * mesh.edge_lengths.mean() * directions
    return _cloud(points, neighbors, name=mesh.name, **smoothing), kept


def matching(
    data: Path,
    pair: str,
    neighbors: int,
    *,
    with_mesh: bool = True,
    with_clean: bool = True,
    diagnose: bool = False,
    choose: bool = False,
    smooth: int = 0,
    on_smoothed: bool = False,
    seed: int = 0,
    sign_neighbors: int = 0,
) -> dict:
    names = [f"tr_reg_{number}" for number in pair.split("-")]
    source, target = (albo.load_mesh(data / "off" / f"{name}.off") for name in names)
    vts = [_read_vts(data / "corres" / f"{name}.vts") for name in names]
    truth = _dense_truth(vts[0], vts[1], target.n_vertices)
    # the left-right mirrored truth: how much of an error is a symmetric flip
    mirrored = _dense_truth(
        _read_vts(data / "corres" / f"{names[0]}.sym.vts"), vts[1], target.n_vertices
    )
    result = {
        "pair": pair,
        "neighbors": neighbors,
        "smooth": smooth,
        "on smoothed": on_smoothed,
        "seed": seed,
        "sign neighbors": sign_neighbors,
    }
    smoothing = {"smooth": smooth, "on_smoothed": on_smoothed, "sign_neighbors": sign_neighbors}

    def error(name: str, p2p: np.ndarray, target_vertices: np.ndarray) -> None:
        """Record the mean error of a map (target points → source mesh vertices) as ``name``."""
        errors, _ = geodesic_errors(source, truth[target_vertices], p2p, samples=1000)
        flipped, _ = geodesic_errors(source, mirrored[target_vertices], p2p, samples=1000)
        result[name] = float(errors.mean())
        result.setdefault("up to symmetry", {})[name] = float(min(errors.mean(), flipped.mean()))

    def variant(name: str, shapes, kept: tuple[np.ndarray, np.ndarray]) -> None:
        """The ALB map of one variant, and with ``choose`` the LB map and albo match's pick."""
        start = time.perf_counter()
        alb = _correspondence(*shapes)
        error(name, kept[0][alb.p2p], kept[1])
        result[f"{name} seconds"] = time.perf_counter() - start
        if choose:
            candidates = {"alb": alb, "lb": _correspondence(*shapes, 0.0)}
            error(f"{name}, α = 0", kept[0][candidates["lb"].p2p], kept[1])
            picked = choose_map(candidates)
            result[f"{name}, by stretch"] = result[name if picked == "alb" else f"{name}, α = 0"]
            result[f"{name}, stretch"] = {
                kind: float(c.params["quality"]["stretch"]) for kind, c in candidates.items()
            }
            result[f"{name}, picked"] = picked

    if with_mesh:
        variant(
            "mesh", (source, target), (np.arange(source.n_vertices), np.arange(target.n_vertices))
        )
    if with_clean:
        (source_cloud, source_kept), (target_cloud, target_kept) = (
            _as_points(m, neighbors, **smoothing) for m in (source, target)
        )
        variant("points", (source_cloud, target_cloud), (source_kept, target_kept))
    rng = np.random.default_rng(seed)
    (source_cloud, source_kept), (target_cloud, target_kept) = (
        _perturbed(m, rng, neighbors, **smoothing) for m in (source, target)
    )
    variant("jittered 70 %", (source_cloud, target_cloud), (source_kept, target_kept))
    if diagnose:
        meshes, kept = (source, target), (source_kept, target_kept)
        clouds = (source_cloud, target_cloud)
        curvatures = tuple(_curvature_at(m, k) for m, k in zip(meshes, kept, strict=True))
        p2p = source_kept[_match(*clouds, curvatures=curvatures)]
        error("jittered, mesh curvature", p2p, target_kept)
        signed = [_with_mesh_signs(c, m, k) for c, m, k in zip(clouds, meshes, kept, strict=True)]
        error("jittered, mesh normal signs", source_kept[_match(*signed)], target_kept)
        p2p = source_kept[_match(*signed, curvatures=curvatures)]
        error("jittered, mesh curvature and signs", p2p, target_kept)
        if not choose:  # the LB maps (with choose, computed above)
            p2p = source_kept[_match(*clouds, 0.0)]
            error("jittered 70 %, α = 0", p2p, target_kept)
            error("mesh, α = 0", _match(source, target, 0.0), np.arange(target.n_vertices))
    return result


def _done(path: str) -> set[str]:
    """The pairs and timing cases already in a results file."""
    if not os.path.exists(path):
        return set()
    with open(path) as handle:
        rows = [json.loads(line) for line in handle if line.strip()]
    return {row.get("pair", row.get("case")) for row in rows}


def main() -> int:
    args = _parse()
    data = Path(args.data)
    done = _done(args.output) if args.skip_done else set()
    if not args.skip_done:
        open(args.output, "w").close()

    def record(row: dict) -> None:
        with open(args.output, "a") as handle:
            handle.write(json.dumps(row) + "\n")
        print(json.dumps(row), flush=True)

    if not args.skip_timing:
        cases = {"ellipsoid 10,000": lambda: _ellipsoid(10_000)}
        faust = data / "faust_r" / "off" / "tr_reg_080.off"
        if faust.exists():
            cases["FAUST_r tr_reg_080"] = lambda: albo.load_mesh(faust).vertices
        for label, points in cases.items():
            if label not in done:
                record(timing(points(), label, args.repeats, args.neighbors))
    if not args.skip_matching and (data / "faust_r").exists():
        for pair in args.pairs.split(","):
            if pair not in done:
                record(
                    matching(
                        data / "faust_r",
                        pair,
                        args.neighbors,
                        with_mesh=not args.skip_mesh,
                        with_clean=not args.skip_clean,
                        diagnose=args.diagnose,
                        choose=args.choose,
                        smooth=args.smooth,
                        on_smoothed=args.on_smoothed,
                        seed=args.seed,
                        sign_neighbors=args.sign_neighbors,
                    )
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
