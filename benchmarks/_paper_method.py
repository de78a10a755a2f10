"""The paper's own rigid-filament integrator, written independently of chaosfil, in numba.

Hu et al. (2022) evolve Eqs. 3–4 with classical fourth-order Runge–Kutta and evaluate the arc-length
integral with Simpson's rule (supplement: ``Delta s = 1e-2``, ``Delta t = 1e-3 .. 1e-2``). Here the
field comes straight from the stream function of the cellular flow,

    Phi(x, y) = sin(k x) sin(k y) / k,   k = pi gamma,
    Phi_x = cos(k x) sin(k y),           Phi_y = sin(k x) cos(k y),

on the rod ``r(s) = (x, y) + s (cos theta, sin theta)``, ``s in [-1/2, 1/2]``:

    H = int Phi ds,   xdot = int Phi_y ds,   ydot = -int Phi_x ds,
    thetadot = 12 H - 6 (Phi(r(1/2)) + Phi(r(-1/2))),

with composite Simpson weights on ``n_nodes`` (odd) equispaced nodes. Units: lengths on L, time
on L/U0, theta in radians (not reduced). Everything is compiled with ``fastmath=False``; the
ensemble is parallel over members (``prange``) on numba's thread pool.

:func:`closed_form_field` (the closed-form H of DESIGN.md, with a Taylor branch for the sinc)
is the right-hand side used for scipy's DOP853 baseline, so that its error is not limited by a
quadrature rule.
"""

from __future__ import annotations

import math
import os

# numba's OpenMP workers must not spin while idle: on a shared machine that steals cores and
# inflates the CPU time this benchmark reports (only effective before OpenMP starts).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
import numpy as np

__all__ = [
    "simpson_weights",
    "simpson_field",
    "simpson_field_many",
    "rk4_ensemble",
    "closed_form_field",
]


def simpson_weights(n_nodes: int = 101) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``s_i`` on ``[-1/2, 1/2]`` and composite Simpson weights (summing to 1).

    ``n_nodes`` must be odd and >= 3 (``n_nodes = 101`` is the paper's ``Delta s = 1e-2``).
    """
    if n_nodes < 3 or n_nodes % 2 == 0:
        raise ValueError(f"n_nodes must be odd and >= 3 for Simpson's rule, got {n_nodes}")
    s = np.linspace(-0.5, 0.5, n_nodes)
    h = 1.0 / (n_nodes - 1)
    w = np.full(n_nodes, 2.0)
    w[1::2] = 4.0
    w[0] = w[-1] = 1.0
    return s, w * (h / 3.0)


@numba.njit(cache=False, fastmath=False, nogil=True)
def simpson_field(
    x: float, y: float, th: float, k: float, s: np.ndarray, w: np.ndarray
) -> tuple[float, float, float]:
    """``(xdot, ydot, thetadot)`` of the rod by Simpson's rule (units L/(L/U0), rad/(L/U0))."""
    c, sn = math.cos(th), math.sin(th)
    h = hx = hy = 0.0
    phi_first = phi_last = 0.0
    n = s.size
    for i in range(n):
        px = x + s[i] * c
        py = y + s[i] * sn
        sx, cx = math.sin(k * px), math.cos(k * px)
        sy, cy = math.sin(k * py), math.cos(k * py)
        phi = sx * sy / k
        h += w[i] * phi
        hx += w[i] * cx * sy
        hy += w[i] * sx * cy
        if i == 0:
            phi_first = phi
        if i == n - 1:
            phi_last = phi
    return hy, -hx, 12.0 * h - 6.0 * (phi_first + phi_last)


@numba.njit(cache=False, fastmath=False, parallel=True)
def simpson_field_many(Z: np.ndarray, k: float, s: np.ndarray, w: np.ndarray) -> np.ndarray:
    """:func:`simpson_field` at each row of ``Z (M, 3)``; returns ``(M, 3)``."""
    out = np.empty_like(Z)
    for m in numba.prange(Z.shape[0]):
        a, b, c = simpson_field(Z[m, 0], Z[m, 1], Z[m, 2], k, s, w)
        out[m, 0], out[m, 1], out[m, 2] = a, b, c
    return out


@numba.njit(cache=False, fastmath=False, parallel=True)
def rk4_ensemble(
    Z0: np.ndarray, k: float, t_end: float, dt: float, s: np.ndarray, w: np.ndarray
) -> np.ndarray:
    """Classical RK4 from ``Z0 (N, 3)`` to ``t_end`` with step ``dt`` (the last step shortened
    so that it lands on ``t_end``), in parallel over members. Returns ``Z(t_end) (N, 3)``."""
    n_full = int(math.floor(t_end / dt + 1e-9))
    last = t_end - n_full * dt
    out = np.empty_like(Z0)
    for m in numba.prange(Z0.shape[0]):
        x, y, th = Z0[m, 0], Z0[m, 1], Z0[m, 2]
        for j in range(n_full + 1):
            h = dt if j < n_full else last
            if h <= 1e-12 * dt:
                break
            a1, b1, c1 = simpson_field(x, y, th, k, s, w)
            a2, b2, c2 = simpson_field(
                x + 0.5 * h * a1, y + 0.5 * h * b1, th + 0.5 * h * c1, k, s, w
            )
            a3, b3, c3 = simpson_field(
                x + 0.5 * h * a2, y + 0.5 * h * b2, th + 0.5 * h * c2, k, s, w
            )
            a4, b4, c4 = simpson_field(x + h * a3, y + h * b3, th + h * c3, k, s, w)
            x += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            y += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            th += h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        out[m, 0], out[m, 1], out[m, 2] = x, y, th
    return out


@numba.njit(cache=False, fastmath=False)
def _sinc(z: float) -> float:
    z2 = z * z
    if z2 < 1e-4:
        return 1.0 + z2 * (-1.0 / 6 + z2 * (1.0 / 120 + z2 * (-1.0 / 5040 + z2 / 362880.0)))
    return math.sin(z) / z


@numba.njit(cache=False, fastmath=False)
def closed_form_field(t: float, Z: np.ndarray, k: float) -> np.ndarray:
    """The rigid field from the closed-form H of the cellular flow, ``solve_ivp`` signature
    ``f(t, Z, k) -> (3,)``; ``k = pi gamma``."""
    x, y, th = Z[0], Z[1], Z[2]
    c, sn = math.cos(th), math.sin(th)
    sa, sb = _sinc(0.5 * k * (c - sn)), _sinc(0.5 * k * (c + sn))
    dm, dp = k * (x - y), k * (x + y)
    h = (math.cos(dm) * sa - math.cos(dp) * sb) / (2.0 * k)
    h_x = 0.5 * (math.sin(dp) * sb - math.sin(dm) * sa)
    h_y = 0.5 * (math.sin(dm) * sa + math.sin(dp) * sb)
    phi_p = math.sin(k * (x + 0.5 * c)) * math.sin(k * (y + 0.5 * sn)) / k
    phi_m = math.sin(k * (x - 0.5 * c)) * math.sin(k * (y - 0.5 * sn)) / k
    out = np.empty(3)
    out[0], out[1], out[2] = h_y, -h_x, 12.0 * h - 6.0 * (phi_p + phi_m)
    return out
