"""Must-hold 2 of issue 13: every array a Mesh, Operator and Spectrum hands out is read-only.

The public attributes are enumerated, not listed, so that a new property cannot escape:
every ndarray reachable from one (directly, inside a tuple, a NamedTuple or a dataclass,
or as the data, indices and indptr of a sparse matrix) must refuse a write with ValueError.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import scipy.sparse as sp

import albo
from albo.mesh import Mesh
from shapes import icosphere


def _arrays(value: Any, path: str, depth: int = 0) -> Iterator[tuple[str, np.ndarray]]:
    """Every ndarray reachable from ``value``, with the attribute path that reaches it."""
    if depth > 4:
        return
    if isinstance(value, np.ndarray):
        yield path, value
    elif sp.issparse(value):
        for part in ("data", "indices", "indptr"):
            yield f"{path}.{part}", getattr(value, part)
    elif isinstance(value, tuple):
        for index, item in enumerate(value):
            yield from _arrays(item, f"{path}[{index}]", depth + 1)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        yield from _public_arrays(value, path, depth + 1)


def _public_arrays(obj: Any, path: str, depth: int = 0) -> Iterator[tuple[str, np.ndarray]]:
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if callable(value) and not sp.issparse(value):
            continue
        yield from _arrays(value, f"{path}.{name}", depth)


def _assert_every_array_refuses_writes(obj: Any, label: str, expected: set[str]) -> None:
    found = dict(_public_arrays(obj, label))
    missing = expected - set(found)
    assert not missing, f"the enumeration no longer reaches {missing}"
    for path, array in found.items():
        assert not array.flags.writeable, f"{path} is writeable"
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0


@pytest.fixture(scope="module")
def sphere() -> Mesh:
    return icosphere(2)


def test_every_mesh_array_is_read_only():
    # an open mesh, so that boundary_edges is not empty
    full = icosphere(2)
    mesh = full.submesh(np.arange(full.n_faces) >= 3).mesh
    _assert_every_array_refuses_writes(
        mesh,
        "mesh",
        {
            "mesh.vertices",
            "mesh.faces",
            "mesh.face_areas",
            "mesh.face_normals",
            "mesh.face_edges",
            "mesh.face_cross",
            "mesh.vertex_areas",
            "mesh.vertex_normals",
            "mesh.edges",
            "mesh.halfedges",
            "mesh.halfedge_edge",
            "mesh.edge_topology.low",
            "mesh.edge_topology.face_b",
            "mesh.boundary_edges",
            "mesh.adjacency.data",
            "mesh.component_labels",
        },
    )


def test_a_write_to_vertex_areas_cannot_change_the_barycentric_mass(sphere):
    # the bug the issue names: m.vertex_areas[:] = 7 changed mass_matrix(m, "barycentric")
    with pytest.raises(ValueError, match="read-only"):
        sphere.vertex_areas[:] = 7.0
    mass = albo.laplacian(sphere, mass="barycentric").mass
    np.testing.assert_array_equal(mass.diagonal(), sphere.vertex_areas)
    assert not np.any(mass.diagonal() == 7.0)


@pytest.mark.parametrize("kind", ["lb", "alb", "kim"])
def test_every_operator_array_is_read_only(sphere, kind):
    op = albo.operators.build(kind, sphere)
    expected = {"op.stiffness.data", "op.stiffness.indices", "op.mass.indptr"}
    if kind != "lb":
        expected |= {"op.curvature.kmin", "op.curvature.dmax", "op.curvature.normals"}
    _assert_every_array_refuses_writes(op, "op", expected)


def test_an_operator_copies_the_matrices_it_is_given(sphere):
    op = albo.laplacian(sphere)
    stiffness, mass = op.stiffness.copy(), op.mass.copy()
    wrapped = albo.Operator(stiffness, mass)
    assert stiffness.data.flags.writeable  # the caller's matrix is not frozen
    stiffness.data[:] = 0.0
    assert wrapped.stiffness.nnz == op.stiffness.nnz
    assert (wrapped.stiffness != op.stiffness).nnz == 0


def test_every_spectrum_array_is_read_only(sphere):
    spectrum = albo.eigen(albo.laplacian(sphere), k=8)
    expected = {"spec.values", "spec.vectors", "spec.residuals", "spec.zero_mask"}
    _assert_every_array_refuses_writes(spectrum, "spec", expected)
    _assert_every_array_refuses_writes(spectrum.head(3), "spec", expected)
    values = np.array(spectrum.values)
    copy = albo.Spectrum(values, spectrum.vectors, spectrum.residuals)
    assert values.flags.writeable  # the caller's array is copied, not frozen
    values[:] = 0.0
    assert copy.values[-1] == spectrum.values[-1]


def test_arrays_stay_read_only_through_pickle(sphere):
    import pickle

    op = albo.anisotropic_laplacian(sphere)
    spectrum = albo.eigen(op, k=6)
    for label, obj, expected in (
        ("mesh", sphere, {"mesh.vertices", "mesh.face_areas"}),
        ("op", op, {"op.stiffness.data", "op.curvature.kmin"}),
        ("spec", spectrum, {"spec.vectors"}),
    ):
        _assert_every_array_refuses_writes(pickle.loads(pickle.dumps(obj)), label, expected)
