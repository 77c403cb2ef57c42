"""Functional maps against pyFM 1.3 (same eigenpairs, same descriptors, same energy)."""

from __future__ import annotations

import numpy as np
import pytest

import albo
from albo.matching import (
    farthest_point_sampling,
    fmap_from_pointwise,
    functional_map,
    map_energy,
    pointwise_map,
    spectral_shape,
    zoomout,
    zoomout_samples,
)
from albo.matching.terms import normalize_descriptors

pyFM = pytest.importorskip("pyFM")
from pyFM.functional import FunctionalMapping  # noqa: E402
from pyFM.mesh import TriMesh  # noqa: E402
from pyFM.optimize import energy_and_grad_std  # noqa: E402
from pyFM.optimize.weights import canonical_taus, resolvent_mask  # noqa: E402

K = 20
K_CLOSE = 10
EIGENPAIRS = 40
TIGHT = {"factr": 10, "pgtol": 1e-12}


def permuted(mesh: albo.Mesh, seed: int, noise: float = 0.0) -> tuple[albo.Mesh, np.ndarray]:
    """A copy with shuffled vertices (new i = old p[i]), optionally jittered; returns p."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(mesh.n_vertices)
    vertices = mesh.vertices[order]
    if noise:
        vertices = vertices + noise * np.mean(mesh.edge_lengths) * rng.standard_normal(
            vertices.shape
        )
    return albo.Mesh(vertices, np.argsort(order)[mesh.faces], name="permuted"), order


def shapes_and_descriptors(source: albo.Mesh, target: albo.Mesh):
    """LB eigenbases and M-normalized WKS (30 energies, every 3rd kept) of both shapes."""
    x = spectral_shape(source, albo.laplacian(source), EIGENPAIRS)
    y = spectral_shape(target, albo.laplacian(target), EIGENPAIRS)
    descriptors = [
        normalize_descriptors(s, albo.wks(s.spectrum, n_energies=30)[:, ::3]) for s in (x, y)
    ]
    return x, y, *descriptors


def pyfm_model(x, y, desc_x, desc_y) -> FunctionalMapping:
    """pyFM's model fed albo's eigenpairs, mass matrices and descriptors."""
    meshes = []
    for shape in (x, y):
        mesh = TriMesh(np.array(shape.mesh.vertices), np.array(shape.mesh.faces))
        mesh.mass = shape.mass
        mesh.eigenvalues = np.array(shape.spectrum.values)
        mesh.eigenvectors = np.array(shape.spectrum.vectors)
        meshes.append(mesh)
    model = FunctionalMapping(*meshes)
    model.descr1, model.descr2 = desc_x.copy(), desc_y.copy()
    return model


def pyfm_energy(x, y, desc_x, desc_y, weights: dict, k: int):
    """pyFM's own energy_and_grad_std with the arguments its fit() builds."""
    model = pyfm_model(x, y, desc_x, desc_y)
    w = np.array([weights["w_descr"], weights["w_lap"], weights["w_dcomm"], weights["w_orient"]])
    w = w / w.sum()
    reduced = model.mesh1.project(model.descr1, k=k), model.mesh2.project(model.descr2, k=k)
    model._set_k(k)
    operators = model._compute_descr_op()
    orientation = model._compute_orientation_op() if w[3] > 0 else []
    mask = resolvent_mask(model.mesh1.eigenvalues[:k], model.mesh2.eigenvalues[:k])
    taus = canonical_taus(*reduced, operators, orientation, mask)
    args = (*(w / np.array(taus)), *reduced, operators, orientation, mask)
    return lambda matrix: energy_and_grad_std(matrix.ravel(), *args)


@pytest.fixture(scope="module")
def wolf_pair(wolf):
    """wolf0 and a jittered, vertex-permuted copy: a near-isometric pair with a known map."""
    target, _ = permuted(wolf, seed=5, noise=0.05)
    return shapes_and_descriptors(wolf, target)


def albo_weights(weights: dict) -> dict:
    return {
        "descriptor_weight": weights["w_descr"],
        "laplacian_weight": weights["w_lap"],
        "commutativity_weight": weights["w_dcomm"],
        "orientation_weight": weights["w_orient"],
    }


