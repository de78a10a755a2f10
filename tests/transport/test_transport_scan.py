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
