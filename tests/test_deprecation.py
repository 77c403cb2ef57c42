"""Old call forms keep working for one release, with a DeprecationWarning (issue 13)."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import albo
from albo.deprecation import keyword_only_after
from shapes import icosphere


def test_options_passed_by_position_still_work_with_a_warning():
    mesh = icosphere(2)
    with pytest.warns(DeprecationWarning, match=r"passing psi, pairing to anisotropic_laplacian"):
        old = albo.anisotropic_laplacian(mesh, 5.0, "exp", "cross")
    new = albo.anisotropic_laplacian(mesh, 5.0, psi="exp", pairing="cross")
    assert old.params == new.params
    assert (old.stiffness != new.stiffness).nnz == 0
    with pytest.warns(DeprecationWarning, match="normalize_area to laplacian"):
        scaled = albo.laplacian(mesh, "voronoi", True)
    assert scaled.params["normalize_area"] is True
    spectrum = albo.eigen(new, k=6)
    with pytest.warns(DeprecationWarning, match="scaled to hks"):
        np.testing.assert_array_equal(
            albo.hks(spectrum, None, True), albo.hks(spectrum, scaled=True)
        )


def test_the_signature_is_the_new_one_and_misuse_is_refused():
    parameters = inspect.signature(albo.anisotropic_laplacian).parameters
    assert parameters["psi"].kind is inspect.Parameter.KEYWORD_ONLY
    assert parameters["alpha"].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD

    @keyword_only_after(1)
    def f(a, *, b=0, c=0):
        return a, b, c

    assert f(1, b=2) == (1, 2, 0)
    with pytest.warns(DeprecationWarning):
        assert f(1, 2, 3) == (1, 2, 3)
    with pytest.raises(TypeError, match="at most 3 arguments"):
        f(1, 2, 3, 4)
    with pytest.raises(TypeError, match="'b' twice"):
        f(1, 2, b=2)
