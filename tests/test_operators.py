"""FEM operators: libigl agreement at α = 0, symmetry/PSD on every real mesh, conventions."""

from __future__ import annotations

import json
import warnings

import igl
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

import albo
from albo.cli import main
from albo.io import parse_mesh
from albo.operators import (
    Operator,
    anisotropic_laplacian,
    kim_laplacian,
    laplacian,
    load_operator,
    mass_matrix,
    stiffness_matrix,
)
from albo.tensor import face_tensors
from conftest import SHARED_DATA
from shapes import icosphere


def _relative_max_abs(a, b) -> float:
    return abs(sp.csr_matrix(a) - sp.csr_matrix(b)).max() / abs(sp.csr_matrix(b)).max()


def _assert_matches_libigl(mesh) -> None:
    cot = igl.cotmatrix(mesh.vertices, mesh.faces)
    voronoi = igl.massmatrix(mesh.vertices, mesh.faces, igl.MASSMATRIX_TYPE_VORONOI)
    for op in (
        laplacian(mesh),
        anisotropic_laplacian(mesh, alpha=0.0),
        anisotropic_laplacian(mesh, alpha=0.0, psi="exp", pairing="cross", angle=0.6),
        kim_laplacian(mesh, alpha=0.0),
    ):
        assert _relative_max_abs(op.stiffness, -cot) <= 1e-12, op.params["kind"]
        assert _relative_max_abs(op.mass, voronoi) <= 1e-12, op.params["kind"]


def test_alpha_zero_is_libigl_cotangent_and_voronoi_on_wolf(wolf):
    _assert_matches_libigl(wolf)


def test_alpha_zero_is_libigl_cotangent_and_voronoi_on_armadillo(shared_data):
    _assert_matches_libigl(albo.load_mesh(shared_data / "classic" / "armadillo.obj"))


def test_other_mass_types_match_libigl(wolf):
    V, F = wolf.vertices, wolf.faces
    bary = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_BARYCENTRIC)
    full = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_FULL)
    assert _relative_max_abs(mass_matrix(wolf, "barycentric"), bary) <= 1e-12
    assert _relative_max_abs(mass_matrix(wolf, "fem"), full) <= 1e-12
    for kind in ("voronoi", "barycentric", "fem"):
        np.testing.assert_allclose(mass_matrix(wolf, kind).sum(), wolf.area, rtol=1e-12)


# -- must-hold 2: every real mesh, every parameter combination -------------------------


def _shared_meshes() -> list[str]:
    if not SHARED_DATA.is_dir():
        return ["(no shared data)"]
    files = sorted(SHARED_DATA.glob("*/*.off")) + sorted(SHARED_DATA.glob("*/*.obj"))
    return [str(path.relative_to(SHARED_DATA)) for path in files]


class _PsdChecker:
    """Checks operators of one mesh; the symbolic Cholesky analysis is shared by all of them."""

    def __init__(self) -> None:
        cholmod = pytest.importorskip("sksparse.cholmod", reason="the PSD proof uses CHOLMOD")
        self.analyze = cholmod.analyze
        self.not_positive_definite = cholmod.CholmodNotPositiveDefiniteError
        self.factor = None
        self.pattern: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self, op: Operator) -> None:
        """Symmetric, S·1 = 0, finite, and generalized eigenvalues ≥ −1e-10·λ_max.

        With M diagonal, the eigenvalues of (S, M) are those of A = M^-½ S M^-½. The
        largest diagonal entry of A is a Rayleigh quotient, hence ≤ λ_max, so a
        successful LLᵀ factorization of A + τI with τ = 1e-10·max(A_ii) proves
        λ_min > −τ ≥ −1e-10·λ_max.
        """
        S, M = op.stiffness, op.mass
        scale = abs(S).max()
        assert np.all(np.isfinite(S.data)) and np.all(np.isfinite(M.data))
        assert abs(S - S.T).max() <= 1e-12 * scale
        assert np.abs(S @ np.ones(op.n)).max() <= 1e-10 * scale
        # scale the stored entries in place (no sparse product), then add τ on the diagonal;
        # operators of one mesh mostly share the pattern, and then one analysis serves all
        scaled = S.tocsc(copy=True)
        inverse_root = 1.0 / np.sqrt(M.diagonal())
        columns = np.repeat(np.arange(op.n), np.diff(scaled.indptr))
        scaled.data *= inverse_root[scaled.indices] * inverse_root[columns]
        tau = 1e-10 * scaled.diagonal().max()
        shifted = (scaled + tau * sp.identity(op.n, format="csc")).tocsc()
        pattern = (shifted.indptr, shifted.indices)
        if self.pattern is None or any(
            not np.array_equal(mine, theirs)
            for mine, theirs in zip(pattern, self.pattern, strict=True)
        ):
            # supernodal = LLᵀ, which fails on a non-positive pivot (simplicial LDLᵀ would not)
            self.factor = self.analyze(shifted, mode="supernodal")
            self.pattern = pattern
        try:
            self.factor.cholesky_inplace(shifted)
        except self.not_positive_definite:  # pragma: no cover - the failure being tested
            pytest.fail(f"not PSD: {op.params}")