# a well-conditioned setting (Hessian condition ~10³): pyFM's tight L-BFGS-B gets within 1e-6
WELL_POSED = {"w_descr": 1.0, "w_lap": 1.0, "w_dcomm": 1.0, "w_orient": 1.0}
# the benchmark setting with and without the orientation term
BENCHMARK = {"w_descr": 1.0, "w_lap": 1e-2, "w_dcomm": 0.1, "w_orient": 1.0}
NO_ORIENTATION = {"w_descr": 1.0, "w_lap": 1e-2, "w_dcomm": 0.1, "w_orient": 0.0}


def check_against_pyfm(x, y, desc_x, desc_y, weights, *, close: bool, k: int = K):
    """albo's map vs pyFM's fit at tight and at default tolerances; returns the difference.

    pyFM's L-BFGS-B stops when the energy decrease falls below factr·ε in absolute terms
    (its energies are ≪ 1), which leaves its map ~1e-6 (relative) from the minimizer at
    k = 15–20 even with factr = 10; the ≤ 1e-6 comparison is made at k = 10, and at every
    k albo's map is checked to be a stationary point of pyFM's own energy.
    """
    ours = functional_map(x, y, desc_x, desc_y, k_x=k, **albo_weights(weights))
    tight = pyfm_model(x, y, desc_x, desc_y)
    tight.fit(K=(k, k), **weights, **TIGHT)
    default = pyfm_model(x, y, desc_x, desc_y)
    default.fit(K=(k, k), **weights)
    energy = pyfm_energy(x, y, desc_x, desc_y, weights, k)
    ours_energy, ours_gradient = energy(ours.matrix)
    # albo's map is a stationary point of pyFM's own energy, and never above pyFM's fits
    assert np.abs(ours_gradient).max() < 1e-12
    assert ours_energy <= energy(tight.FM_12)[0] <= energy(default.FM_12)[0]
    assert ours.params["energy"] == pytest.approx(ours_energy, rel=1e-10)
    difference = np.linalg.norm(ours.matrix - tight.FM_12) / np.linalg.norm(tight.FM_12)
    if close:
        assert difference <= 1e-6
        agree = np.mean(pointwise_map(ours, x, y) == tight.get_p2p())
        assert agree >= 0.999
    return difference


def test_functional_map_equals_pyfm_on_a_permuted_jittered_copy(wolf_pair):
    check_against_pyfm(*wolf_pair, WELL_POSED, close=True, k=K_CLOSE)
    check_against_pyfm(*wolf_pair, WELL_POSED, close=False)


@pytest.mark.parametrize("weights", [BENCHMARK, NO_ORIENTATION], ids=["orient", "no-orient"])
def test_functional_map_is_the_minimizer_pyfm_approaches(wolf_pair, weights):
    """In the ill-conditioned benchmark settings pyFM stops early: albo's energy is lower."""
    check_against_pyfm(*wolf_pair, weights, close=False)


def test_functional_map_equals_pyfm_on_two_poses(shared_data):
    poses = [albo.load_mesh(shared_data / "tosca" / f"wolf{i}.off") for i in (0, 1)]
    pair = shapes_and_descriptors(*poses)
    check_against_pyfm(*pair, WELL_POSED, close=True, k=K_CLOSE)
    check_against_pyfm(*pair, BENCHMARK, close=False)


def test_lbfgs_and_exact_solvers_agree(wolf_pair):
    exact = functional_map(*wolf_pair, k_x=K, **albo_weights(WELL_POSED), solver="exact")
    lbfgs = functional_map(*wolf_pair, k_x=K, **albo_weights(WELL_POSED), solver="lbfgs")
    assert exact.params["solver"] == "exact" and lbfgs.params["solver"] == "lbfgs"
    assert lbfgs.params["energy"] >= exact.params["energy"]
    assert np.linalg.norm(lbfgs.matrix - exact.matrix) <= 1e-5 * np.linalg.norm(exact.matrix)


