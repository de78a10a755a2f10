"""Goodness of fit of the step-length models: KS distances against scipy's distributions, the
vectorised refits against the scalar MLEs, bootstrap p-values uniform under the model and small
under a wrong one; and the faster WRW start grid against the loop it replaced."""

import numpy as np
import pytest
from scipy import stats

from chaosfil.transport import fit_step_lengths, gof, sample_step_lengths
from chaosfil.transport.models import WRW, get_model

L_MIN, L_MAX = 1.0, 30.0


@pytest.mark.parametrize(
    "name, dist, theta",
    [
        ("power_law", stats.pareto(b=1.3, scale=L_MIN), [1.3]),
        ("exponential", stats.expon(loc=L_MIN, scale=1 / 0.4), [0.4]),
        (
            "truncated_exponential",
            stats.truncexpon(b=(L_MAX - L_MIN) * 0.2, loc=L_MIN, scale=5.0),
            [0.2],
        ),
        ("truncated_power_law", stats.truncpareto(b=0.8, c=L_MAX / L_MIN, scale=L_MIN), [0.8]),
    ],
)
def test_ks_distance_of_a_fixed_model_equals_scipy_kstest(name, dist, theta):
    """Our CDFs (in the scale variable z) and KS formula against scipy's own distributions."""
    x = np.sort(dist.rvs(size=700, random_state=np.random.default_rng(2)))
    m = get_model(name)
    lmax = L_MAX if m.truncated else np.inf
    ours = gof.model_ks(m, x, np.array(theta), L_MIN, lmax)
    ref = stats.kstest(x, dist.cdf).statistic
    assert ours == pytest.approx(ref, rel=1e-10, abs=1e-13), f"{name}: {ours} vs scipy {ref}"
    wrong = stats.kstest(x, stats.expon(loc=L_MIN, scale=3.0).cdf).statistic
    assert abs(ours - wrong) > 1e-3, "the oracle distinguishes models"


@pytest.mark.parametrize(
    "name, params",
    [
        ("power_law", {"beta": 1.2}),
        ("exponential", {"b": 0.5}),
        ("truncated_power_law", {"beta": -0.3}),
        ("truncated_exponential", {"b": 0.1}),
        ("wrw_J3", {"q": 2.0, "b": 0.3}),
    ],
)
def test_fitted_ks_equals_kstest_at_the_fitted_parameters(name, params):
    m = get_model(name)
    lmax = L_MAX if m.truncated else None
    l = sample_step_lengths(name, 800, l_min=L_MIN, l_max=lmax, rng=3, **params)
    fit = fit_step_lengths(l, L_MIN, lmax, models=[name])
    ref = stats.kstest(fit.data, lambda v: 1.0 - fit.ccdf(name, v)).statistic
    assert fit.ks[name] == pytest.approx(ref, rel=1e-10), f"{name}: {fit.ks[name]} vs {ref}"
    assert np.isnan(fit.p_value[name]) and fit.best_fits is None and fit.n_boot == 0, (
        "no bootstrap without gof"
    )


@pytest.mark.parametrize(
    "name, beta",
    [("truncated_power_law", 0.7), ("truncated_power_law", -1.5), ("truncated_exponential", 0.0)],
)
def test_vectorised_truncated_mle_equals_the_scalar_brent_solve(name, beta):
    m = get_model(name)
    key = "beta" if "power" in name else "b"
    rows = sample_step_lengths(
        name, 5 * 300, l_min=L_MIN, l_max=L_MAX, rng=4, **{key: beta}
    ).reshape(5, 300)
    Z = float(m.z(L_MAX, L_MIN))
    vec = gof._exp_mle(m.z(rows, L_MIN), Z, True)[:, 0]
    ref = [m.mle(r, L_MIN, L_MAX)[0] for r in rows]
    np.testing.assert_allclose(
        vec, ref, rtol=1e-9, atol=1e-12, err_msg="bisection and Brent find the same root"
    )


