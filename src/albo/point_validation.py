"""What is wrong with a point cloud, in the style of :mod:`albo.validation` (issue 20).

:func:`validate_points` lists every finding with its count; :func:`check_points` raises a
:class:`~albo.MeshError` naming the fatal ones (and what to do) and warns once for the
tolerable ones. Fatal: too few points for the neighbourhoods, NaN or infinite coordinates,
overflowing coordinates, repeated points (a zero-length neighbour has no direction in the
tangent plane), all points on one line. Tolerable: neighbourhoods that are (nearly) a line,
several components of the k-nearest-neighbour graph (each its own zero eigenvalue:
far-apart clusters are separate shapes to the operator).
"""

from __future__ import annotations

import numpy as np

from albo.mesh import cached
from albo.point_normals import knn_components, neighbourhood_variances
from albo.points import PointCloud
from albo.validation import MAX_COORDINATE, Finding, ValidationReport, enforce

__all__ = ["COLLINEAR_RTOL", "check_points", "validate_points"]

COLLINEAR_RTOL = 1e-9
"""A set of points is a line when its second singular value is below this fraction of the
first (scale-free)."""


def _spread(points: np.ndarray) -> np.ndarray:
    """Singular values of a centred point set (k, 3), descending, shape (3,)."""
    return np.linalg.svd(points - points.mean(axis=0), compute_uv=False)


def _duplicates(points: np.ndarray) -> int:
    """Points whose coordinates repeat those of an earlier point."""
    return len(points) - len(np.unique(points, axis=0))


def validate_points(cloud: PointCloud) -> ValidationReport:
    """List every problem of a point cloud with its count (cached on the cloud).

    Parameters
    ----------
    cloud : PointCloud

    Returns
    -------
    ValidationReport
        Findings (fatal first, in the order checked); ``n_components`` is the number of
        components of the k-NN graph (0 when a fatal finding stopped the checks).
    """
    return cached(cloud, _validate)


def _validate(cloud: PointCloud) -> ValidationReport:
    findings: list[Finding] = []

    def add(code: str, count: int, fatal: bool, message: str) -> None:
        if count:
            findings.append(Finding(code, int(count), fatal, message))

    n, k = cloud.n_points, cloud.neighbors
    add(
        "too_few_points",
        int(n <= k),
        True,
        f"the cloud has {n} point(s) but every point needs {k} neighbours; pass "
        f"neighbors ≤ {max(n - 1, 3)} (--neighbors) or give more points (at least "
        f"{max(k + 1, 4)})" + ("" if n >= 4 else "; a surface needs at least 4"),
    )
    bad = int(np.count_nonzero(~np.all(np.isfinite(cloud.points), axis=1)))
    add(
        "nonfinite_points",
        bad,
        True,
        f"{bad} points have NaN or infinite coordinates; remove them in the source",
    )
    if bad or n == 0:
        return ValidationReport(findings)
    largest = float(np.abs(cloud.points).max())
    add(
        "coordinate_overflow",
        int(largest > MAX_COORDINATE),
        True,
        f"coordinates reach {largest:.3g}: squared lengths overflow double precision above "
        f"about {MAX_COORDINATE:.0e}; rescale the points (e.g. to unit size)",
    )
    repeated = _duplicates(cloud.points)
    add(
        "duplicate_points",
        repeated,
        True,
        f"{repeated} points repeat the coordinates of an earlier point (a neighbour at distance "
        "0 has no direction); remove them, e.g. keep np.unique(points, axis=0, "
        "return_index=True)'s first indices (and map correspondences with them)",
    )
    if n >= 2 and not repeated and largest <= MAX_COORDINATE:
        spread = _spread(cloud.points)
        line = bool(spread[1] <= COLLINEAR_RTOL * spread[0])
        add(
            "collinear_points",
            int(line),
            True,
            "all points lie on one line: they span no surface; an operator needs points "
            "sampled from a surface",
        )
    if any(f.fatal for f in findings):
        return ValidationReport(findings)
    variances = neighbourhood_variances(cloud)  # ascending: squared singular values
    thin = int(np.count_nonzero(variances[:, 1] <= (1e3 * COLLINEAR_RTOL) ** 2 * variances[:, 2]))
    add(
        "collinear_neighbourhoods",
        thin,
        False,
        f"{thin} points have (nearly) collinear neighbourhoods (a curve or a scan line, not a "
        "surface); their tangent plane is a guess: raise neighbors (--neighbors)",
    )
    components, _ = knn_components(cloud)
    add(
        "components",
        components if components > 1 else 0,
        False,
        f"the {k}-nearest-neighbour graph has {components} components (far-apart clusters); "
        "each gives its own zero eigenvalue; raise neighbors (--neighbors) if they belong "
        "together",
    )
    return ValidationReport(findings, n_components=components)


def check_points(cloud: PointCloud, source: str = "", *, warn: bool = True) -> ValidationReport:
    """Validate, raise on fatal findings and warn once for tolerable ones.

    Parameters
    ----------
    cloud : PointCloud
    source : str, optional
        File name used in messages.
    warn : bool, default True
        Issue the :class:`~albo.validation.MeshWarning` for tolerable findings.

    Returns
    -------
    ValidationReport

    Raises
    ------
    MeshError
        Listing every fatal finding.
    """
    return enforce(validate_points(cloud), source, warn=warn)
