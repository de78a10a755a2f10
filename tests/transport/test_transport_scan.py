"""l_min scan on synthetic data with a known law: an exponential body with a power-law tail."""

import numpy as np
import pytest
import xarray as xr

from chaosfil.transport import fit_step_lengths, sample_step_lengths, scan_l_min

BETA, L_TAIL = 1.5, 8.0


@pytest.fixture(scope="module")
def mixture():
    """20000 exponential steps (rate 1 above 1) and 1500 power-law steps above 8: above
    l ~ 25 the exponential part is gone (expected count 20000 e^-24 ~ 1e-6) and the law is
    the power law with beta = 1.5; near l = 1 neither model describes the sample."""
    body = sample_step_lengths("exponential", 20000, l_min=1.0, b=1.0, rng=1)
    tail = sample_step_lengths("power_law", 1500, l_min=L_TAIL, beta=BETA, rng=2)
    l = np.concatenate([body, tail])
    return l, scan_l_min(
        l, [1.0, 2.0, 25.0, 40.0], models=["power_law", "exponential"], gof=True, n_boot=200
    )


def test_scan_finds_the_known_law_above_the_crossover(mixture):
    _, ds = mixture
    assert ds["best"].sel(l_min=1.0).item() != "" and not ds["best_fits"].sel(l_min=1.0), (
        "near l = 1 the best of the two models is flagged as not fitting"
    )
    assert ds["p_value"].sel(l_min=1.0).max() < 0.01, "both models ruled out at l_min = 1"
    for lm in (25.0, 40.0):
        row = ds.sel(l_min=lm)
        assert row["best"].item() == "power_law", f"l_min = {lm}: {row['best'].item()}"
        assert row["weight"].sel(candidate="power_law") > 0.99, "decisively"
        beta = row["estimate"].sel(candidate="power_law", param="beta").item()
        se = row["estimate_se"].sel(candidate="power_law", param="beta").item()
        assert abs(beta - BETA) < 3 * se, f"l_min = {lm}: beta {beta} ± {se}, true {BETA}"
        assert row["ks"].sel(candidate="power_law") < row["ks"].sel(candidate="exponential")
    assert (np.diff(ds["n"].values) <= 0).all(), "fewer steps above a higher l_min"


def test_scan_rows_equal_single_fits(mixture):
    l, ds = mixture
    for lm in (2.0, 25.0):
        fit = fit_step_lengths(l, lm, models=["power_law", "exponential"], gof=True, n_boot=200)
        row = ds.sel(l_min=lm)
        assert row["best_candidate"].item() == fit.best_candidate
        for m in ("power_law", "exponential"):
            c = row.sel(candidate=m)
            assert c["weight"].item() == fit.weights[m] and c["ks"].item() == fit.ks[m]
            assert c["p_value"].item() == fit.p_value[m] and c["loglik"].item() == fit.loglik[m]
        assert row["n"].item() == fit.n and bool(row["best_fits"]) == fit.best_fits


def test_scan_default_models_few_steps_and_netcdf(tmp_path):
    l = sample_step_lengths("wrw_J2", 600, l_min=1.0, q=3.0, b=0.3, rng=3)
    top = np.sort(l)[-5]  # only 5 steps at or above: not fitted
    ds = scan_l_min(l, [1.0, top])
    assert list(ds["family"].values) == ["power_law", "exponential", "wrw"]
    assert ds.sizes["candidate"] == 10 and "best_fits" not in ds, "no gof: no best_fits"
    assert ds["best"].values.tolist()[1] == "" and np.isnan(ds["weight"][1]).all(), "too few"
    w = ds["weight"].sel(l_min=1.0)
    assert float(w.sum(skipna=True)) == pytest.approx(1.0), "weights sum to 1"
    path = tmp_path / "scan.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        assert back["best"].values.tolist() == ds["best"].values.tolist()
    with pytest.raises(ValueError, match="l_mins"):
        scan_l_min(l, [])


