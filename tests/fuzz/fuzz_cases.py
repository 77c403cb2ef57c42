"""Seeded hostile meshes and point sets, and the ``albo`` command lines that read them.

Case ``i`` of seed ``s`` is drawn from ``numpy.random.default_rng([s, i])`` alone, so
any case is reproduced from its two numbers (``python tests/fuzz/fuzz_run.py --seed s
--only i``). A case is a base shape (tiny hand-made ones and patches of the bundled
TOSCA wolf), a few mutations of its arrays (flipped, duplicated, NaN/inf/huge/tiny
coordinates, out-of-range and negative indices, degenerate and sliver faces,
non-manifold edges, bowties, disconnected pieces, unreferenced vertices, no faces),
its file in one of OFF/OBJ/PLY/STL (own text writers for OFF and OBJ, so that broken
indices and NaN reach the file), possibly mutated as bytes (truncated, garbage,
binary noise, empty, wrong header counts), and one command with random options.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

import albo
from albo.io import save_mesh

__all__ = ["COMMANDS", "Case", "MESH_MUTATIONS", "make_case"]

Arrays = tuple[np.ndarray, np.ndarray]

COMMANDS = ("info", "operator", "spectrum", "descriptors", "segment", "match", "batch")


@dataclass(frozen=True)
class Case:
    """One fuzz case: the files to write, then the argv to run (``{dir}`` = its folder)."""

    index: int
    files: dict[str, bytes]
    argv: list[str]
    description: str

    def command_line(self, folder: Path) -> list[str]:
        """The argv with ``{dir}`` replaced by the case's folder."""
        return [word.replace("{dir}", str(folder)) for word in self.argv]


# -- base shapes (tiny: a case must take milliseconds) ----------------------------------


@functools.cache
def _wolf() -> albo.Mesh:
    return albo.datasets.sample("wolf")


def _tetrahedron(rng: np.random.Generator) -> Arrays:
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return vertices, faces


def _icosphere(rng: np.random.Generator) -> Arrays:
    sphere = trimesh.creation.icosphere(subdivisions=int(rng.integers(0, 2)))
    return np.array(sphere.vertices), np.array(sphere.faces)


def _grid(rng: np.random.Generator) -> Arrays:
    n = int(rng.integers(3, 8))
    x = np.linspace(0.0, 1.0, n)
    xx, yy = np.meshgrid(x, x, indexing="ij")
    vertices = np.stack([xx, yy, 0.1 * rng.standard_normal(xx.shape)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a, b, c, d = i * n + j, (i + 1) * n + j, (i + 1) * n + j + 1, i * n + j + 1
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)]).reshape(-1, 3)
    return vertices, faces


def _wolf_patch(rng: np.random.Generator) -> Arrays:
    """The faces of the bundled wolf around a random vertex (20-80 vertices)."""
    wolf = _wolf()
    centre = wolf.vertices[rng.integers(wolf.n_vertices)]
    near = np.argsort(np.linalg.norm(wolf.vertices - centre, axis=1))[: int(rng.integers(20, 80))]
    inside = np.zeros(wolf.n_vertices, dtype=bool)
    inside[near] = True
    faces = wolf.faces[inside[wolf.faces].all(axis=1)]
    used = np.unique(faces)
    index = np.full(wolf.n_vertices, -1)
    index[used] = np.arange(len(used))
    return wolf.vertices[used].copy(), index[faces]


BASES: dict[str, Callable[[np.random.Generator], Arrays]] = {
    "tetrahedron": _tetrahedron,
    "icosphere": _icosphere,
    "grid": _grid,
    "wolf-patch": _wolf_patch,
}


# -- mutations of the arrays --------------------------------------------------------------


def _pick(rng: np.random.Generator, n: int) -> int:
    return int(rng.integers(max(n, 1)))


def _flip(rng, v, f):
    f = f.copy()
    rows = rng.random(len(f)) < 0.3
    f[rows] = f[rows][:, ::-1]
    return v, f


def _duplicate_faces(rng, v, f):
    return v, np.vstack([f, f[rng.integers(len(f), size=int(rng.integers(1, 3)))]])


def _duplicate_vertices(rng, v, f):
    return np.vstack([v, v[[_pick(rng, len(v))]]]), f


def _coordinate(value: float):
    def mutate(rng, v, f):
        v = v.copy()
        v[_pick(rng, len(v)), _pick(rng, 3)] = value
        return v, f

    return mutate


def _scale(factor: float):
    return lambda rng, v, f: (v * factor, f)


def _translate(rng, v, f):
    return v + 1e12, f


def _index(value: Callable[[int], int]):
    def mutate(rng, v, f):
        f = f.copy()
        f[_pick(rng, len(f)), _pick(rng, 3)] = value(len(v))
        return v, f

    return mutate