@pytest.mark.parametrize("J", [1, 3, 8])
def test_wrw_bootstrap_refit_reaches_the_bfgs_optimum(J):
    """The Newton kernel's refits against WRW.mle (grid + BFGS) on the same samples."""
    from chaosfil.transport._wrw_kernel import wrw_refit_ks

    m = WRW(J)
    theta = np.array([2.5, 0.4])
    rng = np.random.default_rng(J)
    V = np.sort(m.sample(rng, 6 * 1500, theta, L_MIN, np.inf).reshape(6, 1500), axis=1)
    lo, hi = m._box()
    D, phi, ok = wrw_refit_ks(
        V - L_MIN, m.to_free(theta, L_MIN, np.inf), J + 1, lo, hi, 1e-10 / 1500, 50
    )
    assert ok.all(), "every refit converged"
    for b in range(6):
        ref = m.mle(V[b], L_MIN, np.inf)
        ll_ref = m.loglik(V[b], ref, L_MIN, np.inf)
        ll = m.loglik(V[b], m.from_free(phi[b], L_MIN, np.inf), L_MIN, np.inf)
        assert ll >= ll_ref - 1e-6, f"J={J}, row {b}: Newton lnL {ll} below BFGS {ll_ref}"
        assert D[b] == pytest.approx(gof.model_ks(m, V[b], ref, L_MIN, np.inf), abs=1e-4), (
            "KS at the two optima"
        )


def _p_values(name, params, n, datasets, n_boot, lmax=None):
    out = []
    for i in range(datasets):
        l = sample_step_lengths(name, n, l_min=L_MIN, l_max=lmax, rng=1000 + i, **params)
        fit = fit_step_lengths(l, L_MIN, lmax, models=[name], gof=True, n_boot=n_boot, seed=i)
        out.append(fit.p_value[name])
    return np.array(out)


@pytest.mark.parametrize(
    "name, params, n, datasets, n_boot, lmax",
    [
        ("power_law", {"beta": 1.5}, 150, 300, 200, None),
        ("truncated_exponential", {"b": 0.1}, 150, 300, 200, L_MAX),
        ("wrw_J2", {"q": 3.0, "b": 0.25}, 300, 120, 100, None),
    ],
)
def test_p_values_are_uniform_for_data_from_the_fitted_family(
    name, params, n, datasets, n_boot, lmax
):
    """Under the model the bootstrap p-value is uniform: a KS test of many p-values, and the
    fraction below 0.1 within 3 binomial standard deviations of 0.1."""
    p = _p_values(name, params, n, datasets, n_boot, lmax)
    assert stats.kstest(p, "uniform").pvalue > 1e-3, f"{name}: p-values {np.sort(p)}"
    frac = np.mean(p < 0.1)
    assert abs(frac - 0.1) < 3 * np.sqrt(0.09 / datasets), f"{name}: P(p < 0.1) = {frac}"


def test_power_law_fitted_to_exponential_data_is_ruled_out():
    """Exponential steps over three decades (mean 100 above l_min = 1): the power law is the only
    candidate, so it is best, and the bootstrap flags that it does not fit."""
    l = sample_step_lengths("exponential", 2000, l_min=1.0, b=0.01, rng=8)
    assert l.max() / l.min() > 300, "several decades"
    fit = fit_step_lengths(l, 1.0, models=["power_law"], gof=True, n_boot=300)
    assert fit.p_value["power_law"] < 0.01 and fit.best_fits is False, fit.table()
    assert "does NOT fit" in fit.table(), "flagged in the table"
    both = fit_step_lengths(l, 1.0, models=["power_law", "exponential"], gof="all", n_boot=300)
    assert both.best == "exponential", both.table()
    assert both.ks["exponential"] < 0.2 * both.ks["power_law"], "the right law is far closer"
    assert both.p_value["power_law"] == fit.p_value["power_law"], (
        "a candidate's p-value does not depend on the other candidates"
    )


