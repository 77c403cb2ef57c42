"""The real-pair loop of albo reproduce on albo.batch (albo_paper.pair_batch)."""

from __future__ import annotations

import numpy as np

from albo.datasets import PairFiles
from albo_paper.pair_batch import HIT_WORK, measure_real_pairs, real_pair_batch
from albo_paper.pair_measures import PairCaches, PairSettings, measure_pair
from shapes import icosphere

SETTINGS = PairSettings(
    k=12, k_regions=12, hks_alphas=(10.0,), hit_samples=20, seed=0, consensus_max_vertices=0
)


def _write_off(path, vertices, faces):
    lines = ["OFF", f"{len(vertices)} {len(faces)} 0"]
    lines += [" ".join(map(repr, map(float, v))) for v in vertices]
    lines += ["3 " + " ".join(map(str, f)) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def test_pairs_of_a_null_file_that_needs_repair_are_measured_and_stored(tmp_path):
    # a benchmark null shape with a duplicate face: the task must not refuse it (its step
    # reads the file with repair, and the batch adds no load of its own before such a step)
    sphere = icosphere(2)
    null, deformed = tmp_path / "ball0.off", tmp_path / "ball1.off"
    _write_off(null, sphere.vertices, np.vstack([sphere.faces, sphere.faces[:1]]))
    _write_off(deformed, sphere.vertices * 1.5, sphere.faces)
    entry = PairFiles("tosca", "ball", "ball1", null, deformed, "pose", 0, None)
    cache = tmp_path / "cache"
    first = measure_real_pairs([entry], SETTINGS, hit=[True], cache_dir=cache, workers=0)
    again = measure_real_pairs([entry], SETTINGS, hit=[True], cache_dir=cache, workers=0)
    direct = measure_pair(entry.load(), SETTINGS, hit=True)
    for result in (first[0], again[0]):
        assert result.overlaps.row == "pose (TOSCA)" and result.pose is not None
        assert result.pose.agreement is None  # consensus_max_vertices = 0
        for label, values in direct.overlaps.overlaps.items():
            np.testing.assert_array_equal(result.overlaps.overlaps[label], values)
        assert result.pose.correlation == direct.pose.correlation
        for label, curve in direct.hit.curves.items():
            np.testing.assert_array_equal(result.hit.curves[label], curve)
    assert len(list(cache.glob("*.npz"))) == 1  # one task per null shape, stored once
    # started by the work of both files, a measured hit ratio weighing more
    sizes = null.stat().st_size + deformed.stat().st_size
    for hit, factor in [(True, HIT_WORK), (False, 1.0)]:
        assert real_pair_batch([entry], SETTINGS, hit=[hit]).tasks[0].weight == factor * sizes


def test_a_pair_measured_after_others_equals_a_fresh_one_and_reads_the_hit_spectra(tmp_path):
    # regions at k_regions = 12 on a pair with the hit ratio (k = 16) use the first 12
    # eigenpairs of its LB and ALB spectra: six spectra in all (LB, ALB, Kim on each shape)
    settings = PairSettings(
        k=16, k_regions=12, hks_alphas=(10.0,), hit_samples=20, seed=0, consensus_max_vertices=0
    )
    ball = icosphere(3)
    ellipsoid = ball.with_vertices(ball.vertices * [1.0, 1.6, 0.7])
    files = {}
    for name, mesh in [
        ("egg0", ellipsoid),
        ("egg1", ellipsoid.with_vertices(ellipsoid.vertices[:, [1, 0, 2]])),
    ]:
        files[name] = tmp_path / f"{name}.off"
        _write_off(files[name], mesh.vertices, mesh.faces)
    pair = PairFiles("tosca", "egg", "egg1", files["egg0"], files["egg1"], "pose", 0, None).load()
    fresh = PairCaches(settings)
    alone = measure_pair(pair, settings, hit=True, caches=fresh)
    assert fresh.hit.eigen_count + fresh.regions(hit=False).eigen_count == 6
    shared = PairCaches(settings)
    measure_pair(pair, settings, hit=False, caches=shared)  # the null's k = 12 spectra first
    after = measure_pair(pair, settings, hit=True, caches=shared)
    for label, values in alone.overlaps.overlaps.items():
        np.testing.assert_array_equal(after.overlaps.overlaps[label], values)
    assert after.pose.correlation == alone.pose.correlation
    for label, curve in alone.hit.curves.items():
        np.testing.assert_array_equal(after.hit.curves[label], curve)
