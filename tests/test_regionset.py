"""The one region-set type of both detectors: read-only arrays, one npz layout, old names."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

import albo
from albo.regions import RegionSet, consensus_segmentation, diffusion_mser


@lru_cache(maxsize=1)
def wolf_results():
    mesh = albo.datasets.sample("wolf")
    op = albo.laplacian(mesh)
    spectrum = albo.eigen(op, k=20)
    mser = diffusion_mser(spectrum, mesh, areas=op.mass)
    consensus = consensus_segmentation(spectrum, mesh, n_runs=4, areas=op.mass)
    return mesh, op, spectrum, mser, consensus


def handed_out_arrays(region_set: RegionSet, n_vertices: int):
    """Every array a region set hands out, by a description."""
    yield from ((f"regions[{i}]", r) for i, r in enumerate(region_set.regions))
    yield from ((f"values[{k}]", v) for k, v in region_set.values.items())
    yield from ((f"extras[{k}]", v) for k, v in region_set.extras.items())
    yield from ((f".{k}", getattr(region_set, k)) for k in (*region_set.values, *region_set.extras))
    yield from ((f"to_arrays[{k}]", v) for k, v in region_set.to_arrays().items())
    yield "to_labels", region_set.to_labels(n_vertices)


@pytest.mark.parametrize("detector", ["mser", "consensus"])
def test_every_array_a_region_set_hands_out_is_read_only(detector):
    mesh, *_, mser, consensus = wolf_results()
    region_set = mser if detector == "mser" else consensus
    assert region_set.detector == detector and len(region_set) > 0
    seen = 0
    for what, array in handed_out_arrays(region_set, mesh.n_vertices):
        assert isinstance(array, np.ndarray), what
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0  # noqa: B018 (the write must raise)
        seen += 1
    assert seen > len(region_set) + 4
    with pytest.raises(TypeError):
        region_set.values["level"] = np.zeros(len(region_set))


def test_both_detectors_share_one_layout_and_round_trip_through_npz(tmp_path):
    mesh, *_, mser, consensus = wolf_results()
    assert set(mser.values) == {"level", "area_fraction", "variation", "polarity"}
    assert set(consensus.extras) == {"labels", "objective"}
    for region_set in (mser, consensus):
        path = tmp_path / f"{region_set.detector}.npz"
        region_set.save(path)
        back = RegionSet.load(path)
        assert back.detector == region_set.detector and back.params == region_set.params
        assert all(
            np.array_equal(a, b) for a, b in zip(back.regions, region_set.regions, strict=True)
        )
        for name in (*region_set.values, *region_set.extras):
            np.testing.assert_array_equal(getattr(back, name), getattr(region_set, name))
        assert set(back.values) == set(region_set.values)


def test_arrays_without_params_and_detector_still_load():
    _, _, _, mser, _ = wolf_results()
    arrays = dict(mser.to_arrays("mser"))
    del arrays["mser_params"], arrays["mser_detector"]
    back = RegionSet.from_arrays(arrays, "mser")
    assert back.params == {} and back.detector == "" and len(back) == len(mser)


def test_to_labels_paints_the_smallest_region_on_top():
    region_set = RegionSet([np.arange(6), np.array([1, 2]), np.array([4])])
    np.testing.assert_array_equal(region_set.to_labels(8), [0, 1, 1, 0, 2, 0, -1, -1])


def test_values_need_one_entry_per_region():
    with pytest.raises(ValueError, match="one entry per region"):
        RegionSet([np.arange(3)], {"level": np.zeros(2)})


def test_options_are_keyword_only_and_the_old_names_are_gone():
    mesh, op, spectrum, mser, consensus = wolf_results()
    with pytest.raises(TypeError, match="positional"):
        diffusion_mser(spectrum, mesh, None, "vertex", areas=op.mass)
    with pytest.raises(TypeError, match="positional"):
        albo.regions.component_tree(mesh, mesh.vertices[:, 0], op.mass)
    with pytest.raises(TypeError, match="positional"):
        albo.batch.pipeline("alb", 30)
    with pytest.raises(TypeError, match="mass"):
        albo.regions.mser(mesh, mesh.vertices[:, 0], mass=op.mass)
    for name in ("Regions", "Segmentation"):
        assert not hasattr(albo.regions, name)
    assert not hasattr(mser, "vertices")
