"""Mesh connectivity against independent constructions (np.unique, brute force)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import albo
from albo.mesh import sort_with_order
from shapes import icosphere


def _unique_edges(mesh: albo.Mesh):
    """Oracle: unique edges, half-edge → edge index and face counts from np.unique."""
    low = np.minimum(mesh.halfedges[:, 0], mesh.halfedges[:, 1])
    high = np.maximum(mesh.halfedges[:, 0], mesh.halfedges[:, 1])
    pairs, inverse, counts = np.unique(
        np.column_stack([low, high]), axis=0, return_inverse=True, return_counts=True
    )
    return pairs, inverse.ravel(), counts


@pytest.mark.parametrize("name", ["wolf", "open_fan", "non_manifold"])
def test_edges_equal_the_np_unique_construction(name, wolf):
    meshes = {
        "wolf": wolf,
        # a fan with a boundary and a vertex in no face
        "open_fan": albo.Mesh(
            np.random.default_rng(0).normal(size=(6, 3)), [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
        ),
        # three faces on the edge (0, 1)
        "non_manifold": albo.Mesh(
            np.random.default_rng(1).normal(size=(5, 3)), [[0, 1, 2], [1, 0, 3], [0, 1, 4]]
        ),
    }
    mesh = meshes[name]
    edges, halfedge_edge, counts = _unique_edges(mesh)
    assert np.array_equal(mesh.edges, edges)
    assert np.array_equal(mesh.halfedge_edge, halfedge_edge)
    assert np.array_equal(mesh.edge_face_count, counts)
    topology = mesh.edge_topology
    interior = counts == 2
    assert len(topology.face_a) == np.count_nonzero(interior)
    # every interior edge: its two faces hold both endpoints, and face_a runs tail → head
    for edge_faces in (topology.face_a, topology.face_b):
        faces = mesh.faces[edge_faces]
        assert np.all((faces == topology.tail[:, None]).any(axis=1))
        assert np.all((faces == topology.head[:, None]).any(axis=1))
    corner = np.argmax(mesh.faces[topology.face_a] == topology.tail[:, None], axis=1)
    assert np.array_equal(mesh.faces[topology.face_a, (corner + 1) % 3], topology.head)


def test_orientation_flag_marks_faces_that_run_an_edge_the_same_way():
    consistent = icosphere(1)
    assert not consistent.edge_topology.b_same_direction.any()
    faces = consistent.faces.copy()
    faces[0] = faces[0, ::-1]
    flipped = albo.Mesh(consistent.vertices, faces).edge_topology
    on_face_0 = (flipped.face_a == 0) | (flipped.face_b == 0)
    assert np.array_equal(flipped.b_same_direction, on_face_0)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.integers(0, 40), min_size=0, max_size=60),
    st.sampled_from([41, 2**62]),  # packed sort, and the argsort fallback
)
def test_sort_with_order_is_a_stable_sort(values, bound):
    keys = np.array(values, dtype=np.int64)
    expected_order = np.argsort(keys, kind="stable")
    sorted_keys, order = sort_with_order(keys.copy(), bound)
    assert np.array_equal(order, expected_order)
    assert np.array_equal(sorted_keys, keys[expected_order])


def test_submesh_drops_unused_vertices_and_maps_them():
    mesh = icosphere(1)
    keep = np.ones(mesh.n_faces, dtype=bool)
    keep[np.any(mesh.faces == 0, axis=1)] = False  # the star of vertex 0: a hole
    holed = mesh.submesh(keep)
    assert holed.index_map[0] == -1
    np.testing.assert_array_equal(holed.kept, np.arange(1, mesh.n_vertices))
    np.testing.assert_array_equal(holed.index_map[holed.kept], np.arange(mesh.n_vertices - 1))
    np.testing.assert_array_equal(holed.mesh.vertices, mesh.vertices[1:])
    np.testing.assert_array_equal(holed.kept[holed.mesh.faces], mesh.faces[keep])
    assert mesh.n_boundary_loops == 0 and holed.mesh.n_boundary_loops == 1
    whole = mesh.submesh()
    np.testing.assert_array_equal(whole.mesh.faces, mesh.faces)


def test_boundary_loops_touching_at_a_vertex_count_once():
    # two triangles sharing only vertex 0: one boundary-edge graph component
    vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]]
    mesh = albo.Mesh(vertices, [[0, 1, 2], [0, 3, 4]])
    assert mesh.n_boundary_loops == 1
    apart = albo.Mesh([*vertices, [5, 5, 0]], [[0, 1, 2], [3, 4, 5]])
    assert apart.n_boundary_loops == 2


def test_one_cache_keyed_by_function():
    from albo.mesh import cached

    mesh = icosphere(1)
    calls = []

    def doubled(owner):
        calls.append(owner)
        return owner.vertices * 2.0

    first = cached(mesh, doubled)
    assert cached(mesh, doubled) is first and len(calls) == 1
    assert not first.flags.writeable
    assert mesh.face_areas is mesh.face_areas  # properties share the same cache


def test_objects_with_a_cache_pickle_without_it():
    import pickle

    mesh = icosphere(2)
    op = albo.anisotropic_laplacian(mesh, alpha=10.0)  # fills the mesh and curvature caches
    copy = pickle.loads(pickle.dumps(op))
    assert (copy.stiffness != op.stiffness).nnz == 0
    np.testing.assert_array_equal(copy.curvature.kmax, op.curvature.kmax)
    moved = pickle.loads(pickle.dumps(mesh))
    np.testing.assert_array_equal(moved.face_areas, mesh.face_areas)
    assert not moved.face_areas.flags.writeable
    rebuilt = albo.anisotropic_laplacian(moved, alpha=10.0)
    assert (rebuilt.stiffness != op.stiffness).nnz == 0
