"""Model selection on synthetic samples: the generating model wins and its parameters are
recovered within 3 standard errors; result object, table, plot and errors."""

import matplotlib
import numpy as np
import pytest

from chaosfil.transport import StepLengthFit, fit_step_lengths, sample_step_lengths

matplotlib.use("Agg")

# (generating model, parameters, l_max, sample size). Sizes are large enough that AICc
# separates the families decisively (Delta AICc >> 10) yet keep each fit ~1 s.
UNBOUNDED = [
    ("power_law", {"beta": 1.2}, 3000),
    ("exponential", {"b": 0.5}, 3000),
    ("wrw_J3", {"q": 2.0, "b": 0.3}, 5000),
]
BOUNDED = [
    ("truncated_power_law", {"beta": 0.8}, 2000),
    ("truncated_exponential", {"b": 0.2}, 2000),
]


@pytest.fixture(scope="module")
def unbounded_fits():
    rng = np.random.default_rng(7)
    out = {}
    for name, p, n in UNBOUNDED:
        out[name] = (
            p,
            fit_step_lengths(sample_step_lengths(name, n, l_min=1.0, rng=rng, **p), 1.0),
        )
    return out


def _within_3se(params, truth, name):
    for k, v in truth.items():
        est, se = params[k], params[f"{k}_se"]
        # 3 SE: a correct MLE fails this with probability ~0.3 % per parameter (seeded)
        assert abs(est - v) < 3 * se, f"{name}: {k} = {est:.4g} ± {se:.2g}, true {v}"


@pytest.mark.parametrize("name", [m for m, _, _ in UNBOUNDED])
def test_generating_model_wins_unbounded(unbounded_fits, name):
    truth, fit = unbounded_fits[name]
    family = name.split("_J")[0]
    assert fit.best == family, f"{name} data: best is {fit.best}\n{fit.table()}"
    assert fit.family_weights[family] > 0.95, f"{name}: weight {fit.family_weights}"
    key = "wrw" if family == "wrw" else name
    _within_3se(fit.params[key], truth, name)
    if family == "wrw":
        assert fit.params["wrw"]["J"] == 3, f"tier J=3 expected, got {fit.params['wrw']}"
        assert fit.best_candidate == "wrw_J3", f"best candidate {fit.best_candidate}"


@pytest.mark.parametrize("name, truth, n", BOUNDED)
def test_generating_model_wins_bounded(name, truth, n):
    rng = np.random.default_rng(11)
    l = sample_step_lengths(name, n, l_min=1.0, l_max=30.0, rng=rng, **truth)
    fit = fit_step_lengths(l, 1.0, 30.0)  # l_max given -> the experiments' truncated pair
    assert set(fit.weights) == {"truncated_power_law", "truncated_exponential"}, (
        "default candidates with l_max are the truncated pair"
    )
    assert fit.best == name and fit.weights[name] > 0.95, f"{name}: {fit.table()}"
    _within_3se(fit.params[name], truth, name)


def test_truncated_default_l_max_is_max_of_data():
    rng = np.random.default_rng(3)
    l = sample_step_lengths("truncated_power_law", 500, l_min=1.0, l_max=20.0, beta=0.5, rng=rng)
    fit = fit_step_lengths(l, 1.0, models=["truncated_power_law", "truncated_exponential"])
    assert fit.l_max == l.max(), f"l_max should default to max(l), got {fit.l_max}"


def test_result_structure(unbounded_fits):
    _, fit = unbounded_fits["wrw_J3"]
    assert isinstance(fit, StepLengthFit), "result type"
    assert sum(fit.weights.values()) == pytest.approx(1.0, abs=1e-12), "weights sum to 1"
    assert set(fit.weights) == {"power_law", "exponential", *(f"wrw_J{j}" for j in range(1, 9))}
    assert set(fit.family_weights) == {"power_law", "exponential", "wrw"}, "families"
    w = fit.params["wrw"]
    assert {"q", "q_se", "b", "b_se", "J"} <= set(w), f"wrw params keys {set(w)}"
    assert fit.params["wrw"] == fit.params[f"wrw_J{w['J']}"], "wrw = best tier"
    assert fit.criterion == "AICc" and fit.n == 5000, "criterion and n"
    for m in fit.weights:  # AICc = AIC + 2k(k+1)/(n-k-1)
        k = fit.k[m]
        assert fit.aicc[m] == pytest.approx(
            fit.aic[m] + 2 * k * (k + 1) / (fit.n - k - 1), rel=1e-14
        ), f"AICc of {m}"
    text = fit.table()
    assert "wrw_J3" in text and "AICc" in text, f"table lacks content:\n{text}"
    rows = fit.rows()
    assert rows[0]["model"] == fit.best_candidate and rows[0]["delta_aicc"] == 0, "rows sorted"


