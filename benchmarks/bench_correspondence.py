"""Correspondence benchmark on every shared collection with ground truth (issue 19).

For each pair (source X = the collection's null / full shape, target Y) found by
``albo.datasets.discover`` in ``../shared/data``, one process, one pair after the other:

- ``pyFM``: pyFM 1.3's pipeline as bench_matching.py runs it (``TriMesh`` →
  ``preprocess(n_descr=100, descr_type="WKS", subsample_step=5)`` → ``fit(K=35, w_descr=1,
  w_lap=1e-2, w_dcomm=1e-1, w_orient=1)`` → ``zoomout_refine(nit=15)`` → ``get_p2p``) on the
  shapes scaled to unit area;
- ``LB``, ``ALB``: ``albo.match_fmap`` with its defaults (unit-area normalization, WKS,
  k = 35, 15 ZoomOut steps) on 100 eigenpairs of ``albo.laplacian`` /
  ``albo.anisotropic_laplacian``;
- ``choice``: the one of LB / ALB with the lower truth-free stretch
  (``albo.matching.choose_map``); this is what ``albo match --method fmap`` runs when
  ``--operator`` is not given;
- ``multi-angle``: LB basis with ``albo.descriptors.multi_angle`` (4 angles, 64 eigenpairs,
  25 WKS energies, every 5th kept);
- ``LB + 5 lm``, ``ALB + 5 lm`` (and 10): landmarks taken from the ground truth (5 / 10 of its
  rows, farthest-point samples of their true points on X), as descriptors and fixed rows in
  ZoomOut, with ``match_fmap``'s landmark defaults (k = 20, 60 ZoomOut steps to k = 80, since
  branch h19m; the rows of the runs of 2026-12-21/22 in ``benchmarks/README.md`` ran k = 35,
  15 steps, and their ``ALB + 5 lm, k 20-80`` is today's ``ALB + 5 lm``);
  ``choice + 5 lm`` picks between the two by stretch; ``ALB + 5 lm, k 35-50`` (method
  ``lm5-k35``) is ``ALB + 5 lm`` with the landmark-free sizes (k = 35, 15 steps to 50);
- ``old LB``, ``old ALB`` (method ``old``, with ``--reference-src DIR``): the maps of the
  albo whose sources are in DIR (e.g. a worktree of an earlier commit), by
  ``reference_fmap.py`` in a subprocess, on the same meshes;
- ``partial LB``, ``partial ALB``: ``albo.matching.partial.match_partial`` when the module
  exists, on the part and its whole scaled together by the whole's area (SHREC'16 partial).

Errors: geodesic distance on X between the matched and the true point over √area(X)
(``albo.evaluation.geodesic``), on the truth rows at 1,000 farthest-point samples of X, the
same rows for every method of a pair; with ``.sym.vts`` also the symmetric-aware error
(the smaller of the distances to the true and to the symmetric point). Curves: share of
those rows within r √area(X), r ∈ [0, 0.25].

``--collections`` chooses collections (names below), ``--skip`` and ``--limit`` which pairs
of each collection (LIMIT of them after the first SKIP), ``--classes`` shape classes (in
that order), ``--shard I/N`` every N-th pair, ``--methods`` the columns, ``--basis-cache``
keeps the eigenpairs of each shape for the later pairs it is in; results append to
``--output`` (JSON lines, one per pair, so that a partial run still yields numbers;
``--skip-done`` resumes), ``--maps-dir`` keeps the point maps, and ``--summarize
A.jsonl,B.jsonl`` merges runs, prints the tables and writes one PNG of mean curves per
collection.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

import numpy as np

COLLECTIONS = {
    "faust_r_pose": ("faust_r", ("pose",)),
    "faust_r_people": ("faust_r", ("nonisometric",)),
    "tosca_noniso": ("tosca_noniso", ("nonisometric",)),
    "tosca_pose": ("tosca", ("pose",)),
    "kids": ("kids", ("isometry", "nonisometric")),
    "shrec16_topology": ("shrec16", ("topology",)),
    "shrec16_cuts": ("shrec16", ("cuts",)),
    "shrec16_holes": ("shrec16", ("holes",)),
}
METHODS = (
    "pyFM", "LB", "ALB", "choice", "multi-angle", "lm5", "lm10", "lm5-k35", "old", "partial"
)  # fmt: skip
SHORT_ZOOMOUT = (35, 15)
"""Method ``lm5-k35``: the landmark-free sizes, the map at k = 35 and 15 ZoomOut steps to 50."""
EIGENPAIRS = 100
SAMPLES = 1000


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = os.path.dirname(os.path.abspath(__file__))
    parser.add_argument("--data", default=os.path.join(here, "../../shared/data"))
    parser.add_argument("--collections", default=",".join(COLLECTIONS))
    parser.add_argument("--limit", type=int, default=None, help="pairs per collection")
    parser.add_argument(
        "--skip", type=int, default=0, help="leave out the first SKIP pairs of each collection"
    )
    parser.add_argument(
        "--classes", default=None, help="only these shape classes (comma list), in this order"
    )
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--output", default="bench_correspondence.jsonl")
    parser.add_argument(
        "--shard", default="1/1", metavar="I/N", help="run every N-th pair from the I-th"
    )
    parser.add_argument("--maps-dir", help="also save every point map (one .npz per pair)")
    parser.add_argument(
        "--basis-cache",
        metavar="DIR",
        help="keep each shape's LB and ALB eigenpairs here and reuse them in later pairs",
    )
    parser.add_argument(
        "--skip-done", action="store_true", help="skip the pairs already in --output"
    )
    parser.add_argument(
        "--reference-src", metavar="DIR", help="albo sources of the 'old' columns (method old)"
    )
    parser.add_argument(
        "--summarize", metavar="JSONL[,JSONL...]", help="print tables, write PNGs; no run"
    )
    parser.add_argument("--png-dir", default=".", help="where --summarize writes the PNGs")
    return parser.parse_args()


def pairs_of(args: argparse.Namespace) -> list:
    from albo.datasets import discover

    found = discover(args.data)
    chosen = []
    classes = None if args.classes is None else args.classes.split(",")
    for name in args.collections.split(","):
        dataset, kinds = COLLECTIONS[name]
        members = [
            p
            for p in found
            if p.dataset == dataset
            and p.kind in kinds
            and (classes is None or p.shape_class in classes)
        ]
        if classes is not None:  # in the order of --classes (e.g. small shapes first)
            members.sort(key=lambda p: classes.index(p.shape_class))
        end = None if args.limit is None else args.skip + args.limit
        chosen += [(name, p) for p in members[args.skip : end]]
    index, count = (int(part) for part in args.shard.split("/"))
    return chosen[index - 1 :: count]


def run_pyfm(source, target):
    from pyFM.functional import FunctionalMapping
    from pyFM.mesh import TriMesh

    meshes = [
        TriMesh(np.array(m.vertices) / np.sqrt(m.area), np.array(m.faces)) for m in (source, target)
    ]
    model = FunctionalMapping(*meshes)
    model.preprocess(n_descr=100, descr_type="WKS", subsample_step=5)
    model.fit(K=35, w_descr=1.0, w_lap=1e-2, w_dcomm=1e-1, w_orient=1.0)
    return model.get_p2p(model.zoomout_refine(nit=15))


def pair_name(pair) -> str:
    """``SOURCE → TARGET``, the file stems: a pair's key in the output and the tables."""
    return f"{pair.null_path.stem} → {pair.deformed_path.stem}"


