"""``albo match --method fmap``: outputs, evaluation against a truth, option forwarding."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import albo
from albo.cli import main


def shuffled_wolf(tmp_path, wolf):
    permutation = np.random.default_rng(7).permutation(wolf.n_vertices)  # new i = old p[i]
    shuffled = albo.Mesh(wolf.vertices[permutation], np.argsort(permutation)[wolf.faces])
    albo.save_mesh(tmp_path / "shuffled.off", shuffled)
    truth = tmp_path / "shuffled.labels"
    np.savetxt(truth, permutation + 1, fmt="%d")  # SHREC'10: 1-based null vertex per vertex
    return permutation, truth


def report(printed: str) -> dict:
    return json.loads(printed[printed.index("{") : printed.index("}") + 1])


@pytest.mark.parametrize("operator", ["lb", "alb"])
def test_fmap_recovers_a_vertex_permutation_and_writes_every_output(
    tmp_path, wolf, capsys, operator
):
    pytest.importorskip("potpourri3d")
    permutation, truth = shuffled_wolf(tmp_path, wolf)
    output = tmp_path / "map.csv"
    argv = ["match", "sample:wolf", str(tmp_path / "shuffled.off"), "--method", "fmap"]
    argv += ["--operator", operator, "--truth", str(truth), "-k", "60", "-o", str(output)]
    argv += ["--ply", str(tmp_path / "map.ply"), "--error-samples", "200"]
    assert main(argv) == 0
    summary = report(capsys.readouterr().out)
    table = np.loadtxt(output, delimiter=",", skiprows=1, dtype=np.int64)
    assert np.array_equal(table[:, 1], permutation)
    assert summary["exact_share"] == 1.0 and summary["mean_geodesic_error"] == 0.0
    assert "hit_ratio_1%" not in summary  # a descriptor-ranking measure, for nearest only
    with np.load(tmp_path / "map.npz") as saved:
        assert saved["matrix"].shape == (50, 50)  # k = 35, 15 ZoomOut steps
        params = json.loads(str(saved["params"]))
    assert params["zoomout"] == {"steps": 15, "step": 1, "samples": None}  # below 15,000²
    assert params["k_x"] == 50
    curve = np.loadtxt(tmp_path / "map_errors.csv", delimiter=",", skiprows=1)
    assert np.all(curve[:, 1] == 1.0)  # every error is 0
    assert albo.load_mesh(tmp_path / "map.ply").n_vertices == wolf.n_vertices


def test_fmap_forwards_only_the_options_given_and_renders(tmp_path, wolf, capsys):
    pytest.importorskip("pyvista")
    pytest.importorskip("potpourri3d")
    _, truth = shuffled_wolf(tmp_path, wolf)
    png = tmp_path / "map.png"
    argv = ["match", "sample:wolf", str(tmp_path / "shuffled.off"), "--method", "fmap"]
    argv += ["--operator", "lb", "-k", "30", "--size", "20", "--refine", "none"]
    argv += ["--truth", str(truth), "-o", str(tmp_path / "m.csv"), "--png", str(png)]
    argv += ["--error-samples", "100"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert str(png) in printed and str(tmp_path / "map_errors.png") in printed
    with np.load(tmp_path / "m.npz") as saved:
        assert saved["matrix"].shape == (20, 20)
        params = json.loads(str(saved["params"]))
    assert "zoomout" not in params
    assert png.stat().st_size > 0 and (tmp_path / "map_errors.png").stat().st_size > 0


def test_subsampled_zoomout_option(tmp_path, wolf, capsys):
    permutation, truth = shuffled_wolf(tmp_path, wolf)
    argv = ["match", "sample:wolf", str(tmp_path / "shuffled.off"), "--method", "fmap"]
    argv += ["--operator", "lb", "-k", "60", "--zoomout-samples", "600"]
    assert main(argv + ["-o", str(tmp_path / "m.csv")]) == 0
    table = np.loadtxt(tmp_path / "m.csv", delimiter=",", skiprows=1, dtype=np.int64)
    assert np.array_equal(table[:, 1], permutation)
    with np.load(tmp_path / "m.npz") as saved:
        assert json.loads(str(saved["params"]))["zoomout"]["samples"] == 600
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main(argv[:-1] + ["some", "-o", str(tmp_path / "m.csv")])
    assert "expected a positive integer, 'auto' or 'all'" in capsys.readouterr().err


def test_options_of_the_other_method_are_refused(tmp_path, capsys):
    argv = ["match", "sample:wolf", "sample:wolf", "--method", "fmap", "--kind", "wks"]
    assert main(argv + ["-o", str(tmp_path / "m.csv")]) == 1
    assert "--kind do(es) not apply to --method fmap" in capsys.readouterr().err
    argv = ["match", "sample:wolf", "sample:wolf", "--steps", "3"]
    assert main(argv + ["-o", str(tmp_path / "m.csv")]) == 1
    assert "--steps do(es) not apply to --method nearest" in capsys.readouterr().err


def test_too_few_eigenpairs_for_zoomout_is_a_clear_error(tmp_path, capsys):
    argv = ["match", "sample:wolf", "sample:wolf", "--method", "fmap", "-k", "40"]
    assert main(argv + ["-o", str(tmp_path / "m.csv")]) == 1
    error = capsys.readouterr().err  # issue 21 item 7: in the options' terms, before any work
    assert "needs at least --size 35 + --steps 15 = 50 eigenpairs" in error
    assert "got -k 40" in error and "raise -k to 50" in error
    argv += ["--size", "0"]
    assert main(argv + ["-o", str(tmp_path / "m.csv")]) == 1
    assert "--size must be ≥ 2" in capsys.readouterr().err


def test_help_states_the_library_defaults(capsys):
    from albo.descriptors import N_SCALES
    from albo.evaluation.geodesic import DEFAULT_SAMPLES
    from albo.matching import (
        DEFAULT_WEIGHTS,
        FULL_ZOOMOUT_UP_TO,
        LANDMARK_SIZE,
        LANDMARK_STEPS,
        ZOOMOUT_SAMPLES,
        ZOOMOUT_STEPS,
    )
    from albo.matching.fmap import DEFAULT_SIZE

    with pytest.raises(SystemExit):
        main(["match", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert f"functional map size k ({DEFAULT_SIZE}; {LANDMARK_SIZE} with --landmarks)" in text
    assert f"ZoomOut iterations ({ZOOMOUT_STEPS}; {LANDMARK_STEPS} with --landmarks)" in text
    pairs = math.isqrt(FULL_ZOOMOUT_UP_TO)
    assert f"all up to {pairs:,}² vertex pairs, {ZOOMOUT_SAMPLES} above" in text
    assert f"orientation term ({DEFAULT_WEIGHTS['orientation']:g};" in text
    assert f"geodesic error ({DEFAULT_SAMPLES})" in text
    assert f"WKS energies ({N_SCALES})" in text
