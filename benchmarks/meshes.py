"""Benchmark meshes: a path under the shared data folder, or a jittered icosphere.

``icosphere:S`` is a unit icosphere with S subdivisions (10·4^S + 2 vertices; S = 7:
163,842) whose vertices are moved by 0.1 × the mean edge length of seeded Gaussian
noise, so that no eigenvalue is exactly multiple; ``icosphere:S:J`` moves them by
J × the mean edge length instead (``icosphere:7:0.001``: nearly exact, the eigenvalues
come in tight clusters of the l(l + 1) multiplicities).
"""

from __future__ import annotations

import os
import warnings

import numpy as np

import albo

__all__ = ["load"]


def load(relative: str, data: str) -> albo.Mesh:
    """The mesh named ``relative`` (a path under ``data``, ``icosphere:S`` or ``icosphere:S:J``)."""
    if relative.startswith("icosphere:"):
        import trimesh

        _, subdivisions, *jitter = relative.split(":")
        sphere = trimesh.creation.icosphere(subdivisions=int(subdivisions))
        edges = sphere.vertices[sphere.edges_unique]
        scale = (
            float(jitter[0] if jitter else 0.1)
            * np.linalg.norm(edges[:, 0] - edges[:, 1], axis=1).mean()
        )
        noise = np.random.default_rng(20261216).standard_normal(sphere.vertices.shape)
        return albo.Mesh(sphere.vertices + scale * noise, sphere.faces, name=relative)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return albo.load_mesh(os.path.join(data, relative))
