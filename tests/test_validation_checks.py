"""The mesh checks of albo.validation against direct definitions, on random soups."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from albo.mesh import Mesh
from albo.validation import duplicate_faces, non_manifold_vertices

SOUPS = st.integers(min_value=0, max_value=2**32 - 1).map(np.random.default_rng)


def _soup(rng: np.random.Generator, n_vertices: int = 9, n_faces: int = 14) -> Mesh:
    faces = np.array([rng.choice(n_vertices, 3, replace=False) for _ in range(n_faces)])
    faces = np.vstack([faces, faces[rng.integers(0, n_faces, 3)][:, [1, 2, 0]]])  # repeats
    return Mesh(rng.normal(size=(n_vertices, 3)), faces)


def _fans(faces: np.ndarray, vertex: int) -> int:
    """Fans around ``vertex``: its faces joined through edges at it used by two faces."""
    around = [f for f in range(len(faces)) if vertex in faces[f]]
    users: dict[frozenset, list[int]] = {}
    for f in range(len(faces)):
        for a, b in [(0, 1), (1, 2), (2, 0)]:
            users.setdefault(frozenset((faces[f][a], faces[f][b])), []).append(f)
    group = {f: f for f in around}
    for edge, shared in users.items():
        if vertex in edge and len(shared) == 2:
            a, b = group[shared[0]], group[shared[1]]
            group = {f: (a if g == b else g) for f, g in group.items()}
    return len(set(group.values()))


@settings(max_examples=40, deadline=None)
@given(SOUPS)
def test_duplicate_faces_and_fans_match_their_definitions(rng):
    mesh = _soup(rng)
    seen: set[frozenset] = set()
    expected = []
    for face in mesh.faces:
        expected.append(frozenset(face) in seen)
        seen.add(frozenset(face))
    np.testing.assert_array_equal(duplicate_faces(mesh), expected)
    fans = [_fans(mesh.faces, v) for v in range(mesh.n_vertices)]
    np.testing.assert_array_equal(non_manifold_vertices(mesh), np.array(fans) > 1)


def test_duplicate_faces_past_the_int64_keys():
    # 2.2 million vertices: (n + 1)³ combinations do not fit one int64 key per face
    n = 2_200_000
    faces = np.array([[n - 1, n - 2, n - 3], [0, 1, 2], [n - 3, n - 1, n - 2], [2, 0, 1]])
    mesh = Mesh(np.zeros((n, 3)), faces)
    np.testing.assert_array_equal(duplicate_faces(mesh), [False, False, True, True])