def _repeated_vertex(rng, v, f):
    f = f.copy()
    row = _pick(rng, len(f))
    f[row, 1] = f[row, 0]
    return v, f


def _zero_area(rng, v, f):
    a, b = v[f[0, 0]], v[f[0, 1]]
    v = np.vstack([v, 0.5 * (a + b)])
    return v, np.vstack([f, [[f[0, 0], f[0, 1], len(v) - 1]]])


def _sliver(rng, v, f):
    ratio = 10.0 ** -rng.integers(3, 13)
    a, b = v[f[0, 0]], v[f[0, 1]]
    normal = np.cross(b - a, v[f[0, 2]] - a)
    offset = ratio * np.linalg.norm(b - a) * normal / max(np.linalg.norm(normal), 1e-300)
    v = np.vstack([v, 0.5 * (a + b) + offset])
    return v, np.vstack([f, [[f[0, 1], f[0, 0], len(v) - 1]]])


def _non_manifold_edge(rng, v, f):
    a, b = f[0, 0], f[0, 1]
    v = np.vstack([v, v[a] + [0.0, 0.0, 1.0]])
    return v, np.vstack([f, [[a, b, len(v) - 1]]])


def _bowtie(rng, v, f):
    corner = f[0, 0]
    v = np.vstack([v, v[corner] + [1.0, 0.3, 0.2], v[corner] + [1.0, -0.3, 0.4]])
    return v, np.vstack([f, [[corner, len(v) - 2, len(v) - 1]]])


def _second_piece(rng, v, f):
    return np.vstack([v, v + 5.0]), np.vstack([f, f + len(v)])


def _unreferenced(rng, v, f):
    return np.vstack([v, [[9.0, 9.0, 9.0]]]), f


def _no_faces(rng, v, f):
    return v, f[:0]


def _few_faces(rng, v, f):
    return v, f[: int(rng.integers(1, 3))]


def _shuffle_faces(rng, v, f):
    return v, f[rng.permutation(len(f))]


MESH_MUTATIONS: dict[str, Callable] = {
    "flipped": _flip,
    "duplicate-faces": _duplicate_faces,
    "duplicate-vertex": _duplicate_vertices,
    "nan": _coordinate(np.nan),
    "inf": _coordinate(np.inf),
    "huge-coordinate": _coordinate(1e300),
    "scale-1e150": _scale(1e150),
    "scale-1e76": _scale(1e76),
    "scale-1e-40": _scale(1e-40),
    "scale-1e-200": _scale(1e-200),
    "far-away": _translate,
    "index-out-of-range": _index(lambda n: n + 3),
    "negative-index": _index(lambda n: -2),
    "repeated-vertex": _repeated_vertex,
    "zero-area": _zero_area,
    "sliver": _sliver,
    "non-manifold-edge": _non_manifold_edge,
    "bowtie": _bowtie,
    "two-pieces": _second_piece,
    "unreferenced-vertex": _unreferenced,
    "point-set": _no_faces,
    "one-or-two-faces": _few_faces,
    "shuffled": _shuffle_faces,
}


# -- files ------------------------------------------------------------------------------


def _number(x: float) -> str:
    return repr(float(x))


def _off_text(v: np.ndarray, f: np.ndarray) -> str:
    lines = ["OFF", f"{len(v)} {len(f)} 0"]
    lines += [" ".join(map(_number, row)) for row in v]
    lines += ["3 " + " ".join(map(str, row)) for row in f]
    return "\n".join(lines) + "\n"


def _obj_text(v: np.ndarray, f: np.ndarray) -> str:
    lines = ["v " + " ".join(map(_number, row)) for row in v]
    lines += ["f " + " ".join(str(i + 1) for i in row) for row in f]
    return "\n".join(lines) + "\n"


def _encode(v: np.ndarray, f: np.ndarray, suffix: str, folder: Path) -> tuple[str, bytes]:
    """The file bytes in ``suffix``'s format (OFF text when the format cannot hold the data)."""
    if suffix == ".obj":
        return suffix, _obj_text(v, f).encode()
    writable = len(f) and np.isfinite(v).all() and f.min() >= 0 and f.max() < len(v)
    if suffix in {".ply", ".stl"} and writable:
        path = folder / f"encode{suffix}"
        save_mesh(path, albo.Mesh(v, f))
        data = path.read_bytes()
        path.unlink()
        return suffix, data
    return ".off", _off_text(v, f).encode()