def landmark_rows(source, truth, count: int) -> np.ndarray:
    """(i_x, i_y) of ``count`` truth rows spread over X: farthest-point sampling (Euclidean)
    of the rows' true points, from the row whose point is farthest from their centroid."""
    points = source.vertices[truth.source]
    chosen = [int(np.argmax(np.sum((points - points.mean(axis=0)) ** 2, axis=1)))]
    distance = np.sum((points - points[chosen[0]]) ** 2, axis=1)
    while len(chosen) < count:
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.sum((points - points[chosen[-1]]) ** 2, axis=1))
    pairs = np.column_stack([truth.source[chosen], truth.target[chosen]])
    _, first = np.unique(pairs[:, 1], return_index=True)  # one landmark per target vertex
    return pairs[np.sort(first)]


def cached_shape(mesh, path, basis: str, cache: str | None):
    """``spectral_shape`` of ``mesh`` on the LB or the ALB, from ``cache`` when it was computed
    before for the same file and vertices (a shape is in several pairs of a collection)."""
    import hashlib
    import pickle

    import albo
    from albo.matching import spectral_shape

    def compute():
        operator = albo.laplacian(mesh) if basis == "LB" else albo.anisotropic_laplacian(mesh)
        return spectral_shape(mesh, operator, EIGENPAIRS)

    if cache is None:
        return compute()
    digest = hashlib.sha1(np.ascontiguousarray(mesh.vertices).tobytes()).hexdigest()[:12]
    stored = os.path.join(cache, f"{path.stem}_{digest}_{basis}_{EIGENPAIRS}.pkl")
    if os.path.exists(stored):
        with open(stored, "rb") as handle:
            return pickle.load(handle)
    shape = compute()
    os.makedirs(cache, exist_ok=True)
    with open(stored + ".part", "wb") as handle:
        pickle.dump(shape, handle)
    os.replace(stored + ".part", stored)
    return shape


