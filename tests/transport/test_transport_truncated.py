"""Truncated power law (TPL) and truncated exponential (TE) on [l_min, l_max] (Hu et al.,
Eq. S11, Table S3): exact MLEs against an independent maximisation of the closed-form
likelihood written here, recovery of the truth, how l_max counts in AICc, model selection,
bootstrap p-values with an estimated l_max, and the validators.

Samples are drawn here by inverse CDF (not by ``sample_step_lengths``), so the oracle shares
no code with the package."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import optimize, stats

from chaosfil.transport import fit_step_lengths

L_MIN, L_MAX = 1.0, 30.0


# ------------------------------------------------------------------ independent closed forms
def draw_tpl(rng, n, beta, lo, hi):
    """Inverse CDF of beta l^-(beta+1) / (lo^-beta - hi^-beta) on [lo, hi]."""
    u = rng.random(n)
    if beta == 0.0:
        return lo * (hi / lo) ** u
    return (lo**-beta - u * (lo**-beta - hi**-beta)) ** (-1.0 / beta)


def draw_te(rng, n, b, lo, hi):
    """Inverse CDF of b e^{-b (l - lo)} / (1 - e^{-b (hi - lo)}) on [lo, hi]."""
    u = rng.random(n)
    return lo - np.log(1.0 - u * (1.0 - np.exp(-b * (hi - lo)))) / b


def loglik_tpl(beta, l, lo, hi):
    """Closed-form ln L of the TPL; |.| so that negative beta (a density on [lo, hi]) works."""
    n = l.size
    return (
        n * np.log(abs(beta))
        - n * np.log(abs(lo**-beta - hi**-beta))
        - (beta + 1.0) * np.sum(np.log(l))
    )


def loglik_te(b, l, lo, hi):
    n = l.size
    return n * np.log(abs(b)) - b * np.sum(l - lo) - n * np.log(abs(1.0 - np.exp(-b * (hi - lo))))


LOGLIK = {"truncated_power_law": loglik_tpl, "truncated_exponential": loglik_te}
DRAW = {"truncated_power_law": draw_tpl, "truncated_exponential": draw_te}
KEY = {"truncated_power_law": "beta", "truncated_exponential": "b"}


def oracle_mle(name, l, lo, hi, bracket):
    """Bounded scalar maximisation of the closed-form ln L, polished by brentq on its
    numerical derivative (the score), away from the removable singularity at rate 0."""
    f = LOGLIK[name]
    res = optimize.minimize_scalar(
        lambda r: -f(r, l, lo, hi), bounds=bracket, method="bounded", options={"xatol": 1e-12}
    )
    r0 = res.x
    h = 1e-6 * max(1.0, abs(r0))

    def score(r):
        return (f(r + h, l, lo, hi) - f(r - h, l, lo, hi)) / (2 * h)

    a, b = r0 - 0.05 * max(1.0, abs(r0)), r0 + 0.05 * max(1.0, abs(r0))
    if score(a) > 0 > score(b) and abs(r0) > 1e-3:
        r0 = optimize.brentq(score, a, b, xtol=1e-13)
    return r0


CASES = [  # (model, true rate, oracle bracket)
    ("truncated_power_law", 0.8, (0.05, 3.0)),
    ("truncated_power_law", -0.4, (-2.0, -0.05)),
    ("truncated_exponential", 0.2, (0.01, 2.0)),
    ("truncated_exponential", -0.03, (-0.5, -0.002)),
]


@pytest.mark.parametrize("name, rate, bracket", CASES)
@pytest.mark.parametrize("given_l_max", [True, False])
def test_mle_equals_independent_maximisation(name, rate, bracket, given_l_max):
    rng = np.random.default_rng(101)
    l = DRAW[name](rng, 800, rate, L_MIN, L_MAX)
    hi = L_MAX if given_l_max else float(l.max())
    fit = fit_step_lengths(l, L_MIN, L_MAX if given_l_max else None, models=[name])
    assert fit.l_max == hi, f"l_max {fit.l_max}, expected {hi}"
    ref = oracle_mle(name, l, L_MIN, hi, bracket)
    est = fit.params[name][KEY[name]]
    assert est == pytest.approx(ref, rel=1e-7, abs=1e-9), f"{name}: MLE {est} vs oracle {ref}"
    assert fit.loglik[name] == pytest.approx(LOGLIK[name](est, l, L_MIN, hi), rel=1e-12), (
        "reported lnL is the closed form at the MLE"
    )


@pytest.mark.parametrize("name", ["truncated_power_law", "truncated_exponential"])
def test_sample_maximum_is_the_mle_of_l_max(name):
    """The profile likelihood max_rate ln L(rate, l_max) decreases in l_max >= max(l): so the
    sample maximum is the joint MLE of the truncation, i.e. estimated (and counted in k)."""
    rng = np.random.default_rng(5)
    rate = 0.7 if name == "truncated_power_law" else 0.15
    l = DRAW[name](rng, 600, rate, L_MIN, L_MAX)
    m = float(l.max())
    grid = m * np.linspace(1.0, 1.5, 11)
    bracket = (-3.0, 3.0)
    prof = []
    for hi in grid:
        r = oracle_mle(name, l, L_MIN, hi, bracket)
        prof.append(LOGLIK[name](r, l, L_MIN, hi))
    assert np.all(np.diff(prof) < 0), f"profile ln L not decreasing in l_max: {prof}"
    fit = fit_step_lengths(l, L_MIN, models=[name])
    assert fit.loglik[name] == pytest.approx(prof[0], rel=1e-10), "fit at the profile maximum"


@pytest.mark.parametrize(
    "name, rate", [("truncated_power_law", 0.6), ("truncated_exponential", 0.12)]
)
@pytest.mark.parametrize("given_l_max", [True, False])
def test_truth_recovered_within_3_se(name, rate, given_l_max):
    rng = np.random.default_rng(2024)
    l = DRAW[name](rng, 20000, rate, L_MIN, L_MAX)
    fit = fit_step_lengths(l, L_MIN, L_MAX if given_l_max else None, models=("tpl", "te"))
    p = fit.params[name]
    est, se = p[KEY[name]], p[KEY[name] + "_se"]
    assert abs(est - rate) < 3 * se, f"{name}: {est:.5g} ± {se:.2g}, true {rate}"
    # the SE is the closed-form Fisher information of the rate: Var_rate(z)^-1 / n
    z = np.log(l / L_MIN) if name == "truncated_power_law" else l - L_MIN
    Z = float(np.log(fit.l_max / L_MIN) if name == "truncated_power_law" else fit.l_max - L_MIN)
    zz = np.linspace(0.0, Z, 200001)
    w = np.exp(-est * zz)
    mean = np.trapezoid(zz * w, zz) / np.trapezoid(w, zz)
    var = np.trapezoid((zz - mean) ** 2 * w, zz) / np.trapezoid(w, zz)
    assert se == pytest.approx(1.0 / np.sqrt(l.size * var), rel=1e-4), "SE = Fisher closed form"
    assert z.max() <= Z + 1e-12
    assert fit.best == name and fit.weights[name] > 0.99, fit.table()


# ------------------------------------------------------------------ AICc and l_max_source
def _aicc(ll, k, n):
    return -2.0 * ll + 2.0 * k + 2.0 * k * (k + 1) / (n - k - 1)


def test_l_max_counts_in_k_only_when_estimated():
    rng = np.random.default_rng(9)
    l = draw_tpl(rng, 300, 0.5, L_MIN, L_MAX)
    est = fit_step_lengths(l, L_MIN, models=("tpl", "te"))
    giv = fit_step_lengths(l, L_MIN, float(l.max()), models=("tpl", "te"))
    assert est.l_max_source == "sample maximum" and giv.l_max_source == "given"
    assert est.l_max == giv.l_max == l.max(), "same support"
    for nm in ("truncated_power_law", "truncated_exponential"):
        assert est.k[nm] == 2 and giv.k[nm] == 1, f"{nm}: k {est.k[nm]}, {giv.k[nm]}"
        assert est.loglik[nm] == giv.loglik[nm], "same likelihood"
        assert est.aicc[nm] == pytest.approx(_aicc(est.loglik[nm], 2, est.n), rel=1e-13)
        assert giv.aicc[nm] == pytest.approx(_aicc(giv.loglik[nm], 1, giv.n), rel=1e-13)
        # TPL vs TE: the same k on both sides, so counting l_max leaves the weights alone
        assert est.weights[nm] == pytest.approx(giv.weights[nm], abs=1e-12)
    assert "l_max = sample maximum" in est.table() and "l_max = given" in giv.table()
    unb = fit_step_lengths(l, L_MIN, models=["exponential"])
    assert unb.l_max_source == "none" and unb.l_max == np.inf and unb.k["exponential"] == 1


def test_estimated_truncation_does_not_win_by_construction():
    """Untruncated exponential data: cutting at the sample maximum always raises ln L (by
    ~n P(L > max l), asymptotically Exp(1): mean 1); with l_max counted the exponential keeps
    the weight in most samples, while with it fixed the truncated twin would always win."""
    rng = np.random.default_rng(17)
    gains, wins, N = [], 0, 200
    for _ in range(N):
        l = L_MIN + rng.exponential(2.0, 400)
        fit = fit_step_lengths(l, L_MIN, models=("exponential", "te"))
        g = fit.loglik["truncated_exponential"] - fit.loglik["exponential"]
        gains.append(g)
        wins += fit.weights["exponential"] > 0.5
        fixed = fit_step_lengths(l, L_MIN, float(l.max()), models=("exponential", "te"))
        assert fixed.best == "truncated_exponential", "fixed l_max = max(l) wins always"
    gains = np.array(gains)
    assert np.all(gains > 0), "the truncated density is larger on the same support"
    assert abs(gains.mean() - 1.0) < 4 * gains.std() / np.sqrt(N), f"mean gain {gains.mean()}"
    # P(exponential wins) -> P(Exp(1) < 1 + O(1/n)) = 1 - 1/e ~ 0.63
    assert abs(wins / N - (1 - np.exp(-1))) < 4 * np.sqrt(0.25 / N), f"wins {wins / N}"


@pytest.mark.parametrize(
    "name, rate", [("truncated_power_law", 0.9), ("truncated_exponential", 0.25)]
)
@pytest.mark.parametrize("given_l_max", [True, False])
def test_tpl_vs_te_picks_the_generating_law(name, rate, given_l_max):
    rng = np.random.default_rng(33)
    l = DRAW[name](rng, 1500, rate, L_MIN, 20.0)
    fit = fit_step_lengths(l, L_MIN, 20.0 if given_l_max else None, models=("tpl", "te"))
    assert set(fit.weights) == {"truncated_power_law", "truncated_exponential"}
    assert fit.best == name and fit.weights[name] > 0.99, fit.table()


# ------------------------------------------------------------------ bootstrap with estimated l_max
@pytest.mark.parametrize(
    "name, rate", [("truncated_power_law", 0.5), ("truncated_exponential", 0.1)]
)
def test_p_values_uniform_with_estimated_l_max(name, rate):
    """The bootstrap re-estimates l_max in each replicate: under the model p is uniform."""
    p = []
    for i in range(200):
        l = DRAW[name](np.random.default_rng(500 + i), 120, rate, L_MIN, L_MAX)
        fit = fit_step_lengths(l, L_MIN, models=[name], gof=True, n_boot=200, seed=i)
        assert fit.n_boot_used[name] == 200 and fit.l_max_source == "sample maximum"
        p.append(fit.p_value[name])
    p = np.array(p)
    assert stats.kstest(p, "uniform").pvalue > 1e-3, f"p-values {np.sort(p)}"
    frac = np.mean(p < 0.1)
    assert abs(frac - 0.1) < 3 * np.sqrt(0.09 / p.size), f"P(p < 0.1) = {frac}"


def test_bootstrap_rules_out_the_wrong_truncated_law():
    rng = np.random.default_rng(8)
    l = draw_tpl(rng, 2000, 0.5, L_MIN, L_MAX)
    fit = fit_step_lengths(l, L_MIN, models=("tpl", "te"), gof="all", n_boot=200)
    assert fit.p_value["truncated_exponential"] < 0.01, fit.table()
    assert fit.best == "truncated_power_law" and fit.weights[fit.best] > 0.99, fit.table()
    # (the TPL's own p is calibrated by test_p_values_uniform_with_estimated_l_max)


# ------------------------------------------------------------------ validators
@settings(max_examples=40, deadline=None)
@given(
    l_min=st.floats(0.01, 100.0),
    frac=st.floats(0.0, 1.0),
)
def test_l_max_not_above_l_min_is_refused(l_min, frac):
    l_max = l_min * frac  # in [0, l_min]
    l = l_min + np.arange(1.0, 21.0)
    with pytest.raises(ValueError) as err:
        fit_step_lengths(l, l_min, l_max, models=("tpl", "te"))
    msg = str(err.value)
    assert msg.startswith("l_max must be > l_min"), msg
    assert f"({l_min:.10g}, inf)" in msg and f"got {l_max!r}" in msg, msg


@pytest.mark.parametrize("bad", [np.inf, np.nan, "30", True, [30.0]])
def test_l_max_of_wrong_type_is_refused(bad):
    with pytest.raises(ValueError, match=r"l_max must be > l_min, i\.e\. a finite number in"):
        fit_step_lengths(np.linspace(1.0, 9.0, 30), 1.0, bad, models=("tpl",))


def test_steps_above_a_given_l_max_are_refused_or_excluded():
    l = np.r_[np.linspace(1.0, 9.0, 50), 12.0, 15.5]
    with pytest.raises(ValueError) as err:
        fit_step_lengths(l, 1.0, 10.0)
    msg = str(err.value)
    assert "l_max = 10" in msg and "2 of 52 exceed it" in msg and "15.5" in msg, msg
    fit = fit_step_lengths(l, 1.0, 10.0, above_l_max="exclude")
    assert fit.n == 50 and fit.n_excluded == 2 and fit.l_max == 10.0
    with pytest.raises(ValueError, match=r"above_l_max must be one of \['error', 'exclude'\]"):
        fit_step_lengths(l, 1.0, 20.0, above_l_max="drop")


def test_aliases_and_unknown_names():
    l = draw_te(np.random.default_rng(1), 200, 0.2, L_MIN, L_MAX)
    a = fit_step_lengths(l, L_MIN, models=("tpl", "te"))
    b = fit_step_lengths(l, L_MIN, models=("truncated_power_law", "truncated_exponential"))
    assert a.weights == b.weights and a.params == b.params, "aliases are the full names"
    with pytest.raises(ValueError, match=r"unknown model 'tp'"):
        fit_step_lengths(l, L_MIN, models=("tp",))


@pytest.mark.parametrize("name, rate", [("truncated_power_law", 0.5), ("te", 0.1)])
def test_vectorised_refits_with_estimated_l_max_equal_one_fit_per_replicate(name, rate):
    """bootstrap_ks(l_max_from_sample=True) against fit_step_lengths on each replicate."""
    from chaosfil.transport import gof
    from chaosfil.transport.fits import MODEL_ALIASES
    from chaosfil.transport.models import get_model

    full = MODEL_ALIASES.get(name, name)
    m, theta, n, B = get_model(full), np.array([rate]), 150, 6
    D, failed = gof.bootstrap_ks(
        m, theta, n, L_MIN, L_MAX, B, np.random.default_rng(3), l_max_from_sample=True
    )
    reps = np.sort(m.sample(np.random.default_rng(3), B * n, theta, L_MIN, L_MAX).reshape(B, n))
    ref = [fit_step_lengths(r, L_MIN, models=[name]).ks[full] for r in reps]
    assert failed == 0 and D.size == B
    np.testing.assert_allclose(D, ref, rtol=1e-9, err_msg="vectorised vs scalar refits")
