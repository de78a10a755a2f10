"""Numba kernels of the WRW mixture likelihood (private; arrays in, arrays out, no checks).

One pass over the data with the ``J + 1`` tiers in the inner loop, no ``(n, J+1)``
temporaries: the log-density ``log sum_j w_j r_j exp(-r_j v)`` by a stable log-sum-exp, and
the responsibility sums the analytic gradient needs.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Largest Newton step of the bootstrap refits in ``(1/q, ln b)`` (a factor e^2 in b; ``1/q``
#: lies in ``(0, 1)``, so only ``ln b`` is ever capped).
MAX_STEP = 2.0
#: Double-precision machine epsilon: the refits stop where the decrease they predict is lost
#: in the round-off of the mean nll.
EPS = float(np.finfo(float).eps)
#: Newton fits (:func:`wrw_newton`) stop at a squared decrement of ``NEWTON_DEC_TOL / n``
#: (within ~1e-5 standard errors of the MLE) or after ``NEWTON_MAX_ITER`` iterations.
NEWTON_DEC_TOL = 1e-10
NEWTON_MAX_ITER = 50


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


@numba.njit(cache=True)
def wrw_grid_loglik(v: np.ndarray, logw: np.ndarray, logr: np.ndarray) -> np.ndarray:
    """``ln L`` at every point of an ``(s, t)`` grid: ``out[a, c] = sum_i log sum_j
    exp(logw[a, j]) exp(logr[c, j] - exp(logr[c, j]) v_i)``.

    ``logw`` (A, m): log tier weights per ``s``; ``logr`` (C, m): log rates per ``t``. The
    exponentials depend on ``t`` only, so they are computed once per ``(t, v_i)`` and shared by
    all ``s`` (``C n m`` exponentials instead of ``A C n m``); the log-sum-exp is shifted by
    ``max_j (log r_j - r_j v_i)``, which leaves every weighted sum ``>= min_j w_j > 0``.
    """
    n, m = v.size, logr.shape[1]
    na, nc = logw.shape[0], logr.shape[0]
    w = np.exp(logw)
    out = np.zeros((na, nc))
    e = np.empty(m)
    for c in range(nc):
        for i in range(n):
            cmax = -np.inf
            for j in range(m):
                e[j] = logr[c, j] - math.exp(logr[c, j]) * v[i]
                cmax = max(cmax, e[j])
            for j in range(m):
                e[j] = math.exp(e[j] - cmax)
            for a in range(na):
                s = 0.0
                for j in range(m):
                    s += w[a, j] * e[j]
                out[a, c] += cmax + math.log(s)
    return out


@numba.njit(cache=True)
def _log_weights(s: float, m: int, out: np.ndarray) -> None:
    """``out[j] = log w_j``, ``w_j ∝ q^-(j+1)``, ``q = 1 + e^s``, ``j = 0..m-1`` (sum 1)."""
    lq = s + math.log1p(math.exp(-s)) if s > 0 else math.log1p(math.exp(s))
    tot = 0.0
    for j in range(m):
        tot += math.exp(-j * lq)  # a_j - a_0 with a_j = -(j+1) ln q
    lse = -lq + math.log(tot)
    for j in range(m):
        out[j] = -(j + 1) * lq - lse


@numba.njit(cache=True)
def _mean_nll_derivs(
    v: np.ndarray,
    s: float,
    t: float,
    m: int,
    lw: np.ndarray,
    rates: np.ndarray,
    g: np.ndarray,
    H: np.ndarray,
) -> float:
    """Mean negative log-likelihood of the ``m = J + 1``-tier WRW at ``(s, t) = (ln(q-1),
    ln b)``, its gradient (to ``g``) and its Hessian (to ``H``), in one pass over ``v``.

    With ``c_j = log w_j(s) + (j+1) t - b^(j+1) v`` and responsibilities ``r_j``:
    ``d log phi = sum_j r_j dc_j`` and ``d2 log phi = sum_j r_j d2c_j + Cov_r(dc)``, where
    ``dc_j/ds = sig (m1 - (j+1))``, ``dc_j/dt = (j+1)(1 - b^(j+1) v)``,
    ``d2c_j/ds2 = sig (1 - sig)(m1 - (j+1)) - sig^2 Var_w``, ``d2c_j/dt2 = -(j+1)^2 b^(j+1) v``,
    ``d2c_j/dsdt = 0``; ``sig = (q-1)/q``, ``m1, Var_w`` the mean and variance of ``j+1``
    under the tier weights ``w``. ``ln L`` is summed with Neumaier's compensation: a plain
    sum of 1e6 terms is off by ~1e-14 of its value, more than the decreases that the last
    Newton steps' line search has to see.
    """
    _log_weights(s, m, lw)
    logr = np.empty(m)
    for j in range(m):
        logr[j] = (j + 1) * t
        rates[j] = math.exp(logr[j])
    m1, m2 = 0.0, 0.0
    for j in range(m):
        w = math.exp(lw[j])
        m1 += w * (j + 1)
        m2 += w * (j + 1) ** 2
    sig = 1.0 / (1.0 + math.exp(-s))
    c = np.empty(m)
    ll, gs, gt, hss, hst, htt = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    err = 0.0  # Neumaier's compensation of the ln L sum
    for i in range(v.size):
        cmax = -np.inf
        for j in range(m):
            c[j] = lw[j] + logr[j] - rates[j] * v[i]
            cmax = max(cmax, c[j])
        z, ra, ra2, rb, rb2, rab, rt2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        for j in range(m):
            e = math.exp(c[j] - cmax)
            k = j + 1.0
            bj = k * (1.0 - rates[j] * v[i])
            z += e
            ra += e * k
            ra2 += e * k * k
            rb += e * bj
            rb2 += e * bj * bj
            rab += e * k * bj
            rt2 += e * k * k * rates[j] * v[i]
        ra, ra2, rb, rb2, rab, rt2 = ra / z, ra2 / z, rb / z, rb2 / z, rab / z, rt2 / z
        term = cmax + math.log(z)
        tot = ll + term
        err += (ll - tot) + term if abs(ll) >= abs(term) else (term - tot) + ll
        ll = tot
        gs += sig * (m1 - ra)
        gt += rb
        hss += sig * (1.0 - sig) * (m1 - ra) + sig * sig * (ra2 - ra * ra)
        hst += sig * (ra * rb - rab)
        htt += rb2 - rb * rb - rt2
    n = v.size
    hss -= n * sig * sig * (m2 - m1 * m1)
    g[0], g[1] = -gs / n, -gt / n
    H[0, 0], H[0, 1], H[1, 0], H[1, 1] = -hss / n, -hst / n, -hst / n, -htt / n
    return -(ll + err) / n


@numba.njit(cache=True)
def _tier_probs(s: float) -> tuple[float, float]:
    """``(p, 1 - p)`` with ``p = 1/q = 1/(1 + e^s)``, each to full relative precision."""
    if s > 0.0:
        e = math.exp(-s)
        return e / (1.0 + e), 1.0 / (1.0 + e)
    e = math.exp(s)
    return 1.0 / (1.0 + e), e / (1.0 + e)


@numba.njit(cache=True)
def _moved_s(s: float, p: float, u: float, dp: float, lo: float, hi: float) -> float:
    """``s = ln(u/p)`` after the step ``p -> p + dp`` (``p = 1/(1 + e^s)``, ``u = 1 - p``),
    projected onto ``[lo, hi]``: ``s + log1p(-dp/u) - log1p(dp/p)``, a bound where ``p + dp``
    leaves ``(0, 1)``."""
    if 1.0 + dp / p <= 0.0:
        return hi
    if 1.0 - dp / u <= 0.0:
        return lo
    return min(max(s + math.log1p(-dp / u) - math.log1p(dp / p), lo), hi)


@numba.njit(cache=True)
def wrw_newton(
    v: np.ndarray,
    phi0: np.ndarray,
    m: int,
    lo: np.ndarray,
    hi: np.ndarray,
    dec_tol: float,
    max_iter: int,
):
    """Maximum-likelihood fit of the ``m``-tier WRW to ``v = l - l_min`` from ``phi0``:
    ``(phi, converged, passes)``, ``phi = (s, t) = (ln(q-1), ln b)`` inside the box
    ``[lo, hi]``, ``passes`` the likelihood passes over ``v`` it took.

    Projected Newton with the analytic Hessian (:func:`_mean_nll_derivs`) shifted to positive
    definite where it is not, steps capped at :data:`MAX_STEP` and Armijo backtracking. The
    steps are taken in ``(p, t)`` with ``p = 1/q``: the likelihood is smooth in ``p`` on
    ``[0, 1]`` (tier weights ``∝ p^(j+1)``), while in ``s`` it flattens exponentially towards
    both ends of the box (``q -> 1`` and ``q -> inf``), where Newton in ``s`` creeps. A step
    that would carry ``p`` past a bound stops ``p`` on it and takes ``t`` to the minimum of
    the quadratic model there (a descent direction, so one pass usually accepts it; halving the
    whole step instead takes 20-30 passes before ``p`` stops crossing). Converged
    when the squared Newton decrement ``-g . d`` of the mean nll (twice the predicted decrease)
    is below ``dec_tol`` (``dec_tol = 1e-10 / n`` stops within ~1e-5 standard errors of the
    MLE), when the free gradient of ``ln L`` in ``(p, t)`` is below 1e-5 (a move across the
    whole range of ``p`` changes ``ln L`` by less than that), or, with the decrement below
    ``1e4 dec_tol``, when the decrease it predicts or the one the line search finds is lost in
    the round-off of ``f``.
    """
    n = v.size
    lw, rates = np.empty(m), np.empty(m)
    g, gp = np.empty(2), np.empty(2)
    H, Hp = np.empty((2, 2)), np.empty((2, 2))
    phi = phi0.copy()
    f = _mean_nll_derivs(v, phi[0], phi[1], m, lw, rates, g, H)
    passes = 1
    _, u_min = _tier_probs(lo[0])  # 1 - p at its largest (s = lo)
    p_min, _ = _tier_probs(hi[0])  # p at its smallest (s = hi)
    conv = False
    for _ in range(max_iter):
        # derivatives in (p, t): p' = dp/ds = -p u, p'' = p u (u - p)
        p, u = _tier_probs(phi[0])
        dp_ds = -p * u
        g0 = g[0] / dp_ds
        h00 = (H[0, 0] - g0 * p * u * (u - p)) / (dp_ds * dp_ds)
        h01 = H[0, 1] / dp_ds
        h11 = H[1, 1]
        # the bounds of s are bounds of p (reversed): s = lo is p at its largest
        free0 = not ((phi[0] <= lo[0] and g0 < 0) or (phi[0] >= hi[0] and g0 > 0))
        free1 = not ((phi[1] <= lo[1] and g[1] > 0) or (phi[1] >= hi[1] and g[1] < 0))
        d0, d1 = 0.0, 0.0
        if free0 and free1:
            tr, det = h00 + h11, h00 * h11 - h01 * h01
            lmin = 0.5 * tr - math.sqrt(max(0.25 * tr * tr - det, 0.0))
            sh = max(0.0, -lmin) + 1e-10 * (abs(h00) + abs(h11)) + 1e-300
            a00, a11 = h00 + sh, h11 + sh
            det = a00 * a11 - h01 * h01
            d0 = -(a11 * g0 - h01 * g[1]) / det
            d1 = -(a00 * g[1] - h01 * g0) / det
            # a step past a bound of p: p to that bound and t to the model's minimum there
            room_up, room_down = u - u_min, p - p_min
            if d0 > room_up or d0 < -room_down:
                d0 = room_up if d0 > 0.0 else -room_down
                d1 = -(g[1] + h01 * d0) / a11
        elif free0:
            d0 = -g0 / (h00 if h00 > 0 else 1.0)
        elif free1:
            d1 = -g[1] / (h11 if h11 > 0 else 1.0)
        dec = -(g0 * d0 + g[1] * d1)  # Newton decrement^2: predicted decrease x 2
        gmax = max(abs(g0) if free0 else 0.0, abs(g[1]) if free1 else 0.0)
        if dec < dec_tol or gmax * n < 1e-5:
            conv = True
            break
        if dec < 1e4 * dec_tol and 0.5 * dec < 64 * EPS * abs(f):
            conv = True  # the predicted decrease is below the round-off of f
            break
        big = max(abs(d0), abs(d1))
        if big > MAX_STEP:
            d0, d1 = d0 * MAX_STEP / big, d1 * MAX_STEP / big
        a = 1.0
        moved = False
        fn, s_new, t_new = f, phi[0], phi[1]
        while a > 1e-12:
            s_new = _moved_s(phi[0], p, u, a * d0, lo[0], hi[0])
            t_new = min(max(phi[1] + a * d1, lo[1]), hi[1])
            p_new, u_new = _tier_probs(s_new)
            step_p = p_new - p if p < 0.5 else u - u_new
            fn = _mean_nll_derivs(v, s_new, t_new, m, lw, rates, gp, Hp)
            passes += 1
            if fn <= f + 1e-4 * (g0 * step_p + g[1] * (t_new - phi[1])):
                moved = True
                break
            a *= 0.5
        if not moved:
            conv = dec < 1e4 * dec_tol  # at the round-off floor of f
            break
        stalled = f - fn <= 4e-16 * abs(f)  # no decrease above round-off
        phi[0], phi[1], f = s_new, t_new, fn
        g[0], g[1] = gp[0], gp[1]
        for r in range(2):
            for q in range(2):
                H[r, q] = Hp[r, q]
        if stalled:
            conv = dec < 1e4 * dec_tol
            break
    return phi, conv, passes


@numba.njit(cache=True, parallel=True)
def wrw_refit_ks(
    V: np.ndarray,
    phi0: np.ndarray,
    m: int,
    lo: np.ndarray,
    hi: np.ndarray,
    dec_tol: float,
    max_iter: int,
):
    """Refit the ``m``-tier WRW to each (sorted) row of ``V = l - l_min`` by
    :func:`wrw_newton` from ``phi0`` and return its Kolmogorov-Smirnov distance:
    ``(D (B,), phi (B, 2), converged (B,))``."""
    B, n = V.shape
    D = np.empty(B)
    PHI = np.empty((B, 2))
    ok = np.zeros(B, dtype=np.bool_)
    for b in numba.prange(B):
        v = V[b]
        phi, conv, _ = wrw_newton(v, phi0, m, lo, hi, dec_tol, max_iter)
        lw, rates = np.empty(m), np.empty(m)
        _log_weights(phi[0], m, lw)
        for j in range(m):
            rates[j] = math.exp((j + 1) * phi[1])
        w = np.exp(lw)
        dmax = 0.0
        for i in range(n):
            c = 0.0
            for j in range(m):
                c += w[j] * math.exp(-rates[j] * v[i])
            F = 1.0 - c
            dmax = max(dmax, (i + 1) / n - F, F - i / n)
        D[b] = dmax
        PHI[b, 0], PHI[b, 1] = phi[0], phi[1]
        ok[b] = conv
    return D, PHI, ok
