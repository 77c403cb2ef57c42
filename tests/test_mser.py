"""Component trees and maximally stable components (albo.regions.mser)."""

from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pytest
import scipy.sparse as sp
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull

import albo
from albo.operators import laplacian
from albo.regions import (
    component_tree,
    diffusion_mser,
    edge_component_tree,
    mser,
    select_stable,
)
from albo.spectrum import eigen
from shapes import grid_plane, icosphere

# --------------------------------------------------------------------------- helpers


@lru_cache(maxsize=8)
def reference_spectrum(mesh: albo.Mesh, k: int):
    """Eigenpairs of the isotropic cotangent operator, and its (lumped Voronoi) mass."""
    op = laplacian(mesh)
    return eigen(op, k=k), op.mass


@lru_cache(maxsize=2)
def horse_spectrum():
    mesh = albo.datasets.sample("horse")
    spectrum, mass = reference_spectrum(mesh, 30)
    return mesh, spectrum, mass


def random_mesh(seed: int, n_points: int, drop_fraction: float) -> albo.Mesh:
    """Convex hull of random points on a sphere, with a random subset of faces removed."""
    rng = np.random.default_rng(seed)
    points = rng.standard_normal((n_points, 3))
    points /= np.linalg.norm(points, axis=1, keepdims=True)
    faces = ConvexHull(points).simplices
    keep = rng.random(len(faces)) >= drop_fraction
    return albo.Mesh(points, faces[keep])


def brute_force_components(
    n: int, edges: np.ndarray, vertex_level: np.ndarray, edge_level: np.ndarray, area: np.ndarray
) -> dict[frozenset, tuple[float, float]]:
    """Every component of every sublevel graph: {vertex set: (first level, area)}."""
    found: dict[frozenset, tuple[float, float]] = {}
    for level in np.unique(np.concatenate([vertex_level, edge_level])):
        present = vertex_level <= level
        chosen = edges[edge_level <= level]
        graph = sp.coo_matrix((np.ones(len(chosen)), (chosen[:, 0], chosen[:, 1])), shape=(n, n))
        _, label = connected_components(graph, directed=False)
        for component in np.unique(label[present]):
            members = np.flatnonzero((label == component) & present)
            found.setdefault(
                frozenset(members.tolist()), (float(level), float(area[members].sum()))
            )
    return found


def tree_components(tree) -> dict[frozenset, tuple[float, float]]:
    return {
        frozenset(tree.members(i).tolist()): (float(tree.level[i]), float(tree.area[i]))
        for i in range(len(tree))
    }


def assert_same_components(tree, expected) -> None:
    got = tree_components(tree)
    assert len(got) == len(tree), "two tree nodes hold the same vertex set"
    assert set(got) == set(expected)
    for members, (level, area) in expected.items():
        assert got[members][0] == level
        assert got[members][1] == pytest.approx(area, rel=1e-12, abs=1e-12)
    # Parent = the smallest strictly larger component containing the node.
    for i in range(len(tree)):
        members = set(tree.members(i).tolist())
        supersets = [len(s) for s in expected if members < s]
        if tree.parent[i] == i:
            assert not supersets
        else:
            parent = set(tree.members(tree.parent[i]).tolist())
            assert members < parent and len(parent) == min(supersets)
            assert tree.level[tree.parent[i]] > tree.level[i]


def is_connected(mesh: albo.Mesh, vertices: np.ndarray) -> bool:
    sub = mesh.adjacency[vertices][:, vertices]
    return connected_components(sub, directed=False)[0] == 1


