"""Householder QR of many small tangent bases in one compiled call (the Benettin step).

For each member's ``d x k`` matrix of tangent vectors ``M`` (columns), :func:`qr_logs` returns
the ``Q`` of the thin QR factorisation ``M = Q R`` with the signs of ``diag R`` absorbed
(``R_ii > 0``; this ``Q`` is unique for a full-rank ``M``) and ``log R_ii``. The factorisation
is Householder's (Golub & Van Loan, *Matrix Computations*, 4th ed., Alg. 5.2.1), as LAPACK's
``geqrf``; one numba call over all members replaces a LAPACK call per member and the numpy
calls around it, which dominate the cost of a small system's QR every ``tau``. A member with a
non-finite entry gets NaN in ``Q`` and in its logarithms.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["qr_logs", "qr_rows"]


@njit(cache=True, nogil=True)
def _householder(a: np.ndarray, v: np.ndarray, q: np.ndarray, logs: np.ndarray) -> None:
    """One member: ``a (d, k)`` (overwritten) to ``q (d, k)`` and ``logs (k,)``; ``v (k, d)``
    is scratch."""
    d, k = a.shape
    for c in range(k):
        # Householder vector of column c below the diagonal: H x = alpha e_c, computed on
        # x / max|x| (the reflection does not depend on the scale; no under- or overflow)
        scale = 0.0
        for r in range(c, d):
            scale = max(scale, abs(a[r, c]))
        for r in range(d):
            v[c, r] = 0.0
        if scale == 0.0:
            logs[c] = -math.inf
            continue
        norm = 0.0
        for r in range(c, d):
            v[c, r] = a[r, c] / scale
            norm += v[c, r] * v[c, r]
        norm = math.sqrt(norm)
        alpha = -norm if v[c, c] >= 0 else norm  # R_cc / scale
        v[c, c] -= alpha
        vv = 0.0
        for r in range(c, d):
            vv += v[c, r] * v[c, r]
        for cc in range(c, k):
            s = 0.0
            for r in range(c, d):
                s += v[c, r] * a[r, cc]
            s *= 2.0 / vv
            for r in range(c, d):
                a[r, cc] -= s * v[c, r]
        for r in range(c, d):
            v[c, r] /= math.sqrt(vv)
        logs[c] = math.log(norm) + math.log(scale)
        a[c, c] = alpha * scale  # R_cc
    # Q = H_0 H_1 ... H_{k-1} [I; 0], then the columns times sign(R_cc)
    for r in range(d):
        for c in range(k):
            q[r, c] = 1.0 if r == c else 0.0
    for c in range(k - 1, -1, -1):
        for cc in range(k):
            s = 0.0
            for r in range(c, d):
                s += v[c, r] * q[r, cc]
            for r in range(c, d):
                q[r, cc] -= 2.0 * s * v[c, r]
    for c in range(k):
        if a[c, c] < 0:
            for r in range(d):
                q[r, c] = -q[r, c]


@njit(cache=True, nogil=True)
def _qr_logs(m: np.ndarray, q: np.ndarray, logs: np.ndarray) -> None:
    n, d, k = m.shape
    a = np.empty((d, k))
    v = np.empty((k, d))
    for j in range(n):
        finite = True
        for r in range(d):
            for c in range(k):
                a[r, c] = m[j, r, c]
                finite = finite and math.isfinite(a[r, c])
        if not finite:
            q[j] = np.nan
            logs[j] = np.nan
            continue
        _householder(a, v, q[j], logs[j])


@njit(cache=True, nogil=True)
def _qr_rows(state: np.ndarray, d: int, k: int, n: int, logs: np.ndarray) -> None:
    b = state.shape[1]
    a = np.empty((d, k))
    v = np.empty((k, d))
    q = np.empty((d, k))
    lg = np.empty(k)
    for j in range(b):
        finite = True
        for r in range(d):
            for c in range(k):
                a[r, c] = state[d + r * k + c, j]
                finite = finite and math.isfinite(a[r, c])
        if not finite:  # a failed lane (parked): zero tangent rows, NaN logarithms
            for r in range(d * k):
                state[d + r, j] = 0.0
            if j < n:
                logs[j] = np.nan
            continue
        _householder(a, v, q, lg)
        for r in range(d):
            for c in range(k):
                state[d + r * k + c, j] = q[r, c]
        if j < n:
            logs[j] = lg


def qr_logs(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(Q, log R_ii)`` of the thin QR factorisation of every ``m[j]`` (``(n, d, k)``,
    ``k <= d``), signs of ``diag R`` absorbed into ``Q`` (``R_ii > 0``).

    Returns
    -------
    q, logs
        ``(n, d, k)`` orthonormal columns and ``(n, k)`` logarithms of the diagonal of ``R``
        (``-inf`` for a dependent column; NaN for a member with a non-finite entry).

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.chaos._qr import qr_logs
    >>> m = np.array([[[3.0, 1.0], [4.0, 2.0]]])
    >>> q, logs = qr_logs(m)
    >>> bool(np.allclose(q[0].T @ q[0], np.eye(2))), np.round(np.exp(logs), 12).tolist()
    (True, [[5.0, 0.4]])
    """
    m = np.ascontiguousarray(m, dtype=np.float64)
    if m.ndim != 3 or m.shape[2] > m.shape[1]:
        raise ValueError(f"m must have shape (n, d, k) with k <= d, got {m.shape}")
    q = np.empty_like(m)
    logs = np.empty(m.shape[::2])
    _qr_logs(m, q, logs)
    return q, logs


def qr_rows(state: np.ndarray, d: int, k: int, n: int) -> np.ndarray:
    """:func:`qr_logs` on the tangent rows of a batch state, in place: ``state (nvars, B)``
    holds ``Z (d)`` then ``M`` (``d x k``, row-major: row ``d + i k + j`` is component ``i``
    of vector ``j``) in every lane; ``M`` is replaced by its ``Q`` (signs of ``diag R``
    absorbed), a lane with a non-finite entry by zeros.

    Returns
    -------
    ``(n, k)`` the logarithms of ``diag R`` of the first ``n`` lanes (NaN for a non-finite
    lane).

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.chaos._qr import qr_rows

    ``Z = (0, 0)`` and ``M = [[3, 1], [4, 2]]`` in one lane (rows ``3, 1, 4, 2``):

    >>> state = np.array([[0.0], [0.0], [3.0], [1.0], [4.0], [2.0]])
    >>> logs = qr_rows(state, 2, 2, 1)
    >>> m = state[2:, 0].reshape(2, 2)
    >>> np.round(np.exp(logs), 12).tolist(), bool(np.allclose(m.T @ m, np.eye(2)))
    ([[5.0, 0.4]], True)
    """
    if state.ndim != 2 or state.shape[0] < d + d * k or not 1 <= k <= d:
        raise ValueError(f"state must have shape (>= d + d k, B), got {state.shape}, d={d}, k={k}")
    logs = np.empty((n, k))
    _qr_rows(state, d, k, n, logs)
    return logs