def test_gof_options_table_and_errors():
    l = sample_step_lengths("wrw_J3", 1500, l_min=1.0, q=2.0, b=0.3, rng=5)
    fams = fit_step_lengths(l, 1.0, gof=True, n_boot=50)
    done = {m for m, p in fams.p_value.items() if np.isfinite(p)}
    assert done == {"power_law", "exponential", fams.params and f"wrw_J{fams.params['wrw']['J']}"}
    assert fams.n_boot == 50 and fams.best_fits is not None
    rows = fams.rows()
    assert all("ks" in r and "p_value" in r for r in rows), "rows carry KS and p"
    head = fams.table().splitlines()[1]
    assert "KS" in head and head.rstrip().endswith("p"), head
    every = fit_step_lengths(l, 1.0, gof="all", n_boot=20)
    assert all(np.isfinite(every.p_value[m]) for m in every.weights), "all weighted candidates"
    best = fit_step_lengths(l, 1.0, gof="best", n_boot=50)
    assert {m for m, p in best.p_value.items() if np.isfinite(p)} == {best.best_candidate}
    assert best.p_value[best.best_candidate] == fams.p_value[fams.best_candidate], (
        "the best's p-value is the one gof=True gives it (its own bootstrap stream)"
    )
    assert best.best_fits == fams.best_fits and best.n_boot_used == {
        best.best_candidate: fams.n_boot_used[fams.best_candidate]
    }
    with pytest.raises(ValueError, match="gof must be"):
        fit_step_lengths(l, 1.0, gof="yes")
    with pytest.raises(ValueError, match="n_boot"):
        fit_step_lengths(l, 1.0, gof=True, n_boot=0)


# ------------------------------------------------------------ WRW start grid (speed-up)
@pytest.mark.parametrize(
    "name, params",
    [("wrw_J3", {"q": 2.0, "b": 0.3}), ("exponential", {"b": 1.0}), ("power_law", {"beta": 1.1})],
)
def test_grid_kernel_gives_the_reference_fit(name, params, monkeypatch):
    """The shared-exponential grid kernel against the per-point loop it replaced: the same
    start point (apart from exact ties in s at t = 0, where b = 1 and s drops out) and the same
    fit to optimizer tolerance."""
    l = sample_step_lengths(name, 3000, l_min=1.0, rng=6, **params)
    for J in (1, 4, 8):
        a, b = WRW(J)._grid_start(l - 1.0), WRW(J)._grid_start_reference(l - 1.0)
        assert np.array_equal(a, b) or (a[1] == b[1] and abs(a[1]) < 1e-12), f"J={J}: {a} vs {b}"
    new = fit_step_lengths(l, 1.0)
    monkeypatch.setattr(WRW, "_grid_start", WRW._grid_start_reference)
    old = fit_step_lengths(l, 1.0)
    assert new.best_candidate == old.best_candidate and new.degenerate == old.degenerate
    # BFGS stops at |grad of the mean nll| < 1e-4/sqrt(n): along the flat directions of
    # degenerate tiers ln L may then differ by ~1e-5 between two starts
    for m in new.loglik:
        assert new.loglik[m] == pytest.approx(old.loglik[m], abs=1e-4), m
        assert new.weights.get(m, 0.0) == pytest.approx(old.weights.get(m, 0.0), abs=1e-4), m
        for k in ("beta", "b", "q"):
            v, se = new.params[m].get(k, np.nan), new.params[m].get(k + "_se", np.nan)
            if np.isfinite(v) and np.isfinite(se) and m not in new.degenerate:
                assert abs(v - old.params[m][k]) < 1e-2 * se, f"{m}.{k}: {v} vs {old.params[m][k]}"


