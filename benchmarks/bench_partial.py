"""Partial matching benchmark: SHREC'16 partial shapes matched to their null shapes.

For every class (cat, centaur, david, horse, wolf) and kind (cuts, holes) of
``../shared/data/shrec16_partial`` (see its SOURCE.md), each partial shape Y is matched to
its class's null shape X with :func:`albo.matching.match_partial` (default settings), on the
LB basis (``albo.laplacian``) and on the ALB basis (``albo.anisotropic_laplacian``, α = 10).
Both meshes go through ``albo.io.load_repaired`` (consistent orientation; the cat null's 12
non-manifold edges are split there) and are scaled together by 1/√area(X), as
``albo match --partial`` does. The null spectrum (FULL_PAIRS eigenpairs) is computed once
per class and basis; each part gets PART_PAIRS.

Ground truth: ``albo.io.read_barycentric`` against the null file's faces, the corner of
largest weight (``Barycentric.dense``), carried through both repairs. The error of a part
vertex is the heat-method geodesic distance on X between the matched and the true vertex,
over √area(X), on 1000 farthest-point samples (``albo.evaluation.geodesic``). The indicator
is scored by its intersection over union with the true part (the null vertices that are a
true correspondent, dilated by one ring).

``--classes``, ``--kinds``, ``--bases`` and ``--numbers`` (shape numbers, in the order they
run) select what runs. The shapes run round-robin: every class and kind of shape number n
before number n + 1, so that a run stopped early is a sample spread over all classes.
Both bases of a shape are evaluated together (they share the geodesic solves). Each result
is appended to ``--output`` (JSON lines, one per shape and basis) as it finishes;
``--skip-done`` leaves out what that file already holds, so a stopped run resumes.
``--table`` only prints the summary of the file (the markdown block of
``benchmarks/README.md``) and ``--csv`` writes its compact per-shape table.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import time
from typing import Any

import numpy as np

import albo
from albo.evaluation.geodesic import geodesic_errors
from albo.io import load_repaired, parse_mesh, read_barycentric
from albo.matching import match_partial, spectral_shape

CLASSES = ("cat", "centaur", "david", "horse", "wolf")
KINDS = ("cuts", "holes")
BASES = {"lb": albo.laplacian, "alb": albo.anisotropic_laplacian}
FULL_PAIRS, PART_PAIRS = 160, 85


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--data",
        default=os.path.join(os.path.dirname(__file__), "../../shared/data/shrec16_partial"),
    )
    parser.add_argument("--classes", default=",".join(CLASSES))
    parser.add_argument("--kinds", default=",".join(KINDS))
    parser.add_argument("--bases", default="lb,alb")
    parser.add_argument(
        "--numbers", default=None, help="shape numbers in run order, e.g. 4-15,1-3 (default: all)"
    )
    parser.add_argument("--output", default="bench_partial.json", help="results (JSON lines)")
    parser.add_argument(
        "--skip-done", action="store_true", help="skip the shapes and bases --output holds"
    )
    parser.add_argument(
        "--zoom-orientation", type=float, default=None,
        help="match_partial's zoom_orientation (default: the library's)",
    )  # fmt: skip
    parser.add_argument("--run", default="", help="label stored with every row (the run column)")
    parser.add_argument("--table", action="store_true", help="only summarize --output")
    parser.add_argument("--csv", default=None, help="also write the per-shape table here")
    parser.add_argument(
        "--baseline", default=None,
        help="with --table: a per-shape CSV (--csv) of another run, compared on the same shapes",
    )  # fmt: skip
    return parser.parse_args()


def parse_numbers(text: str | None) -> list[int] | None:
    """``"4-15,1-3"`` → [4, 5, ..., 15, 1, 2, 3]; None stays None (every number)."""
    if text is None:
        return None
    numbers: list[int] = []
    for piece in text.split(","):
        low, _, high = piece.partition("-")
        numbers.extend(range(int(low), int(high or low) + 1))
    return numbers


def scaled(mesh: albo.Mesh, factor: float) -> albo.Mesh:
    """The mesh with its vertices multiplied by ``factor``."""
    return albo.Mesh(mesh.vertices * factor, mesh.faces, name=mesh.name)


def shape_numbers(folder: str, kind: str, name: str) -> list[int]:
    """Numbers K of the ``{kind}_{name}_shape_K.off`` files, ascending."""
    pattern = re.compile(rf"{kind}_{name}_shape_(\d+)\.off$")
    found = [pattern.match(entry) for entry in os.listdir(folder)]
    return sorted(int(match.group(1)) for match in found if match)


def part_truth(
    null_path: str, null_index_map: np.ndarray, part_path: str, part_index_map: np.ndarray
):
    """Repaired part vertex → repaired null vertex (−1 where a repair removed one)."""
    points = read_barycentric(part_path.replace(".off", ".baryc_gt"), parse_mesh(null_path).faces)
    file_truth = points.dense()
    truth = np.full(int(part_index_map.max()) + 1, -1, dtype=np.int64)
    kept = part_index_map >= 0
    mapped = np.where(file_truth >= 0, null_index_map[np.maximum(file_truth, 0)], -1)
    truth[part_index_map[kept]] = mapped[kept]
    return truth


def true_part(null: albo.Mesh, truth: np.ndarray) -> np.ndarray:
    """The null vertices covered by the part: true correspondents and their one ring."""
    covered = np.zeros(null.n_vertices, dtype=bool)
    covered[truth[truth >= 0]] = True
    touched = covered[null.faces].any(axis=1)
    covered[null.faces[touched].ravel()] = True
    return covered


def round_robin(
    data: str, classes: list[str], kinds: list[str], numbers: list[int] | None
) -> list[tuple[str, str, int]]:
    """(class, kind, number) of the shapes to run, every class and kind of n before n + 1."""
    present = {
        (name, kind): set(shape_numbers(os.path.join(data, kind), kind, name))
        for name in classes
        for kind in kinds
    }
    order = numbers or sorted(set().union(*present.values()))
    return [
        (name, kind, number)
        for number in order
        for name in classes
        for kind in kinds
        if number in present[name, kind]
    ]


def read_rows(path: str) -> list[dict]:
    """The result rows of a JSON-lines file (none when it does not exist)."""
    if not os.path.exists(path):
        return []
    with open(path) as lines:
        return [json.loads(line) for line in lines if line.strip()]


def summary(rows: list[dict]) -> str:
    """The markdown table of benchmarks/README.md: per class and kind, both bases."""
    lines = [
        "| class | kind | shape numbers | LB mean (range) | LB median | LB IoU "
        "| ALB mean (range) | ALB median | ALB IoU |",
        "|---|---|---:|---|---:|---:|---|---:|---:|",
    ]
    groups = sorted({(r["class"], r["kind"]) for r in rows})
    for name, kind in groups:
        cells = []
        for basis in ("lb", "alb"):
            group = [r for r in rows if (r["class"], r["kind"], r["basis"]) == (name, kind, basis)]
            if not group:
                cells.append("– | – | –")
                continue
            means = np.array([r["mean_geodesic_error"] for r in group])
            cells.append(
                f"{means.mean():.4f} ({means.min():.4f}–{means.max():.4f}) | "
                f"{np.median(means):.4f} | {np.mean([r['indicator_iou'] for r in group]):.3f}"
            )
        numbers = sorted({r["shape"] for r in rows if (r["class"], r["kind"]) == (name, kind)})
        lines.append(f"| {name} | {kind} | {number_ranges(numbers)} | {cells[0]} | {cells[1]} |")
    lines.append("")
    for kind, target in (("cuts", 0.10), ("holes", 0.20)):
        for basis in ("lb", "alb"):
            group = [r for r in rows if (r["kind"], r["basis"]) == (kind, basis)]
            if not group:
                continue
            means = np.array([r["mean_geodesic_error"] for r in group])
            classes = {r["class"] for r in group}
            lines.append(
                f"- {kind} {basis.upper()}: mean {means.mean():.4f} over {len(group)} shapes of "
                f"{len(classes)} classes, {np.sum(means > target)} shapes above {target:.2f} "
                f"(worst {means.max():.4f})"
            )
    return "\n".join(lines)


def comparison(rows: list[dict], baseline_path: str) -> str:
    """Markdown table: per class, kind and basis, the baseline's and these rows' mean error
    on the shapes both hold, and how many shapes moved by more than 10 % and 0.005."""
    with open(baseline_path) as table:
        header, *lines = [line.rstrip("\n").split(",") for line in table if line.strip()]
    before = {}
    for values in lines:
        row = dict(zip(header, values, strict=True))
        key = (row["class"], row["kind"], int(row["shape"]), row["basis"])
        before[key] = float(row["mean_geodesic_error"])
    out = [
        "| class | kind | basis | shapes | before | now | better | worse |",
        "|---|---|---|---|---:|---:|---:|---:|",
    ]
    groups = sorted({(r["class"], r["kind"], r["basis"]) for r in rows})
    for name, kind, basis in groups:
        pairs = [
            (before[name, kind, r["shape"], basis], r["mean_geodesic_error"], r["shape"])
            for r in rows
            if (r["class"], r["kind"], r["basis"]) == (name, kind, basis)
            and (name, kind, r["shape"], basis) in before
        ]
        if not pairs:
            continue
        old, new = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
        better = np.sum(new < old / 1.1 - 0.005)
        worse = np.sum(new > old * 1.1 + 0.005)
        numbers = number_ranges(sorted(p[2] for p in pairs))
        out.append(f"| {name} | {kind} | {basis.upper()} | {numbers} | {old.mean():.4f} | "
                   f"{new.mean():.4f} | {better} | {worse} |")  # fmt: skip
    return "\n".join(out)


def number_ranges(numbers: list[int]) -> str:
    """[1, 2, 3, 5] → "1–3, 5" (ascending input)."""
    pieces: list[str] = []
    start = previous = numbers[0]
    for number in [*numbers[1:], None]:
        if number is not None and number == previous + 1:
            previous = number
            continue
        pieces.append(str(start) if start == previous else f"{start}–{previous}")
        if number is not None:
            start = previous = number
    return ", ".join(pieces)


def write_csv(rows: list[dict], path: str) -> None:
    """One line per shape and basis: the numbers of the table, 4 significant digits."""
    columns = ("class", "kind", "shape", "basis", "n_part", "area_ratio",
               "mean_geodesic_error", "median_geodesic_error", "indicator_iou",
               "orientation_agreement", "run")  # fmt: skip
    ordered = sorted(rows, key=lambda r: (r["class"], r["kind"], r["shape"], r["basis"]))
    with open(path, "w") as table:
        table.write(",".join(columns) + "\n")
        for row in ordered:
            values = [row.get(column) for column in columns]
            table.write(
                ",".join("" if v is None else f"{v:.4g}" if isinstance(v, float) else str(v)
                         for v in values) + "\n"
            )  # fmt: skip


def main() -> None:
    args = _parse()
    if args.table:
        rows = read_rows(args.output)
        print(summary(rows))
        if args.baseline:
            print()
            print(comparison(rows, args.baseline))
        if args.csv:
            write_csv(rows, args.csv)
        return
    bases = args.bases.split(",")
    done = {(r["class"], r["kind"], r["shape"], r["basis"]) for r in read_rows(args.output)}
    if not args.skip_done:
        done = set()
    jobs = round_robin(
        args.data, args.classes.split(","), args.kinds.split(","), parse_numbers(args.numbers)
    )
    nulls: dict[str, tuple[str, Any, float, albo.Mesh]] = {}
    spectra: dict[tuple[str, str], tuple[Any, float]] = {}
    output = open(args.output, "a")  # noqa: SIM115 - kept open for the whole run
    for name, kind, number in jobs:
        todo = [basis for basis in bases if (name, kind, number, basis) not in done]
        if not todo:
            continue
        if name not in nulls:
            null_path = os.path.join(args.data, "null", f"{name}.off")
            null_repaired = load_repaired(null_path)
            factor = 1 / np.sqrt(null_repaired.mesh.area)
            nulls[name] = (null_path, null_repaired, factor, scaled(null_repaired.mesh, factor))
        null_path, null_repaired, factor, null = nulls[name]
        part_path = os.path.join(args.data, kind, f"{kind}_{name}_shape_{number}.off")
        part_repaired = load_repaired(part_path)
        part_mesh = scaled(part_repaired.mesh, factor)
        truth = part_truth(null_path, null_repaired.index_map, part_path, part_repaired.index_map)
        covered = true_part(null, truth)
        results, seconds = [], []
        for basis in todo:
            if (name, basis) not in spectra:
                start = time.perf_counter()
                full = spectral_shape(null, BASES[basis](null), FULL_PAIRS)
                spectra[name, basis] = (full, time.perf_counter() - start)
            full, full_seconds = spectra[name, basis]
            start = time.perf_counter()
            part = spectral_shape(part_mesh, BASES[basis](part_mesh), PART_PAIRS)
            options = {}
            if args.zoom_orientation is not None:
                options["zoom_orientation"] = args.zoom_orientation
            results.append(match_partial(full, part, **options))
            seconds.append(time.perf_counter() - start)
        errors, _ = geodesic_errors(null, truth, [result.p2p for result in results])
        for basis, result, error, took in zip(todo, results, errors, seconds, strict=True):
            chosen = result.indicator > 0.5
            iou = np.sum(covered & chosen) / np.sum(covered | chosen)
            row = {
                "class": name, "kind": kind, "shape": number, "basis": basis,
                "n_part": part_mesh.n_vertices, "area_ratio": result.params["area_ratio"],
                "mean_geodesic_error": float(error.mean()),
                "median_geodesic_error": float(np.median(error)),
                "indicator_iou": float(iou), "seconds": took,
                "orientation_agreement": result.params["orientation"],
                "zoom_orientation": result.params["zoom_orientation"], "run": args.run,
                "full_spectrum_seconds": spectra[name, basis][1],
            }  # fmt: skip
            output.write(json.dumps(row) + "\n")
            output.flush()
            print(
                f"{name:8s} {kind:5s} {number:3d} {basis:3s} r={row['area_ratio']:.2f} "
                f"err={row['mean_geodesic_error']:.4f} iou={iou:.3f} {took:.1f}s",
                flush=True,
            )
    output.close()
    print()
    print(summary(read_rows(args.output)))


if __name__ == "__main__":
    main()