def run_reference(source, target, src: str) -> dict:
    """Point maps (and seconds) of ``reference_fmap.py`` run with ``PYTHONPATH=src``."""
    import subprocess
    import tempfile

    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "reference_fmap.py")
    with tempfile.TemporaryDirectory() as scratch:
        given, answer = os.path.join(scratch, "in.npz"), os.path.join(scratch, "out.npz")
        np.savez(
            given,
            vertices_x=source.vertices,
            faces_x=source.faces,
            vertices_y=target.vertices,
            faces_y=target.faces,
        )
        environment = {**os.environ, "PYTHONPATH": os.path.abspath(src)}
        subprocess.run([sys.executable, script, given, answer], env=environment, check=True)
        with np.load(answer) as found:
            return {name: found[name] for name in found.files}


def run_pair(
    collection: str,
    pair,
    methods: set[str],
    reference_src: str | None = None,
    maps_dir: str | None = None,
    basis_cache: str | None = None,
) -> dict:
    from albo.descriptors import multi_angle
    from albo.evaluation.geodesic import (
        ERROR_THRESHOLDS,
        error_curve,
        evaluated_rows,
        geodesic_errors,
    )
    from albo.matching import choose_map, match_fmap, normalize_pair

    source, target, truth = pair.load_truth()
    maps, seconds, stretch = {}, {}, {}

    def timed(name, function):
        start = time.perf_counter()
        result = function()
        seconds[name] = time.perf_counter() - start
        if hasattr(result, "p2p"):
            maps[name] = result.p2p
            stretch[name] = result.params.get("quality", {}).get("stretch")
            return result
        maps[name] = np.asarray(result, dtype=np.int64)
        return result

    if "pyFM" in methods:
        timed("pyFM", lambda: run_pyfm(source, target))
    start = time.perf_counter()
    shapes = {}
    if methods - {"pyFM", "old"}:  # every other method runs on albo's two bases
        files = ((source, pair.null_path), (target, pair.deformed_path))
        shapes = {
            basis: [cached_shape(m, path, basis, basis_cache) for m, path in files]
            for basis in ("LB", "ALB")
        }
    basis_seconds = time.perf_counter() - start
    partial = collection.startswith("shrec16_cuts") or collection.startswith("shrec16_holes")
    results = {}
    for basis in ("LB", "ALB"):
        if methods & {"LB", "ALB", "choice"}:
            results[basis] = timed(basis, lambda b=basis: match_fmap(*shapes[b]))
    if "choice" in methods and results:
        chosen = choose_map(results)
        maps["choice"], stretch["choice"] = maps[chosen], stretch[chosen]
        seconds["choice"] = seconds["LB"] + seconds["ALB"]
    if "old" in methods:
        if reference_src is None:
            raise SystemExit("method 'old' needs --reference-src DIR")
        old = run_reference(source, target, reference_src)
        for basis in ("LB", "ALB"):
            maps[f"old {basis}"] = old[basis]
            seconds[f"old {basis}"] = float(old[f"seconds_{basis}"])
    if "multi-angle" in methods:
        start = time.perf_counter()
        angles = [multi_angle(m, k=64, n_scales=25)[:, ::5] for m in (source, target)]
        extra = time.perf_counter() - start
        timed("multi-angle", lambda: match_fmap(*shapes["LB"], desc_x=angles[0], desc_y=angles[1]))
        seconds["multi-angle"] += extra
    for count in (5, 10):
        if f"lm{count}" not in methods:
            continue
        landmarks = landmark_rows(source, truth, count)
        candidates = {}
        for basis in ("LB", "ALB"):
            name = f"{basis} + {count} lm"
            candidates[name] = timed(
                name, lambda b=basis, lm=landmarks: match_fmap(*shapes[b], landmarks=lm)
            )
        best = choose_map(candidates)
        maps[f"choice + {count} lm"], stretch[f"choice + {count} lm"] = maps[best], stretch[best]
    if "lm5-k35" in methods:
        landmarks = landmark_rows(source, truth, 5)
        timed(
            "ALB + 5 lm, k 35-50",
            lambda: match_fmap(
                *shapes["ALB"], landmarks=landmarks, k_x=SHORT_ZOOMOUT[0], steps=SHORT_ZOOMOUT[1]
            ),
        )
    if "partial" in methods and partial:
        try:
            from albo.matching.partial import match_partial
        except ImportError:
            match_partial = None
        if match_partial is not None:
            for basis in ("LB", "ALB"):
                full, part = normalize_pair(*shapes[basis], "source")
                timed(f"partial {basis}", lambda f=full, p=part: match_partial(f, p))
    if maps_dir is not None:  # every point map, to study truth-free criteria afterwards
        os.makedirs(maps_dir, exist_ok=True)
        stem = f"{collection}__{pair_name(pair)}".replace(" → ", "__")
        np.savez_compressed(os.path.join(maps_dir, stem + ".npz"), **maps)
    rows = evaluated_rows(source, truth, SAMPLES)
    names = list(maps)
    stacked = np.stack([maps[n] for n in names])
    errors, _ = geodesic_errors(source, truth, stacked, samples=rows)
    row = {
        "collection": collection,
        "pair": pair_name(pair),
        "n_x": source.n_vertices,
        "n_y": target.n_vertices,
        "evaluated": len(rows),
        "truth_rows": truth.n_rows,
        "basis_seconds": basis_seconds,
        "landmarks": {c: landmark_rows(source, truth, c).tolist() for c in (5, 10)},
        "load": os.getloadavg()[0],
        "methods": {
            n: {
                "error": float(errors[j].mean()),
                "curve": error_curve(errors[j], ERROR_THRESHOLDS).round(4).tolist(),
                "seconds": seconds.get(n),
                "stretch": stretch.get(n),
            }
            for j, n in enumerate(names)
        },
    }
    if truth.symmetric is not None:
        mirrored, _ = geodesic_errors(source, truth, stacked, samples=rows, symmetric=True)
        for j, n in enumerate(names):
            row["methods"][n]["error_symmetric"] = float(mirrored[j].mean())
    if results:
        row["chosen"] = choose_map(results)
    return row


