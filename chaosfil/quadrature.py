r"""Gauss–Legendre quadrature on the filament, ``s in [-1/2, 1/2]``, and its node-count rule.

The integrand of ``H = int Phi(r_c + s p) ds`` is, for a trigonometric-polynomial flow, a sum of
``c_j exp(i omega_j s)`` with ``|omega_j| <= kmax`` (the flow's largest wavenumber). For
``f(s) = exp(i omega s)`` on an interval of length 1 the n-point Gauss–Legendre remainder obeys
(Abramowitz & Stegun 25.4.30; Davis & Rabinowitz, *Methods of Numerical Integration*, 2nd ed., §2.7)

.. math:: |E_n| \le \frac{2 (n!)^4}{(2n + 1) \, ((2n)!)^3} \, \omega^{2n}

(the factor 2 covers the real and imaginary parts). :func:`node_count` takes the smallest ``n``
for which the implied error of the rigid vector field (velocity and angular velocity) is below
the requested tolerance.
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["gauss_legendre", "gl_error_bound", "field_error_bound", "node_count", "MAX_NODES"]

#: Largest node count the rule will return.
MAX_NODES = 96


@functools.lru_cache(maxsize=128)
def _gl(n: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    x, w = np.polynomial.legendre.leggauss(n)
    return tuple(0.5 * x), tuple(0.5 * w)


def _refine(x: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Newton steps on ``P_n(x) = 0`` in the precision of ``x``; returns nodes and weights on
    ``[-1, 1]`` (``w = 2 / ((1 - x^2) P_n'(x)^2)``)."""
    one = x.dtype.type(1)
    for _ in range(3):
        p0, p1 = np.ones_like(x), x.copy()
        for k in range(2, n + 1):
            p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
        dp = n * (x * p1 - p0) / (x * x - one)
        x = x - p1 / dp
    p0, p1 = np.ones_like(x), x.copy()
    for k in range(2, n + 1):
        p0, p1 = p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k
    dp = n * (x * p1 - p0) / (x * x - one)
    return x, 2 / ((one - x * x) * dp * dp)


def gauss_legendre(n: int, dtype: type = float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``s_i`` in ``(-1/2, 1/2)`` and weights ``w_i`` (summing to 1) of n-point GL.

    ``dtype=numpy.longdouble`` refines numpy's float64 rule by Newton steps on the Legendre
    recurrence in long double, for long-double reference integrations.

    Notes
    -----
    Nodes in units of L (the arc length s of the rod); Gauss' formula of Abramowitz & Stegun
    25.4.29, mapped to [-1/2, 1/2].

    Examples
    --------
    n nodes integrate polynomials of degree ``2n - 1`` exactly on ``[-1/2, 1/2]``:

    >>> import numpy as np
    >>> from chaosfil.quadrature import gauss_legendre
    >>> s, w = gauss_legendre(5)
    >>> bool(np.isclose(w.sum(), 1.0)), bool(np.isclose(np.sum(w * s**8), 2 * 0.5**9 / 9))
    (True, True)
    """
    if not (isinstance(n, int | np.integer) and 1 <= n <= MAX_NODES):
        raise ValueError(f"n (quadrature nodes) must be an integer in [1, {MAX_NODES}], got {n!r}")
    s, w = _gl(int(n))
    if np.dtype(dtype) == np.float64:
        return np.array(s), np.array(w)
    x, wx = _refine(2 * np.array(s, dtype=dtype), int(n))
    return x / 2, wx / 2


def gl_error_bound(n: int, omega: float) -> float:
    """Bound on the n-point GL error for ``int_{-1/2}^{1/2} exp(i omega s) ds``.

    Notes
    -----
    ``omega`` in 1/L; Abramowitz & Stegun 25.4.30 (the bound in the module docstring).

    Examples
    --------
    The bound holds for the integral of ``exp(i omega s)``, ``2 sin(omega/2) / omega``:

    >>> import numpy as np
    >>> from chaosfil.quadrature import gauss_legendre, gl_error_bound
    >>> s, w = gauss_legendre(5)
    >>> err = abs(np.sum(w * np.exp(3j * s)) - 2 * np.sin(1.5) / 3)
    >>> bool(err <= gl_error_bound(5, 3.0))
    True
    """
    lg = (
        4 * math.lgamma(n + 1)
        - math.log(2 * n + 1)
        - 3 * math.lgamma(2 * n + 1)
        + 2 * n * math.log(max(abs(omega), 1e-300))
    )
    return 2.0 * math.exp(lg) if lg < 700 else math.inf


def field_error_bound(n: int, wavenumber: float, amplitude: float) -> float:
    """Bound on the quadrature error of the rigid field ``(xdot, ydot, thetadot)``.

    ``xdot, ydot`` integrate ``grad Phi`` (modes of size ``<= amplitude * wavenumber``) and
    ``thetadot = 12 H - ...`` integrates ``Phi`` with weight 12; ``amplitude`` bounds the sum of
    the moduli of the Fourier coefficients of ``Phi``.

    Notes
    -----
    ``wavenumber`` in 1/L, ``amplitude`` (max|Phi|) in U0 L; the bound is in U0 (and U0/L for
    thetadot); Abramowitz & Stegun 25.4.30 applied to Eqs. 3-4.

    Examples
    --------
    >>> import math
    >>> from chaosfil.quadrature import field_error_bound
    >>> k, amp = math.sqrt(2) * math.pi, 1 / math.pi        # the cellular flow at gamma = 1
    >>> field_error_bound(10, k, amp) < 1e-15 < field_error_bound(9, k, amp)
    True
    """
    return amplitude * max(wavenumber, 12.0) * gl_error_bound(n, wavenumber)


def node_count(wavenumber: float, amplitude: float, tol: float) -> int:
    """Smallest n whose :func:`field_error_bound` is at most ``tol`` (at least 2 nodes).

    Notes
    -----
    ``wavenumber`` in 1/L, ``amplitude`` in U0 L, ``tol`` in U0; docs/model.md ("Quadrature").

    Examples
    --------
    >>> import math
    >>> from chaosfil.quadrature import node_count
    >>> node_count(math.sqrt(2) * math.pi, 1 / math.pi, 1e-15)      # gamma = 1 (docs/model.md)
    10
    """
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
    for n in range(2, MAX_NODES + 1):
        if field_error_bound(n, wavenumber, amplitude) <= tol:
            return n
    raise ValueError(
        f"no Gauss-Legendre rule with <= {MAX_NODES} nodes reaches tol={tol:g} for wavenumber "
        f"{wavenumber:g}; lower the wavenumber (gamma) or loosen tol"
    )
