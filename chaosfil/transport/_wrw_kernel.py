"""Numba kernels of the WRW mixture likelihood (private; arrays in, arrays out, no checks).

One pass over the data with the ``J + 1`` tiers in the inner loop, no ``(n, J+1)``
temporaries: the log-density ``log sum_j w_j r_j exp(-r_j v)`` by a stable log-sum-exp, and
the responsibility sums the analytic gradient needs.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def wrw_logpdf(v: np.ndarray, logw: np.ndarray, rates: np.ndarray) -> np.ndarray:
    """``log phi(v_i)`` for ``phi(v) = sum_j w_j r_j exp(-r_j v)``."""
    n, m = v.size, rates.size
    logr = np.log(rates)
    out = np.empty(n)
    c = np.empty(m)
    for i in range(n):
        cmax = -np.inf
        for j in range(m):
            c[j] = logw[j] + logr[j] - rates[j] * v[i]
            cmax = max(cmax, c[j])
        s = 0.0
        for j in range(m):
            s += math.exp(c[j] - cmax)
        out[i] = cmax + math.log(s)
    return out


@numba.njit(cache=True)
def wrw_loglik_terms(v: np.ndarray, logw: np.ndarray, rates: np.ndarray):
    """``(ln L, sum_ij r_ij (j+1), sum_ij r_ij (j+1)(1 - rate_j v_i))``, ``r_ij`` the
    responsibilities (posterior tier probabilities)."""
    n, m = v.size, rates.size
    logr = np.log(rates)
    c = np.empty(m)
    ll, a, b = 0.0, 0.0, 0.0
    for i in range(n):
        cmax = -np.inf
        for j in range(m):
            c[j] = logw[j] + logr[j] - rates[j] * v[i]
            cmax = max(cmax, c[j])
        s, sa, sb = 0.0, 0.0, 0.0
        for j in range(m):
            e = math.exp(c[j] - cmax)
            s += e
            sa += e * (j + 1)
            sb += e * (j + 1) * (1.0 - rates[j] * v[i])
        ll += cmax + math.log(s)
        a += sa / s
        b += sb / s
    return ll, a, b
