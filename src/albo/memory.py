"""Memory estimates for dense paths, checked before they allocate.

A dense generalized eigensolve of an n-vertex operator needs several n × n
float64 matrices (8 n² bytes each): 10⁵ vertices are 80 GB per matrix. Such a
request must be refused with the estimate, not end in the kernel's OOM killer.
:func:`check_memory` compares an estimate with the memory the system reports as
available (Linux ``MemAvailable``; total physical memory elsewhere).
"""

from __future__ import annotations

import os

__all__ = [
    "BUDGET_FRACTION",
    "MemoryBudgetError",
    "available_memory",
    "check_memory",
    "dense_eigen_bytes",
    "format_bytes",
]

#: Share of the available memory one dense step may plan to use.
BUDGET_FRACTION = 0.8
#: n × n float64 matrices alive at the peak of ``scipy.linalg.eigh(S, M, subset_by_index=…)``
#: on densified S and M: the two inputs and LAPACK's copies of both (overwrite off).
DENSE_EIGEN_MATRICES = 4


class MemoryBudgetError(ValueError):
    """A step would need more memory than the system has available."""


def format_bytes(size: float) -> str:
    """``size`` bytes as text with a decimal unit (``"24.1 GB"``)."""
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if abs(size) < 1000 or unit == "TB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1000
    raise AssertionError("unreachable")  # pragma: no cover


def available_memory() -> int | None:
    """Bytes of memory available to a new allocation, or ``None`` if unknown.

    Returns
    -------
    int or None
        Linux: ``MemAvailable`` of ``/proc/meminfo``; elsewhere the physical
        memory from ``os.sysconf``; ``None`` when neither is readable.
    """
    try:
        with open("/proc/meminfo", encoding="ascii") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, OSError, ValueError):
        return None


def dense_eigen_bytes(n: int, k: int) -> int:
    """Peak bytes of a dense generalized eigensolve of n × n matrices for k pairs.

    Parameters
    ----------
    n : int
        Matrix size (active vertices).
    k : int
        Eigenpairs kept (the (n, k) eigenvector block).

    Returns
    -------
    int
        ``8 · (4 n² + n k + 40 n)``: four n × n matrices, the eigenvectors and
        LAPACK's O(n) workspace; an upper bound (measured peaks at n = 3000: 235 MB
        for k = 10, 309 MB for k = n, estimates 289 MB and 360 MB).
    """
    return 8 * (DENSE_EIGEN_MATRICES * n * n + n * k + 40 * n)


def check_memory(need: int, *, what: str, advice: str, budget: int | None = None) -> None:
    """Refuse a step whose memory estimate exceeds the budget.

    Parameters
    ----------
    need : int
        Estimated peak bytes of the step.
    what : str
        The step, for the message (``"a dense eigensolve of 52,565 vertices"``).
    advice : str
        What to do instead (``"use solver='block'"``).
    budget : int, optional
        Bytes allowed; default :data:`BUDGET_FRACTION` of :func:`available_memory`
        (no check when that is unknown).

    Raises
    ------
    MemoryBudgetError
        If ``need > budget``; the message gives both numbers and ``advice``.
    """
    if budget is None:
        available = available_memory()
        if available is None:
            return
        budget = int(BUDGET_FRACTION * available)
    if need > budget:
        raise MemoryBudgetError(
            f"{what} needs about {format_bytes(need)} of memory, more than the "
            f"{format_bytes(budget)} available; {advice}"
        )
