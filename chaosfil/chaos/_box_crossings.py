"""Crossings of the sticking boxes' boundary lines, found on heyoka's continuous output.

A numba kernel over the Taylor polynomials of ``x`` and ``y`` (units L) over every step of a
batch (heyoka's continuous output, ``tcs[:, :2]``): the times at which a coordinate ``v``
crosses a line ``(n +- h) W`` (``W`` units L, ``h`` units W), i.e. enters or leaves a band
``|v/W - n| < h``. No Python runs per root; the kernel releases the GIL, so the engine's worker
threads run it in parallel.

Per step of size ``H`` the polynomial ``p(tau) = sum_j c_j tau^j`` (``tau = t - t_k``) is
bracketed by its start value ``c_0`` and the next step's (the state sequence, so a line at a
step boundary is crossed exactly once). The deviation from the chord is at most ``D = sum_{j>=2}
|c_j| H^j``, and ``p`` is monotone on the step when ``|c_1| > sum_{j>=2} j |c_j| H^{j-1}``:

* monotone steps cross exactly the lines between the two end values, once each;
* other steps with a line within ``D`` of the end values are sampled at
  :data:`_SAMPLES` + 1 points, each sign change of ``p - line`` being a crossing (two roots of
  one line within ``H / _SAMPLES`` of each other, an excursion shorter than that, are missed);
* each root is polished by Newton's method safeguarded by bisection in its bracket, to machine
  precision.

These are the roots that event functions ``cos(2 pi v/W) - cos(2 pi h)`` would give heyoka's
event detection (Biscani & Izzo 2021, MNRAS 504, 2614), without the events' Taylor series or a
Python callback per root.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: Subintervals on which a non-monotone step near a line is sampled.
_SAMPLES = 32


@njit(cache=True, nogil=True, inline="always")
def _poly(
    tcs: np.ndarray, k: int, ax: int, b: int, tau: float
) -> tuple[float, float]:  # pragma: no cover
    """Value and derivative at ``tau`` of variable ``ax``'s polynomial over step ``k`` of lane
    ``b`` (``tcs[k, ax, :, b]``)."""
    order = tcs.shape[2] - 1
    v = tcs[k, ax, order, b]
    dv = 0.0
    for j in range(order - 1, -1, -1):
        dv = dv * tau + v
        v = v * tau + tcs[k, ax, j, b]
    return v, dv


@njit(cache=True, nogil=True, inline="always")
def _root(
    tcs: np.ndarray,
    k: int,
    ax: int,
    b: int,
    line: float,
    ta: float,
    tb: float,
    fa: float,
    fb: float,
) -> float:  # pragma: no cover
    """The root of ``p - line`` (``p`` as in :func:`_poly`) in ``[ta, tb]`` (``fa``, ``fb``
    its values there, of opposite signs or zero): Newton's method from the chord, bisection
    whenever a step leaves the bracket. A Newton correction below ``1e-8`` of the bracket
    ends it: converging quadratically, its own error is ``|p''/2p'| 1e-16`` times the bracket
    squared, below 1e-16 of the bracket while ``|p''/p'|`` times the bracket is below 2."""
    if fa == 0.0:
        return ta
    width = tb - ta
    tau = ta + width * fa / (fa - fb) if fa != fb else 0.5 * (ta + tb)
    for _ in range(100):
        f, df = _poly(tcs, k, ax, b, tau)
        f -= line
        if f == 0.0:
            return tau
        if (f < 0.0) == (fa < 0.0):
            ta, fa = tau, f
        else:
            tb = tau
        new = tau - f / df if df != 0.0 else math.nan
        if ta < new < tb:
            if abs(new - tau) <= 1e-8 * width:
                return new
        else:
            new = 0.5 * (ta + tb)
        if abs(new - tau) <= 4e-16 * max(abs(tau), tb - ta, 1e-300):
            return new
        tau = new
    return tau


@njit(cache=True, nogil=True)
def _grow(a: np.ndarray) -> np.ndarray:  # pragma: no cover
    out = np.empty(2 * a.size, a.dtype)
    out[: a.size] = a
    return out


