"""The command line: help everywhere, version, `albo info` and its exit codes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import albo
from albo.cli import build_parser, main
from shapes import icosphere


def subcommands() -> list[str]:
    parser = build_parser()
    action = next(a for a in parser._actions if a.dest == "command")
    return sorted(action.choices)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert albo.__version__ in capsys.readouterr().out


@pytest.mark.parametrize("command", subcommands())
def test_every_subcommand_has_help(command, capsys):
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert f"albo {command}" in out and len(out.splitlines()) > 3


def test_info_on_bundled_horse(capsys):
    assert main(["info", "sample:horse"]) == 0
    out = capsys.readouterr().out
    for expected in [
        "vertices      19248",
        "faces         38492",
        "genus         0",
        "usable        yes",
    ]:
        assert expected in out


def test_info_unusable_mesh_exits_2(tmp_path, capsys):
    path = tmp_path / "dup.off"
    path.write_text("OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 2\n")
    assert main(["info", str(path)]) == 2
    out = capsys.readouterr().out
    assert "FATAL duplicate_faces" in out and "usable        no" in out
    assert main(["info", "--repair", str(path)]) == 0


def test_info_parse_error_exits_2_without_traceback(tmp_path):
    path = tmp_path / "bad.off"
    path.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    result = subprocess.run(
        [sys.executable, "-m", "albo", "info", str(path)], capture_output=True, text=True
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and "truncated" in result.stderr


def test_missing_file_exits_1(tmp_path, capsys):
    assert main(["info", str(tmp_path / "none.off")]) == 1
    assert "no such mesh file" in capsys.readouterr().err


@pytest.mark.parametrize("normalize_area", [False, True])
def test_lb_operator_file_carries_the_requested_curvature(tmp_path, wolf, normalize_area):
    from albo.curvature import principal_curvature
    from albo.operators import load_operator

    flags = ["--curvature-method", "reference"] + (["--normalize-area"] if normalize_area else [])
    outputs = {}
    for kind in ("lb", "alb"):
        outputs[kind] = tmp_path / f"{kind}.npz"
        command = ["operator", "sample:wolf", "--operator", kind, "-o", str(outputs[kind])]
        assert main(command + flags) == 0
    saved = load_operator(outputs["lb"]).curvature
    assert saved.method == "reference"
    # the reference estimator is dimensionless: scaling the mesh does not change it
    expected = principal_curvature(wolf, method="reference")
    np.testing.assert_allclose(saved.kmax, expected.kmax, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(saved.kmin, expected.kmin, rtol=1e-9, atol=1e-12)
    # the same curvature the anisotropic operator was built from with the same options
    np.testing.assert_allclose(saved.kmax, load_operator(outputs["alb"]).curvature.kmax)


def test_lb_operator_curvature_is_on_the_area_normalized_mesh(tmp_path, wolf):
    from albo.curvature import principal_curvature
    from albo.operators import load_operator

    output = tmp_path / "lb.npz"
    command = ["operator", "sample:wolf", "--operator", "lb", "--normalize-area", "-o"]
    assert main(command + [str(output)]) == 0
    saved = load_operator(output).curvature
    assert saved.method == "normal_cycle"
    # normal-cycle curvature is in 1/length: lengths / sqrt(area) → curvature × sqrt(area)
    expected = principal_curvature(wolf).kmax * np.sqrt(wolf.area)
    np.testing.assert_allclose(saved.kmax, expected, rtol=1e-9, atol=1e-9)


def test_demo_and_reproduce_explain_the_missing_viz_extra(tmp_path, monkeypatch, capsys):
    # None in sys.modules makes `import pyvista` raise ImportError, as when it is not installed
    monkeypatch.setitem(sys.modules, "pyvista", None)
    monkeypatch.setitem(sys.modules, "vtk", None)
    data = tmp_path / "data"  # one TOSCA pair, so that reproduce gets to its first figure
    data.mkdir()
    for pose in ("wolf0", "wolf1"):
        (data / f"{pose}.off").symlink_to(albo.datasets.sample_path("wolf"))
    commands = {
        "demo": ["demo", "--out", str(tmp_path / "demo")],
        "reproduce": ["reproduce", "--quick", "--data", str(data), "--out", str(tmp_path)],
    }
    messages = {}
    for name, command in commands.items():
        assert main(command) == 1
        captured = capsys.readouterr()
        assert "wrote" not in captured.out
        messages[name] = captured.err.splitlines()[-1]
    assert messages["demo"].startswith("albo demo: ")
    assert "pip install 'albo[viz]'" in messages["demo"]
    assert messages["reproduce"] == messages["demo"].replace("albo demo:", "albo reproduce:", 1)


# --- albo match -----------------------------------------------------------------------------


def test_match_recovers_a_vertex_permutation_and_reports_against_the_truth(tmp_path, wolf, capsys):
    permutation = np.random.default_rng(3).permutation(wolf.n_vertices)  # new i = old p[i]
    inverse = np.argsort(permutation)
    shuffled = albo.Mesh(wolf.vertices[permutation], inverse[wolf.faces])
    albo.save_mesh(tmp_path / "shuffled.off", shuffled)
    truth = tmp_path / "shuffled.labels"
    np.savetxt(truth, permutation + 1, fmt="%d")  # SHREC'10: 1-based null vertex per vertex
    output, ply = tmp_path / "matches.csv", tmp_path / "matches.ply"
    argv = ["match", "sample:wolf", str(tmp_path / "shuffled.off"), "--truth", str(truth)]
    argv += ["-k", "20", "-o", str(output), "--ply", str(ply)]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    table = np.loadtxt(output, delimiter=",", skiprows=1, dtype=np.int64)
    assert np.array_equal(table[:, 0], np.arange(wolf.n_vertices))
    exact = np.mean(table[:, 1] == permutation)
    assert exact > 0.99  # the same geometry: each vertex finds itself
    report = json.loads(printed[printed.index("{") : printed.index("}") + 1])
    assert report["exact_share"] == pytest.approx(exact)
    assert report["hit_ratio_1%"] == 1.0
    written = albo.load_mesh(ply)
    assert written.n_vertices == wolf.n_vertices


def test_match_carries_a_ref_truth_through_repair(tmp_path, wolf, capsys):
    """The truth refers to the files' vertices: with --repair it follows the index maps,
    and a _ref.txt may leave out its trailing vertices (no match), as KIDS files do."""
    n = wolf.n_vertices
    outside = wolf.vertices.max(axis=0) + 1.0
    # unreferenced vertices first and last: repair drops them, shifting every index by one
    stray = np.vstack([outside, wolf.vertices, outside + 1.0])
    albo.save_mesh(tmp_path / "target.off", albo.Mesh(stray, wolf.faces + 1))
    truth = tmp_path / "target_ref.txt"  # file vertex i + 2 ↔ wolf vertex i + 1 (1-based)
    pairs = np.column_stack([np.arange(2, n + 2), np.arange(1, n + 1)])  # the last left out
    np.savetxt(truth, pairs, fmt="%d")
    output = tmp_path / "matches.csv"
    argv = ["match", "sample:wolf", str(tmp_path / "target.off"), "--truth", str(truth)]
    assert main([*argv, "--repair", "-k", "20", "-o", str(output)]) == 0
    printed = capsys.readouterr().out
    report = json.loads(printed[printed.index("{") : printed.index("}") + 1])
    assert report["exact_share"] > 0.99 and report["hit_ratio_1%"] == 1.0
    assert len(np.loadtxt(output, delimiter=",", skiprows=1)) == n  # the repaired target


def test_match_refuses_an_identity_truth_between_different_vertex_counts(tmp_path, capsys):
    albo.save_mesh(tmp_path / "ico.off", icosphere(1))
    argv = ["match", "sample:wolf", str(tmp_path / "ico.off"), "--truth", "identity"]
    assert main(argv) == 1
    assert "one vertex order" in capsys.readouterr().err
