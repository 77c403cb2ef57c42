import numpy as np
import pytest
import scipy.sparse as sp

import albo
from albo.factorization import (
    BACKENDS,
    NotPositiveDefiniteError,
    available_backends,
    describe_backend,
    factor_spd,
    resolve_backend,
)
from albo.linalg import shift_for
from shapes import icosphere

INSTALLED = available_backends()


@pytest.fixture(scope="module")
def shifted():
    op = albo.laplacian(icosphere(3))
    return sp.csc_matrix(op.stiffness - shift_for(op.stiffness, op.mass) * op.mass)


def test_auto_is_the_first_installed_backend_and_superlu_is_always_there():
    assert INSTALLED[-1] == "superlu"
    assert list(INSTALLED) == [b for b in BACKENDS if b in INSTALLED]
    assert resolve_backend("auto") == INSTALLED[0]


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_solves_in_the_input_order(shifted, backend):
    if backend not in INSTALLED:
        pytest.skip(f"{backend} is not installed here")
    rhs = np.random.default_rng(0).standard_normal((shifted.shape[0], 3))
    factor = factor_spd(shifted, backend=backend)
    assert factor.backend == backend
    np.testing.assert_allclose(shifted @ factor.solve(rhs), rhs, atol=1e-9)
    np.testing.assert_allclose(shifted @ factor.solve(rhs[:, 0]), rhs[:, 0], atol=1e-9)


@pytest.mark.parametrize("backend", BACKENDS)
def test_every_backend_refuses_an_indefinite_matrix(backend):
    if backend not in INSTALLED:
        pytest.skip(f"{backend} is not installed here")
    indefinite = sp.csc_matrix(np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    with pytest.raises(NotPositiveDefiniteError, match="not positive definite"):
        factor_spd(indefinite, backend=backend)


def test_unknown_and_missing_backends_say_what_to_do(monkeypatch):
    with pytest.raises(ValueError, match="unknown factorization backend 'umfpack'.*'cholespy'"):
        resolve_backend("umfpack")
    monkeypatch.setattr("albo.factorization._installed", lambda backend: backend == "superlu")
    assert available_backends() == ("superlu",)
    with pytest.raises(ValueError, match="not installed: pip install cholespy"):
        resolve_backend("cholespy")


def test_the_slow_backend_says_how_to_get_the_fast_one():
    assert "pip install cholespy" in describe_backend("superlu")
    assert "pip install" not in describe_backend("cholespy")
