"""Experiment runners, the report and the reproduce/demo commands, on small shapes."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla

import albo
from albo import evaluation
from albo.descriptors import default_times, hks
from albo.pairs import ShapePair
from albo_paper import fig7, figures, report, spectra

K = 20  # eigenpairs: enough for φ10 and the GPS embedding, fast on wolf (4344 vertices)


@pytest.fixture(scope="module")
def cache() -> spectra.SpectrumCache:
    return spectra.SpectrumCache(K)


@pytest.fixture(scope="module")
def permuted_wolf(wolf):
    """wolf0 with its vertices in a random order, and the labels permuted → original."""
    order = np.random.default_rng(3).permutation(wolf.n_vertices)
    inverse = np.argsort(order)
    mesh = albo.Mesh(wolf.vertices[order], inverse[wolf.faces], name="wolf0-permuted")
    return mesh, order  # vertex i of mesh is vertex order[i] of wolf


def test_mesh_key_follows_content(wolf):
    same = albo.Mesh(wolf.vertices.copy(), wolf.faces.copy(), name="other name")
    assert spectra.mesh_key(same) == spectra.mesh_key(wolf)
    moved = wolf.vertices.copy()
    moved[0, 0] += 1e-9
    assert spectra.mesh_key(wolf.with_vertices(moved)) != spectra.mesh_key(wolf)


def test_cache_computes_once_and_truncates(wolf):
    cache = spectra.SpectrumCache(K)
    first = cache.spectrum(wolf, spectra.LB)
    assert cache.spectrum(wolf, spectra.LB) is first and cache.eigen_count == 1
    head = cache.spectrum(wolf, spectra.LB, k=8)
    assert cache.eigen_count == 1 and head.k == 8
    np.testing.assert_array_equal(head.values, first.values[:8])
    cache.forget(wolf)
    cache.spectrum(wolf, spectra.LB, k=5)
    assert cache.eigen_count == 2


def test_cache_keeps_the_hks_of_its_spectrum(wolf):
    cache = spectra.SpectrumCache(K)
    times, signature = cache.hks(wolf, spectra.ALB)
    spectrum = cache.spectrum(wolf, spectra.ALB)
    np.testing.assert_array_equal(times, default_times(spectrum))
    np.testing.assert_array_equal(signature, hks(spectrum, times=times))
    assert cache.hks(wolf, spectra.ALB)[1] is signature and cache.eigen_count == 1
    # a larger spectrum replaces the cached one: the signature follows it
    cache.spectrum(wolf, spectra.ALB, k=K + 4)
    assert cache.hks(wolf, spectra.ALB)[1] is not signature
    cache.forget(wolf)
    assert cache.hks(wolf, spectra.ALB)[1] is not signature and cache.eigen_count == 3


def test_cache_fingerprints_each_mesh_object_once(wolf, monkeypatch):
    fingerprinted = []
    original_mesh_key = spectra.mesh_key

    def counting_mesh_key(mesh):
        fingerprinted.append(mesh)
        return original_mesh_key(mesh)

    monkeypatch.setattr(spectra, "mesh_key", counting_mesh_key)
    cache = spectra.SpectrumCache(K)
    first = cache.spectrum(wolf, spectra.LB, k=5)  # spectrum → operator: both need the key
    cache.spectrum(wolf, spectra.LB, k=5)
    cache.operator(wolf, spectra.LB)
    assert len(fingerprinted) == 1
    # a different object with the same content is fingerprinted once and shares the entry
    same = albo.Mesh(wolf.vertices.copy(), wolf.faces.copy(), name="copy")
    assert cache.spectrum(same, spectra.LB, k=5) is first and cache.eigen_count == 1
    cache.spectrum(same, spectra.LB, k=5)
    assert len(fingerprinted) == 2 and fingerprinted[1] is same


def test_operator_spec_labels_and_validation():
    assert spectra.LB.label == "LB"
    assert spectra.ALB.label == "ALB α=10"
    assert spectra.OperatorSpec("alb", 10.0, "cross").label == "ALB α=10 cross"
    assert spectra.KIM.label == "Kim α=10"
    with pytest.raises(ValueError, match="operator kind"):
        spectra.OperatorSpec("cot")


def test_fig2_shows_kmax(wolf, cache):
    panels = figures.fig2_curvature([wolf], cache)
    np.testing.assert_array_equal(panels.fields[0], albo.principal_curvature(wolf).kmax)
    low, high = panels.clim[0]
    share_inside = np.mean((panels.fields[0] >= low) & (panels.fields[0] <= high))
    assert 0.85 < share_inside < 0.95  # 5th to 95th percentile


def test_fig4_eigenfunction_is_preserved_under_vertex_permutation(wolf, permuted_wolf, cache):
    mesh_b, order = permuted_wolf
    panels = figures.fig4_eigenfunction(wolf, mesh_b, cache, truth_b=order, index=10)
    assert [m is wolf for m in panels.meshes] == [True, False, True, False]
    for label in ("LB", "ALB α=10"):
        key = f"{label}: {figures.POSE_CORRELATION}"
        assert panels.numbers[key] == pytest.approx(1.0, abs=1e-6)
    lb_a, lb_b = panels.fields[0], panels.fields[1]
    np.testing.assert_allclose(lb_b, lb_a[order], atol=1e-6 * np.abs(lb_a).max())  # sign aligned
    with pytest.raises(ValueError, match="needs k > 30"):
        figures.fig4_eigenfunction(wolf, mesh_b, cache, index=30)


@pytest.mark.filterwarnings("ignore::albo.diffusion.DiffusionWarning")  # few steps on purpose
def test_fig3_matches_an_independent_implicit_euler(wolf, cache):
    pytest.importorskip("albo.diffusion")
    panels = figures.fig3_heat(wolf, cache, steps=4)
    source = figures.top_centre_vertex(wolf)
    # oracle for the isotropic panel: (M + (t/4) S)^-1 M repeated 4 times, with libigl's operators
    igl = pytest.importorskip("igl")
    stiffness = -igl.cotmatrix(wolf.vertices, wolf.faces)
    mass = igl.massmatrix(wolf.vertices, wolf.faces, igl.MASSMATRIX_TYPE_VORONOI)
    sigma = 2 * wolf.edge_lengths.mean()
    u = np.exp(-0.5 * (np.linalg.norm(wolf.vertices - wolf.vertices[source], axis=1) / sigma) ** 2)
    step = sla.factorized(
        sp.csc_matrix(mass + (figures.PAPER_HEAT_TIME * wolf.area / 4) * stiffness)
    )
    for _ in range(4):
        u = step(mass @ u)
    np.testing.assert_allclose(panels.fields[1], u / u.max(), atol=1e-6)
    for field in panels.fields:
        assert field.max() == pytest.approx(1.0) and field.min() >= -1e-9
    assert not np.allclose(panels.fields[0], panels.fields[2], atol=1e-3)  # pairings differ
    assert set(panels.numbers) == {
        f"{t}: area share with u ≥ ½ max" for t in ("ALB α=10", "LB", "ALB α=10 cross")
    }


def test_top_centre_vertex_is_on_the_back(wolf):
    vertex = wolf.vertices[figures.top_centre_vertex(wolf)]
    low, high = wolf.vertices.min(axis=0), wolf.vertices.max(axis=0)
    assert vertex[2] > low[2] + 0.7 * (high[2] - low[2])
    assert abs(vertex[1] - (low[1] + high[1]) / 2) < 0.25 * (high[1] - low[1])


def test_regions_to_labels_paints_smaller_regions_on_top():
    regions = [np.arange(10), np.arange(3, 6), np.array([8])]
    labels = figures.regions_to_labels(regions, 12)
    np.testing.assert_array_equal(labels, [0, 0, 0, 1, 1, 1, 0, 0, 2, 0, -1, -1])


def test_match_labels_undoes_a_permutation_of_labels():
    rng = np.random.default_rng(0)
    labels_a = rng.integers(0, 5, size=200)
    correspondence = rng.permutation(200)
    renamed = np.array([3, 0, 4, 1, 2])
    labels_b = renamed[labels_a[correspondence]]
    labels_b[:7] = -1
    matched = evaluation.match_labels(labels_a, labels_b, correspondence, np.ones(200))
    np.testing.assert_array_equal(matched[7:], labels_a[correspondence][7:])
    assert np.all(matched[:7] == -1)
    # a B label with no counterpart gets a fresh number after A's
    labels_b[7] = 9
    assert evaluation.match_labels(labels_a, labels_b, correspondence, np.ones(200))[7] >= 5


def test_fig1_consensus_on_identical_poses_agrees_everywhere(wolf, cache):
    twin = albo.Mesh(wolf.vertices, wolf.faces, name="twin")
    panels = figures.fig1_consensus(wolf, twin, np.arange(wolf.n_vertices), cache)
    assert panels.kind == "labels" and len(panels.fields) == 4
    for label in ("LB", "ALB α=10"):
        share = panels.numbers[f"{label}: {figures.POSE_AGREEMENT}"]
        assert share == pytest.approx(1.0)
    np.testing.assert_array_equal(panels.fields[0], panels.fields[1])


def _stub_detector(offset: int):
    """Regions = two fixed index blocks on null shapes, shifted by ``offset`` on others."""

    def detect(mesh, cache, spec):
        shift = 0 if mesh.name == "wolf0" else offset
        blocks = [np.arange(0, 400) + shift, np.arange(1000, 1600) + shift]
        return albo.regions.RegionSet(blocks, {"level": np.zeros(2)}, detector="stub")

    return detect


def _pair(wolf, deformed, truth, kind, synthetic):
    return ShapePair(wolf, deformed, truth, kind, 1, synthetic, "TOSCA")


def test_fig7_repeatability_rows_real_and_synthetic_apart(wolf, cache):
    twin = albo.Mesh(wolf.vertices, wolf.faces, name="twin")
    identity = np.arange(wolf.n_vertices)
    pairs = [_pair(wolf, twin, identity, "pose", False), _pair(wolf, twin, identity, "noise", True)]
    result = fig7.fig7_repeatability(pairs, cache, specs=(spectra.LB,), detector=_stub_detector(0))
    assert set(result.rows) == {"pose (TOSCA)", "noise (synthetic, from TOSCA)"}
    assert set(result.average) == {"real", "synthetic"}
    for row in result.rows.values():
        curve = row.curves["LB"]
        assert curve[0] == 100.0 and curve[-2] == 100.0  # identical regions: overlap 1 > 0.99
        assert row.regions["LB"] == 2.0
    disjoint = fig7.fig7_repeatability(
        pairs[:1], cache, specs=(spectra.LB,), detector=_stub_detector(2000)
    )
    assert np.all(disjoint.rows["pose (TOSCA)"].curves["LB"] == 0.0)


def test_fig7_repeatability_with_mser_on_identical_shapes(wolf, cache):
    twin = albo.Mesh(wolf.vertices, wolf.faces, name="twin")
    pairs = [_pair(wolf, twin, np.arange(wolf.n_vertices), "pose", False)]
    result = fig7.fig7_repeatability(pairs, cache, specs=(spectra.LB, spectra.ALB))
    for label in ("LB", "ALB α=10"):
        row = result.rows["pose (TOSCA)"]
        assert row.regions[label] > 0
        assert row.curves[label][99] == 100.0  # every region overlaps its twin by 1


def test_fig7_hit_ratio_perfect_on_a_permuted_copy(wolf, permuted_wolf, cache):
    pytest.importorskip("albo.descriptors")
    mesh_b, order = permuted_wolf
    pair = ShapePair(wolf, mesh_b, order, "pose")
    hit = fig7.fig7_hit_ratio(pair, cache, alphas=(10.0,), n_samples=40)
    assert set(hit.curves) == {"isotropic HKS", "anisotropic HKS α=10"}
    for curve in hit.curves.values():
        assert curve[0] == pytest.approx(1.0)  # the true match ranks first
        assert np.all(np.diff(curve) >= 0)


def _fake_repeatability(gain_alb: float, gain_kim: float) -> dict:
    thresholds = np.linspace(0, 1, 101)
    base = 100 * (1 - thresholds)
    curves = {"LB": base, "ALB α=10": base + gain_alb, "Kim α=10": base + gain_kim}
    row = fig7.RepeatabilityRow(False, "isometry", 5, curves, dict.fromkeys(curves, 12.0))
    synthetic = dataclasses.replace(row, synthetic=True, kind="holes")
    return fig7.Repeatability(
        thresholds,
        {"isometry (SHREC'10)": row, "holes (synthetic, from 0003.null.0)": synthetic},
        {"real": curves, "synthetic": curves},
        tuple(curves),
        (),
    )


def _fake_hit(gain: float) -> fig7.HitRatio:
    fractions = np.linspace(0, 0.01, 41)
    iso = np.linspace(0.2, 0.6, 41)
    return fig7.HitRatio(
        fractions,
        {"isotropic HKS": iso, "anisotropic HKS α=10": iso + gain / 100},
        100,
        "michael0",
        "michael1",
    )


def test_report_states_the_numbers(tmp_path):
    path = report.write_report(
        tmp_path / "report.md",
        "test run",
        {"mode": "test"},
        repeatability=_fake_repeatability(15.0, 12.0),
        hit=_fake_hit(2.0),
    )
    text = path.read_text()
    assert "SYNTHETIC deformations" in text
    assert "| holes (synthetic, from 0003.null.0) | 5 |" in text
    # repeatability at overlaps 0.5 and 0.75 for the three operators
    assert "LB @0.5 | ALB α=10 @0.5 | Kim α=10 @0.5 | LB @0.75" in text
    assert "| isometry (SHREC'10) | 5 | 50.0 | 65.0 | 62.0 | 25.0 | 40.0 | 37.0 |" in text
    # hit ratio at 0.25 %, 0.5 %, 1 %
    assert "hit @ 0.25 % | hit @ 0.5 % | hit @ 1 %" in text
    assert "| isotropic HKS | 30.0 | 40.0 | 60.0 |" in text


def test_write_curve_csv(tmp_path):
    x = np.array([0.0, 0.5, 1.0])
    path = report.write_curve_csv(tmp_path / "c.csv", "overlap", x, {"LB": x * 2, "ALB": x})
    lines = path.read_text().splitlines()
    assert lines[0] == "overlap,LB,ALB" and lines[2] == "0.5,1.0,0.5"
    with pytest.raises(ValueError, match="shape"):
        report.write_curve_csv(tmp_path / "d.csv", "x", x, {"bad": x[:2]})


def test_demo_figures_on_wolf_are_rendered(wolf, cache, tmp_path):
    pytest.importorskip("pyvista")
    image = pytest.importorskip("matplotlib.image")
    from albo_paper.reproduction import render_figure

    for panels in (figures.fig2_curvature([wolf], cache), figures.fig6_mser(wolf, cache)):
        rgb = image.imread(str(render_figure(panels, tmp_path)))[..., :3]
        shape = np.any(rgb < 0.97, axis=-1)
        assert 0.05 < shape.mean() < 0.9
        assert len(np.unique(np.round(rgb[shape] * 255), axis=0)) > 10


def test_real_pairs_follow_the_plan_limits(tmp_path):
    from types import SimpleNamespace

    from albo.io import save_mesh
    from albo_paper import plan as reproduction
    from shapes import icosphere

    small, large = tmp_path / "small.off", tmp_path / "large.off"
    save_mesh(small, icosphere(1))
    save_mesh(large, icosphere(3))

    def entry(dataset, strength, path=small, shape_class="a"):
        return SimpleNamespace(
            dataset=dataset,
            shape_class=shape_class,
            strength=strength,
            null_path=small,
            deformed_path=path,
        )

    entries = [entry("tosca", 0), entry("shrec10", 1), entry("shrec10", 3), entry("kids", 1)]
    entries.append(entry("shrec10", 1, path=large, shape_class="b"))
    plan = dataclasses.replace(
        reproduction.QUICK, max_vertices=100, real_strengths=(1,), real_per_dataset=None
    )
    assert reproduction.select_real(entries, plan) == [entries[0], entries[1], entries[3]]
    only = dataclasses.replace(plan, real_datasets=("shrec10",))
    assert reproduction.select_real(entries, only) == [entries[1]]
    assert set(reproduction.PLANS) == {"full", "quick"}


def test_commands_are_registered():
    from albo.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["reproduce", "--quick", "--data", "x", "--out", "y"])
    assert args.quick and args.data == "x" and args.out == "y"
    assert parser.parse_args(["demo"]).out == "out"


def test_reproduce_end_to_end_on_a_tiny_collection(wolf, tmp_path):
    pytest.importorskip("pyvista")
    import json

    from albo.factorization import available_backends
    from tiny_reproduction import RECORDED, run_tiny

    numbers = run_tiny(wolf, tmp_path)
    # the numbers recorded from the code before the reproduction was refactored, bit for bit;
    # they were recorded with CHOLMOD (scikit-sparse): another backend agrees to rounding only
    if "cholmod" in available_backends():
        assert numbers == json.loads(RECORDED.read_text(encoding="utf-8"))
    # a second run finds every figure and pair in the batch cache: nothing is recomputed,
    # and the numbers are the same bit for bit
    cache = tmp_path / "out" / "cache"
    stored = {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npz")}
    assert len(stored) == 5  # three figure groups, the real pair, the synthetic pair
    assert run_tiny(wolf, tmp_path) == numbers
    assert {p.name: p.stat().st_mtime_ns for p in cache.glob("*.npz")} == stored
    text = (tmp_path / "out" / "report.md").read_text()
    assert "Fig. 7 left skipped: no ground-truth pair michael0 → michael1" in text
    # one real pair: inconclusive by rule, however the operators compare
    assert "- **INCONCLUSIVE** (real shapes, all pairs; 1 pairs)" in text
    assert "- **INCONCLUSIVE** (SYNTHETIC deformations, all pairs; 1 pairs)" in text
    assert "fewer than 6 pairs: inconclusive by rule" in text
    assert "| pose (TOSCA) | 1 |" in text and "| noise (synthetic, from wolf0) | 1 |" in text
    # a rigid motion changes nothing intrinsic: LB's φ10 correlates perfectly across the poses
    assert re.search(r"- LB: \|correlation\| of the eigenfunction across poses: 1(\.0*)?\n", text)
    written = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"fig1.png", "fig2.png", "fig3.png", "fig4.png", "fig6.png"} <= written
    assert {"fig7_right_average_real.csv", "fig7_middle_alb_per_type.png"} <= written


def test_demo_without_the_viz_extra_says_how_to_install_it(monkeypatch, tmp_path, capsys):
    import sys

    from albo.cli import main

    monkeypatch.setitem(sys.modules, "pyvista", None)
    assert main(["demo", "--out", str(tmp_path)]) == 1
    assert "pip install 'albo[viz]'" in capsys.readouterr().err
