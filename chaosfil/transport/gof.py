"""Absolute goodness of fit of the step-length models: KS distance and bootstrap p-value.

Clauset, Shalizi & Newman (2009), Sec. 4.1: the Kolmogorov-Smirnov distance ``D`` between the
data and a fitted model, and the p-value of a parametric bootstrap -- draw synthetic samples of
the same size from the fitted model, refit the same model to each by maximum likelihood,
compute each one's ``D``; ``p`` is the fraction of synthetic ``D`` at least as large as the
observed one. Because each replicate is refitted, ``p`` accounts for the parameters having been
estimated from the data (a plain KS test against a fitted model would be far too lenient).
Here ``l_min`` (and ``l_max``) are fixed, so the fit is conditional on the support and the
synthetic samples are drawn from the fitted model on that support (Clauset et al.'s
semi-parametric draw below ``l_min`` is for an estimated ``l_min`` and does not apply). When
``l_max`` was the sample maximum (estimated) each replicate is refitted on ``[l_min, max]`` of
its own draws (``l_max_from_sample``), so ``p`` accounts for that estimate as well.

Everything is vectorised over replicates: power laws and exponentials are exponentials in a
scale variable ``z`` (``ln(l/l_min)`` or ``l - l_min``), so the synthetic samples, their MLEs
(closed form; truncated models by a vectorised bisection of the score equation) and their KS
distances (``D`` is invariant under the monotone map ``l -> z``) are array operations; WRW tiers
are refitted in a parallel numba kernel (:func:`chaosfil.transport._wrw_kernel.wrw_refit_ks`)
by the projected Newton method that also finishes the fit itself
(:func:`~chaosfil.transport._wrw_kernel.wrw_newton`), started from the fitted parameters; the
rare replicates where it does not converge within
:data:`~chaosfil.transport._wrw_kernel.NEWTON_MAX_ITER` iterations are finished by BFGS.
"""

from __future__ import annotations

import zlib

import numpy as np

from chaosfil.transport._wrw_kernel import NEWTON_DEC_TOL, NEWTON_MAX_ITER, wrw_refit_ks
from chaosfil.transport.models import WRW, ExpOnScale, Model

__all__ = ["ks_distance", "model_ks", "bootstrap_ks", "decided", "GOF_LEVEL", "rng_for"]

#: Clauset et al. (2009): a model is ruled out when ``p < 0.1``.
GOF_LEVEL = 0.1
#: Replicates per vectorised batch are chosen so that a batch holds about this many draws.
BATCH_DRAWS = 1 << 21
#: Early stop (``gof_stop``): batch size, and the error rate of the Clopper-Pearson interval
#: that must exclude :data:`GOF_LEVEL` (with 0 exceedances from 51 replicates on, so after
#: three batches).
STOP_BATCH = 25
STOP_ALPHA = 0.01


def ks_distance(cdf_sorted: np.ndarray) -> np.ndarray:
    """KS distance ``sup |F_n - F|`` from the model CDF at the sorted sample, along the last axis.

    ``max_i max(i/n - F(x_(i)), F(x_(i)) - (i-1)/n)``, the exact supremum for a continuous
    ``F`` (as :func:`scipy.stats.kstest`).
    """
    F = np.asarray(cdf_sorted, dtype=float)
    n = F.shape[-1]
    i = np.arange(1, n + 1)
    return np.maximum(np.max(i / n - F, axis=-1), np.max(F - (i - 1) / n, axis=-1))


def _exp_cdf(z: np.ndarray, r: np.ndarray, Z: float | np.ndarray, truncated: bool) -> np.ndarray:
    """CDF of ``∝ exp(-r z)`` on ``[0, Z]`` (``Z = inf`` untruncated) at ``z``; ``r`` (B, 1),
    ``Z`` a float or per row (B, 1)."""
    if not truncated:
        return -np.expm1(-r * z)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        pos = -np.expm1(-r * z) / -np.expm1(-r * Z)
        a = -r
        neg = np.exp(-a * (Z - z)) * np.expm1(-a * z) / np.expm1(-a * Z)
        out = np.where(r > 0, pos, neg)
    return np.where(np.abs(r * Z) < 1e-12, z / Z, out)