REUSE_MODELS = ["power_law", "exponential", "wrw_J1", "wrw_J2"]


@pytest.fixture(scope="module")
def wrw_steps():
    """2000 WRW J = 2 steps and the Fig. 2a-style fits (every family's best candidate
    bootstrapped, early stop) at two of three lower bounds."""
    l = sample_step_lengths("wrw_J2", 2000, l_min=1.0, q=3.0, b=0.3, rng=4)
    kw = {"gof_stop": True, "n_boot": 100}
    fits = [fit_step_lengths(l, lm, models=REUSE_MODELS, gof=True, **kw) for lm in (1.0, 3.0)]
    return l, fits, kw


def test_reused_rows_equal_refitted_rows_and_are_not_refitted(wrw_steps, scan_fit_calls):
    """A row taken from a gof=True fit is the row scan_l_min computes itself with gof="best":
    same steps, candidates, weights and the best candidate's bootstrap stream (child of
    SeedSequence(seed) keyed by its name); the other families' p-values are dropped."""
    l, fits, kw = wrw_steps
    grid = [1.0, 2.0, 3.0]
    calls = scan_fit_calls
    fresh = scan_l_min(l, grid, models=REUSE_MODELS, gof="best", **kw)
    assert calls == grid, calls
    calls.clear()
    reused = scan_l_min(l, grid, models=REUSE_MODELS, gof="best", fits=fits, **kw)
    assert calls == [2.0], f"only the l_min without a fit is refitted, got {calls}"
    xr.testing.assert_equal(reused, fresh)
    for fit in fits:
        row = reused.sel(l_min=fit.l_min)
        c = fit.best_candidate
        assert row["best_candidate"].item() == c and int(row["n"]) == fit.n
        assert row["p_value"].sel(candidate=c).item() == fit.p_value[c], "the fit's p-value"
        assert bool(row["best_fits"]) == fit.best_fits
        others = [m for m in REUSE_MODELS if m != c and np.isfinite(fit.p_value[m])]
        assert others, "gof=True bootstrapped other families too"
        assert row["p_value"].sel(candidate=others).isnull().all(), "gof='best' keeps one p"


def test_reuse_refuses_a_fit_of_other_steps_or_settings(wrw_steps):
    l, fits, kw = wrw_steps
    scan = {"models": REUSE_MODELS, "gof": "best", **kw}
    with pytest.raises(ValueError, match=r"fits: each fit's l_min must be one of l_mins"):
        scan_l_min(l, [2.0], fits=fits[:1], **scan)
    with pytest.raises(ValueError, match=r"fitted 2000 of 2000 steps, not the scan's 1999"):
        scan_l_min(l[1:], [1.0], fits=fits[:1], **scan)
    with pytest.raises(ValueError, match=r"has candidates"):
        scan_l_min(l, [1.0], fits=fits[:1], **{**scan, "models": REUSE_MODELS[:3]})
    with pytest.raises(ValueError, match=r"\(n_boot, seed, gof_stop\) = \(100, 0, True\)"):
        scan_l_min(l, [1.0], fits=fits[:1], **{**scan, "seed": 1})
    with pytest.raises(ValueError, match=r"no bootstrap p-value of .* which gof='all' needs"):
        scan_l_min(l, [1.0], fits=fits[:1], **{**scan, "gof": "all"})
    with pytest.raises(ValueError, match=r"at most one fit per l_min"):
        scan_l_min(l, [1.0], fits=fits[:1] * 2, **scan)
    no_gof = fit_step_lengths(l, 1.0, models=REUSE_MODELS)
    with pytest.raises(ValueError, match=r"no bootstrap p-value"):
        scan_l_min(l, [1.0], fits=[no_gof], **scan)
    plain = scan_l_min(l, [1.0], models=REUSE_MODELS, fits=[no_gof])
    assert plain["p_value"].isnull().all() and "best_fits" not in plain, "gof=False: no p"