# --------------------------------------------------------------------------- component tree


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n_points=st.integers(6, 40),
    drop=st.sampled_from([0.0, 0.3, 0.6]),
    n_values=st.sampled_from([3, 8, 0]),
)
def test_component_tree_matches_every_sublevel_set(seed, n_points, drop, n_values):
    mesh = random_mesh(seed, n_points, drop)
    rng = np.random.default_rng(seed + 1)
    n = mesh.n_vertices
    # n_values = 0: continuous values; otherwise few integer levels (many ties).
    f = rng.standard_normal(n) if n_values == 0 else rng.integers(0, n_values, n).astype(float)
    area = rng.uniform(0.5, 2.0, n)
    tree = component_tree(mesh, f, areas=area)
    edges = mesh.edges
    edge_level = np.maximum(f[edges[:, 0]], f[edges[:, 1]])
    assert_same_components(tree, brute_force_components(n, edges, f, edge_level, area))
    assert np.all(tree.parent[tree.parent] >= tree.parent)  # sorted: parents after children


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_points=st.integers(6, 40), ties=st.booleans())
def test_edge_component_tree_matches_every_sublevel_graph(seed, n_points, ties):
    mesh = random_mesh(seed, n_points, 0.0)
    rng = np.random.default_rng(seed + 2)
    edges = mesh.edges
    w = rng.integers(0, 4, len(edges)).astype(float) if ties else rng.random(len(edges))
    area = rng.uniform(0.5, 2.0, mesh.n_vertices)
    tree = edge_component_tree(mesh, w, areas=area)
    vertex_level = np.full(mesh.n_vertices, np.inf)
    np.minimum.at(vertex_level, edges.ravel(), np.repeat(w, 2))
    expected = brute_force_components(mesh.n_vertices, edges, vertex_level, w, area)
    assert_same_components(tree, expected)


def test_component_tree_default_areas_are_the_mesh_vertex_areas():
    mesh = icosphere(2)
    f = mesh.vertices[:, 2]
    tree = component_tree(mesh, f)
    root = np.flatnonzero(tree.parent == np.arange(len(tree)))
    assert len(root) == 1
    assert tree.area[root[0]] == pytest.approx(mesh.area)
    assert tree.size[root[0]] == mesh.n_vertices


def union_find_tree(
    n: int, edges: np.ndarray, vertex_level: np.ndarray, edge_level: np.ndarray, area: np.ndarray
) -> dict[tuple[int, int], list]:
    """Sequential oracle: union-find over all edges (no spanning tree), one level at a time.

    A component is named by (vertex count, sum of per-vertex random 64-bit keys mod 2^64),
    kept incrementally, so vertex sets are never materialized. Returns
    {name: [first level, area, parent name or None]}.
    """
    keys = np.random.default_rng(7).integers(0, 2**63, n, dtype=np.uint64).tolist()
    parent, count, key, weight = list(range(n)), [1] * n, keys, area.tolist()
    name_of: list[tuple[int, int] | None] = [None] * n  # current name of every root
    found: dict[tuple[int, int], list] = {}

    def find(v: int) -> int:
        while parent[v] != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    vertex_order = np.argsort(vertex_level, kind="stable").tolist()
    edge_order = np.argsort(edge_level, kind="stable").tolist()
    next_vertex = next_edge = 0
    for level in np.unique(np.concatenate([vertex_level, edge_level])).tolist():
        changed, superseded = set(), []
        while next_vertex < n and vertex_level[vertex_order[next_vertex]] == level:
            changed.add(vertex_order[next_vertex])
            next_vertex += 1
        while next_edge < len(edges) and edge_level[edge_order[next_edge]] == level:
            a, b = (find(int(v)) for v in edges[edge_order[next_edge]])
            next_edge += 1
            if a == b:
                continue
            for root in (a, b):
                if name_of[root] is not None:
                    superseded.append((name_of[root], root))
                    name_of[root] = None
            if count[a] < count[b]:
                a, b = b, a
            parent[b] = a
            count[a] += count[b]
            key[a] = (key[a] + key[b]) % 2**64
            weight[a] += weight[b]
            changed.discard(b)
            changed.add(a)
        for root in changed:
            name_of[root] = (count[root], key[root])
            found[name_of[root]] = [level, weight[root], None]
        for name, vertex in superseded:
            found[name][2] = name_of[find(vertex)]
    return found


def assert_tree_matches_union_find(tree, n, edges, vertex_level, edge_level, area) -> None:
    expected = union_find_tree(n, edges, vertex_level, edge_level, area)
    keys = np.random.default_rng(7).integers(0, 2**63, n, dtype=np.uint64)
    running = np.concatenate([[np.uint64(0)], np.cumsum(keys[tree.order], dtype=np.uint64)])
    key = running[tree.start + tree.size] - running[tree.start]  # wraps mod 2^64 like the oracle
    names = list(zip(tree.size.tolist(), key.tolist(), strict=True))
    assert len(set(names)) == len(tree) == len(expected)
    assert set(names) == set(expected)
    for i, name in enumerate(names):
        level, node_area, parent_name = expected[name]
        assert tree.level[i] == level
        assert tree.area[i] == pytest.approx(node_area, rel=1e-9)
        assert (names[tree.parent[i]] if tree.parent[i] != i else None) == parent_name


