"""Viewer fields from albo's results.

Curvature, eigenfunctions, heat, HKS/WKS, regions and correspondences, each a
:class:`~albo.viz.view.Field` on one shape (or on a pair).

Every builder checks that its input belongs to the mesh (vertex counts, and for a
spectrum its M-orthonormality on this mesh's mass matrix) and raises ``ValueError``
with the reason otherwise, so a page is never built from a result of another mesh.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from albo.mesh import Mesh, MeshLike, as_mesh
from albo.regions.regionset import RegionSet
from albo.spectrum import Spectrum
from albo.viz.view import Field

__all__ = [
    "HEAT_STEPS",
    "ORTHONORMALITY_TOLERANCE",
    "SIGNATURE_STEPS",
    "check_spectrum",
    "correspondence_fields",
    "curvature_fields",
    "eigenfunction_field",
    "heat_field",
    "merge_fields",
    "regions_field",
    "signature_field",
    "top_centre_vertex",
]

ORTHONORMALITY_TOLERANCE = 1e-4
"""Largest |φᵢᵀ M φᵢ − 1| of a spectrum on its own mesh's mass matrix M; a spectrum
of another mesh (another pose with the same vertex count) lies far above it."""

HEAT_STEPS = 8
"""Diffusion times of a heat field by default (:func:`albo.descriptors.default_times`)."""

SIGNATURE_STEPS = 16
"""Scales of an HKS/WKS field by default (log-spaced, :func:`albo.descriptors.default_times`)."""

_LENGTH = "1/length"


def check_spectrum(spectrum: Spectrum, mesh: Mesh) -> None:
    """Refuse a spectrum that is not of ``mesh``.

    Parameters
    ----------
    spectrum : Spectrum
        Eigenpairs with ``params["operator"]`` as :func:`albo.spectrum.eigen` records it.
    mesh : Mesh
        The shape it should belong to.

    Raises
    ------
    ValueError
        If its vector length differs from the vertex count, its recorded face count
        differs, or its eigenvectors are not M-orthonormal for this mesh's mass matrix
        (of the recorded mass type), i.e. it was computed on another mesh.
    """
    from albo.operators import mass_matrix

    where = mesh.name or "the mesh"
    if spectrum.n != mesh.n_vertices:
        raise ValueError(
            f"the spectrum has eigenvectors of length {spectrum.n}, but {where} has "
            f"{mesh.n_vertices} vertices: it is the spectrum of another mesh"
        )
    operator = spectrum.params.get("operator", {})
    faces = operator.get("n_faces")
    if faces is not None and int(faces) != mesh.n_faces:
        raise ValueError(
            f"the spectrum was computed on a mesh of {faces} faces, {where} has "
            f"{mesh.n_faces}: it is the spectrum of another mesh"
        )
    mass = mass_matrix(mesh, operator.get("mass", "voronoi"))
    if operator.get("normalize_area"):
        mass = mass / mesh.area
    gram = np.einsum("ij,ij->j", spectrum.vectors, mass @ spectrum.vectors)
    deviation = float(np.abs(gram - 1.0).max())
    if deviation > ORTHONORMALITY_TOLERANCE:
        raise ValueError(
            f"the spectrum's eigenvectors are not M-orthonormal on {where} "
            f"(max |φᵀMφ − 1| = {deviation:.2g}): it is the spectrum of another mesh "
            "(another pose?); compute it on this mesh"
        )


def curvature_fields(
    mesh: Mesh, kmin: np.ndarray, kmax: np.ndarray, *, method: str = "normal_cycle"
) -> list[Field]:
    """κ_min, κ_max and the mean curvature (κ_min + κ_max)/2.

    Parameters
    ----------
    mesh : Mesh
        The shape, n vertices.
    kmin, kmax : ndarray, shape (n,)
        Principal curvatures (:class:`albo.curvature.Curvature`, or albo curvature's PLY).
    method : str
        The estimator: ``"normal_cycle"`` gives 1/length, ``"reference"`` dimensionless.

    Returns
    -------
    list of Field
        Colour limits at the 5th and 95th percentiles, as the paper's Fig. 2 renders.
    """
    kmin, kmax = np.asarray(kmin, dtype=float), np.asarray(kmax, dtype=float)
    for name, values in (("κ_min", kmin), ("κ_max", kmax)):
        if values.shape != (mesh.n_vertices,):
            raise ValueError(
                f"{name} has shape {values.shape}, but {mesh.name or 'the mesh'} has "
                f"{mesh.n_vertices} vertices: it is the curvature of another mesh"
            )
    units = _LENGTH if method == "normal_cycle" else "dimensionless"
    named = (("κ_min", kmin), ("κ_max", kmax), ("mean curvature", (kmin + kmax) / 2))
    return [Field(name, [values], units=units, cmap="jet", robust=True) for name, values in named]


def eigenfunction_field(spectrum: Spectrum, mesh: Mesh) -> Field:
    """The eigenfunctions φ₀…φ_{k−1} (slider), each coloured symmetric around zero.

    The eigenvalues and :data:`HEAT_STEPS` default times come along, so that a click on
    the shape shows the heat from the clicked vertex.
    """
    from albo.descriptors import default_times

    check_spectrum(spectrum, mesh)
    kind = spectrum.params.get("operator", {}).get("kind", "")
    steps = [f"φ{i}  λ = {value:.4g}" for i, value in enumerate(spectrum.values)]
    return Field(
        "eigenfunctions" + (f" ({kind.upper()})" if kind else ""),
        [spectrum.vectors.T],
        steps=steps,
        units=_LENGTH,
        label="φ (M-orthonormal)",
        cmap="coolwarm",
        symmetric=True,
        eigenvalues=[spectrum.values],
        heat_times=[default_times(spectrum, HEAT_STEPS) if spectrum.k > 1 else None],
    )


def heat_field(
    spectrum: Spectrum, mesh: Mesh, source: int, *, times: Sequence[float] | None = None
) -> Field:
    """Heat from a unit source at one vertex, k_t(source, ·), at several times (slider).

    Parameters
    ----------
    spectrum, mesh : Spectrum, Mesh
        Eigenpairs of the shape (the truncated heat kernel sum, :func:`albo.diffusion.heat_kernel`).
    source : int
        The source vertex.
    times : sequence of float, optional
        Diffusion times in length²; default eight log-spaced from 4/λ_max to 4/λ₁.
    """
    from albo.descriptors import default_times
    from albo.diffusion import heat_kernel

    check_spectrum(spectrum, mesh)
    if not 0 <= source < mesh.n_vertices:
        raise ValueError(
            f"the heat source must be a vertex in [0, {mesh.n_vertices - 1}], got {source}"
        )
    steps = default_times(spectrum, HEAT_STEPS) if times is None else np.asarray(times, float)
    heat = np.atleast_2d(heat_kernel(spectrum, steps, int(source)))
    return Field(
        f"heat from vertex {source}",
        [heat],
        steps=[f"t = {t:.3g}" for t in steps],
        units="1/length²",
        label="heat",
        cmap="turbo",
    )


def signature_field(
    spectrum: Spectrum, mesh: Mesh, kind: str = "hks", *, scales: Sequence[float] | None = None
) -> Field:
    """HKS over diffusion times, or WKS over log-energies, one step per scale (paper §3.2).

    Parameters
    ----------
    spectrum, mesh : Spectrum, Mesh
        The shape's eigenpairs.
    kind : {"hks", "wks"}
    scales : sequence of float, optional
        Times (length²) or log-energies; default :data:`SIGNATURE_STEPS` log-spaced ones.
    """
    from albo.descriptors import default_energies, default_times, hks, wks

    check_spectrum(spectrum, mesh)
    if kind == "hks":
        times = (
            default_times(spectrum, SIGNATURE_STEPS)
            if scales is None
            else np.asarray(scales, dtype=float)
        )
        values, steps = hks(spectrum, times), [f"t = {t:.3g}" for t in times]
    elif kind == "wks":
        energies = (
            default_energies(spectrum, SIGNATURE_STEPS)
            if scales is None
            else np.asarray(scales, dtype=float)
        )
        values, steps = wks(spectrum, energies), [f"log e = {e:.3g}" for e in energies]
    else:
        raise ValueError(f"kind must be 'hks' or 'wks', got {kind!r}")
    return Field(kind.upper(), [values.T], steps=steps, units="1/length²", cmap="viridis")


def regions_field(regions: RegionSet, mesh: Mesh, name: str = "") -> Field:
    """A region set (MSER, consensus): coloured, listed, each highlightable."""
    return Field(name or f"regions ({regions.detector or 'set'})", [regions], kind="regions")


def correspondence_fields(
    source: Mesh,
    target: Mesh,
    matches: np.ndarray,
    *,
    truth: np.ndarray | None = None,
    samples: int | None = 1000,
) -> list[Field]:
    """Colour transfer source → target, and the geodesic error on the target with a truth.

    Parameters
    ----------
    source, target : Mesh
        The pair, in this order on the page.
    matches : ndarray of int, shape (n_target,)
        Matched source vertex of every target vertex (``albo match``'s CSV).
    truth : ndarray of int, shape (n_target,), optional
        True source vertex of every target vertex, −1 for none.
    samples : int or None
        Target vertices whose geodesic error is computed (farthest-point samples of the
        source, :func:`albo.evaluation.geodesic.geodesic_errors`; None: every vertex
        with a truth); every other target vertex shows the error of its nearest
        evaluated vertex.

    Returns
    -------
    list of Field
        ``correspondence`` (position colours), and with ``truth`` ``geodesic error``
        (dimensionless: distance / √area of the source) on the target only.
    """
    from albo.colors import position_colors

    matches = np.asarray(matches)
    if matches.shape != (target.n_vertices,) or not np.issubdtype(matches.dtype, np.integer):
        raise ValueError(
            f"the matches need one source vertex per target vertex: shape "
            f"({target.n_vertices},) of integers, got {matches.shape} {matches.dtype}"
        )
    if matches.min() < 0 or matches.max() >= source.n_vertices:
        raise ValueError(f"the matches must be source vertices in [0, {source.n_vertices - 1}]")
    colours = position_colors(source.vertices)
    fields = [Field("correspondence", [colours, colours[matches]], kind="rgb")]
    if truth is not None:
        from scipy.spatial import cKDTree

        from albo.evaluation.geodesic import geodesic_errors

        errors, evaluated = geodesic_errors(source, truth, matches, samples=samples)
        nearest = cKDTree(target.vertices[evaluated]).query(target.vertices)[1]
        fields.append(
            Field(
                "geodesic error",
                [None, errors[nearest]],
                units="distance / √area",
                label="geodesic error",
                cmap="inferno",
                limits=[(0.0, max(float(errors.max()), 1e-12))],
            )
        )
    return fields


def merge_fields(per_shape: Sequence[Sequence[Field]]) -> list[Field]:
    """One page's fields from each shape's own: fields of one name are shown together.

    Parameters
    ----------
    per_shape : sequence (one per shape) of sequences of single-shape Field
        A field given on some shapes only is drawn gray on the others. Fields of the
        same name keep their common first steps (two spectra of different k).

    Returns
    -------
    list of Field
        In order of first appearance, each with one entry per shape.
    """
    order: dict[str, list[Field | None]] = {}
    for index, fields in enumerate(per_shape):
        for spec in fields:
            entries = order.setdefault(spec.name, [None] * len(per_shape))
            entries[index] = spec
    merged = []
    for entries in order.values():
        present = [spec for spec in entries if spec is not None]
        first = present[0]
        n_steps = min(len(spec.steps) for spec in present)
        values = [
            None
            if spec is None
            else (
                np.atleast_2d(spec.values[0])[:n_steps]
                if first.kind == "scalar"
                else spec.values[0]
            )
            for spec in entries
        ]
        merged.append(
            Field(
                first.name,
                values,
                kind=first.kind,
                steps=first.steps[:n_steps],
                units=first.units,
                label=first.label,
                cmap=first.cmap,
                limits=None if first.limits is None else first.limits[:n_steps],
                robust=first.robust,
                symmetric=first.symmetric,
                eigenvalues=_per_shape(entries, "eigenvalues", n_steps),
                heat_times=_per_shape(entries, "heat_times", None),
            )
        )
    return merged


def _per_shape(entries: list[Field | None], name: str, n_steps: int | None) -> list[Any] | None:
    """One shape's ``eigenvalues`` or ``heat_times`` for each entry (None if none has them)."""
    if all(spec is None or getattr(spec, name) is None for spec in entries):
        return None
    return [
        None
        if spec is None or getattr(spec, name) is None
        else np.asarray(getattr(spec, name)[0])[:n_steps]
        for spec in entries
    ]


def top_centre_vertex(mesh: MeshLike) -> int:
    """The vertex nearest to the centre of the top face (+z) of the bounding box.

    On z-up TOSCA animals this is a point in the middle of the back.
    """
    mesh = as_mesh(mesh)
    low, high = mesh.vertices.min(axis=0), mesh.vertices.max(axis=0)
    target = np.array([(low[0] + high[0]) / 2, (low[1] + high[1]) / 2, high[2]])
    return int(np.argmin(np.linalg.norm(mesh.vertices - target, axis=1)))