def test_early_stop_settles_the_same_verdict_with_fewer_refits():
    """gof_stop: a clearly wrong model is ruled out after 75 refits, a right one accepted early;
    the decision rule against the exact binomial interval."""
    wrong = sample_step_lengths("exponential", 2000, l_min=1.0, b=0.01, rng=8)
    full = fit_step_lengths(wrong, 1.0, models=["power_law"], gof=True, n_boot=1000)
    fast = fit_step_lengths(wrong, 1.0, models=["power_law"], gof=True, n_boot=1000, gof_stop=True)
    assert fast.n_boot_used["power_law"] == 75 and full.n_boot_used["power_law"] == 1000
    assert fast.best_fits is full.best_fits is False, "same verdict"
    assert "early stop" in fast.table() and "early stop" not in full.table()
    right = sample_step_lengths("power_law", 2000, l_min=1.0, beta=1.3, rng=9)
    ok = fit_step_lengths(right, 1.0, models=["power_law"], gof=True, n_boot=1000, gof_stop=True)
    p = ok.p_value["power_law"]
    m = ok.n_boot_used["power_law"]
    assert m < 1000 or 0.05 < p < 0.2, "stops early unless p is near 0.1"
    # the rule: Clopper-Pearson 99 % interval of k/m excludes 0.1
    assert gof.decided(0, 51) and not gof.decided(0, 50), "0 of m: upper bound 1 - 0.005^(1/m)"
    assert 1 - 0.005 ** (1 / 51) < 0.1 < 1 - 0.005 ** (1 / 50), "closed-form oracle"
    assert gof.decided(25, 50) and not gof.decided(5, 50), "0.5 clear of 0.1; 0.1 is not"


def _profile_optimum(m, v):
    """Largest ``ln L`` of ``m`` on ``v = l - l_min`` by nested bounded scalar searches: over
    ``t = ln b`` for each ``p = 1/q``, then over ``p`` (an oracle independent of the Newton
    kernel and of BFGS)."""
    from scipy import optimize

    lo, hi = m._box()

    def profile(p):
        s = np.log((1.0 - p) / p)
        r = optimize.minimize_scalar(
            lambda t: -np.sum(m._terms(v, np.array([s, t]))[0]),
            bounds=(lo[1], hi[1]),
            method="bounded",
            options={"xatol": 1e-10},
        )
        return r.fun

    p_lo, p_hi = 1.0 / (1.0 + np.exp(hi[0])), 1.0 / (1.0 + np.exp(lo[0]))
    r = optimize.minimize_scalar(profile, bounds=(p_lo, p_hi), method="bounded")
    return -r.fun


@pytest.mark.parametrize("J, q, b", [(1, 1.0 + 1e-6, 1.8), (6, 300.0, 0.65)])
def test_newton_reaches_the_optimum_on_the_flat_ends_of_q(J, q, b):
    """Near ``q -> 1`` and ``q -> inf`` the likelihood is flat in ``ln(q-1)``: the refits (steps
    in ``1/q``) converge within 10 iterations and the fit reaches the same optimum, each at
    least the profile-likelihood oracle's ``ln L``."""
    from chaosfil.transport._wrw_kernel import wrw_refit_ks

    m, n = WRW(J), 20000
    rng = np.random.default_rng(J)
    V = np.sort(m.sample(rng, 6 * n, np.array([q, b]), L_MIN, np.inf).reshape(6, n), axis=1)
    lo, hi = m._box()
    phi0 = np.clip(m.to_free(np.array([q, b]), L_MIN, np.inf), lo, hi)
    D, phi, ok = wrw_refit_ks(V - L_MIN, phi0, J + 1, lo, hi, 1e-10 / n, 10)
    assert ok.all(), "every refit converged within 10 Newton iterations"
    for r in range(6):
        oracle = _profile_optimum(m, V[r] - L_MIN)
        refit = m.loglik(V[r], m.from_free(phi[r], L_MIN, np.inf), L_MIN, np.inf)
        fit = m.loglik(V[r], m.mle(V[r], L_MIN, np.inf), L_MIN, np.inf)
        assert refit >= oracle - 1e-6, f"row {r}: refit ln L {refit} below the oracle {oracle}"
        assert fit == pytest.approx(refit, abs=1e-6), f"row {r}: fit and refit optima"


