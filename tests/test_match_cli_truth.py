"""``albo match`` with the field's ground-truth formats, landmarks, scale and the basis choice.

The commands run as a user runs them (``python -m albo match ...`` in a subprocess) on a
small asymmetric shape (642 vertices) against a vertex-permuted, rescaled copy of itself.
"""

from __future__ import annotations

import importlib.util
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
        "--landmarks", "landmarks.txt", "-k", "80", "-o", "map.csv", "--curve", "c.csv",
        "--zoomout-samples", "200", cwd=folder,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    table = np.loadtxt(folder / "map.csv", delimiter=",", skiprows=1, dtype=np.int64)
    # unit-area normalization makes the 1.6× copy the same shape: the exact permutation
    np.testing.assert_array_equal(table[:, 1], permutation)
    report = summary(done.stdout)
    assert report["truth_points"] == 200 and report["evaluated_points"] == 200
    assert report["exact_share"] == 1.0 and report["mean_geodesic_error"] == 0.0
    # with landmarks: the ALB basis only, k = 20 → 80 over 60 ZoomOut steps
    assert "(80 eigenpairs, alb)" in done.stdout and "kept" not in done.stdout
    assert fmap_settings(folder / "map.npz") == ((80, 80), 60, 2)
    assert "looks partial" not in done.stderr  # 2.56× the area, but closed: not a part
    curve = np.loadtxt(folder / "c.csv", delimiter=",", skiprows=1)
    assert np.all(curve[:, 1] == 1.0)
    assert "share_of_evaluated_points" in (folder / "c.csv").read_text().splitlines()[0]
    # without landmarks, unchanged: LB and ALB, the lower stretch kept, k = 35 → 50
    argv = ["a.off", "b.off", "--method", "fmap", "-k", "50", "--zoomout-samples", "200"]
    done = albo_match(*argv, "-o", "free.csv", cwd=folder)
    assert done.returncode == 0, done.stderr
    assert "stretch (truth-free" in done.stdout and "kept" in done.stdout  # lb and alb
    assert fmap_settings(folder / "free.npz") == ((50, 50), 15, 0)


def fmap_settings(path) -> tuple[tuple[int, int], int, int]:
    """Shape of the saved functional map, its ZoomOut steps and fixed landmark rows."""
    with np.load(path) as saved:
        params, shape = json.loads(str(saved["params"])), saved["matrix"].shape
    return shape, params["zoomout"]["steps"], params.get("landmarks_fixed", 0)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--truth", "a.vts:bad.vts"], "bad.vts: line 3: 'x' is not an integer"),
        (["--truth", "a.vts:short.vts"], "a.vts has 200 rows but short.vts has 199"),
        (["--truth", "a.vts:zero.vts"], "zero.vts: line 1: index 0, but indices are 1-based"),
        (["--landmarks", "lm.txt"], "lm.txt: line 2: TARGET vertex 9999 is not in 0..641"),
        (["-k", "40"], "needs at least --size 35 \\+ --steps 15 = 50 eigenpairs.*got -k 40"),
        (["--landmarks", "lm0.txt", "-k", "60"], "--size 20 \\+ --steps 60 = 80 eigenpairs"),
        (
            ["--landmarks", "lm0.txt", "-k", "30", "--steps", "20"],
            "--steps 20 = 40 .*-k 30.*with --landmarks the defaults are --size 20, --steps 60",
        ),
        (["--size", "0"], "--size must be ≥ 2"),
    ],
)
def test_bad_truth_landmarks_and_sizes_are_refused_before_any_work(pair, argv, message):
    folder, _ = pair
    (folder / "bad.vts").write_text("1\n2\nx\n")
    (folder / "short.vts").write_text("1\n" * 199)
    (folder / "zero.vts").write_text("0\n" * 200)
    (folder / "lm.txt").write_text("0 0\n1 9999\n")
    (folder / "lm0.txt").write_text("0 0\n")
    done = albo_match("a.off", "b.off", "--method", "fmap", "-o", "m.csv", *argv, cwd=folder)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert re.search(message, done.stderr), done.stderr
    assert "eigenpairs" not in done.stderr.split("error")[0]  # nothing computed first
    assert not (folder / "m.csv").exists()


def test_partial_matches_a_cut_back_to_its_whole_from_a_baryc_gt(tmp_path, wolf):
    """Must-hold 6: ``albo match FULL PART --partial --truth PART.baryc_gt -o --curve --png``."""
    pytest.importorskip("albo.matching.partial")
    pytest.importorskip("potpourri3d")
    along = wolf.vertices[:, 1]  # wolf0 without its 30 % extreme along the body axis
    part = wolf.submesh(np.all(wolf.vertices[wolf.faces][:, :, 1] < np.quantile(along, 0.7), 1))
    albo.save_mesh(tmp_path / "part.off", part.mesh)
    kept = np.flatnonzero(part.index_map >= 0)  # part vertex i is wolf vertex kept[i]
    # SHREC'16 partial truth: a wolf face holding each vertex, weight 1 on that corner
    faces = wolf.faces
    first_face = np.empty(wolf.n_vertices, dtype=np.int64)
    first_face[faces[::-1].ravel()] = np.repeat(np.arange(len(faces))[::-1], 3)
    corner = np.argmax(faces[first_face[kept]] == kept[:, None], axis=1)
    weights = np.eye(3)[corner]
    table = np.column_stack([first_face[kept] + 1, weights])
    np.savetxt(tmp_path / "part.baryc_gt", table, fmt=["%d", "%g", "%g", "%g"])
    albo.save_mesh(tmp_path / "wolf.off", wolf)
    argv = ["wolf.off", "part.off", "--method", "fmap", "--partial", "--operator", "lb"]
    argv += ["--truth", "part.baryc_gt", "-k", "130", "-o", "map.csv", "--curve", "c.csv"]
    rendering = importlib.util.find_spec("pyvista") is not None
    done = albo_match(*argv, *(["--png", "m.png"] if rendering else []), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "partial functional map" in done.stdout and "estimated matched part" in done.stdout
    assert "orientation agreement" in done.stdout and "mirror image (left" not in done.stdout
    assert summary(done.stdout)["mean_geodesic_error"] <= 0.01
    assert (tmp_path / "map.csv").is_file() and (tmp_path / "c.csv").is_file()
    assert not rendering or (tmp_path / "m_errors.png").is_file()


def test_a_part_matched_as_a_whole_is_said_to_look_partial(pair):
    folder, _ = pair
    whole = albo.load_mesh(folder / "a.off")
    part = whole.submesh(np.all(whole.vertices[whole.faces, 0] < 0.2, axis=1))
    albo.save_mesh(folder / "part.off", part.mesh)
    done = albo_match(
        "a.off", "part.off", "--method", "fmap", "--operator", "lb", "-k", "50", cwd=folder
    )
    assert done.returncode == 0, done.stderr
    assert "the pair looks partial" in done.stderr and "with --partial" in done.stderr
