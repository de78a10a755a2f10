"""Likelihood-based statistics shared by the step-length fits (private).

* :func:`hessian` -- central-difference Hessian of a scalar function;
* :func:`standard_errors` -- SEs from the observed Fisher information ``-H`` of the
  log-likelihood, computed in a model's free parameters and mapped to natural ones;
* :func:`aic`, :func:`aicc`, :func:`akaike_weights` -- Burnham & Anderson (2002).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

__all__ = ["hessian", "standard_errors", "aic", "aicc", "akaike_weights"]

#: Relative step of the finite-difference Hessian (in free parameters, which are O(1)):
#: truncation error ~ h^2 ~ 1e-8 relative, round-off ~ eps / h^2 ~ 1e-8 relative.
HESSIAN_STEP = 1e-4


def hessian(
    f: Callable[[np.ndarray], float],
    x: np.ndarray,
    grad: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Central-difference Hessian of ``f`` at ``x`` with steps ``h_i = 1e-4 max(1, |x_i|)``.

    With ``grad`` (the analytic gradient of ``f``) the Hessian is the symmetrised central
    difference of the gradient (``2 n`` gradient calls instead of ``4 n^2`` calls of ``f``).
    """
    x = np.asarray(x, dtype=float)
    h = HESSIAN_STEP * np.maximum(1.0, np.abs(x))
    n = x.size
    if grad is not None:
        G = np.array([(grad(x + e) - grad(x - e)) / (2.0 * e[i]) for i, e in enumerate(np.diag(h))])
        return 0.5 * (G + G.T)
    H = np.empty((n, n))
    for i in range(n):
        for j in range(i, n):
            ei, ej = np.eye(n)[i] * h[i], np.eye(n)[j] * h[j]
            H[i, j] = H[j, i] = (
                f(x + ei + ej) - f(x + ei - ej) - f(x - ei + ej) + f(x - ei - ej)
            ) / (4.0 * h[i] * h[j])
    return H


def standard_errors(
    loglik_free: Callable[[np.ndarray], float],
    phi: np.ndarray,
    dtheta_dphi: np.ndarray,
    grad_free: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """Standard errors of ``theta(phi)`` at the MLE ``phi``.

    ``Cov(phi) = (-H)^-1`` with ``H`` the Hessian of the log-likelihood in the free
    parameters (observed Fisher information); at an interior maximum the gradient vanishes, so
    ``Cov(theta) = D Cov(phi) D`` with ``D = diag(d theta / d phi)``. NaN when ``-H`` is not
    positive definite (a flat or boundary optimum, where asymptotic SEs do not apply).
    ``grad_free``: optional analytic gradient of ``loglik_free`` (see :func:`hessian`).
    """
    info = -hessian(loglik_free, phi, grad_free)
    try:
        np.linalg.cholesky(info)
    except np.linalg.LinAlgError:
        return np.full(phi.size, np.nan)
    cov = np.linalg.inv(info)
    return np.abs(dtheta_dphi) * np.sqrt(np.diag(cov))


def aic(loglik: float, k: int) -> float:
    """Akaike information criterion ``2k - 2 ln L``."""
    return 2.0 * k - 2.0 * loglik


def aicc(loglik: float, k: int, n: int) -> float:
    """Small-sample AIC ``AIC + 2k(k+1)/(n-k-1)`` (needs ``n > k + 1``)."""
    return aic(loglik, k) + 2.0 * k * (k + 1) / (n - k - 1)


def akaike_weights(criterion: Mapping[str, float]) -> dict[str, float]:
    """``w_i = exp(-Delta_i/2) / sum_j exp(-Delta_j/2)``, ``Delta_i = IC_i - min IC``."""
    names = list(criterion)
    ic = np.array([criterion[k] for k in names])
    d = ic - np.min(ic)
    w = np.exp(-0.5 * d)
    w /= w.sum()
    return dict(zip(names, w.tolist(), strict=True))
