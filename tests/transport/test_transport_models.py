"""Step-length models of Eq. (S11): normalisation, CCDF, samplers, closed-form MLEs and SEs,
and agreement with the `powerlaw` package (test-only dependency)."""

import warnings

import numpy as np
import pytest
from scipy import integrate, optimize, stats

from chaosfil.transport import fit_step_lengths, sample_step_lengths
from chaosfil.transport.models import get_model

L_MIN, L_MAX = 1.0, 40.0
CASES = [  # (model, theta in the model's order, l_max)
    ("power_law", [1.3], np.inf),
    ("truncated_power_law", [0.7], L_MAX),
    ("truncated_power_law", [-0.5], L_MAX),  # bounded domain: negative beta is a density
    ("exponential", [0.5], np.inf),
    ("truncated_exponential", [0.3], L_MAX),
    ("truncated_exponential", [-0.05], L_MAX),
    ("wrw_J0", [np.nan, 0.4], np.inf),
    ("wrw_J1", [3.0, 0.3], np.inf),
    ("wrw_J5", [2.0, 0.4], np.inf),
]


@pytest.fixture
def rng():
    return np.random.default_rng(20240607)


def _pdf(m, theta, l_max):
    return lambda l: float(np.exp(m.logpdf(np.array([l]), np.asarray(theta), L_MIN, l_max))[0])


@pytest.mark.parametrize("name, theta, l_max", CASES)
def test_density_integrates_to_one_and_ccdf_matches(name, theta, l_max):
    m = get_model(name)
    f = _pdf(m, theta, l_max)
    total = integrate.quad(f, L_MIN, l_max, limit=400, epsabs=0, epsrel=1e-11)[0]
    # quad with epsrel 1e-11 on a smooth density: 1e-8 leaves room for the tail integration
    assert total == pytest.approx(1.0, rel=1e-8), f"{name}: integral of phi = {total}"
    for l in (1.5, 4.0, 20.0):
        tail = integrate.quad(f, l, l_max, limit=400, epsabs=0, epsrel=1e-11)[0]
        c = float(m.ccdf(np.array([l]), np.asarray(theta), L_MIN, l_max)[0])
        assert c == pytest.approx(tail, rel=1e-7), f"{name}: C({l}) {c} != int_l phi {tail}"


def test_wrw_is_eq_s11_normalised_for_finite_J():
    # For finite J our density is Eq. S11 divided by sum_j (q-1) q^-(j+1) = 1 - q^-(J+1).
    q, b, J = 2.0, 0.4, 3
    l = np.linspace(1.0, 30.0, 7)
    j = np.arange(J + 1)[:, None]
    eq_s11 = (q - 1) * np.sum(
        q ** -(j + 1) * b ** (j + 1) * np.exp(-(b ** (j + 1)) * (l - 1.0)), axis=0
    )
    ours = np.exp(get_model("wrw_J3").logpdf(l, np.array([q, b]), 1.0, np.inf))
    np.testing.assert_allclose(
        ours,
        eq_s11 / (1 - q ** -(J + 1)),
        rtol=1e-12,
        err_msg="WRW density != Eq. S11 / (1 - q^-(J+1))",
    )


@pytest.mark.parametrize("name, theta, l_max", CASES)
def test_sampler_matches_cdf(name, theta, l_max, rng):
    m = get_model(name)
    x = m.sample(rng, 4000, np.asarray(theta), L_MIN, l_max)
    assert np.all(x >= L_MIN) and np.all(x <= l_max), f"{name}: samples outside the support"
    cdf = lambda v: 1.0 - m.ccdf(np.atleast_1d(v), np.asarray(theta), L_MIN, l_max)  # noqa: E731
    p = stats.kstest(x, cdf).pvalue
    # seeded: a correct sampler fails this only with probability 1e-4 per case
    assert p > 1e-4, f"{name}: KS p-value {p:.2g} says the sampler is not the distribution"


def test_closed_form_mles_and_standard_errors(rng):
    l = sample_step_lengths("power_law", 3000, l_min=2.0, beta=1.1, rng=rng)
    fit = fit_step_lengths(l, 2.0, models=["power_law", "exponential"])
    n = l.size
    beta = n / np.sum(np.log(l / 2.0))  # Clauset et al. (2009), Eq. (3.1)
    b = 1.0 / np.mean(l - 2.0)
    p = fit.params
    assert p["power_law"]["beta"] == pytest.approx(beta, rel=1e-12), "power-law MLE closed form"
    assert p["exponential"]["b"] == pytest.approx(b, rel=1e-12), "exponential MLE closed form"
    # observed Fisher information n/beta^2 (resp. n/b^2); the finite-difference Hessian is
    # accurate to ~1e-8 relative (step 1e-4), so 1e-6 is a safe bound
    assert p["power_law"]["beta_se"] == pytest.approx(beta / np.sqrt(n), rel=1e-6), "PL SE"
    assert p["exponential"]["b_se"] == pytest.approx(b / np.sqrt(n), rel=1e-6), "exp SE"
    # ln L = sum ln(beta l_min^beta l^-(beta+1)) = n ln(beta/l_min) - (beta+1) sum ln(l/l_min)
    ll = n * np.log(beta / 2.0) - (beta + 1) * np.sum(np.log(l / 2.0))
    assert fit.loglik["power_law"] == pytest.approx(ll, rel=1e-12), "power-law lnL closed form"


