"""``albo match`` with the field's ground-truth formats, landmarks, scale and the basis choice.

The commands run as a user runs them (``python -m albo match ...`` in a subprocess) on a
small asymmetric shape (642 vertices) against a vertex-permuted, rescaled copy of itself.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest

import albo
from shapes import icosphere


def lumpy_shape() -> albo.Mesh:
    """An ellipsoid with two bumps: no symmetry for a map to flip along."""
    sphere = icosphere(3)
    points = sphere.vertices * np.array([1.0, 0.7, 0.5])
    for centre, height in (((0.6, 0.5, 0.3), 0.35), ((-0.5, -0.2, 0.4), 0.2)):
        distance = np.sum((sphere.vertices - np.array(centre)) ** 2, axis=1)
        points = points * (1 + height * np.exp(-distance / 0.15))[:, None]
    return albo.Mesh(points, sphere.faces)


@pytest.fixture
def pair(tmp_path):
    """SOURCE, TARGET (permuted, lengths × 1.6) and the .vts pair of 200 rows."""
    source = lumpy_shape()
    permutation = np.random.default_rng(3).permutation(source.n_vertices)  # new i = old p[i]
    target = albo.Mesh(1.6 * source.vertices[permutation], np.argsort(permutation)[source.faces])
    albo.save_mesh(tmp_path / "a.off", source)
    albo.save_mesh(tmp_path / "b.off", target)
    rows = np.random.default_rng(4).choice(source.n_vertices, 200, replace=False)
    np.savetxt(tmp_path / "a.vts", permutation[rows] + 1, fmt="%d")  # source vertex, 1-based
    np.savetxt(tmp_path / "b.vts", rows + 1, fmt="%d")  # the same points on the target
    return tmp_path, permutation


def albo_match(*argv, cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "albo", "match", *map(str, argv)],
        capture_output=True, text=True, cwd=cwd, timeout=600,
    )  # fmt: skip


def summary(stdout: str) -> dict:
    return json.loads(stdout[stdout.index("{") : stdout.index("}") + 1])


def test_vts_truth_landmarks_and_basis_choice_on_a_rescaled_permuted_copy(pair):
    pytest.importorskip("potpourri3d")
    folder, permutation = pair
    (folder / "landmarks.txt").write_text(
        "# source target (0-based)\n" + "".join(f"{permutation[i]} {i}\n" for i in (5, 300))
    )
    done = albo_match(
        "a.off", "b.off", "--method", "fmap", "--truth", "a.vts:b.vts",
        "--landmarks", "landmarks.txt", "-k", "50", "-o", "map.csv", "--curve", "c.csv",
        cwd=folder,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = np.loadtxt(folder / "map.csv", delimiter=",", skiprows=1, dtype=np.int64)
    # unit-area normalization makes the 1.6× copy the same shape: the exact permutation
    np.testing.assert_array_equal(table[:, 1], permutation)
    report = summary(done.stdout)
    assert report["truth_points"] == 200 and report["evaluated_points"] == 200
    assert report["exact_share"] == 1.0 and report["mean_geodesic_error"] == 0.0
    assert "stretch (truth-free" in done.stdout and "kept" in done.stdout  # lb and alb
    assert "areas differ by 2.56×" in done.stderr and "--partial" in done.stderr
    curve = np.loadtxt(folder / "c.csv", delimiter=",", skiprows=1)
    assert np.all(curve[:, 1] == 1.0)
    assert "share_of_evaluated_points" in (folder / "c.csv").read_text().splitlines()[0]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--truth", "a.vts:bad.vts"], "bad.vts: line 3: 'x' is not an integer"),
        (["--truth", "a.vts:short.vts"], "a.vts has 200 rows but short.vts has 199"),
        (["--truth", "a.vts:zero.vts"], "zero.vts: line 1: index 0, but indices are 1-based"),
        (["--landmarks", "lm.txt"], "lm.txt: line 2: TARGET vertex 9999 is not in 0..641"),
        (["-k", "40"], "needs at least --size 35 \\+ --steps 15 = 50 eigenpairs.*got -k 40"),
        (["--size", "0"], "--size must be ≥ 2"),
    ],
)
def test_bad_truth_landmarks_and_sizes_are_refused_before_any_work(pair, argv, message):
    folder, _ = pair
    (folder / "bad.vts").write_text("1\n2\nx\n")
    (folder / "short.vts").write_text("1\n" * 199)
    (folder / "zero.vts").write_text("0\n" * 200)
    (folder / "lm.txt").write_text("0 0\n1 9999\n")
    done = albo_match("a.off", "b.off", "--method", "fmap", "-o", "m.csv", *argv, cwd=folder)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert re.search(message, done.stderr), done.stderr
    assert "eigenpairs" not in done.stderr.split("error")[0]  # nothing computed first
    assert not (folder / "m.csv").exists()


def test_partial_matches_a_cut_back_to_its_whole(pair):
    pytest.importorskip("albo.matching.partial")
    pytest.importorskip("potpourri3d")
    folder, _ = pair
    whole = albo.load_mesh(folder / "a.off")
    part = whole.submesh(np.all(whole.vertices[whole.faces, 0] < 0.4, axis=1))  # cut an end
    albo.save_mesh(folder / "part.off", part.mesh)
    kept = np.flatnonzero(part.index_map >= 0)
    labels = np.empty(part.mesh.n_vertices, dtype=np.int64)
    labels[part.index_map[kept]] = kept
    np.savetxt(folder / "part.labels", labels + 1, fmt="%d")
    done = albo_match(
        "a.off", "part.off", "--method", "fmap", "--partial", "--truth", "part.labels",
        "-k", "60", "-o", "map.csv", "--curve", "c.csv", cwd=folder,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert summary(done.stdout)["mean_geodesic_error"] <= 0.01