def _mutate_bytes(rng: np.random.Generator, data: bytes, suffix: str) -> tuple[bytes, str]:
    kind = str(rng.choice(["none"] * 6 + ["truncated", "garbage", "binary", "empty", "counts"]))
    if kind == "truncated":
        return data[: int(rng.integers(0, max(len(data), 1)))], kind
    if kind == "garbage":
        at = int(rng.integers(0, max(len(data), 1)))
        return data[:at] + bytes(rng.integers(0, 256, 16, dtype=np.uint8)) + data[at:], kind
    if kind == "binary":
        return bytes(rng.integers(0, 256, int(rng.integers(1, 400)), dtype=np.uint8)), kind
    if kind == "empty":
        return b"", kind
    if kind == "counts" and suffix == ".off":
        lines = data.split(b"\n")
        lines[1] = b"%d %d 0" % tuple(rng.integers(0, 50, 2))
        return b"\n".join(lines), kind
    return data, "none"


# -- command lines ----------------------------------------------------------------------


def _options(rng: np.random.Generator, command: str) -> list[str]:
    words: list[str] = []
    if rng.random() < 0.25:
        words.append("--repair")
    if command == "info":
        return words
    words += ["--operator", str(rng.choice(["alb", "lb", "kim"]))]
    if rng.random() < 0.4:
        words += ["--alpha", str(rng.choice(["0", "1", "10", "200", "1e300", "-1", "nan"]))]
    if rng.random() < 0.2:
        words += ["--psi", str(rng.choice(["rational", "exp"]))]
    if rng.random() < 0.15:
        words += ["--curvature-scale", str(rng.choice(["none", "sqrt_area", "0", "-2", "x"]))]
    if command == "operator":
        return words + ["-o", "{dir}/out.npz"]
    words += ["-k", str(rng.choice(["1", "3", "5", "5", "0", "500"]))]
    if rng.random() < 0.15:
        words += ["--boundary", "dirichlet"]
    if command == "spectrum":
        return words + ["-o", "{dir}/out.npz"]
    if command == "descriptors":
        words += ["--kind", str(rng.choice(["hks", "wks", "sihks", "gps"]))]
        if rng.random() < 0.2:
            words += ["--samples", str(rng.choice(["1", "0", "7"]))]
        return words + ["-o", str(rng.choice(["{dir}/out.npz", "{dir}/out.csv"]))]
    if command == "segment":
        method = str(rng.choice(["consensus", "mser"]))
        words += ["--method", method]
        if method == "consensus" and rng.random() < 0.3:
            words += ["--clusters", str(rng.choice(["2", "0", "5000"]))]
        return words + ["-o", "{dir}/out.npz"]
    if command == "match":
        return words + ["-o", "{dir}/out.csv"]
    return words


def _batch_options(rng: np.random.Generator) -> list[str]:
    words = ["--workers", "0", "--out", "{dir}/results", "-k", str(rng.choice(["3", "5"]))]
    if rng.random() < 0.3:
        words += ["--descriptors", str(rng.choice(["hks,wks", "gps", "sihks"]))]
    if rng.random() < 0.2:
        words += ["--regions", "mser"]
    if rng.random() < 0.25:
        words.append("--repair")
    return words


def make_case(seed: int, index: int, folder: Path) -> Case:
    """Case ``index`` of ``seed`` (``folder``: scratch space for the PLY/STL encoders)."""
    rng = np.random.default_rng([seed, index])
    base = str(rng.choice(list(BASES)))
    v, f = BASES[base](rng)
    names = list(rng.choice(list(MESH_MUTATIONS), size=int(rng.integers(0, 3)), replace=False))
    for name in names:
        if len(f):  # after "point-set" there is nothing left to mutate
            # a mutation reading corners of faces an earlier one broke is left out
            with contextlib.suppress(IndexError):
                v, f = MESH_MUTATIONS[name](rng, v, f)
    suffix = str(rng.choice([".off", ".obj", ".ply", ".stl"]))
    suffix, data = _encode(v, np.asarray(f, dtype=np.int64), suffix, folder)
    data, damage = _mutate_bytes(rng, data, suffix)
    command = str(rng.choice(COMMANDS))
    mesh = "{dir}/" + f"mesh{suffix}"
    files = {f"mesh{suffix}": data}
    if command == "match":
        other = str(rng.choice(["same", "clean"]))
        target = mesh
        if other == "clean":
            clean_v, clean_f = BASES[base](rng)
            files["target.off"] = _off_text(clean_v, clean_f).encode()
            target = "{dir}/target.off"
        argv = ["match", mesh, target, *_options(rng, command)]
    elif command == "batch":
        argv = ["batch", mesh, *_batch_options(rng)]
    else:
        argv = [command, mesh, *_options(rng, command)]
    description = f"{base} + {','.join(names) or 'clean'} as {suffix} ({damage} bytes)"
    return Case(index, files, argv, description)