@njit(cache=True, nogil=True)
def line_crossings(
    times: np.ndarray, tcs: np.ndarray, state: np.ndarray, n_lanes: int, W: float, h: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover
    """Crossings of the lines ``(n +- h) W`` by ``x`` and ``y`` over a batch's steps.

    Parameters
    ----------
    times
        ``(S + 1, B)`` step boundaries of each lane (units L/U0).
    tcs
        ``(S, nvars, order + 1, B)`` Taylor coefficients over each step, in powers of
        ``t - times[k]``, of ``x`` (variable 0), ``y`` (1) and the others (C order).
    state
        ``(nvars, B)`` the state at ``times[S]`` (after the steps).
    n_lanes
        Lanes to scan (the first ``n_lanes``; the rest are padding).
    W, h
        Lattice spacing (units L) and the bands' half-width (units W, ``0 < h < 1/2``).

    Returns
    -------
    axis, lane, t, sgn, cell
        Per crossing: the coordinate (0: x, 1: y), its lane, time (units L/U0), direction (+1
        entering the band ``|v/W - n| < h``, -1 leaving it) and the band's index ``n``.
    """
    cap = 256
    axis_out = np.empty(cap, np.int64)
    lane = np.empty(cap, np.int64)
    tt = np.empty(cap)
    sgn = np.empty(cap, np.int64)
    cell = np.empty(cap, np.int64)
    m = 0
    n_steps, order, n_b = tcs.shape[0], tcs.shape[2] - 1, tcs.shape[3]
    iw = 1.0 / W
    p_at = np.empty(_SAMPLES + 1)  # the coordinate / W at the sample points of one step
    H = np.empty(n_b)
    dev = np.empty(n_b)  # sum_{j>=2} |c_j| H^(j-2); times H^2: the bound on |p - chord|
    for k in range(n_steps):
        for b in range(n_b):
            H[b] = times[k + 1, b] - times[k, b]
        for ax in range(2):
            # the lanes innermost: contiguous, vectorised
            for b in range(n_b):
                dev[b] = 0.0
            for j in range(order, 1, -1):
                for b in range(n_b):
                    dev[b] = dev[b] * H[b] + abs(tcs[k, ax, j, b])
            nxt = tcs[k + 1, ax, 0] if k + 1 < n_steps else state[ax]
            for b in range(n_lanes):
                d = dev[b] * H[b] * H[b] * iw
                u0, u1 = tcs[k, ax, 0, b] * iw, nxt[b] * iw
                lo, hi = min(u0, u1) - d, max(u0, u1) + d
                if not (H[b] > 0.0 and math.isfinite(lo + hi)):
                    continue  # a lane at its end, or a failed one (the engine reports it)
                # a line n + h or n - h within reach
                reach_p = math.floor(hi - h) != math.floor(lo - h)
                reach_m = math.floor(hi + h) != math.floor(lo + h)
                if not (reach_p or reach_m):
                    continue
                slope = 0.0  # sum_{j>=2} j |c_j| H^(j-2); monotone if |c_1| > slope H
                for j in range(order, 1, -1):
                    slope = slope * H[b] + j * abs(tcs[k, ax, j, b])
                n_sub = 1 if abs(tcs[k, ax, 1, b]) > slope * H[b] else _SAMPLES
                p_at[0], p_at[n_sub] = u0, u1
                for i in range(1, n_sub):
                    p_at[i] = _poly(tcs, k, ax, b, H[b] * i / n_sub)[0] * iw
                for s in (1.0, -1.0):  # lines n + h, then n - h
                    if not (reach_p if s > 0 else reach_m):
                        continue
                    for i in range(n_sub):
                        a0, a1 = p_at[i] - s * h, p_at[i + 1] - s * h
                        up = a1 > a0
                        first = int(math.floor(min(a0, a1))) + 1
                        for n in range(first, int(math.floor(max(a0, a1))) + 1):
                            ta, tb = H[b] * i / n_sub, H[b] * (i + 1) / n_sub
                            line = (n + s * h) * W
                            tau = _root(tcs, k, ax, b, line, ta, tb, (a0 - n) * W, (a1 - n) * W)
                            if m == lane.size:
                                axis_out, lane, tt = _grow(axis_out), _grow(lane), _grow(tt)
                                sgn, cell = _grow(sgn), _grow(cell)
                            axis_out[m] = ax
                            lane[m] = b
                            tt[m] = times[k, b] + tau
                            # entering: down through n + h, up through n - h
                            sgn[m] = 1 if (s > 0) != up else -1
                            cell[m] = n
                            m += 1
    return axis_out[:m], lane[:m], tt[:m], sgn[:m], cell[:m]