def test_difference_mask_matches_pyfm_plain_eigenvalue_term(wolf_pair):
    x, y, desc_x, desc_y = wolf_pair
    ours = functional_map(
        x, y, desc_x, desc_y, k_x=K, mask="difference", **albo_weights(WELL_POSED)
    )
    model = pyfm_model(x, y, desc_x, desc_y)
    model.fit(K=(K, K), **WELL_POSED, use_resolvent_laplacian=False, **TIGHT)
    energy = map_energy(x, y, desc_x, desc_y, k_x=K, mask="difference", **albo_weights(WELL_POSED))
    assert ours.params["energy"] <= energy.value(model.FM_12)
    assert np.linalg.norm(ours.matrix - model.FM_12) <= 1e-5 * np.linalg.norm(model.FM_12)


def test_rectangular_map_and_weight_scale_invariance(wolf_pair):
    x, y, desc_x, desc_y = wolf_pair
    weights = albo_weights(BENCHMARK)
    ours = functional_map(x, y, desc_x, desc_y, k_x=K, k_y=K + 5, **weights)
    assert ours.matrix.shape == (K + 5, K)
    scaled = functional_map(
        x, y, desc_x, desc_y, k_x=K, k_y=K + 5, **{k: 10 * v for k, v in weights.items()}
    )
    np.testing.assert_allclose(scaled.matrix, ours.matrix, rtol=0, atol=1e-10)


def test_zoomout_equals_pyfm_zoomout(wolf_pair):
    from pyFM.refine.zoomout import zoomout_refine

    x, y, desc_x, desc_y = wolf_pair
    initial = functional_map(x, y, desc_x, desc_y, k_x=K, **albo_weights(BENCHMARK))
    refined = zoomout(initial, x, y, steps=10)
    assert refined.matrix.shape == (K + 10, K + 10)
    theirs = zoomout_refine(
        initial.matrix, np.array(x.spectrum.vectors), np.array(y.spectrum.vectors), nit=10,
        A2=y.mass,
    )  # fmt: skip
    np.testing.assert_allclose(refined.matrix, theirs, atol=1e-10)
    assert refined.params["zoomout"] == {"steps": 10, "step": 1, "samples": None}


def test_subsampled_zoomout_equals_pyfm_on_the_same_samples(wolf_pair):
    from pyFM.refine.zoomout import zoomout_refine

    x, y, desc_x, desc_y = wolf_pair
    initial = functional_map(x, y, desc_x, desc_y, k_x=K, **albo_weights(BENCHMARK))
    refined = zoomout(initial, x, y, steps=10, samples=500)
    subsample = zoomout_samples(x.mesh, y.mesh, 500)
    assert [len(s) for s in subsample] == [500, 500]
    assert all(len(np.unique(s)) == 500 for s in subsample)
    theirs = zoomout_refine(
        initial.matrix, np.array(x.spectrum.vectors), np.array(y.spectrum.vectors), nit=10,
        subsample=subsample,
    )  # fmt: skip
    np.testing.assert_allclose(refined.matrix, theirs, atol=1e-10)
    assert not np.allclose(refined.matrix, zoomout(initial, x, y, steps=10).matrix, atol=1e-3)
    assert refined.params["zoomout"] == {"steps": 10, "step": 1, "samples": 500}


def test_zoomout_samples_are_deterministic_farthest_points(wolf):
    first = zoomout_samples(wolf, wolf, 300)
    again = zoomout_samples(wolf, wolf, 300)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    # farthest point sampling: every vertex is nearer a sample than the samples are apart
    samples = wolf.vertices[first[0]]
    gaps = np.linalg.norm(samples[:, None] - samples[None], axis=-1)
    np.fill_diagonal(gaps, np.inf)
    from scipy.spatial import cKDTree

    covering = cKDTree(samples).query(wolf.vertices)[0].max()
    assert covering <= gaps.min(axis=1).max() + 1e-12
    # the same points on a reordered copy (new vertex i = old order[i])
    shuffled, order = permuted(wolf, seed=3)
    _, on_copy = zoomout_samples(wolf, shuffled, 300)
    assert np.array_equal(np.sort(order[on_copy]), np.sort(first[0]))
    every = zoomout_samples(wolf, wolf, wolf.n_vertices + 1)[0]
    assert np.array_equal(every, np.arange(wolf.n_vertices))
    with pytest.raises(ValueError, match="samples"):
        zoomout_samples(wolf, wolf, 0)
    assert farthest_point_sampling(wolf, 3, first=17)[0] == 17
    with pytest.raises(ValueError, match="not a vertex of a face"):
        farthest_point_sampling(wolf, 3, first=wolf.n_vertices)