def _trunc_mean(rho: np.ndarray) -> np.ndarray:
    """Vectorised ``1/rho - 1/expm1(rho)`` (mean of ``z/Z``), small-``rho`` series near 0."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        out = 1.0 / rho - 1.0 / np.expm1(rho)
    return np.where(np.abs(rho) < 1e-6, 0.5 - rho / 12.0, out)


def _exp_mle(z: np.ndarray, Z: float | np.ndarray, truncated: bool) -> np.ndarray:
    """Rate MLE of each row of ``z`` (B, n) (``Z`` a float or per row, (B, 1)): ``1/mean`` or
    the truncated score equation
    ``E_r[z] = mean(z)`` by bisection (the same root as the scalar Brent solve of
    :meth:`ExpOnScale.mle`, to ~1e-15 relative), shape (B, 1)."""
    zbar = z.mean(axis=1, keepdims=True)
    if not truncated:
        return 1.0 / zbar
    c = zbar / Z
    lo, hi = -2.0 / (1.0 - c) - 10.0, 2.0 / c + 10.0  # _trunc_mean decreases from 1 to 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        up = _trunc_mean(mid) > c
        lo, hi = np.where(up, mid, lo), np.where(up, hi, mid)
        if np.all(hi - lo <= 1e-15 * np.maximum(1.0, np.abs(mid))):
            break
    return 0.5 * (lo + hi) / Z


def model_ks(
    model: Model, x_sorted: np.ndarray, theta: np.ndarray, l_min: float, l_max: float
) -> float:
    """KS distance between the sorted sample ``x_sorted`` (inside the support) and ``model``."""
    if isinstance(model, ExpOnScale):
        Z = float(model.z(l_max, l_min))
        F = _exp_cdf(
            model.z(x_sorted, l_min)[None, :], np.array([[float(theta[0])]]), Z, model.truncated
        )
    else:
        F = 1.0 - model.ccdf(x_sorted, theta, l_min, l_max)[None, :]
    return float(ks_distance(F)[0])


def rng_for(seed: int | None, name: str) -> np.random.Generator:
    """The bootstrap generator of candidate ``name``: a child of ``SeedSequence(seed)`` keyed by
    the name, so a candidate's p-value does not depend on which other candidates are fitted."""
    base = np.random.SeedSequence(seed)
    return np.random.default_rng(
        np.random.SeedSequence(base.entropy, spawn_key=(zlib.crc32(name.encode()),))
    )


def decided(exceed: int, m: int, level: float = GOF_LEVEL, alpha: float = STOP_ALPHA) -> bool:
    """True when the Clopper-Pearson ``1 - alpha`` interval of ``p`` from ``exceed`` of ``m``
    replicates lies entirely below or above ``level`` (the decision ``p < level`` is settled).
    """
    # scipy loads on first use, so `import chaosfil` and the CLI start fast
    from scipy import stats

    if m == 0:
        return False
    lo = 0.0 if exceed == 0 else float(stats.beta.ppf(alpha / 2, exceed, m - exceed + 1))
    hi = 1.0 if exceed == m else float(stats.beta.ppf(1 - alpha / 2, exceed + 1, m - exceed))
    return hi < level or lo > level


def bootstrap_ks(
    model: Model,
    theta: np.ndarray,
    n: int,
    l_min: float,
    l_max: float,
    n_boot: int,
    rng: np.random.Generator,
    stop_above: float | None = None,
    l_max_from_sample: bool = False,
) -> tuple[np.ndarray, int]:
    """KS distances of ``n_boot`` synthetic samples of size ``n`` drawn from ``model(theta)`` on
    ``[l_min, l_max]``, each refitted by maximum likelihood.

    With ``l_max_from_sample`` (a truncated model whose ``l_max`` was the sample maximum) each
    replicate is refitted with its own maximum as ``l_max``, as the data were.

    With ``stop_above`` (the observed distance) replicates are drawn in batches of at most
    :data:`STOP_BATCH` and the loop stops as soon as :func:`decided` settles ``p < 0.1`` either
    way, so fewer than ``n_boot`` may be returned.

    Returns ``(D, n_failed)``: the distances of the replicates whose refit converged, and how
    many did not (WRW only; they are left out of the p-value).
    """
    per = max(1, BATCH_DRAWS // n)
    if stop_above is not None:
        per = min(per, STOP_BATCH)
    out, failed = [], 0
    if isinstance(model, WRW):
        lo, hi = model._box()
        phi0 = np.clip(model.to_free(theta, l_min, l_max), lo, hi)
        dec_tol = NEWTON_DEC_TOL / n
    for b0 in range(0, n_boot, per):
        B = min(per, n_boot - b0)
        l = np.sort(model.sample(rng, B * n, theta, l_min, l_max).reshape(B, n), axis=1)
        if isinstance(model, ExpOnScale):
            z = model.z(l, l_min)
            Z = z[:, -1:] if (l_max_from_sample and model.truncated) else model._Z(l_min, l_max)
            out.append(
                ks_distance(_exp_cdf(z, _exp_mle(z, Z, model.truncated), Z, model.truncated))
            )
        elif isinstance(model, WRW) and model.J > 0:
            D, phi, ok = wrw_refit_ks(
                np.ascontiguousarray(l - l_min), phi0, model.J + 1, lo, hi, dec_tol, NEWTON_MAX_ITER
            )
            for b in np.flatnonzero(~ok):  # rare: BFGS, as for the fit
                res = model._bfgs(l[b] - l_min, phi[b])
                if res.success:
                    th = model.from_free(np.clip(res.x, lo, hi), l_min, l_max)
                    D[b], ok[b] = model_ks(model, l[b], th, l_min, l_max), True
            out.append(D[ok])
            failed += int(np.sum(~ok))
        else:  # WRW J = 0 is the exponential
            z = l - l_min
            out.append(ks_distance(_exp_cdf(z, 1.0 / z.mean(axis=1, keepdims=True), np.inf, False)))
        if stop_above is not None:
            d = np.concatenate(out)
            if decided(int(np.sum(d >= stop_above)), d.size):
                break
    return np.concatenate(out), failed