@pytest.mark.parametrize("quantized", [False, True])
def test_component_trees_of_a_real_shape_match_a_union_find_oracle(wolf, quantized):
    # wolf0 (4344 vertices): a spanning tree ~90 edges deep and merge chains thousands of
    # nodes long, far beyond the small random meshes of the exhaustive tests above.
    spectrum, mass = reference_spectrum(wolf, 30)
    areas = mass.diagonal()
    edges = wolf.edges
    f = (spectrum.vectors**2) @ np.exp(-spectrum.values * 100.0)
    if quantized:  # a few dozen distinct levels: long runs of ties
        f = np.round(f / f.max() * 30)
    tree = component_tree(wolf, f, areas=areas)
    edge_level = np.maximum(f[edges[:, 0]], f[edges[:, 1]])
    assert_tree_matches_union_find(tree, wolf.n_vertices, edges, f, edge_level, areas)
    # Edge-weighted: the distance between the endpoints' HKS embeddings at two times.
    g = (spectrum.vectors**2) @ np.exp(-spectrum.values * 400.0)
    w = np.hypot(f[edges[:, 0]] - f[edges[:, 1]], g[edges[:, 0]] - g[edges[:, 1]])
    if quantized:
        w = np.round(w / w.max() * 30)
    edge_tree = edge_component_tree(wolf, w, areas=areas)
    vertex_level = np.full(wolf.n_vertices, np.inf)
    np.minimum.at(vertex_level, edges.ravel(), np.repeat(w, 2))
    assert_tree_matches_union_find(edge_tree, wolf.n_vertices, edges, vertex_level, w, areas)


# --------------------------------------------------------------------------- detector


GRID = grid_plane(90)
WELLS = [(0.2, 0.25), (0.75, 0.3), (0.3, 0.75), (0.55, 0.55)]
PEAKS = [(0.8, 0.8), (0.15, 0.5), (0.6, 0.12)]
RADIUS, SIGMA = 0.08, 0.06


def bump_function() -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Gaussian wells and peaks truncated at RADIUS on a gently sloping plateau.

    Each well is ``0.1 g(d)`` and each peak ``1 - 0.1 g(d)`` inside its disc, with g the
    Gaussian profile rescaled to [0, 1] on the disc; outside, ``0.45 + 0.1 x``. Returns the
    function and the expected basins (vertex sets of the discs).
    """
    xy = GRID.vertices[:, :2]
    f = 0.45 + 0.1 * xy[:, 0]
    rim = 1.0 - np.exp(-(RADIUS**2) / (2 * SIGMA**2))
    basins = {"wells": [], "peaks": []}
    for kind, centres in (("wells", WELLS), ("peaks", PEAKS)):
        for centre in centres:
            d = np.linalg.norm(xy - centre, axis=1)
            inside = d <= RADIUS
            profile = (1.0 - np.exp(-(d[inside] ** 2) / (2 * SIGMA**2))) / rim
            f[inside] = 0.1 * profile if kind == "wells" else 1.0 - 0.1 * profile
            basins[kind].append(np.flatnonzero(inside))
    return f, basins["wells"], basins["peaks"]


def as_sets(regions) -> set[frozenset]:
    return {frozenset(r.tolist()) for r in regions.regions}


def test_gaussian_bumps_give_exactly_their_basins():
    f, wells, peaks = bump_function()
    regions = mser(GRID, f, delta=0.2, polarity="min")
    assert as_sets(regions) == {frozenset(b.tolist()) for b in wells}
    assert len(regions) == len(wells)
    assert np.all(regions.variation == 0.0)
    assert np.all(regions.polarity == "min")
    # Levels are the rims (largest value inside each basin), in the input's units.
    assert sorted(regions.level) == pytest.approx(sorted(f[b].max() for b in wells))
    fractions = sorted(GRID.vertex_areas[b].sum() / GRID.area for b in wells)
    assert sorted(regions.area_fraction) == pytest.approx(fractions)


def test_polarity_selects_minima_maxima_or_both():
    f, wells, peaks = bump_function()
    wells_set = {frozenset(b.tolist()) for b in wells}
    peaks_set = {frozenset(b.tolist()) for b in peaks}
    maxima = mser(GRID, f, delta=0.2, polarity="max")
    assert as_sets(maxima) == peaks_set
    assert np.all(maxima.polarity == "max")
    both = mser(GRID, f, delta=0.2, polarity="both")
    assert as_sets(both) == wells_set | peaks_set
    maxima_in_both = [r for r, p in zip(both.regions, both.polarity, strict=True) if p == "max"]
    assert {frozenset(r.tolist()) for r in maxima_in_both} == peaks_set
    flipped = mser(GRID, -f, delta=0.2, polarity="min")
    assert as_sets(flipped) == peaks_set
    assert sorted(flipped.level) == pytest.approx(sorted(-maxima.level))


def terrace_function(inner: float, outer: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A flat disc (level 0) inside a slightly larger annulus ramp (0.4-0.45) on a plateau."""
    xy = GRID.vertices[:, :2]
    d = np.linalg.norm(xy - 0.5, axis=1)
    f = 0.9 + 0.1 * xy[:, 0]
    ring = d <= outer
    f[ring] = 0.4 + 0.05 * (d[ring] - inner) / (outer - inner)
    f[d <= inner] = 0.0
    return f, np.flatnonzero(d <= inner), np.flatnonzero(ring)