def error(row: dict, name: str) -> float:
    """Mean geodesic error of method ``name`` in a result row."""
    return row["methods"][name]["error"]


def report_against_best(members: list) -> None:
    """Print the choice against the per-pair best basis, pyFM and (``old`` columns) the old
    best basis, each over the pairs where all the columns it compares were run."""

    def having(*names: str) -> list:
        return [r for r in members if all(n in r["methods"] for n in names)]

    rows = having("LB", "ALB", "choice")
    if not rows:
        return
    best = [min(error(r, "LB"), error(r, "ALB")) for r in rows]
    choice = [error(r, "choice") for r in rows]
    print(
        f"\n{len(rows)} pairs with LB, ALB and choice: per-pair best of LB/ALB "
        f"{np.mean(best):.4f}, choice {np.mean(choice):.4f}, "
        f"ratio {np.mean(choice) / np.mean(best):.3f}"
    )
    worse = [(r["pair"], round(c / b, 2)) for r, c, b in zip(rows, choice, best, strict=True)]
    worse = [w for w in worse if w[1] > 1.5]
    print(f"pairs where the choice is > 1.5x the better of LB/ALB: {worse or 'none'}")
    with_pyfm = having("LB", "ALB", "choice", "pyFM")
    if with_pyfm:
        choice_mean = np.mean([error(r, "choice") for r in with_pyfm])
        pyfm_mean = np.mean([error(r, "pyFM") for r in with_pyfm])
        print(f"{len(with_pyfm)} pairs with pyFM: choice {choice_mean:.4f}, pyFM {pyfm_mean:.4f}")
    with_old = having("choice", "old LB", "old ALB")
    if with_old:
        ratios = [
            (
                r["pair"],
                error(r, "choice") / min(error(r, "old LB"), error(r, "old ALB")),
                error(r, "choice") / error(r, "old ALB"),
            )
            for r in with_old
        ]
        old_best = np.mean([min(error(r, "old LB"), error(r, "old ALB")) for r in with_old])
        print(
            f"{len(with_old)} pairs with the old code: old per-pair best {old_best:.4f}, "
            f"old ALB (old default) {np.mean([error(r, 'old ALB') for r in with_old]):.4f}, "
            f"new choice {np.mean([error(r, 'choice') for r in with_old]):.4f}"
        )
        moved = [(p, round(a, 3)) for p, a, _ in ratios if a > 1.02]
        print(f"pairs where the choice is > 1.02x the old best basis: {moved or 'none'}")
        print(
            "choice / old best, choice / old ALB: "
            + ", ".join(f"{p} {a:.3f} {d:.3f}" for p, a, d in ratios)
        )