@pytest.mark.filterwarnings("ignore::albo.tensor.TensorWarning")  # exp at α = 100 decouples
@pytest.mark.parametrize("name", _shared_meshes())
def test_operators_symmetric_psd_on_every_shared_mesh(shared_data, name):
    mesh = parse_mesh(shared_data / name)  # raw: orientation/duplicate problems included
    curvature = albo.principal_curvature(mesh)
    check = _PsdChecker()
    for builder in (anisotropic_laplacian, kim_laplacian):
        isotropic = None
        for alpha in (0.0, 1.0, 10.0, 100.0):
            for psi in ("rational", "exp"):
                for angle in (0.0, np.pi / 4):
                    op = builder(mesh, alpha=alpha, psi=psi, angle=angle, curvature=curvature)
                    if alpha == 0.0 and isotropic is not None:
                        # ψ ≡ 1 for every ψ and angle: the same matrix, checked once
                        assert (op.stiffness != isotropic.stiffness).nnz == 0
                        continue
                    isotropic = op if alpha == 0.0 else isotropic
                    check(op)


def test_psd_check_detects_an_indefinite_matrix(wolf):
    op = laplacian(wolf)
    i, j = wolf.edges[0]
    difference = np.zeros(op.n)
    difference[[i, j]] = [1.0, -1.0]
    energy = difference @ op.stiffness @ difference
    # subtracting energy/2 · f fᵀ (f = e_i − e_j) keeps S symmetric with S·1 = 0, but fᵀSf < 0
    dent = sp.csr_matrix(([1.0, -1.0, -1.0, 1.0], ([i, i, j, j], [i, j, i, j])), shape=(op.n, op.n))
    indefinite = Operator(op.stiffness - 0.5 * energy * dent, op.mass)
    with pytest.raises(pytest.fail.Exception, match="not PSD"):
        _PsdChecker()(indefinite)


# -- local formula, symmetry, degenerate input ------------------------------------------


def test_compact_and_full_tensor_paths_agree(wolf):
    tensors = face_tensors(wolf, albo.principal_curvature(wolf), 10.0, angle=0.3)
    compact = stiffness_matrix(wolf, tensors)
    full = stiffness_matrix(wolf, tensors.full())
    assert _relative_max_abs(compact, full) <= 1e-12


def test_single_triangle_local_stiffness():
    vertices = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.5, 1.5, 0]])
    mesh = albo.Mesh(vertices, [[0, 1, 2]])
    D = np.diag([0.3, 2.0, 0.0])[None]  # anisotropic, in the z = 0 plane
    K = stiffness_matrix(mesh, D).toarray()
    # direct FEM: ∇Φ_a constant, K_ab = A ∇Φ_aᵀ D ∇Φ_b with gradients from the inverse Jacobian
    jacobian = np.array([vertices[1, :2] - vertices[0, :2], vertices[2, :2] - vertices[0, :2]]).T
    grads = np.vstack([[-1.0, -1.0], np.eye(2)]) @ np.linalg.inv(jacobian)  # rows ∇Φ_a
    area = 0.5 * abs(np.linalg.det(jacobian))
    np.testing.assert_allclose(K, area * grads @ D[0, :2, :2] @ grads.T, atol=1e-14)


def test_stiffness_is_bitwise_symmetric_and_mass_positive(horse):
    op = anisotropic_laplacian(horse, alpha=10.0, angle=0.5)
    assert (op.stiffness != op.stiffness.T).nnz == 0
    assert op.mass.diagonal().min() > 0
    assert op.n == horse.n_vertices


