"""map_orientation: the truth-free sign of a map's orientation (mirror images are −1)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

import albo
from albo.matching import map_orientation
from shapes import icosphere


def mirror_vertex_map(mesh: albo.Mesh) -> np.ndarray:
    """The vertex map of the reflection x → −x of a mesh symmetric under it."""
    reflected = mesh.vertices * np.array([-1.0, 1.0, 1.0])
    distances, nearest = cKDTree(mesh.vertices).query(reflected)
    assert distances.max() < 1e-9  # the icosphere is symmetric under the reflection
    return nearest


def test_identity_keeps_the_orientation_and_a_mirror_reverses_it():
    sphere = icosphere(3)
    identity = np.arange(sphere.n_vertices)
    assert map_orientation(identity, sphere, sphere) == 1.0
    # the reflection is an isometry that tears nothing, yet reverses the orientation
    assert map_orientation(mirror_vertex_map(sphere), sphere, sphere) == -1.0
    # a mirror-image mesh (outward faces) matched vertex by vertex is a mirror map too
    flipped = albo.Mesh(sphere.vertices * np.array([-1.0, 1.0, 1.0]), sphere.faces[:, ::-1])
    assert map_orientation(identity, flipped, sphere) == -1.0


def test_a_map_mirrored_on_half_the_shape_is_near_zero():
    sphere = icosphere(3)
    half = np.where(
        sphere.vertices[:, 0] < 0, mirror_vertex_map(sphere), np.arange(sphere.n_vertices)
    )
    assert abs(map_orientation(half, sphere, sphere)) < 0.2


def test_a_collapsed_map_gives_no_evidence_and_bad_lengths_are_refused():
    sphere = icosphere(2)
    assert map_orientation(np.zeros(sphere.n_vertices, dtype=int), sphere, sphere) == 0.0
    with pytest.raises(ValueError, match="one entry per vertex of Y"):
        map_orientation(np.arange(sphere.n_vertices - 1), sphere, sphere)
