"""The command line on a bare machine, a large mesh, a full disk and Ctrl-C (issue 14).

Each test names the item of the issue it checks; every one of them fails on the code
before the fix (no backend line, exit 0 on unconverged pairs, half-written files, ...).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import resource
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh

import albo
from albo.cli import main
from albo.io import save_mesh

REPO = Path(__file__).resolve().parents[1]


def hide_modules(folder: Path, *names: str) -> dict[str, str]:
    """An environment in which importing each top-level package in ``names`` fails."""
    for name in names:
        package = folder / name
        package.mkdir(parents=True, exist_ok=True)
        # what a missing package raises (pytest.importorskip skips only this kind)
        hidden = f"raise ModuleNotFoundError('{name} hidden by the test', name='{name}')\n"
        (package / "__init__.py").write_text(hidden)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(folder), str(REPO / "src"), env.get("PYTHONPATH", "")])
    return env


def albo_command(*argv: str) -> list[str]:
    return [sys.executable, "-m", "albo", *map(str, argv)]


# -- item 1: a machine without SuiteSparse ------------------------------------------------


def test_the_suite_collects_without_scikit_sparse(tmp_path):
    env = hide_modules(tmp_path / "hidden", "sksparse")
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "--collect-only", "-q", "-p", "no:cacheprovider"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]


# -- item 2: the fallback says what it is, finishes, and stops on Ctrl-C -------------------


def test_spectrum_names_the_slow_backend_and_how_to_get_the_fast_one(tmp_path):
    env = hide_modules(tmp_path / "hidden", "sksparse", "cholespy")
    done = subprocess.run(
        albo_command("spectrum", "sample:wolf", "-k", "10", "-o", tmp_path / "s.npz"),
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "SciPy SuperLU" in line]
    assert len(lines) == 1 and "pip install cholespy" in lines[0]
    assert albo.Spectrum.load(tmp_path / "s.npz").params["factorization"] == "superlu"


@pytest.fixture(scope="module")
def big_sphere(tmp_path_factory) -> Path:
    """trimesh's 163,842-vertex icosphere, vertices in trimesh's order (issue 14, item 2)."""
    sphere = trimesh.creation.icosphere(subdivisions=7)
    path = tmp_path_factory.mktemp("big") / "ico7.ply"
    save_mesh(path, albo.Mesh(sphere.vertices, sphere.faces))
    return path


@pytest.mark.parametrize("hidden", [(), ("sksparse", "cholespy")], ids=["auto", "scipy-only"])
def test_ctrl_c_stops_a_long_spectrum(tmp_path, big_sphere, hidden):
    env = hide_modules(tmp_path / "hidden", *hidden)
    output = tmp_path / "s.npz"
    child = subprocess.Popen(
        albo_command("spectrum", big_sphere, "--operator", "lb", "-k", "20", "-o", output),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # The backend line is printed just before the factorization starts.
    seen = []
    for line in child.stderr:
        seen.append(line)
        if "sparse factorization:" in line:
            break
    else:
        pytest.fail("no backend line: " + "".join(seen))
    time.sleep(0.5)
    child.send_signal(signal.SIGINT)
    sent = time.monotonic()
    try:
        child.wait(timeout=20)
    finally:
        child.kill()
    waited = time.monotonic() - sent
    assert child.returncode in (130, -signal.SIGINT), (child.returncode, waited)
    assert not output.exists()


# -- item 3: unconverged eigenpairs are an error unless asked for ---------------------------

UNCONVERGED = ["spectrum", "sample:wolf", "--alpha", "100", "--psi", "exp", "-k", "10"]


def test_unconverged_spectrum_exits_nonzero_and_writes_nothing(tmp_path, capsys):
    output = tmp_path / "s.npz"
    assert main([*UNCONVERGED, "-o", str(output)]) == 1
    err = capsys.readouterr().err
    assert "residual" in err and "--allow-unconverged" in err
    assert not output.exists()


def test_allow_unconverged_keeps_the_result(tmp_path):
    output = tmp_path / "s.npz"
    assert main([*UNCONVERGED, "--allow-unconverged", "-o", str(output)]) == 0
    assert albo.Spectrum.load(output).k == 10


# -- item 4: dense paths refuse what they cannot hold ---------------------------------------


def test_dense_solver_over_the_memory_budget_is_refused_with_the_estimate(
    tmp_path, capsys, monkeypatch
):
    monkeypatch.setattr("albo.memory.available_memory", lambda: 2 * 10**9)
    output = tmp_path / "s.npz"
    argv = ["spectrum", "sample:horse", "--solver", "dense", "-k", "10", "-o", str(output)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    # 19,248 vertices: four 19,248² float64 matrices ≈ 11.9 GB.
    assert "11.9 GB" in err and "1.6 GB available" in err
    assert not output.exists()


def test_spectral_heat_refuses_more_eigenpairs_than_vertices(tmp_path, capsys):
    argv = ["heat", "sample:wolf", "--source", "0", "--time", "1", "--method", "spectral"]
    assert main([*argv, "-k", "99999", "-o", str(tmp_path / "h.ply")]) == 1
    assert "4344" in capsys.readouterr().err
    assert not (tmp_path / "h.ply").exists()


# -- item 5: a full disk or Ctrl-C while saving leaves the previous file -------------------

FULL_DISK = """
import resource, signal, sys
from albo.cli import main
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize(
    "argv",
    [
        ["spectrum", "sample:wolf", "-k", "5"],
        ["operator", "sample:wolf"],
        ["curvature", "sample:wolf"],
        ["descriptors", "sample:wolf", "-k", "5"],
    ],
    ids=lambda argv: argv[0],
)
def test_full_disk_leaves_the_previous_file_and_no_temporary(tmp_path, argv):
    suffix = ".npz"
    output = tmp_path / f"out{suffix}"
    output.write_bytes(b"previous")
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(FULL_DISK), *argv, "-o", str(output)],
        capture_output=True,
        text=True,
        timeout=300,
        preexec_fn=lambda: resource.setrlimit(resource.RLIMIT_CORE, (0, 0)),
    )
    assert done.returncode == 1, done.stderr
    assert "error" in done.stderr and "Traceback" not in done.stderr
    assert output.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [output.name]