def test_degenerate_faces_are_skipped_silently():
    mesh = icosphere(2)
    n = mesh.n_vertices
    # a zero-area sliver glued onto existing vertices, plus a collapsed face
    faces = np.vstack([mesh.faces, [[0, 0, 1]], [[mesh.faces[0, 0], mesh.faces[0, 1], n]]])
    vertices = np.vstack([mesh.vertices, mesh.vertices[[mesh.faces[0, 0]]]])  # repeated point
    degenerate = albo.Mesh(vertices, faces)
    assert np.count_nonzero(degenerate.face_areas == 0) == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for op in (
            laplacian(degenerate),
            anisotropic_laplacian(degenerate),
            kim_laplacian(degenerate),
            anisotropic_laplacian(degenerate, mass="fem"),
        ):
            assert np.all(np.isfinite(op.stiffness.data)) and np.all(np.isfinite(op.mass.data))
            assert op.params["skipped_faces"] == 2
    clean = laplacian(mesh)
    reduced = laplacian(degenerate).stiffness[:n, :n]
    assert _relative_max_abs(reduced, clean.stiffness) <= 1e-14


def test_mesh_without_area_is_refused():
    flat = albo.Mesh([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]], [[0, 1, 2]])
    with pytest.raises(ValueError, match="positive area"):
        anisotropic_laplacian(flat)
    with pytest.raises(ValueError, match="mass"):
        laplacian(icosphere(1), mass="lumped")


# -- must-hold 5: vertex permutations ---------------------------------------------------


@settings(max_examples=15, deadline=None)
@given(
    permutation=st.permutations(range(162)),
    alpha=st.sampled_from([0.0, 3.0, 25.0]),
    kind=st.sampled_from(["alb", "kim"]),
    mass=st.sampled_from(["voronoi", "fem"]),
)
def test_vertex_permutation_permutes_the_operator(permutation, alpha, kind, mass):
    mesh = icosphere(2)  # 162 vertices
    mesh = mesh.with_vertices(mesh.vertices * [1.0, 0.8, 1.3])  # non-umbilic
    order = np.asarray(permutation)  # new vertex i is old vertex order[i]
    inverse = np.argsort(order)
    permuted = albo.Mesh(mesh.vertices[order], inverse[mesh.faces])
    builder = anisotropic_laplacian if kind == "alb" else kim_laplacian
    base = builder(mesh, alpha=alpha, mass=mass, angle=0.2)
    moved = builder(permuted, alpha=alpha, mass=mass, angle=0.2)
    for attribute in ("stiffness", "mass"):
        expected = getattr(base, attribute)[order][:, order]
        assert _relative_max_abs(getattr(moved, attribute), expected) <= 1e-12


# -- units, scale, area normalization ---------------------------------------------------


def test_default_operator_is_scale_invariant(wolf):
    scale = 37.0
    base = anisotropic_laplacian(wolf, alpha=10.0)
    scaled = anisotropic_laplacian(wolf.with_vertices(wolf.vertices * scale), alpha=10.0)
    assert _relative_max_abs(scaled.stiffness, base.stiffness) <= 1e-10
    assert _relative_max_abs(scaled.mass, base.mass * scale**2) <= 1e-12
    # raw curvature (1/length) is not: the same α means something else after scaling
    raw = anisotropic_laplacian(wolf, alpha=10.0, curvature_scale="none")
    raw_scaled = anisotropic_laplacian(
        wolf.with_vertices(wolf.vertices * scale), alpha=10.0, curvature_scale="none"
    )
    assert _relative_max_abs(raw_scaled.stiffness, raw.stiffness) > 0.05


def test_normalize_area(wolf):
    op = anisotropic_laplacian(wolf, alpha=10.0, normalize_area=True, curvature_scale="none")
    np.testing.assert_allclose(op.mass.sum(), 1.0, rtol=1e-12)
    # a curvature computed on the original mesh is rescaled to the normalized one
    given_curvature = anisotropic_laplacian(
        wolf,
        alpha=10.0,
        normalize_area=True,
        curvature_scale="none",
        curvature=albo.principal_curvature(wolf),
    )
    assert _relative_max_abs(given_curvature.stiffness, op.stiffness) <= 1e-9
    assert laplacian(wolf, normalize_area=True).mass.sum() == pytest.approx(1.0)