def test_duplicate_suppression_keeps_the_larger_of_two_similar_regions():
    f, inner, outer = terrace_function(0.2, 0.22)
    areas = GRID.vertex_areas
    diversity = (areas[outer].sum() - areas[inner].sum()) / areas[outer].sum()
    assert 0.1 < diversity < 0.25
    both = mser(GRID, f, delta=0.3, polarity="min", min_diversity=diversity - 0.05)
    assert as_sets(both) == {frozenset(inner.tolist()), frozenset(outer.tolist())}
    deduplicated = mser(GRID, f, delta=0.3, polarity="min", min_diversity=diversity + 0.05)
    assert as_sets(deduplicated) == {frozenset(outer.tolist())}


def test_area_and_variation_filters():
    f, wells, _ = bump_function()
    fraction = GRID.vertex_areas[wells[0]].sum() / GRID.area
    assert len(mser(GRID, f, delta=0.2, polarity="min", min_area=fraction * 1.5)) == 0
    assert len(mser(GRID, f, delta=0.2, polarity="min", max_area=fraction * 0.5)) == 0
    # With a small delta the wells' Gaussian floors vary: nothing under max_variation=1e-6.
    strict = mser(GRID, f, delta=0.02, polarity="min", max_variation=1e-6)
    assert np.all(strict.variation < 1e-6)


def test_select_stable_variation_is_the_vlfeat_definition():
    f, _, _ = bump_function()
    tree = component_tree(GRID, f)
    delta = 0.05
    _, variation = select_stable(tree, delta)
    rng = np.random.default_rng(0)
    for i in rng.choice(len(tree), 50, replace=False):
        # Largest ancestor with level <= level + delta, found by walking up.
        top = i
        while tree.parent[top] != top and tree.level[tree.parent[top]] <= tree.level[i] + delta:
            top = tree.parent[top]
        assert variation[i] == pytest.approx((tree.area[top] - tree.area[i]) / tree.area[i])


def test_two_sided_variation_spans_delta_below_on_the_larger_child_branch(wolf):
    spectrum, mass = reference_spectrum(wolf, 30)
    f = (spectrum.vectors**2) @ np.exp(-spectrum.values * 100.0)
    tree = component_tree(wolf, f, areas=mass)
    delta = 0.02 * (f.max() - f.min())
    _, one_sided = select_stable(tree, delta)
    _, two_sided = select_stable(tree, delta, stability="two-sided")
    children = [[] for _ in range(len(tree))]
    for child, parent in enumerate(tree.parent.tolist()):
        if parent != child:
            children[parent].append(child)
    rng = np.random.default_rng(1)
    for i in rng.choice(len(tree), 200, replace=False):
        top = i
        while tree.parent[top] != top and tree.level[tree.parent[top]] <= tree.level[i] + delta:
            top = tree.parent[top]
        # Walk down through the larger child (lower index on a tie) while above level - delta.
        below = i
        while below >= 0 and tree.level[below] > tree.level[i] - delta:
            kids = children[below]
            below = min(kids, key=lambda c: (-tree.area[c], c)) if kids else -1
        lower = tree.area[below] if below >= 0 else 0.0
        assert two_sided[i] == pytest.approx((tree.area[top] - lower) / tree.area[i])
    # the lower component matters: the two measures differ on most nodes
    assert np.count_nonzero(two_sided > one_sided) > len(tree) // 2
    with pytest.raises(ValueError, match="stability must be one of"):
        select_stable(tree, delta, stability="symmetric")