def test_ctrl_c_while_saving_leaves_the_previous_file(tmp_path, monkeypatch, capsys):
    output = tmp_path / "s.npz"
    output.write_bytes(b"previous")
    real_savez = np.savez

    def interrupted_savez(file, *args, **kwargs):
        real_savez(file, *args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savez", interrupted_savez)
    monkeypatch.setattr(np, "savez_compressed", interrupted_savez)
    assert main(["spectrum", "sample:wolf", "-k", "5", "-o", str(output)]) == 130
    assert output.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == [output.name]


# -- item 6: batch records broken paths as failed tasks -------------------------------------


@pytest.mark.parametrize("pattern", ["", "*.off"], ids=["folder", "glob"])
def test_batch_records_a_dangling_symlink_as_failed_and_does_the_others(tmp_path, pattern):
    shapes = tmp_path / "shapes"
    shapes.mkdir()
    (shapes / "wolf.off").symlink_to(albo.datasets.sample_path("wolf"))
    (shapes / "gone.off").symlink_to(tmp_path / "nowhere.off")
    out = tmp_path / "results"
    inputs = str(shapes / pattern) if pattern else str(shapes)
    argv = ["batch", inputs, "-k", "5", "--out", str(out), "--workers", "0", "--no-progress"]
    assert main(argv) == 1
    with open(out / "summary.csv", newline="") as table:
        rows = list(csv.DictReader(table))
    assert sorted(row["status"] for row in rows) == ["error", "ok"]
    failed = next(row for row in rows if row["status"] == "error")
    assert "broken symbolic link" in failed["error"] and "gone.off" in failed["error"]


# -- item 7: the extension picks the format, refused before any work -----------------------


@pytest.mark.parametrize(
    "argv",
    [
        ["spectrum", "MESH", "-o", "s.txt"],
        ["descriptors", "MESH", "-o", "d.txt"],
        ["operator", "MESH", "-o", "op.csv"],
        ["curvature", "MESH", "-o", "c.off"],
        ["heat", "MESH", "--source", "0", "--time", "1", "-o", "h.npz"],
        ["segment", "MESH", "-o", "r.csv"],
        ["match", "MESH", "MESH", "-o", "m.ply"],
    ],
    ids=lambda argv: argv[0],
)
def test_an_unknown_output_extension_is_refused_before_the_mesh_is_read(tmp_path, argv, capsys):
    # The mesh does not exist: only a check made before any work reports the extension.
    missing = str(tmp_path / "missing.off")
    argv = [missing if a == "MESH" else str(tmp_path / a) if "." in a else a for a in argv]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert "the extension picks the format" in err and "missing.off" not in err


def test_descriptors_to_csv_writes_a_csv_table(tmp_path, capsys):
    output = tmp_path / "d.csv"
    assert main(["descriptors", "sample:wolf", "-k", "10", "-o", str(output)]) == 0
    table = np.loadtxt(output, delimiter=",", comments="#")
    assert table.shape == (4344, 100)
    assert f"wrote {output}" in capsys.readouterr().out


# -- item 10: console noise ----------------------------------------------------------------


def test_warnings_are_one_clean_line_and_quiet_silences_them(tmp_path):
    # A mesh with a boundary: the open cylinder warns about its boundary loops.
    from shapes import cylinder

    mesh = tmp_path / "open.off"
    save_mesh(mesh, cylinder(nu=24, nh=8))
    done = subprocess.run(
        albo_command("spectrum", mesh, "-k", "5", "-o", tmp_path / "s.npz"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert ".py:" not in done.stderr and "albo: warning:" in done.stderr
    quiet = subprocess.run(
        albo_command("spectrum", mesh, "-k", "5", "--quiet", "-o", tmp_path / "q.npz"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_info_into_a_closed_pipe_ends_quietly():
    # The reader is gone before albo writes (as `albo info X | head -3` once head exits).
    producer = subprocess.Popen(
        albo_command("info", "sample:horse"), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    producer.stdout.close()
    _, err = producer.communicate(timeout=300)
    assert b"Broken pipe" not in err and b"Errno 32" not in err


def test_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path):
    done = subprocess.run(
        albo_command("spectrum", "sample:wolf", "-k", "5", "-o", tmp_path / "s.npz"),
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and "stage" not in done.stderr and "\r" not in done.stderr


def test_no_cli_warning_shows_a_source_path_on_the_shared_meshes(shared_data, tmp_path):
    # Must-hold 4: info on a spread of the shared meshes, and the eigen commands on
    # meshes with boundaries (the warning every TOSCA/SHREC partial shape triggers).
    partial = shared_data / "shrec16_partial"
    runs = [["info", mesh] for mesh in sorted(shared_data.glob("*/*.off"))[::4]]
    runs += [["info", mesh] for mesh in sorted(shared_data.glob("*/*.obj"))]
    open_shapes = ["cuts/cuts_horse_shape_15.off", "holes/holes_horse_shape_8.off"]
    for mesh in [partial / name for name in open_shapes]:
        runs.append(["spectrum", mesh, "-k", "5", "-o", tmp_path / "s.npz"])
        runs.append(["descriptors", mesh, "--kind", "wks", "-k", "5", "-o", tmp_path / "d.npz"])
    # One interpreter runs every command with its real stderr (pytest's warning capture
    # would hide what a user sees); each command's stderr is delimited by a marker line.
    driver = (
        "import json, sys\n"
        "from albo.cli import main\n"
        "for argv in json.loads(sys.argv[1]):\n"
        "    print('=== ' + ' '.join(argv), file=sys.stderr, flush=True)\n"
        "    main(argv)\n"
    )
    argvs = json.dumps([[str(arg) for arg in argv] for argv in runs])
    done = subprocess.run(
        [sys.executable, "-c", driver, argvs], capture_output=True, text=True, timeout=900
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stderr.count("=== ") == len(runs)
    assert ".py:" not in done.stderr and "Traceback" not in done.stderr, done.stderr


# -- items 8 and 9: findings a user needs, messages that say what they are -----------------


def write(path: Path, text: str) -> Path:
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def info(path, capsys, *extra) -> tuple[int, str]:
    code = main(["info", str(path), *extra])
    captured = capsys.readouterr()
    return code, captured.out + captured.err


def test_a_bowtie_vertex_is_reported(tmp_path, capsys):
    bowtie = write(
        tmp_path / "bowtie.off",
        "OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n-1 0 0\n0 -1 0\n3 0 1 2\n3 0 3 4\n",
    )
    _, out = info(bowtie, capsys)
    assert "non_manifold_vertices: 1 vertices" in out and "vertex 0" in out


def test_coincident_vertices_are_reported(tmp_path, capsys, wolf):
    # Split wolf0 along one face: its three corners get coincident copies.
    vertices = np.vstack([wolf.vertices, wolf.vertices[wolf.faces[0]]])
    faces = np.array(wolf.faces)
    faces[0] = wolf.n_vertices + np.arange(3)
    save_mesh(tmp_path / "split.off", albo.Mesh(vertices, faces))
    _, out = info(tmp_path / "split.off", capsys)
    assert "coincident_vertices: 3 vertices" in out


@pytest.mark.parametrize("suffix", [".obj", ".ply"])
def test_polygons_read_by_trimesh_are_reported(tmp_path, suffix):
    text = (
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n"
        if suffix == ".obj"
        else "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
        "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n"
    )
    path = write(tmp_path / f"quad{suffix}", text)
    done = subprocess.run(albo_command("info", path), capture_output=True, text=True, timeout=120)
    assert "were triangulated (1 faces in the file, 2 triangles)" in done.stderr


def test_repair_says_what_it_did(tmp_path, capsys, wolf):
    faces = np.array(wolf.faces)
    faces[:5] = faces[:5, ::-1]
    save_mesh(tmp_path / "flipped.off", albo.Mesh(wolf.vertices, faces))
    _, out = info(tmp_path / "flipped.off", capsys, "--repair")
    assert "flipped 5 faces" in out


def test_repair_that_removes_every_face_says_so(tmp_path, capsys):
    line = write(tmp_path / "line.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n2 0 0\n3 0 1 2\n")
    code, out = info(line, capsys, "--repair")
    assert code == 2 and "remove every face" in out and "zero-size" not in out


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda d: (d / "folder.off").mkdir() or d / "folder.off", "is a folder, not a mesh"),
        (
            lambda d: write(
                d / "points.ply",
                "ply\nformat ascii 1.0\nelement vertex 3\n"
                "property float x\nproperty float y\nproperty float z\nend_header\n"
                "0 0 0\n1 0 0\n0 1 0\n",
            ),
            "3 vertices and no faces",
        ),
        (lambda d: write(d / "points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "3 vertices and no"),
        (
            lambda d: write(d / "huge.off", "OFF\n3 1 0\n0 0 0\n1e300 0 0\n0 1e300 0\n3 0 1 2\n"),
            "overflow double precision",
        ),
    ],
    ids=["folder", "ply-points", "obj-points", "huge"],
)
def test_misleading_messages_now_say_what_they_are(tmp_path, capsys, make, expected):
    _, out = info(make(tmp_path), capsys)
    assert expected in out
    assert "no such mesh file" not in out and "no vertices" not in out
    assert "overflow encountered" not in out and "surface area nan" not in out


def test_nonfinite_options_and_unknown_scales_name_the_choices(tmp_path, capsys):
    output = str(tmp_path / "op.npz")
    with pytest.raises(SystemExit):
        main(["operator", "sample:wolf", "--angle", "nan", "-o", output])
    assert "--angle: must be a finite number" in capsys.readouterr().err
    assert main(["operator", "sample:wolf", "--curvature-scale", "bogus", "-o", output]) == 1
    assert "'auto'" in capsys.readouterr().err


def test_a_labels_file_that_does_not_fit_is_not_an_unusable_mesh(tmp_path, capsys):
    labels = write(tmp_path / "truth.labels", "1\n99999\n")
    argv = ["match", "sample:wolf", "sample:wolf", "--truth", str(labels), "-k", "5"]
    assert main([*argv, "-o", str(tmp_path / "m.csv")]) == 1
    err = capsys.readouterr().err
    assert "truth.labels" in err and "unusable mesh" not in err


def test_spectrum_load_of_another_file_says_so(tmp_path):
    with pytest.raises(ValueError, match="not an albo spectrum file"):
        albo.Spectrum.load(albo.datasets.sample_path("wolf"))


# -- item 11: no silent surprises ----------------------------------------------------------


def test_hks_from_one_nonzero_eigenvalue_is_refused(tmp_path, capsys):
    argv = ["descriptors", "sample:wolf", "--kind", "hks", "-k", "2"]
    assert main([*argv, "-o", str(tmp_path / "d.npz")]) == 1
    assert "every column would be the same" in capsys.readouterr().err
    assert not (tmp_path / "d.npz").exists()


def test_curvature_options_of_the_other_estimator_are_refused(tmp_path, capsys):
    output = str(tmp_path / "c.npz")
    assert main(["curvature", "sample:wolf", "--smoothing", "5", "-o", output]) == 1
    assert "--smoothing applies to --method reference only" in capsys.readouterr().err
    argv = ["curvature", "sample:wolf", "--method", "reference", "--rings", "2", "-o", output]
    assert main(argv) == 1


def test_spectral_heat_with_negative_temperatures_warns(tmp_path, capsys):
    argv = ["heat", "sample:wolf", "--source", "0", "--time", "1", "--method", "spectral"]
    assert main([*argv, "-k", "50", "-o", str(tmp_path / "h.ply")]) == 0
    assert "albo: warning: the spectral solution with 50 eigenpairs has negative" in (
        capsys.readouterr().err
    )


def test_reproduce_report_names_every_dropped_pair_and_undecided_claim(wolf, tmp_path):
    """A pair above the plan's size limit is named in report.md with the reason."""
    pytest.importorskip("pyvista")
    from albo.evaluation.deformations import sampling
    from albo_paper import reproduction
    from albo_paper.claims import FIG1_CLAIM, FIG4_CLAIM
    from tiny_reproduction import tiny_plan

    small = sampling(wolf, strength=5).deformed
    data = tmp_path / "data"
    save_mesh(data / "wolf0.off", small)
    save_mesh(data / "wolf1.off", small.with_vertices(small.vertices[:, [1, 0, 2]]))
    limit = small.n_vertices - 1
    plan = tiny_plan(max_vertices=limit)
    text = reproduction.run_reproduction(str(data), tmp_path / "out", plan, workers=0).read_text()
    assert (
        f"1 real pair(s) not used in Fig. 7 middle/right and the Fig. 1/4 measures "
        f"({small.n_vertices:,} vertices, above the plan's {limit:,}): wolf0 → wolf1 (tosca)"
    ) in text
    for claim in (FIG1_CLAIM, FIG4_CLAIM):
        assert f"claim not decided, no near-isometric real pair measured: {claim}" in text


def test_pose_scores_name_the_pairs_fig1_was_not_measured_on(wolf, tmp_path):
    from albo.datasets import PairFiles
    from albo.io import save_mesh
    from albo_paper import reproduction
    from albo_paper.fig7 import PairOverlaps
    from albo_paper.figures import PoseMeasures
    from albo_paper.pair_measures import PairMeasures
    from albo_paper.plan import QUICK

    save_mesh(tmp_path / "wolf0.off", wolf)
    entry = PairFiles(
        "tosca", "wolf", "wolf0", tmp_path / "wolf0.off", tmp_path / "wolf0.off", "pose", 0, None
    )
    overlaps = PairOverlaps("wolf0", "pose (TOSCA)", "pose", False, {"LB": np.ones(3)})
    measured = PairMeasures(overlaps, PoseMeasures({"LB": 1.0}, None))
    plan = dataclasses.replace(QUICK, consensus_max_vertices=100)
    fig1, fig4, skipped = reproduction.pose_claim_scores([entry], [measured], plan)
    assert len(fig4) == 1 and fig4[0].scores == {"LB": 1.0} and not fig1
    assert skipped == [
        f"Fig. 1 (consensus) not measured on wolf0 → wolf0: "
        f"{wolf.n_vertices:,} vertices, above the plan's 100"
    ]


def test_heat_cli_and_library_share_one_default():
    import inspect

    from albo.cli import build_parser
    from albo.diffusion import heat_diffusion

    args = build_parser().parse_args(["heat", "m.off", "--source", "0", "--time", "1"])
    defaults = inspect.signature(heat_diffusion).parameters
    assert (args.method, args.steps) == (defaults["method"].default, defaults["steps"].default)


def test_unconverged_implicit_heat_warns_and_converged_does_not(wolf):
    from albo.diffusion import DiffusionWarning, heat_diffusion

    op = albo.laplacian(wolf)
    source = np.zeros(wolf.n_vertices)
    source[100] = 1.0 / op.mass.diagonal()[100]
    # t = 50 with one step is far from converged (the step-doubling estimate says so)
    with pytest.warns(DiffusionWarning, match="implicit Euler heat with 1 step"):
        coarse = heat_diffusion(op, source, 50.0, method="implicit", steps=1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DiffusionWarning)
        fine = heat_diffusion(op, source, 0.05, method="implicit", steps=200)
    assert np.all(np.isfinite(coarse)) and np.all(np.isfinite(fine))


def test_truncated_spectral_heat_warns_at_short_times(wolf):
    from albo.diffusion import DiffusionWarning, heat_diffusion

    op = albo.laplacian(wolf)
    spectrum = albo.eigen(op, k=20)
    source = np.zeros(wolf.n_vertices)
    source[100] = 1.0 / op.mass.diagonal()[100]
    with pytest.warns(DiffusionWarning, match="spectral heat with 20 eigenpairs"):
        heat_diffusion(op, source, 1e-3, spectrum=spectrum)
    # a smooth start lies in the basis: no warning
    smooth = spectrum.vectors[:, 3]
    with warnings.catch_warnings():
        warnings.simplefilter("error", DiffusionWarning)
        heat_diffusion(op, smooth, 1e-3, spectrum=spectrum)


@pytest.mark.parametrize("quiet", [False, True])
def test_reproduce_quiet_turns_its_progress_bars_off(tmp_path, monkeypatch, quiet):
    from albo_paper import reproduction

    seen = {}

    def run_reproduction(data, out, plan, *, progress):
        seen["progress"] = progress
        out.mkdir(parents=True)
        (out / "report.md").write_text("# report\n")
        return out / "report.md"

    monkeypatch.setattr(reproduction, "run_reproduction", run_reproduction)
    argv = ["reproduce", "--quick", "--out", str(tmp_path / "r")] + (["--quiet"] if quiet else [])
    assert main(argv) == 0
    assert seen["progress"] is not quiet
