import tracemalloc

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sp

from albo.memory import (
    MemoryBudgetError,
    available_memory,
    check_memory,
    dense_eigen_bytes,
    format_bytes,
)


def test_dense_estimate_bounds_the_measured_peak():
    # tracemalloc sees NumPy's allocations, LAPACK's workspace arrays included.
    n, k = 1200, 10
    rng = np.random.default_rng(0)
    stiffness = sp.random(n, n, density=5 / n, random_state=rng)
    stiffness = stiffness + stiffness.T + 10 * sp.identity(n)
    mass = sp.identity(n, format="csr")
    tracemalloc.start()
    scipy.linalg.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, k - 1])
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert 0.5 * dense_eigen_bytes(n, k) < peak <= dense_eigen_bytes(n, k)


def test_over_budget_is_refused_with_the_estimate():
    need = dense_eigen_bytes(52565, 10)
    with pytest.raises(MemoryBudgetError) as caught:
        check_memory(need, what="a dense eigensolve", advice="use --solver block", budget=10**9)
    message = str(caught.value)
    assert format_bytes(need) in message and "1.0 GB available" in message
    assert "use --solver block" in message
    check_memory(10**6, what="x", advice="y", budget=10**9)


def test_the_default_budget_is_the_available_memory(monkeypatch):
    monkeypatch.setattr("albo.memory.available_memory", lambda: 2 * 10**9)
    with pytest.raises(MemoryBudgetError, match="1.6 GB available"):
        check_memory(2 * 10**9, what="x", advice="y")
    monkeypatch.setattr("albo.memory.available_memory", lambda: None)
    check_memory(10**15, what="x", advice="y")


def test_this_machine_reports_its_memory():
    assert available_memory() > 10**8


def test_format_bytes():
    assert format_bytes(999) == "999 B"
    assert format_bytes(24.1e9) == "24.1 GB"