def sequential_selection(tree, delta, min_area, max_area, max_variation, min_diversity):
    """VLFeat's vl_mser_process selection, literally: node by node, largest first."""
    parent, level, area = tree.parent.tolist(), tree.level.tolist(), tree.area.tolist()
    total = sum(a for i, a in enumerate(area) if parent[i] == i)
    variation = []
    for i in range(len(tree)):
        top = i
        while parent[top] != top and level[parent[top]] <= level[i] + delta:
            top = parent[top]
        variation.append((area[top] - area[i]) / area[i])
    stable = [True] * len(tree)
    for i in range(len(tree)):
        stable[parent[i] if variation[i] < variation[parent[i]] else i] = False
    for i in reversed(range(len(tree))):
        if not stable[i]:
            continue
        fraction = area[i] / total
        if variation[i] >= max_variation or not min_area <= fraction <= max_area:
            stable[i] = False
        elif parent[i] != i:
            ancestor = parent[i]
            while not stable[ancestor] and parent[ancestor] != ancestor:
                ancestor = parent[ancestor]
            if (area[ancestor] - area[i]) / area[ancestor] < min_diversity:
                stable[i] = False
    return np.flatnonzero(stable)


def test_select_stable_matches_the_sequential_vlfeat_selection(wolf):
    spectrum, mass = reference_spectrum(wolf, 30)
    f = (spectrum.vectors**2) @ np.exp(-spectrum.values * 100.0)
    delta = 0.02 * (f.max() - f.min())
    counts = []
    for polarity in (1.0, -1.0):
        tree = component_tree(wolf, polarity * f, areas=mass)
        for min_diversity in (0.0, 0.2, 0.5, 0.9):
            settings = dict(min_area=0.001, max_area=0.9, max_variation=1.0)
            nodes, _ = select_stable(tree, delta, min_diversity=min_diversity, **settings)
            expected = sequential_selection(tree, delta, min_diversity=min_diversity, **settings)
            np.testing.assert_array_equal(nodes, expected)
            counts.append(len(nodes))
    # The comparison means something: regions nest, and suppression removes some of them.
    assert counts[0] > counts[3] > 0 and counts[4] > counts[7] > 0


