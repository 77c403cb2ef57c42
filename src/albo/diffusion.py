"""Heat diffusion ∂u/∂t = Δ_D u on a mesh, spectrally or by implicit Euler.

With the operator L = −M⁻¹S, the heat equation M ∂u/∂t = −S u has the solution
u(t) = Φ e^{−Λt} Φᵀ M u₀ in the eigenbasis (exact up to the truncation to k
eigenpairs), or is integrated by implicit Euler steps (M + hS) u_{j+1} = M u_j.
Both conserve the total heat 1ᵀMu under natural (Neumann) boundary conditions,
because 1ᵀS = 0. Time has units of length² (for a mesh in metres: m²).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from albo.linalg import factorize
from albo.operators import OperatorLike, as_operator
from albo.spectrum import Spectrum, eigen

__all__ = ["HEAT_RTOL", "DiffusionWarning", "heat_diffusion", "heat_kernel"]

#: Relative error (M-norm) of a heat solution above which :func:`heat_diffusion` warns.
HEAT_RTOL = 0.02


class DiffusionWarning(UserWarning):
    """A heat solution whose estimated error is above :data:`HEAT_RTOL`."""


def _times(t: Any) -> tuple[np.ndarray, bool]:
    """Validated times as a 1-D array and whether a scalar was given."""
    times = np.asarray(t, dtype=np.float64)
    scalar = times.ndim == 0
    times = times.reshape(-1)
    if times.size == 0 or not np.all(np.isfinite(times)) or np.any(times < 0):
        raise ValueError(f"times must be finite and non-negative, got {t!r}")
    return times, scalar


def heat_diffusion(
    op: OperatorLike,
    u0: np.ndarray,
    t: float | np.ndarray,
    *,
    method: str = "spectral",
    spectrum: Spectrum | None = None,
    steps: int = 1,
    k: int = 200,
) -> np.ndarray:
    """Diffuse the initial heat ``u0`` for time ``t``.

    Parameters
    ----------
    op : Operator or (stiffness, mass) pair
        The operator (S, M), as :func:`albo.operators.as_operator` reads it; heat flows
        by M ∂u/∂t = −S u.
    u0 : array_like, shape (n,) or (n, c)
        Initial temperature per vertex (c independent columns).
    t : float or array_like, shape (T,)
        Diffusion time(s) ≥ 0, in length² units.
    method : {"spectral", "implicit"}, default "spectral"
        "spectral": u = Φ e^{−Λt} Φᵀ M u₀ with the eigenpairs of ``spectrum``
        (components above the k-th eigenvalue are dropped, so at t = 0 this is
        the M-orthogonal projection of u₀). "implicit": ``steps`` backward-Euler
        steps of size t/steps, (M + (t/steps) S) u_{j+1} = M u_j, with one
        sparse factorization per requested time.
    spectrum : Spectrum, optional
        Eigenpairs of ``op`` for the spectral method; computed with
        ``eigen(op, k)`` if omitted.
    steps : int, default 1
        Number of implicit Euler steps per time.
    k : int, default 200
        Number of eigenpairs computed when ``spectrum`` is None (spectral method).

    Returns
    -------
    numpy.ndarray
        u(t), shape of ``u0`` for scalar ``t``, else (T, *u0.shape).

    Warns
    -----
    DiffusionWarning
        When the estimated relative error (M-norm, over all times and columns) is above
        :data:`HEAT_RTOL`. Spectral: the bound e^{−λ_k t} ‖u₀ − ΦΦᵀMu₀‖_M on the
        dropped components (no extra solve). Implicit: the difference from the same
        integration with half as many steps of twice the size (two steps of half the
        size when ``steps`` is 1), the first-order error estimate of backward Euler
        (one more factorization and at most ``steps`` / 2 solves per time).
    """
    op = as_operator(op)
    stiffness, mass = op.stiffness, op.mass
    n = stiffness.shape[0]
    initial = np.asarray(u0, dtype=np.float64)
    if initial.ndim not in (1, 2) or initial.shape[0] != n:
        raise ValueError(f"u0 must have shape ({n},) or ({n}, c), got {initial.shape}")
    if not np.all(np.isfinite(initial)):
        raise ValueError("u0 contains NaN or infinite values")
    times, scalar = _times(t)
    if method == "spectral":
        if spectrum is None:
            spectrum = eigen(op, k=min(k, n))
        if spectrum.n != n:
            raise ValueError(f"spectrum has {spectrum.n} vertices but the operator has {n}")
        coefficients = spectrum.vectors.T @ (mass @ initial)
        decay = np.exp(-np.outer(times, spectrum.values))
        if initial.ndim == 1:
            result = (decay * coefficients) @ spectrum.vectors.T
        else:
            result = np.einsum("nk,tk,kc->tnc", spectrum.vectors, decay, coefficients)
        # ‖u₀‖²_M − ‖Φᵀ M u₀‖²: the M-energy of the components beyond the basis
        dropped = max(float(np.sum(initial * (mass @ initial)) - np.sum(coefficients**2)), 0.0)
        bound = np.exp(-times * spectrum.values[-1]) * np.sqrt(dropped)
        _warn_if_inaccurate(
            float(np.sqrt(np.sum(bound**2))),
            _m_norm(mass, result),
            f"spectral heat with {spectrum.k} eigenpairs (dropped components up to",
            "use more eigenpairs (k) or method='implicit'",
        )
    elif method == "implicit":
        if isinstance(steps, bool) or int(steps) != steps or steps < 1:
            raise ValueError(f"steps must be a positive integer, got {steps!r}")
        steps = int(steps)
        result = np.stack(
            [_implicit_euler(stiffness, mass, initial, time, steps) for time in times]
        )
        # backward Euler's error is ≈ C/steps, so error(steps) ≈ |u_steps − u_other| ·
        # other / |steps − other|
        other = steps // 2 if steps > 1 else 2
        check = np.stack([_implicit_euler(stiffness, mass, initial, time, other) for time in times])
        _warn_if_inaccurate(
            _m_norm(mass, result - check) * other / abs(steps - other),
            _m_norm(mass, result),
            f"implicit Euler heat with {steps} step(s) is not converged (estimated error",
            "use more steps or method='spectral'",
        )
    else:
        raise ValueError(f"method must be 'spectral' or 'implicit', got {method!r}")
    return result[0] if scalar else result


def _m_norm(mass: Any, values: np.ndarray) -> float:
    """‖values‖_M over all leading (time) and trailing (column) axes."""
    rows = np.moveaxis(values, -2 if values.ndim == 3 else -1, 0).reshape(mass.shape[0], -1)
    return float(np.sqrt(max(float(np.sum(rows * (mass @ rows))), 0.0)))


def _warn_if_inaccurate(error: float, norm: float, what: str, remedy: str) -> None:
    """Warn (DiffusionWarning) when error / norm is above HEAT_RTOL."""
    if norm > 0 and error > HEAT_RTOL * norm:
        warnings.warn(
            f"{what} {100 * error / norm:.0f} % of the solution's M-norm); {remedy}",
            DiffusionWarning,
            stacklevel=4,  # the caller of heat_diffusion (past its keyword-only wrapper)
        )


def _implicit_euler(
    stiffness: Any, mass: Any, initial: np.ndarray, time: float, steps: int
) -> np.ndarray:
    """``steps`` backward-Euler steps of size time/steps from ``initial``."""
    if time == 0:
        return initial.copy()
    solve, _ = factorize(mass + (time / steps) * stiffness)
    u = initial
    for _ in range(steps):
        u = solve(mass @ u)
    return u


def heat_kernel(spectrum: Spectrum, t: float | np.ndarray, sources: int | np.ndarray) -> np.ndarray:
    """Heat kernel k_t(x, s) = Σᵢ e^{−λᵢt} φᵢ(x) φᵢ(s) from the eigenpairs.

    Parameters
    ----------
    spectrum : Spectrum
        Eigenpairs (truncated sum over its k pairs).
    t : float or array_like, shape (T,)
        Time(s) ≥ 0, in length² units.
    sources : int or array_like of int, shape (s,)
        Source vertex index or indices.

    Returns
    -------
    numpy.ndarray
        Shape (n,) for one time and one source, (n, s) for several sources,
        with a leading (T,) axis for several times. Units 1/length²: the heat
        at x after time t from a unit amount of heat placed at s, i.e.
        ``heat_diffusion(op, e_s / M_ss, t)``.
    """
    times, scalar_time = _times(t)
    indices = np.asarray(sources)
    if indices.size == 0 or not np.issubdtype(indices.dtype, np.integer):
        raise ValueError(f"sources must be vertex indices, got {sources!r}")
    if indices.min() < 0 or indices.max() >= spectrum.n:
        raise ValueError(f"sources must lie in [0, {spectrum.n - 1}], got {sources!r}")
    decay = np.exp(-np.outer(times, spectrum.values))
    at_sources = spectrum.vectors[indices.reshape(-1)]
    kernel = np.einsum("nk,tk,sk->tns", spectrum.vectors, decay, at_sources)
    if indices.ndim == 0:
        kernel = kernel[..., 0]
    return kernel[0] if scalar_time else kernel