def test_plot_draws_data_and_fits(unbounded_fits):
    import matplotlib.pyplot as plt

    from chaosfil.plots import step_length_ccdf

    _, fit = unbounded_fits["power_law"]
    ax = step_length_ccdf(fit)
    assert ax.get_xscale() == "log" and ax.get_yscale() == "log", "C(l) is log-log"
    assert len(ax.get_lines()) == 1 + 3, "data + best candidate of each of 3 families"
    c = fit.ccdf("power_law", [1.0, 10.0])
    np.testing.assert_allclose(
        c,
        [1.0, 10.0 ** -fit.params["power_law"]["beta"]],
        rtol=1e-12,
        err_msg="power-law CCDF (l/l_min)^-beta",
    )
    plt.close("all")


def test_degenerate_wrw_tiers_are_not_weighted(unbounded_fits):
    # On exponential data every WRW tier collapses onto tier 0 (q -> bound) and equals the
    # exponential with one uninformative parameter; those tiers are flagged and unweighted.
    _, fit = unbounded_fits["exponential"]
    assert fit.degenerate, "expected degenerate WRW tiers on exponential data"
    assert not set(fit.degenerate) & set(fit.weights), "degenerate tiers must not be weighted"
    assert fit.weights["exponential"] > 0.95, f"exponential weight {fit.weights}"


def test_tiers_that_equal_a_lower_tier_are_not_weighted():
    """At ``q`` ~ 200 the tiers above the second carry weights ``q^-(j+1) < 1e-6``: tiers 3-8
    reach the same ``ln L`` (to < 1e-3) as tier 2 and would each take its weight again."""
    l = sample_step_lengths("wrw_J1", 50000, l_min=1.0, rng=3, q=50.0, b=0.65)
    fit = fit_step_lengths(l, 1.0)
    copies = {f"wrw_J{j}" for j in range(3, 9)}
    assert set(fit.degenerate) == copies, f"degenerate {fit.degenerate}"
    assert all(abs(fit.loglik[m] - fit.loglik["wrw_J2"]) < 1e-3 for m in copies), fit.table()
    assert set(fit.weights) == {"power_law", "exponential", "wrw_J1", "wrw_J2"}
    assert sum(fit.weights.values()) == pytest.approx(1.0, abs=1e-12), "weights sum to 1"


def test_wrw_J0_is_the_exponential():
    rng = np.random.default_rng(5)
    l = sample_step_lengths("exponential", 300, l_min=1.0, b=0.7, rng=rng)
    fit = fit_step_lengths(l, 1.0, models=["exponential", "wrw_J0"])
    assert fit.loglik["wrw_J0"] == pytest.approx(fit.loglik["exponential"], rel=1e-12), (
        "J=0 WRW must equal the exponential"
    )
    assert fit.k["wrw_J0"] == 1 and np.isnan(fit.params["wrw_J0"]["q"]), "q absent for J=0"


def test_steps_below_l_min_are_excluded():
    l = np.r_[np.full(5, 0.5), np.linspace(1.0, 9.0, 50)]
    fit = fit_step_lengths(l, 1.0, models=["exponential"])
    assert fit.n == 50 and fit.n_excluded == 5, f"n={fit.n}, excluded={fit.n_excluded}"


@pytest.mark.parametrize(
    "args, kw, match",
    [
        (([1.0, 2.0] * 10, 0.0), {}, r"l_min must be > 0"),
        (([1.0, 2.0] * 10, -1.0), {}, r"l_min must be > 0"),
        (([1.0, 2.0] * 10, 1.0, 1.0), {}, r"l_max must be > l_min"),
        (([], 1.0), {}, r"at least 10 step lengths"),
        (([1.5, 2.0, 3.0], 1.0), {}, r"at least 10 step lengths"),
        (([1.0, np.nan] * 10, 1.0), {}, r"l must contain only finite"),
        (([2.0] * 20, 1.0), {}, r"all step lengths are equal"),
        (([1.0, 2.0] * 10, 1.0), {"models": ["levy"]}, r"unknown model 'levy'"),
        (([[1.0, 2.0]] * 10, 1.0), {}, r"l must have ndim"),
    ],
)
def test_fit_errors(args, kw, match):
    with pytest.raises(ValueError, match=match):
        fit_step_lengths(*args, **kw)