@pytest.mark.parametrize("inside", [3e-10, 1e-3, 0.5])
def test_newton_stops_a_step_in_q_at_the_bound_it_would_cross(inside):
    """Data that put more weight on the slower tier than any ``q > 1`` allows have their WRW J1
    optimum on the ``q -> 1`` bound. From a start ``inside`` it (3e-10 is the round trip of
    ``ln(q-1)`` through ``q`` at the bound), the Newton step in ``1/q`` would cross the bound:
    it stops there and takes ``t`` to the model's minimum on the bound, instead of halving the
    whole step until it no longer crosses (20-30 likelihood passes per refit before). The
    optimum is the profile oracle's, the same as from the bound itself."""
    from chaosfil.transport._wrw_kernel import wrw_newton

    rng, n = np.random.default_rng(11), 20000
    rates = np.where(rng.random(n) < 0.3, 0.5, 0.25)  # weights 0.3, 0.7 on b, b^2 (b = 0.5)
    v = np.sort(rng.exponential(1.0 / rates))
    m = WRW(1)
    lo, hi = m._box()
    ref, conv, _ = wrw_newton(v, np.array([lo[0], 0.0]), 2, lo, hi, 1e-10 / n, 50)
    assert conv and ref[0] == lo[0], "the optimum is on the q -> 1 bound"
    oracle = _profile_optimum(m, v)
    ll_ref = m.loglik(v + L_MIN, m.from_free(ref, L_MIN, np.inf), L_MIN, np.inf)
    assert ll_ref >= oracle - 1e-6
    phi, conv, passes = wrw_newton(v, np.array([lo[0] + inside, ref[1]]), 2, lo, hi, 1e-10 / n, 50)
    assert conv and passes <= 4, f"{passes} likelihood passes from {inside} inside the bound"
    ll = m.loglik(v + L_MIN, m.from_free(phi, L_MIN, np.inf), L_MIN, np.inf)
    assert ll == pytest.approx(ll_ref, abs=1e-8)


def test_a_fit_that_newton_leaves_unconverged_is_finished_by_bfgs(monkeypatch):
    """With no Newton iterations allowed, ``WRW.mle`` still reaches the optimum (BFGS on all
    data), where the subsample's optimum alone falls short by ~0.05 in ln L."""
    from chaosfil.transport import models

    l = sample_step_lengths("wrw_J3", 20000, l_min=L_MIN, q=2.0, b=0.3, rng=4)
    m = WRW(3)
    best = m.loglik(l, m.mle(l, L_MIN, np.inf), L_MIN, np.inf)
    monkeypatch.setattr(models, "NEWTON_MAX_ITER", 0)
    assert m.loglik(l, m.mle(l, L_MIN, np.inf), L_MIN, np.inf) == pytest.approx(best, abs=1e-6)
    monkeypatch.setattr(WRW, "_bfgs", lambda self, v, phi0: type("R", (), {"fun": np.inf})())
    short = m.loglik(l, m.mle(l, L_MIN, np.inf), L_MIN, np.inf)
    assert best - short > 1e-3, "the oracle: without the fallback the fit stops short"


def test_the_newton_objective_is_summed_to_round_off():
    """The mean nll that the Newton line search compares, at 1e6 steps, against ``math.fsum``
    of the per-step log-densities: within a few ulps (a plain running sum is off by ~1e-14 of
    its value here, more than the decreases the last Newton steps must see)."""
    import math

    from chaosfil.transport._wrw_kernel import _mean_nll_derivs, wrw_logpdf

    m, n = WRW(3), 10**6
    v = np.sort(m.sample(np.random.default_rng(5), n, np.array([2.0, 0.3]), 0.0, np.inf))
    s, t = np.log(2.0 - 1.0), np.log(0.3)
    lw, rates, g, H = np.empty(4), np.empty(4), np.empty(2), np.empty((2, 2))
    f = _mean_nll_derivs(v, s, t, 4, lw, rates, g, H)
    ref = -math.fsum(wrw_logpdf(v, lw, rates)) / n
    assert abs(f - ref) <= 8 * np.finfo(float).eps * abs(ref), f"{f!r} vs {ref!r}"
    naive = -float(np.cumsum(wrw_logpdf(v, lw, rates))[-1]) / n
    assert abs(naive - ref) > 8 * np.finfo(float).eps * abs(ref), "the oracle tells them apart"