@pytest.mark.parametrize(
    "name, rate", [("truncated_exponential", 0.15), ("truncated_power_law", 0.6)]
)
def test_truncated_mle_solves_score_and_se_is_closed_form(name, rate, rng):
    kw = {"b": rate} if name == "truncated_exponential" else {"beta": rate}
    l = sample_step_lengths(name, 2000, l_min=L_MIN, l_max=L_MAX, rng=rng, **kw)
    fit = fit_step_lengths(l, L_MIN, L_MAX, models=[name])
    key = "b" if "exponential" in name else "beta"
    r = fit.params[name][key]
    z = (l - L_MIN) if "exponential" in name else np.log(l / L_MIN)
    Z = (L_MAX - L_MIN) if "exponential" in name else np.log(L_MAX / L_MIN)
    mean = 1 / r - Z / np.expm1(r * Z)  # E_r[z] of exp(-r z) on [0, Z]
    assert mean == pytest.approx(np.mean(z), rel=1e-10), f"{name}: score equation not solved"
    var = 1 / r**2 - Z**2 * np.exp(r * Z) / np.expm1(r * Z) ** 2  # observed info = n Var_r[z]
    assert fit.params[name][f"{key}_se"] == pytest.approx(1 / np.sqrt(l.size * var), rel=1e-6), (
        f"{name}: SE != 1/sqrt(n Var)"
    )


def _powerlaw_fit(data, **kw):
    powerlaw = pytest.importorskip("powerlaw")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return powerlaw, powerlaw.Fit(data, verbose=False, **kw)


def test_power_law_mle_agrees_with_powerlaw_package(rng):
    l = sample_step_lengths("power_law", 2000, l_min=1.5, beta=0.9, rng=rng)
    _, pl = _powerlaw_fit(l, xmin=1.5)
    ours = fit_step_lengths(l, 1.5, models=["power_law"]).params["power_law"]["beta"]
    # both are the closed form alpha = 1 + n / sum ln(x/xmin): only round-off differs
    assert ours == pytest.approx(pl.power_law.alpha - 1, abs=1e-6), "beta vs powerlaw alpha-1"


def test_exponential_mle_agrees_with_powerlaw_likelihood(rng):
    # powerlaw fits Lambda with a general-purpose optimiser that stops ~5e-5 relative from the
    # optimum, so we maximise *its* log-likelihood tightly and compare that maximiser at 1e-6.
    l = sample_step_lengths("exponential", 2000, l_min=1.5, b=0.4, rng=rng)
    powerlaw, pl = _powerlaw_fit(l, xmin=1.5)
    ours = fit_step_lengths(l, 1.5, models=["exponential"])

    def pl_nll(lam):
        d = powerlaw.Exponential(xmin=1.5, parameters=[lam], discrete=False)
        return -float(np.sum(np.log(d.pdf(l))))

    lam = optimize.minimize_scalar(pl_nll, bracket=(0.3, 0.5), tol=1e-12).x
    assert ours.params["exponential"]["b"] == pytest.approx(lam, abs=1e-6), "exp MLE vs powerlaw"
    assert -pl_nll(ours.params["exponential"]["b"]) == pytest.approx(
        ours.loglik["exponential"], rel=1e-10
    ), "same log-likelihood function as powerlaw"
    assert pl.exponential.Lambda == pytest.approx(lam, rel=1e-3), "powerlaw's own fit is close"


def test_truncated_power_law_agrees_with_powerlaw_xmax(rng):
    # powerlaw's Power_Law with xmax is Eq. S11's truncated power law (normalised on
    # [xmin, xmax]); compare likelihood values and the maximiser.
    l = sample_step_lengths("truncated_power_law", 2000, l_min=1.0, l_max=30.0, beta=0.6, rng=rng)
    powerlaw, _ = _powerlaw_fit(l, xmin=1.0, xmax=30.0)
    ours = fit_step_lengths(l, 1.0, 30.0, models=["truncated_power_law"])

    def pl_nll(alpha):
        d = powerlaw.Power_Law(xmin=1.0, xmax=30.0, parameters=[alpha], discrete=False)
        return -float(np.sum(np.log(d.pdf(l))))

    alpha = optimize.minimize_scalar(pl_nll, bracket=(1.4, 1.8), tol=1e-12).x
    beta = ours.params["truncated_power_law"]["beta"]
    assert beta == pytest.approx(alpha - 1, abs=1e-6), "TPL beta vs powerlaw xmax fit"
    assert -pl_nll(beta + 1) == pytest.approx(ours.loglik["truncated_power_law"], rel=1e-10), (
        "same truncated power-law likelihood as powerlaw"
    )


def test_wrw_gradient_and_hessian_paths_agree(rng):
    # analytic gradient vs central differences of the log-likelihood, and the SEs from the
    # gradient-difference Hessian vs the function-difference Hessian (both FD errors ~1e-8)
    from chaosfil.transport import _stats

    m = get_model("wrw_J3")
    l = m.sample(rng, 3000, np.array([2.0, 0.3]), 1.0, np.inf)
    theta = m.mle(l, 1.0, np.inf)
    phi0 = np.array([0.2, -1.1])

    def f(p):
        return m.loglik(l, m.from_free(p, 1.0, np.inf), 1.0, np.inf)

    fd = [(f(phi0 + e) - f(phi0 - e)) / 2e-6 for e in np.eye(2) * 1e-6]
    np.testing.assert_allclose(
        m.loglik_grad_free(l, phi0, 1.0, np.inf),
        fd,
        rtol=1e-6,
        err_msg="WRW analytic gradient != finite differences",
    )
    phi = m.to_free(theta, 1.0, np.inf)
    d = m.dtheta_dphi(phi, 1.0, np.inf)
    se_f = _stats.standard_errors(f, phi, d)
    se_g = _stats.standard_errors(f, phi, d, lambda p: m.loglik_grad_free(l, p, 1.0, np.inf))
    np.testing.assert_allclose(se_g, se_f, rtol=1e-4, err_msg="SE: gradient vs function FD")
