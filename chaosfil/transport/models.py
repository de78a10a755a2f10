"""Step-length distributions of Hu et al., Eq. (S11): densities, CCDFs, samplers and MLEs.

All densities live on ``l >= l_min`` (and ``l <= l_max`` for the truncated ones); lengths in the
caller's units (``L`` for chaosfil results). Model names:

=========================  ==========================================================  =======
name                       density ``phi(l)``                                          params
=========================  ==========================================================  =======
``power_law``              ``beta l_min^beta l^-(beta+1)``                             beta>0
``truncated_power_law``    ``beta l^-(beta+1) / (l_min^-beta - l_max^-beta)``          beta real
``exponential``            ``b exp(-b (l - l_min))``                                   b>0
``truncated_exponential``  ``b exp(-b (l - l_min)) / (1 - exp(-b (l_max - l_min)))``   b real
``wrw_J{J}``               ``sum_j w_j b^(j+1) exp(-b^(j+1) (l - l_min))``, j=0..J     q>1, b>0
=========================  ==========================================================  =======

Power laws are exponentials in ``z = ln(l / l_min)`` (rate ``beta``), exponentials are
exponentials in ``z = l - l_min`` (rate ``b``); one class (:class:`ExpOnScale`) implements all
four, with the Jacobian ``dz/dl`` (``1/l`` or 1) added to the log-density. On a bounded domain
the rate may be zero or negative (``beta = 0``: ``phi ∝ 1/l``; ``b = 0``: uniform).

Weierstrassian random walk (WRW): Eq. (S11) writes ``w_j = (q - 1) q^-(j+1)``, which sums to
``1 - q^-(J+1)``, i.e. is normalised only as ``J -> inf``. We normalise for finite ``J``:
``w_j = (q - 1) q^-(j+1) / (1 - q^-(J+1))`` (same shape, integrates to 1). Tier ``j`` is an
exponential of mean ``b^-(j+1)`` with weight ``∝ q^-(j+1)``. For ``J = 0`` the WRW *is* the
exponential (``q`` drops out; reported as NaN, 1 free parameter).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from chaosfil._validate import positive_float, positive_int
from chaosfil.transport._wrw_kernel import (
    NEWTON_DEC_TOL,
    NEWTON_MAX_ITER,
    wrw_grid_loglik,
    wrw_loglik_terms,
    wrw_logpdf,
    wrw_newton,
)

__all__ = ["Model", "ExpOnScale", "WRW", "get_model", "FAMILIES", "sample_step_lengths"]

#: Model families and their public names (``wrw`` stands for its tiers ``wrw_J{J}``).
FAMILIES = ("power_law", "truncated_power_law", "exponential", "truncated_exponential", "wrw")


class Model(ABC):
    """A step-length distribution on ``[l_min, l_max]`` (``l_max = inf`` if not truncated).

    ``theta`` is the parameter vector in natural units (:attr:`param_names`); ``phi`` a free
    (unconstrained) reparametrisation used by the optimiser and the Hessian.
    """

    name: str
    family: str
    param_names: tuple[str, ...]
    truncated: bool = False

    @property
    def k(self) -> int:
        """Number of free parameters (``l_min``, ``l_max`` are fixed, not estimated)."""
        return len(self.param_names)

    @abstractmethod
    def logpdf(self, l: np.ndarray, theta: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """Log-density at ``l`` (all inside the support)."""

    @abstractmethod
    def ccdf(self, l: np.ndarray, theta: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """``C(l) = P(L >= l)``: 1 below ``l_min``, 0 above ``l_max``."""

    @abstractmethod
    def sample(
        self, rng: np.random.Generator, n: int, theta: np.ndarray, l_min: float, l_max: float
    ) -> np.ndarray:
        """``n`` independent draws."""

    @abstractmethod
    def mle(self, l: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """Maximum-likelihood ``theta`` for the sample ``l`` (inside the support)."""

    @abstractmethod
    def to_free(self, theta: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """``phi(theta)``."""

    @abstractmethod
    def from_free(self, phi: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """``theta(phi)``."""

    @abstractmethod
    def dtheta_dphi(self, phi: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """Diagonal of the Jacobian ``d theta / d phi`` (the map is coordinate-wise)."""

    def loglik(self, l: np.ndarray, theta: np.ndarray, l_min: float, l_max: float) -> float:
        """Log-likelihood ``sum log phi(l_i)``."""
        return float(np.sum(self.logpdf(l, theta, l_min, l_max)))

    def loglik_grad_free(
        self, l: np.ndarray, phi: np.ndarray, l_min: float, l_max: float
    ) -> np.ndarray | None:
        """Gradient of the log-likelihood in ``phi`` if available analytically, else None."""
        return None


# ------------------------------------------------------------------ exponential in a scale z
def _log_rate_norm(r: float, Z: float) -> float:
    """``log(r / (1 - exp(-r Z)))``: log normaliser of ``r e^{-r z}`` on ``[0, Z]``, any real r."""
    rho = r * Z
    if abs(rho) < 1e-8:
        return -np.log(Z) + rho / 2
    if rho > 0:
        return float(np.log(r) - np.log(-np.expm1(-rho)))
    return float(np.log(-r) + rho - np.log(-np.expm1(rho)))


def _trunc_mean(rho: float) -> float:
    """Mean of ``z / Z`` under ``e^{-rho u}`` on ``u in [0, 1]``: ``1/rho - 1/expm1(rho)``."""
    if abs(rho) < 1e-6:
        return 0.5 - rho / 12
    with np.errstate(over="ignore"):
        return float(1.0 / rho - 1.0 / np.expm1(rho))


@dataclass(frozen=True)
class ExpOnScale(Model):
    """``phi_z(z) ∝ exp(-r z)`` in ``z = ln(l/l_min)`` (power laws) or ``z = l - l_min``."""

    name: str
    rate_name: str
    log_scale: bool
    truncated: bool = False

    @property
    def family(self) -> str:  # type: ignore[override]
        return self.name

    @property
    def param_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.rate_name,)

    def z(self, l: np.ndarray | float, l_min: float) -> np.ndarray:
        """The scale variable ``z(l)``."""
        return np.log(np.asarray(l) / l_min) if self.log_scale else np.asarray(l) - l_min

    def _Z(self, l_min: float, l_max: float) -> float:
        return float(self.z(l_max, l_min))

    def logpdf(self, l, theta, l_min, l_max):
        r = float(theta[0])
        z = self.z(l, l_min)
        norm = _log_rate_norm(r, self._Z(l_min, l_max)) if self.truncated else np.log(r)
        jac = -np.log(l) if self.log_scale else 0.0
        return norm - r * z + jac

    def ccdf(self, l, theta, l_min, l_max):
        r = float(theta[0])
        z = np.clip(self.z(np.maximum(l, l_min), l_min), 0.0, None)
        if not self.truncated:
            return np.exp(-r * z)
        Z = self._Z(l_min, l_max)
        z = np.minimum(z, Z)
        if abs(r * Z) < 1e-12:
            return (Z - z) / Z
        if r > 0:
            return -np.expm1(-r * (Z - z)) * np.exp(-r * z) / -np.expm1(-r * Z)
        return np.expm1(r * (Z - z)) / np.expm1(r * Z)

    def sample(self, rng, n, theta, l_min, l_max):
        r = float(theta[0])
        u = rng.random(n)
        if not self.truncated:
            z = -np.log1p(-u) / r
        else:
            Z = self._Z(l_min, l_max)
            if abs(r * Z) < 1e-12:
                z = u * Z
            else:  # for r < 0 draw Z - z, which has rate |r|
                a = abs(r)
                w = -np.log1p(-u * -np.expm1(-a * Z)) / a
                z = w if r > 0 else Z - w
        return l_min * np.exp(z) if self.log_scale else l_min + z

    def mle(self, l, l_min, l_max):
        # scipy loads on first use, so `import chaosfil` and the CLI start fast
        from scipy import optimize

        zbar = float(np.mean(self.z(l, l_min)))
        if zbar <= 0:
            raise ValueError("all step lengths equal l_min; the rate is not identifiable")
        if not self.truncated:
            return np.array([1.0 / zbar])  # closed form (Clauset et al. 2009, Eq. 3.1)
        Z = self._Z(l_min, l_max)
        c = zbar / Z
        if not 0 < c < 1:
            raise ValueError("all step lengths equal l_max; the rate is not identifiable")
        lo, hi = -2.0 / (1.0 - c) - 10.0, 2.0 / c + 10.0
        rho = optimize.brentq(lambda p: _trunc_mean(p) - c, lo, hi, xtol=1e-14, rtol=1e-15)
        return np.array([rho / Z])  # score equation E_r[z] = mean(z)

    def to_free(self, theta, l_min, l_max):
        r = float(theta[0])
        return np.array([r * self._Z(l_min, l_max)]) if self.truncated else np.log([r])

    def from_free(self, phi, l_min, l_max):
        p = float(phi[0])
        return np.array([p / self._Z(l_min, l_max)]) if self.truncated else np.exp([p])

    def dtheta_dphi(self, phi, l_min, l_max):
        return (
            np.array([1.0 / self._Z(l_min, l_max)])
            if self.truncated
            else np.exp(np.asarray(phi, dtype=float))
        )


# ------------------------------------------------------------------ Weierstrassian random walk
@dataclass(frozen=True)
class WRW(Model):
    """J-tier Weierstrassian random walk, Eq. (S11), normalised for finite ``J``."""

    J: int

    family = "wrw"  # type: ignore[assignment]

    @property
    def name(self) -> str:  # type: ignore[override]
        return f"wrw_J{self.J}"

    #: ``theta = (q, b)`` for every tier; ``q`` is NaN (absent) for ``J = 0``.
    param_names = ("q", "b")  # type: ignore[assignment]

    # free parameters: (s, t) = (ln(q - 1), ln b); (t,) for J = 0
    def _st(self, phi: np.ndarray) -> tuple[float, float]:
        return (0.0, float(phi[0])) if self.J == 0 else (float(phi[0]), float(phi[1]))

    def _log_weights(self, s: float) -> np.ndarray:
        if self.J == 0:
            return np.zeros(1)
        a = -np.arange(1, self.J + 2) * np.logaddexp(0.0, s)  # -(j+1) ln q, q = 1 + e^s
        return a - (a[0] + np.log(np.sum(np.exp(a - a[0]))))  # a[0] is the largest

    def weights_rates(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Tier weights ``w_j`` (sum 1) and rates ``b^(j+1)``, ``j = 0..J``."""
        phi = self.to_free(theta, 1.0, np.inf)
        s, t = self._st(phi)
        return np.exp(self._log_weights(s)), np.exp(np.arange(1, self.J + 2) * t)

    def _terms(self, v: np.ndarray, phi: np.ndarray, grad: bool = False):
        """Log-density at ``v = l - l_min`` and (if ``grad``) the gradient of ``ln L`` in
        ``phi``: ``d/dt = sum_ij r_ij (j+1)(1 - b^(j+1) v_i)`` and
        ``d/d ln q = -sum_ij r_ij (j+1) + n sum_j w_j (j+1)``, ``d ln q/ds = (q-1)/q``."""
        s, t = self._st(phi)
        jj = np.arange(1, self.J + 2)
        lw = self._log_weights(s)
        rates = np.exp(jj * t)
        if not grad:
            return wrw_logpdf(v, lw, rates), None
        ll, sa, sb = wrw_loglik_terms(v, lw, rates)
        if self.J == 0:
            return ll, np.array([sb])
        dlnq = -sa + v.size * float(np.exp(lw) @ jj)
        return ll, np.array([dlnq * np.exp(s) / (1.0 + np.exp(s)), sb])

    def logpdf(self, l, theta, l_min, l_max):
        lp, _ = self._terms(np.asarray(l, dtype=float) - l_min, self.to_free(theta, l_min, l_max))
        return lp

    def ccdf(self, l, theta, l_min, l_max):
        w, rates = self.weights_rates(theta)
        v = np.clip(np.asarray(l, dtype=float) - l_min, 0.0, None)
        return np.exp(-np.outer(v, rates)) @ w

    def sample(self, rng, n, theta, l_min, l_max):
        w, rates = self.weights_rates(theta)
        tier = rng.choice(self.J + 1, size=n, p=w)
        return l_min + rng.exponential(1.0 / rates[tier])

    def _box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the free parameters: ``|s| <= 15`` (``s = ln(q-1)``, absent
        for ``J = 0``) and every rate ``b^(j+1)`` in ``e^[-40, 40]``."""
        tb = 40.0 / (self.J + 1)
        if self.J == 0:
            return np.array([-tb]), np.array([tb])
        return np.array([-15.0, -tb]), np.array([15.0, tb])

    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The coarse start grid: 9 values of ``s = ln(q-1)``, 25 of ``t = ln b``."""
        lo, hi = self._box()
        return (np.log(np.geomspace(0.02, 200.0, 9)), np.linspace(lo[-1] * 0.9, hi[-1] * 0.9, 25))

    def _grid_start(self, sub: np.ndarray) -> np.ndarray:
        """Best point of the coarse ``(s, t)`` grid (9 x 25) for the sample ``sub``, all grid
        log-likelihoods in one kernel call (:func:`wrw_grid_loglik`)."""
        ss, ts = self._grid()
        logw = np.array([self._log_weights(s) for s in ss])
        logr = np.outer(ts, np.arange(1, self.J + 2))
        ll = wrw_grid_loglik(np.ascontiguousarray(sub, dtype=float), logw, logr)
        top = float(np.max(ll))
        rows, cols = np.nonzero(ll >= top - 1e-12 * abs(top))  # maxima to rounding, s-major
        if np.all(cols == cols[0]):
            # one t column: if several s tie (at t = 0 every rate is 1 and s drops out of the
            # likelihood) take the middle one rather than whichever rounding favours
            a, c = rows[rows.size // 2], cols[0]
        else:
            a, c = np.unravel_index(int(np.argmax(ll)), ll.shape)
        return np.array([ss[a], ts[c]])

    def _grid_start_reference(self, sub: np.ndarray) -> np.ndarray:
        """:meth:`_grid_start` as a Python loop over the grid, one likelihood call per point
        (the implementation before the shared-exponential kernel; test oracle and benchmark
        baseline)."""
        ss, ts = self._grid()
        best, arg = -np.inf, None
        for s in ss:
            for t in ts:
                phi = np.array([s, t])
                ll = float(np.sum(self._terms(sub, phi)[0]))
                if ll > best:
                    best, arg = ll, phi
        return arg

    def _nll(self, v: np.ndarray):
        """Mean negative log-likelihood and gradient in ``phi``; the box :meth:`_box` is
        imposed by clipping (flat outside), so that BFGS can run unconstrained."""
        lo, hi = self._box()

        def f(phi):
            p = np.clip(phi, lo, hi)
            ll, g = self._terms(v, p, grad=True)
            return -ll / v.size, -g * (p == phi) / v.size

        return f

    def mle(self, l, l_min, l_max, start: np.ndarray | None = None):
        """MLE in two stages: BFGS on a quantile subsample (<= 2000 order statistics) from the
        best grid point and from ``start`` (the previous tier's optimum), then projected
        Newton on all data (:meth:`_polish`) from the better one."""
        # scipy loads on first use, so `import chaosfil` and the CLI start fast
        from scipy import optimize

        v = np.asarray(l, dtype=float) - l_min
        vbar = float(np.mean(v))
        if vbar <= 0:
            raise ValueError("all step lengths equal l_min; the rate is not identifiable")
        if self.J == 0:
            return np.array([np.nan, 1.0 / vbar])  # the exponential's closed form
        lo, hi = self._box()
        sub = np.quantile(v, (np.arange(2000) + 0.5) / 2000) if v.size > 4000 else v
        f_sub = self._nll(sub)
        starts = [self._grid_start(sub)]
        if start is not None:
            starts.append(np.clip(self.to_free(start, l_min, l_max), lo, hi))
        opts = {"gtol": 1e-9, "maxiter": 1000}
        pre = min(
            (optimize.minimize(f_sub, p0, jac=True, method="BFGS", options=opts) for p0 in starts),
            key=lambda r: r.fun,
        )
        return self._polish(v, pre.x, l_min, l_max)

    def _polish(self, v: np.ndarray, phi: np.ndarray, l_min: float, l_max: float) -> np.ndarray:
        """``theta`` after projected Newton on ``v`` from ``phi`` (:func:`wrw_newton`, steps in
        ``1/q``), the method of the bootstrap refits, then BFGS where Newton did not converge
        (:meth:`_bfgs`)."""
        lo, hi = self._box()
        out, conv, _ = wrw_newton(
            np.ascontiguousarray(v, dtype=float),
            np.clip(np.asarray(phi, dtype=float), lo, hi),
            self.J + 1,
            lo,
            hi,
            NEWTON_DEC_TOL / v.size,
            NEWTON_MAX_ITER,
        )
        if not conv:
            res = self._bfgs(v, out)
            if res.fun < self._nll(v)(out)[0]:
                out = np.clip(res.x, lo, hi)
        return self.from_free(out, l_min, l_max)

    def _bfgs(self, v: np.ndarray, phi0: np.ndarray) -> Any:
        """BFGS on all of ``v = l - l_min`` from ``phi0``, for a fit or a refit that Newton
        leaves unconverged: scipy's ``OptimizeResult``, stopped at a gradient of the mean nll
        below ``1e-4/sqrt(n)`` (the remaining error in ``phi`` is ~1e-3 of its standard error
        even for weakly determined parameters)."""
        # scipy loads on first use, so `import chaosfil` and the CLI start fast
        from scipy import optimize

        opts = {"gtol": 1e-4 / np.sqrt(v.size), "maxiter": 1000}
        return optimize.minimize(self._nll(v), phi0, jac=True, method="BFGS", options=opts)

    def loglik_grad_free(self, l, phi, l_min, l_max):
        return self._terms(np.asarray(l, dtype=float) - l_min, np.asarray(phi), grad=True)[1]

    def to_free(self, theta, l_min, l_max):
        if self.J == 0:
            return np.log([float(theta[-1])])
        q, b = float(theta[0]), float(theta[1])
        return np.array([np.log(q - 1.0), np.log(b)])

    def from_free(self, phi, l_min, l_max):
        s, t = self._st(phi)
        return np.array([np.nan if self.J == 0 else 1.0 + np.exp(s), np.exp(t)])

    def dtheta_dphi(self, phi, l_min, l_max):
        s, t = self._st(phi)
        return np.array([np.exp(t)]) if self.J == 0 else np.array([np.exp(s), np.exp(t)])

    @property
    def k(self) -> int:
        return 1 if self.J == 0 else 2


_EXP_FAMILY = {
    "power_law": ExpOnScale("power_law", log_scale=True, truncated=False, rate_name="beta"),
    "truncated_power_law": ExpOnScale(
        "truncated_power_law", log_scale=True, truncated=True, rate_name="beta"
    ),
    "exponential": ExpOnScale("exponential", log_scale=False, truncated=False, rate_name="b"),
    "truncated_exponential": ExpOnScale(
        "truncated_exponential", log_scale=False, truncated=True, rate_name="b"
    ),
}


def get_model(name: str) -> Model:
    """The model called ``name``: one of :data:`FAMILIES` except ``wrw``, or ``wrw_J{J}``."""
    if name in _EXP_FAMILY:
        return _EXP_FAMILY[name]
    if name.startswith("wrw_J") and name[5:].isdigit() and int(name[5:]) <= 20:
        return WRW(int(name[5:]))
    raise ValueError(
        f"unknown model {name!r}; allowed: {', '.join(FAMILIES[:-1])}, or "
        f"'wrw_J<J>' with 0 <= J <= 20 ('wrw' means wrw_J1..wrw_J8)"
    )


def sample_step_lengths(
    model: str,
    n: int,
    *,
    l_min: float,
    l_max: float | None = None,
    rng: np.random.Generator | int | None = None,
    **params: float,
) -> np.ndarray:
    """Draw ``n`` step lengths from a model of Eq. (S11) by inverse CDF (or tier, then exp).

    Parameters
    ----------
    model
        ``power_law``, ``truncated_power_law``, ``exponential``, ``truncated_exponential`` or
        ``wrw_J{J}``.
    n
        Sample size (>= 1).
    l_min, l_max
        Support ``[l_min, l_max]`` (length units); ``l_max`` only for truncated models.
    rng
        A ``numpy.random.Generator`` or a seed.
    **params
        ``beta`` (power laws), ``b`` (exponentials), ``q`` and ``b`` (WRW).

    Examples
    --------
    >>> from chaosfil.transport import sample_step_lengths
    >>> l = sample_step_lengths("truncated_power_law", 500, l_min=1.0, l_max=10.0, rng=0, beta=1.5)
    >>> l.shape, bool((l >= 1.0).all() and (l <= 10.0).all())
    ((500,), True)
    """
    m = get_model(model)
    n = positive_int("n", n)
    l_min = positive_float("l_min", l_min)
    if m.truncated:
        if l_max is None or positive_float("l_max", l_max) <= l_min:
            raise ValueError(f"{model} needs l_max > l_min={l_min:g}, got {l_max!r}")
    else:
        l_max = np.inf
    if isinstance(m, WRW) and m.J == 0:
        params = {"q": np.nan, **params}
    missing = [p for p in m.param_names if p not in params]
    if missing:
        raise ValueError(f"{model} needs parameter(s) {missing}")
    theta = np.array([float(params[p]) for p in m.param_names])
    if isinstance(m, WRW):
        if (m.J > 0 and not theta[0] > 1) or not theta[1] > 0:
            raise ValueError(f"{model} needs q > 1 and b > 0, got q={theta[0]}, b={theta[1]}")
    elif not m.truncated and not theta[0] > 0:
        raise ValueError(f"{model} needs {m.param_names[0]} > 0, got {theta[0]}")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return m.sample(gen, n, theta, l_min, float(l_max))