def merged_rows(paths: str) -> dict[str, list]:
    """Rows of several runs (comma-separated JSONL files), merged per pair, by collection."""
    merged: dict[tuple[str, str], dict] = {}
    for name in paths.split(","):
        for line in open(name):
            if line.strip():
                row = json.loads(line)
                known = merged.setdefault((row["collection"], row["pair"]), row)
                known["methods"] = {**known["methods"], **row["methods"]}
                if row.get("chosen"):
                    known["chosen"] = row["chosen"]
    by_collection: dict[str, list] = {}
    for row in merged.values():
        by_collection.setdefault(row["collection"], []).append(row)
    return by_collection


def summarize(path: str, png_dir: str) -> None:
    from albo import viz
    from albo.evaluation.geodesic import ERROR_THRESHOLDS

    for collection, members in merged_rows(path).items():
        names = list(dict.fromkeys(n for r in members for n in r["methods"]))
        complete = [r for r in members if all(n in r["methods"] for n in names)]
        print(f"\n### {collection} ({len(members)} pairs, {len(complete)} with every column)\n")
        print("| pair | " + " | ".join(names) + " | chosen |")
        print("|---" * (len(names) + 2) + "|")
        for r in members:
            cells = [f"{error(r, n):.4f}" if n in r["methods"] else "—" for n in names]
            print(f"| {r['pair']} | " + " | ".join(cells) + f" | {r.get('chosen') or ''} |")
        if complete:
            means = [np.mean([error(r, n) for r in complete]) for n in names]
            print(
                f"| **mean of the {len(complete)} complete pairs** | "
                + " | ".join(f"**{m:.4f}**" for m in means)
                + " | |"
            )
        report_against_best(members)
        symmetric = [n for n in names if "error_symmetric" in members[0]["methods"].get(n, {})]
        if symmetric and complete:
            cells = [
                f"{n} {np.mean([r['methods'][n]['error_symmetric'] for r in complete]):.4f}"
                for n in symmetric
            ]
            print("symmetric-aware means (complete pairs): " + ", ".join(cells))
        curves = {
            f"{n} ({len(run)})": np.mean([r["methods"][n]["curve"] for r in run], axis=0)
            for n in names
            if (run := [r for r in members if n in r["methods"]])
        }
        png = os.path.join(png_dir, f"correspondence_{collection}.png")
        viz.plot_curves(
            ERROR_THRESHOLDS, curves, png, "geodesic error / √area(source)",
            "share of evaluated truth points",
            title=f"{collection}: mean curves (pairs per method in brackets)",
        )  # fmt: skip
        print(f"\n(curves: {png})")


def main() -> int:
    args = _parse()
    if args.summarize:
        summarize(args.summarize, args.png_dir)
        return 0
    warnings.simplefilter("ignore")
    methods = set(args.methods.split(","))
    done = set()
    if args.skip_done and os.path.exists(args.output):
        done = {(r["collection"], r["pair"]) for r in map(json.loads, open(args.output)) if r}
    for collection, pair in pairs_of(args):
        if (collection, pair_name(pair)) in done:
            continue
        start = time.perf_counter()
        row = run_pair(
            collection, pair, methods, args.reference_src, args.maps_dir, args.basis_cache
        )
        row["seconds"] = time.perf_counter() - start
        with open(args.output, "a") as handle:
            handle.write(json.dumps(row) + "\n")
        brief = {n: round(m["error"], 4) for n, m in row["methods"].items()}
        print(collection, row["pair"], f"{row['seconds']:.0f}s", brief, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