def test_paper_alpha_values_slow_diffusion_across_the_horse_leg(horse):
    """α ∈ {5, 10, 20} (default scale) give graded anisotropic diffusion on a horse leg.

    Heat from a vertex on the front leg, one implicit Euler step of a few edge lengths:
    the spread around the leg shrinks steadily with α (own pairing) while the spread
    along the leg stays close to the isotropic one; the cross pairing does the opposite.
    """
    V = horse.vertices
    source = int(np.argmin(np.linalg.norm(V - [22.56, 112.43, 41.40], axis=1)))
    normal = horse.vertex_normals[source]
    axis = np.array([0.0, 0.0, 1.0])  # the leg is vertical
    axis = axis - axis @ normal * normal
    axis /= np.linalg.norm(axis)
    around = np.cross(normal, axis)
    offsets = V - V[source]
    window = np.linalg.norm(offsets, axis=1) < 20.0
    time = 4 * horse.edge_lengths.mean() ** 2
    curvature = albo.principal_curvature(horse)

    def spreads(alpha, pairing="own"):
        op = anisotropic_laplacian(horse, alpha=alpha, pairing=pairing, curvature=curvature)
        heat = sla.spsolve((op.mass + time * op.stiffness).tocsc(), op.mass[:, source].toarray())
        weights = heat.ravel() * window
        along = np.sqrt(weights @ (offsets @ axis) ** 2 / weights.sum())
        across = np.sqrt(weights @ (offsets @ around) ** 2 / weights.sum())
        return along, across

    along0, across0 = spreads(0.0)
    previous = across0
    for alpha in (5.0, 10.0, 20.0):
        along, across = spreads(alpha)
        assert across < 0.95 * previous, alpha  # steadily slower around the leg
        assert along > 0.85 * along0, alpha  # and not along it
        previous = across
    assert previous > 0.3 * across0  # α = 20 is strong but not degenerate
    along_cross, across_cross = spreads(10.0, "cross")
    assert along_cross < 0.6 * along0 and across_cross / along_cross > across0 / along0


def test_kim_reweighting_on_non_obtuse_faces():
    sphere = icosphere(3)
    mesh = sphere.with_vertices(sphere.vertices * [1.0, 1.0, 1.3])  # acute, anisotropic
    curvature = albo.principal_curvature(mesh)
    op = kim_laplacian(mesh, alpha=10.0, curvature=curvature)
    tensors = face_tensors(mesh, curvature, 10.0).full()
    V, F = mesh.vertices, mesh.faces
    # expected: Σ over faces of −cot/2 · ‖D_f ê‖ for each edge (a, b)
    rows, cols, values = [], [], []
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        edge = V[F[:, b]] - V[F[:, a]]
        u, w = V[F[:, a]] - V[F[:, c]], V[F[:, b]] - V[F[:, c]]
        cot = np.einsum("ij,ij->i", u, w) / np.linalg.norm(np.cross(u, w), axis=1)
        assert cot.min() > 0  # no obtuse angle: the PSD cap does not apply
        unit = edge / np.linalg.norm(edge, axis=1, keepdims=True)
        factor = np.linalg.norm(np.einsum("fij,fj->fi", tensors, unit), axis=1)
        rows.append(F[:, a])
        cols.append(F[:, b])
        values.append(-0.5 * cot * factor)
    off = sp.coo_matrix(
        (np.concatenate(values), (np.concatenate(rows), np.concatenate(cols))),
        shape=(mesh.n_vertices,) * 2,
    )
    off = off + off.T
    expected = off - sp.diags(np.asarray(off.sum(axis=1)).ravel())
    assert _relative_max_abs(op.stiffness, expected) <= 1e-12
    assert _relative_max_abs(op.stiffness, laplacian(mesh).stiffness) > 0.05


def test_kim_stays_psd_on_obtuse_triangles():
    rng = np.random.default_rng(0)
    mesh = icosphere(3)
    jittered = mesh.with_vertices(mesh.vertices + 0.03 * rng.standard_normal(mesh.vertices.shape))
    op = kim_laplacian(jittered, alpha=100.0)
    assert (jittered.face_areas > 0).all()
    lowest = sla.eigsh(op.stiffness, k=1, M=op.mass, sigma=-1e-3, which="LM")[0][0]
    highest = sla.eigsh(op.stiffness, k=1, M=op.mass, which="LA")[0][0]
    assert lowest >= -1e-10 * highest


# -- Operator objects -------------------------------------------------------------------


