"""Point clouds sampled from analytic surfaces, with their exact principal curvatures."""

from __future__ import annotations

import numpy as np

ELLIPSOID_AXES = np.array([1.5, 1.0, 0.7])
TORUS_RADII = (2.0, 0.8)


def sphere_points(n: int, seed: int = 0, radius: float = 1.0) -> np.ndarray:
    """``n`` uniformly random points on a sphere, (n, 3)."""
    directions = np.random.default_rng(seed).normal(size=(n, 3))
    return radius * directions / np.linalg.norm(directions, axis=1)[:, None]


def ellipsoid_points(n: int) -> np.ndarray:
    """A Fibonacci spiral on the unit sphere stretched to :data:`ELLIPSOID_AXES`, (n, 3)."""
    i = np.arange(n) + 0.5
    polar = np.arccos(1 - 2 * i / n)
    azimuth = np.pi * (1 + 5**0.5) * i
    sphere = np.stack(
        [np.cos(azimuth) * np.sin(polar), np.sin(azimuth) * np.sin(polar), np.cos(polar)], 1
    )
    return sphere * ELLIPSOID_AXES


def ellipsoid_curvature(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact (κ_min, κ_max) of the ellipsoid at points on it (convex: positive)."""
    a, b, c = ELLIPSOID_AXES
    h = np.sqrt((points**2 / ELLIPSOID_AXES**4).sum(1))
    gauss = 1 / (a * a * b * b * c * c * h**4)
    mean = (a * a + b * b + c * c - (points**2).sum(1)) / (2 * a * a * b * b * c * c * h**3)
    gap = np.sqrt(np.maximum(mean * mean - gauss, 0))
    return mean - gap, mean + gap


def torus_points(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-uniform random points on the torus :data:`TORUS_RADII`, and their tube angles."""
    major, minor = TORUS_RADII
    rng = np.random.default_rng(seed)
    chosen: list[np.ndarray] = []
    while sum(len(part) for part in chosen) < n:
        u, v = rng.uniform(0, 2 * np.pi, (2, n))
        accept = rng.uniform(0, 1, n) < (major + minor * np.cos(v)) / (major + minor)
        chosen.append(np.stack([u[accept], v[accept]], 1))
    u, v = np.concatenate(chosen)[:n].T
    ring = major + minor * np.cos(v)
    return np.stack([ring * np.cos(u), ring * np.sin(u), minor * np.sin(v)], 1), v


def torus_curvature(tube_angle: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact (κ_min, κ_max) of the torus at the given tube angles (outward normals)."""
    major, minor = TORUS_RADII
    around_tube = np.full_like(tube_angle, 1 / minor)
    around_axis = np.cos(tube_angle) / (major + minor * np.cos(tube_angle))
    return np.minimum(around_tube, around_axis), np.maximum(around_tube, around_axis)