@pytest.mark.parametrize("kind", ["lb", "alb"])
def test_zoomout_recovers_a_vertex_permutation_exactly(wolf, kind):
    target, order = permuted(wolf, seed=11)
    build = albo.laplacian if kind == "lb" else albo.anisotropic_laplacian
    x = spectral_shape(wolf, build(wolf), EIGENPAIRS)
    y = spectral_shape(target, build(target), EIGENPAIRS)
    desc_x, desc_y = (albo.wks(s.spectrum, n_energies=30)[:, ::3] for s in (x, y))
    initial = functional_map(x, y, desc_x, desc_y, k_x=K)
    refined = zoomout(initial, x, y, steps=15)
    assert np.array_equal(pointwise_map(refined, x, y), order)
    # on farthest-point samples the iterations see no exact pairs, the final map is exact
    subsampled = zoomout(initial, x, y, steps=15, samples=800)
    assert np.array_equal(pointwise_map(subsampled, x, y), order)


def test_pointwise_and_functional_maps_round_trip(wolf):
    target, order = permuted(wolf, seed=2)
    x = spectral_shape(wolf, albo.laplacian(wolf), 30)
    y = spectral_shape(target, albo.laplacian(target), 30)
    fmap = fmap_from_pointwise(order, x, y, k_x=30)
    # an isometry's functional map is orthogonal (eigenvectors are equal up to sign)
    np.testing.assert_allclose(fmap.matrix @ fmap.matrix.T, np.eye(30), atol=1e-6)
    assert np.array_equal(pointwise_map(fmap, x, y), order)


def test_bad_inputs_are_refused(wolf_pair, wolf):
    x, y, desc_x, desc_y = wolf_pair
    with pytest.raises(ValueError, match="compute more eigenpairs"):
        functional_map(x, y, desc_x, desc_y, k_x=EIGENPAIRS + 1)
    with pytest.raises(ValueError, match="same descriptors"):
        functional_map(x, y, desc_x, desc_y[:, :-1], k_x=K)
    with pytest.raises(ValueError, match="NaN"):
        functional_map(x, y, np.where(desc_x > 0, np.nan, desc_x), desc_y, k_x=K)
    with pytest.raises(ValueError, match="weights"):
        functional_map(x, y, desc_x, desc_y, k_x=K, descriptor_weight=-1.0)
    with pytest.raises(ValueError, match="solver"):
        functional_map(x, y, desc_x, desc_y, k_x=K, solver="newton")
    with pytest.raises(ValueError, match="point map"):
        fmap_from_pointwise(np.zeros(3, dtype=int), x, y, k_x=K)
    two = albo.Mesh(
        np.vstack([wolf.vertices, wolf.vertices + 100.0]),
        np.vstack([wolf.faces, wolf.faces + wolf.n_vertices]),
    )
    with pytest.warns(albo.spectrum.SpectrumWarning):
        split = spectral_shape(two, albo.laplacian(two), 10)
    descriptors = np.ones((two.n_vertices, 2))
    with pytest.raises(ValueError, match="connected"):
        functional_map(split, split, descriptors, descriptors, k_x=5)


def test_match_fmap_refuses_a_bad_zoomout_subsample(wolf_pair):
    from albo.matching import match_fmap

    x, y, _, _ = wolf_pair
    for samples in ("many", 0):
        with pytest.raises(ValueError, match="samples must be a positive int, 'auto' or None"):
            match_fmap(x, y, samples=samples)