def test_bad_input_is_rejected_with_a_message():
    mesh = icosphere(1)
    with pytest.raises(ValueError, match="shape"):
        mser(mesh, np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        mser(mesh, np.full(mesh.n_vertices, np.nan))
    with pytest.raises(ValueError, match="polarity"):
        mser(mesh, mesh.vertices[:, 0], polarity="dark")
    with pytest.raises(ValueError, match="positive"):
        mser(mesh, mesh.vertices[:, 0], areas=np.zeros(mesh.n_vertices))
    assert len(mser(mesh, np.ones(mesh.n_vertices))) == 0  # constant: nothing is stable
    with pytest.raises(ValueError, match="polarity"):
        mser(mesh, np.ones(mesh.n_vertices), polarity="dark")
    with pytest.raises(ValueError, match="delta"):
        mser(mesh, mesh.vertices[:, 0], delta=0.0)
    with pytest.raises(ValueError, match="max_area"):
        mser(mesh, mesh.vertices[:, 0], min_area=0.5, max_area=0.4)
    unreferenced = albo.Mesh(np.vstack([mesh.vertices, [[5.0, 5.0, 5.0]]]), mesh.faces)
    with pytest.raises(ValueError, match="zero area"):
        mser(unreferenced, unreferenced.vertices[:, 0])


# --------------------------------------------------------------------------- diffusion MSER


def test_diffusion_mser_kinds_on_a_small_shape(wolf):
    spectrum, mass = reference_spectrum(wolf, 30)
    for weighting, kind in [
        ("vertex", "hks"),
        ("edge", "diffusion"),
        ("edge", "commute"),
        ("edge", "heat"),
    ]:
        regions = diffusion_mser(spectrum, wolf, weighting=weighting, kind=kind, areas=mass)
        assert 1 <= len(regions) <= 200, (weighting, kind)
        assert regions.params["kind"] == kind
        assert np.all(regions.area_fraction <= 0.75)
        assert all(is_connected(wolf, r) for r in regions.regions)
    with pytest.raises(ValueError, match="does not go with"):
        diffusion_mser(spectrum, wolf, weighting="vertex", kind="commute")


def test_vertex_diffusion_mser_is_mser_of_the_heat_kernel_signature(wolf):
    spectrum, mass = reference_spectrum(wolf, 30)
    t = 50.0
    hks = (spectrum.vectors**2) @ np.exp(-spectrum.values * t)
    direct = mser(wolf, hks, areas=mass)
    diffusion = diffusion_mser(spectrum, wolf, t=t, areas=mass)
    assert as_sets(direct) == as_sets(diffusion)


def test_horse_both_weightings_with_defaults():
    mesh, spectrum, mass = horse_spectrum()
    for weighting in ("vertex", "edge"):
        regions = diffusion_mser(spectrum, mesh, weighting=weighting, areas=mass)
        assert 5 <= len(regions) <= 200, weighting
        assert np.all(regions.area_fraction <= 0.75)
        fractions = [mass.diagonal()[r].sum() / mass.diagonal().sum() for r in regions.regions]
        assert fractions == pytest.approx(list(regions.area_fraction))
        assert all(is_connected(mesh, r) for r in regions.regions)


def test_cli_segment_mser_writes_regions_and_colored_ply(tmp_path):
    from albo.cli import main
    from albo.io import load_mesh

    output = tmp_path / "wolf.npz"
    assert main(["segment", "sample:wolf", "--method", "mser", "-k", "20", "-o", str(output)]) == 0
    saved = np.load(output)
    offsets = saved["region_offsets"]
    assert len(offsets) == len(saved["region_area_fraction"]) + 1 >= 2
    assert np.all(saved["region_area_fraction"] <= 0.75)
    mesh = load_mesh(output.with_suffix(".ply"))
    assert mesh.n_vertices == 4344
    colors = trimesh.load(output.with_suffix(".ply"), process=False).visual.vertex_colors
    assert len(np.unique(colors, axis=0)) >= 2
    assert main(["segment", "sample:wolf", "--method", "mser", "--kind", "commute"]) == 1
    two_sided = tmp_path / "two_sided.npz"
    arguments = ["--method", "mser", "-k", "20", "--stability", "two-sided", "-o", str(two_sided)]
    assert main(["segment", "sample:wolf", *arguments]) == 0
    assert json.loads(str(np.load(two_sided)["region_params"]))["stability"] == "two-sided"


def test_edge_weights_match_their_spectral_definitions(wolf):
    from albo.regions.mser import _edge_distances

    spectrum, _ = reference_spectrum(wolf, 30)
    values, vectors, edges = spectrum.values, spectrum.vectors, wolf.edges
    t = 200.0
    i, j = edges[:, 0], edges[:, 1]

    def kernel(a, b, time):  # h_time(a, b) = sum_k exp(-lambda_k time) phi_k(a) phi_k(b)
        return np.einsum("ek,k,ek->e", vectors[a], np.exp(-values * time), vectors[b])

    # Diffusion distance^2 at t = h_2t(x,x) + h_2t(y,y) - 2 h_2t(x,y); the identity cancels,
    # so it is exact only up to rounding relative to the kernel's diagonal.
    diagonal_i, diagonal_j = kernel(i, i, 2 * t), kernel(j, j, 2 * t)
    expected = diagonal_i + diagonal_j - 2 * kernel(i, j, 2 * t)
    got = _edge_distances(spectrum, edges, "diffusion", t)
    assert got**2 == pytest.approx(expected, rel=1e-9, abs=1e-12 * diagonal_i.max())
    assert _edge_distances(spectrum, edges, "heat", t) == pytest.approx(
        1.0 / kernel(i, j, t), rel=1e-9
    )
    # Commute time: the constant eigenfunction (lambda_0 = 0) is left out.
    difference = (vectors[i, 1:] - vectors[j, 1:]) ** 2
    commute = np.sqrt(difference @ (1.0 / values[1:]))
    assert _edge_distances(spectrum, edges, "commute", t) == pytest.approx(commute, rel=1e-9)