def test_params_are_json_and_save_load_round_trip(tmp_path, wolf):
    op = anisotropic_laplacian(wolf, alpha=5.0, psi=lambda k, a: np.exp(-a * k * k), angle=0.1)
    text = json.dumps(op.params)
    for key, value in {"kind": "alb", "alpha": 5.0, "pairing": "own", "mass": "voronoi"}.items():
        assert op.params[key] == value
    assert op.params["psi"].startswith("callable")
    assert op.params["curvature_method"] == "normal_cycle"
    assert "normalize_area" in op.params and json.loads(text) == op.params
    path = tmp_path / "op.npz"
    op.save(path)
    loaded = load_operator(path)
    assert (loaded.stiffness != op.stiffness).nnz == 0 and (loaded.mass != op.mass).nnz == 0
    assert loaded.params == op.params
    np.testing.assert_array_equal(loaded.curvature.kmax, op.curvature.kmax)
    laplacian(wolf).save(path)
    assert load_operator(path).curvature is None


def test_public_names():
    assert albo.Operator is Operator
    assert albo.anisotropic_laplacian is anisotropic_laplacian
    assert albo.laplacian is laplacian and albo.kim_laplacian is kim_laplacian


def test_cli_operator_writes_a_loadable_operator(tmp_path, wolf, capsys):
    path = tmp_path / "op.npz"
    code = main(["operator", "sample:wolf", "--alpha", "5", "--angle", "30", "-o", str(path)])
    assert code == 0 and "4344 vertices" in capsys.readouterr().out
    loaded = load_operator(path)
    expected = anisotropic_laplacian(wolf, alpha=5.0, angle=np.radians(30))
    assert _relative_max_abs(loaded.stiffness, expected.stiffness) == 0
    assert _relative_max_abs(loaded.mass, expected.mass) == 0
    assert loaded.params["alpha"] == 5.0 and loaded.params["kind"] == "alb"
    np.testing.assert_array_equal(loaded.curvature.kmin, expected.curvature.kmin)
    assert main(["operator", "sample:wolf", "--operator", "lb", "-o", str(path)]) == 0
    isotropic = load_operator(path)
    assert isotropic.params["kind"] == "lb" and isotropic.curvature is not None
    assert main(["operator", "sample:wolf", "-o", str(tmp_path / "op.mat")]) == 1


# -- registry and operator-like input -------------------------------------------------


def test_build_goes_through_the_registry(wolf):
    from albo.operators import OPERATOR_KINDS, build

    assert dict(OPERATOR_KINDS) == {
        "alb": anisotropic_laplacian,
        "lb": laplacian,
        "kim": kim_laplacian,
    }
    built = build("alb", wolf, alpha=3.0, mass="barycentric")
    direct = anisotropic_laplacian(wolf, alpha=3.0, mass="barycentric")
    assert built.params == direct.params
    assert (built.stiffness != direct.stiffness).nnz == 0
    assert (built.mass != direct.mass).nnz == 0
    assert build("lb", wolf).params["kind"] == "lb"
    with pytest.raises(ValueError, match=r"unknown operator kind 'alpha'.*'alb', 'lb', 'kim'"):
        build("alpha", wolf)
    with pytest.raises(ValueError, match=r"'lb' takes no option 'alpha'.*mass"):
        build("lb", wolf, alpha=1.0)


@pytest.mark.filterwarnings("ignore::albo.diffusion.DiffusionWarning")  # few steps on purpose
def test_as_operator_is_the_one_conversion(wolf):
    from albo.operators import as_operator

    op = laplacian(wolf)
    assert as_operator(op) is op
    pair = as_operator((op.stiffness, op.mass))
    assert isinstance(pair, Operator) and pair.params == {}
    assert (pair.stiffness != op.stiffness).nnz == 0
    with pytest.raises(TypeError, match=r"\(stiffness, mass\) pair"):
        as_operator(op.stiffness)
    # eigen and heat_diffusion read the same forms
    u0 = np.zeros(wolf.n_vertices)
    u0[0] = 1.0
    from_pair = albo.heat_diffusion((op.stiffness, op.mass), u0, 1.0, method="implicit")
    from_op = albo.heat_diffusion(op, u0, 1.0, method="implicit")
    np.testing.assert_array_equal(from_pair, from_op)
    with pytest.raises(TypeError, match="as an operator"):
        albo.heat_diffusion(op.stiffness, u0, 1.0)
