"""MSD by FFT against closed forms (ballistic v^2 tau^2, Brownian 4 D tau) and the direct
O(T^2) sum; the exponent fit, its bootstrap CI and window rule; the Dataset schema."""

import numpy as np
import pytest
import xarray as xr

from chaosfil.transport import msd, msd_exponent


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def _direct_msd(x, y, m):
    return np.mean((x[m:] - x[:-m]) ** 2 + (y[m:] - y[:-m]) ** 2) if m else 0.0


def test_fft_equals_direct_sum(rng):
    x, y = np.cumsum(rng.normal(size=(2, 300)), axis=1) + 50.0  # offset tests the centring
    ds = msd((x, y), lags=np.arange(0, 300) * 0.5, dt=0.5)
    direct = np.array([_direct_msd(x, y, m) for m in range(300)])
    # FFT round-off ~ eps * |r|^2 * log n relative to |r|^2 ~ 1e3: 1e-9 absolute is generous
    np.testing.assert_allclose(
        ds["msd"].values[0], direct, rtol=1e-10, atol=1e-9, err_msg="FFT MSD != direct sum"
    )


def test_ballistic_track_msd_is_v2_tau2():
    t = np.arange(2000) * 0.1
    v = np.array([[0.3, -0.4], [1.0, 2.0]])  # two members, speeds 0.5 and sqrt(5)
    x, y = v[:, :1] * t, v[:, 1:] * t
    ds = msd((x, y), t=t)
    tau = ds["lag"].values
    expected = np.sum(v**2, axis=1)[:, None] * tau**2
    # exact up to FFT round-off relative to |r|^2 ~ (v T)^2 ~ 1e5 times eps -> 1e-9 relative
    np.testing.assert_allclose(
        ds["msd"].values, expected, rtol=1e-8, atol=1e-9, err_msg="ballistic MSD != v^2 tau^2"
    )
    res = msd_exponent((x, y), t=t, window=(1.0, 50.0))
    assert res.nu == pytest.approx(2.0, abs=1e-8), f"ballistic nu = {res.nu}"


def test_brownian_msd_is_4Dtau_and_nu_is_one(rng):
    D, dt, N, T = 0.25, 1.0, 200, 2000
    steps = rng.normal(scale=np.sqrt(2 * D * dt), size=(2, N, T))
    x, y = np.cumsum(steps, axis=2)
    ds = msd((x, y), dt=dt)
    tau, mean = ds["lag"].values, ds["msd_mean"].values
    sel = (tau >= 1) & (tau <= 100)
    # E[time-averaged MSD] = 4 D tau exactly; relative sd of one track's TAMSD ~ sqrt(4tau/3T)
    # <= 0.26 at tau = 100, / sqrt(200 tracks) -> <= 0.02; 0.08 is 4 sigma
    np.testing.assert_allclose(
        mean[sel], 4 * D * tau[sel], rtol=0.08, err_msg="Brownian <MSD> != 4 D tau"
    )
    res = msd_exponent((x, y), dt=dt, n_boot=400, seed=1)
    assert res.window == (10.0, 199.9), f"default window (10, T/10), got {res.window}"
    # bootstrap sd of nu is ~0.006 here, so 0.05 is ~8 sd; the CI check is a 95 % statement,
    # deterministic with the fixed seeds
    assert res.nu == pytest.approx(1.0, abs=0.05), f"Brownian nu = {res.nu}"
    assert res.ci[0] < 1.0 < res.ci[1], f"95% CI {res.ci} should contain 1"
    assert res.ci[1] - res.ci[0] < 0.1, f"CI {res.ci} implausibly wide for 200 tracks"
    assert res.amplitude == pytest.approx(4 * D, rel=0.2), "K = 4D for Brownian"
    assert res.lags.min() >= 10 and res.lags.max() <= 199.9, "lags inside the window"
    again = msd_exponent((x, y), dt=dt, n_boot=400, seed=1)
    assert again.ci == res.ci, "bootstrap is reproducible with a seed"


def test_dataset_schema_and_netcdf_round_trip(tmp_path, rng):
    x, y = np.cumsum(rng.normal(size=(2, 3, 500)), axis=2)
    tracks = xr.Dataset(
        {"x": (("member", "time"), x), "y": (("member", "time"), y)},
        coords={"member": [10, 11, 12], "time": 0.01 * np.arange(500)},
    )
    ds = msd(tracks)
    assert ds["msd"].dims == ("member", "lag") and ds["msd_mean"].dims == ("lag",), "dims"
    assert ds["member"].values.tolist() == [10, 11, 12], "member coord carried over"
    np.testing.assert_allclose(
        ds["lag"].values,
        0.01 * ds["lag_steps"].values,
        rtol=1e-12,
        err_msg="lag coord in time units",
    )
    assert "units" in ds["lag"].attrs and "units" in ds["msd"].attrs, "units on lag and msd"
    same = msd((x, y), dt=0.01)
    np.testing.assert_allclose(
        same["msd"].values,
        ds["msd"].values,
        rtol=1e-13,
        err_msg="array and Dataset input give the same MSD",
    )
    path = tmp_path / "msd.nc"
    ds.to_netcdf(path)
    back = xr.open_dataset(path)
    xr.testing.assert_allclose(back.load(), ds)
    back.close()


def test_tracks_of_different_lengths_are_averaged_where_they_reach(rng):
    x = np.cumsum(rng.normal(size=(2, 400)), axis=1)
    y = np.cumsum(rng.normal(size=(2, 400)), axis=1)
    x[1, 200:] = np.nan  # member 1 observed for 200 samples only
    y[1, 200:] = np.nan
    ds = msd((x, y), dt=1.0, lags=[1.0, 150.0, 300.0])
    assert ds["n_members"].values.tolist() == [2, 2, 1], "counts per lag"
    assert np.isnan(ds["msd"].values[1, 2]), "NaN beyond a member's span"
    assert ds["msd_mean"].values[2] == pytest.approx(ds["msd"].values[0, 2]), "mean of those"


def test_single_track_has_nan_ci(rng):
    x, y = np.cumsum(rng.normal(size=(2, 2000)), axis=1)
    res = msd_exponent((x, y), dt=1.0)
    assert np.isnan(res.ci[0]) and np.isnan(res.ci[1]) and res.n_members == 1, "no bootstrap"


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"window": (0.0, 10.0)}, r"window\[0\] must be > 0"),
        ({"window": (20.0, 10.0)}, r"0 < tau_min < tau_max"),
        ({"window": (1.0, 1e6)}, r"tau_max <= "),
        ({"window": (1.0, 1.5)}, r"need >= 3"),
        ({"n_boot": 0}, r"n_boot must be an integer >= 1"),
    ],
)
def test_msd_exponent_errors(kw, match, rng):
    x, y = np.cumsum(rng.normal(size=(2, 2, 1000)), axis=2)
    with pytest.raises(ValueError, match=match):
        msd_exponent((x, y), dt=1.0, **kw)


def test_msd_errors(rng):
    x, y = np.cumsum(rng.normal(size=(2, 100)), axis=1)
    with pytest.raises(ValueError, match=r"default MSD fit window .* is empty"):
        msd_exponent((x, y), dt=1.0)  # span 99 < 100
    with pytest.raises(ValueError, match=r"uniformly sampled"):
        msd((x, y), t=np.cumsum(rng.uniform(0.5, 1.5, 100)))
    with pytest.raises(ValueError, match=r"multiples of the sampling interval"):
        msd((x, y), dt=1.0, lags=[1.5])
    with pytest.raises(ValueError, match=r"lags must lie in"):
        msd((x, y), dt=1.0, lags=[500.0])
    with pytest.raises(ValueError, match=r"pass dt .* or t"):
        msd((x, y))
    with pytest.raises(ValueError, match=r"MSD is zero"):
        msd_exponent((np.zeros(2000), np.zeros(2000)), dt=1.0)


# ------------------------------------------------------------------ MSD Dataset as input
def _assert_same_exponent(a, b, what):
    # the same estimator on the same resamples; the two paths sum the curves in different
    # orders, so equal to rounding (bitwise on one CPU, last-digit differences on another)
    close = dict(rtol=1e-13, atol=0)
    np.testing.assert_allclose(a.nu, b.nu, **close, err_msg=f"{what}: nu")
    np.testing.assert_allclose(a.ci, b.ci, **close, err_msg=f"{what}: interval")
    np.testing.assert_allclose(a.nu_boot, b.nu_boot, **close, err_msg=f"{what}: replicates")
    np.testing.assert_array_equal(a.lags, b.lags, err_msg=f"{what}: lags")
    assert a.window == b.window and a.n_members == b.n_members, what


def test_msd_dataset_gives_the_same_nu_as_its_tracks(rng):
    """Resampling tracks = resampling their MSD curves: same nu, CI and replicates."""
    x, y = np.cumsum(rng.normal(size=(2, 30, 3000)), axis=2)
    x[5:] += 0.02 * np.arange(3000) ** 1.2  # some members super-diffusive
    ref = msd_exponent((x, y), dt=0.5, n_boot=300, seed=4)
    ds = msd((x, y), dt=0.5)
    res = msd_exponent(ds, n_boot=300, seed=4)
    assert ref.source == "tracks" and res.source == "msd", "source recorded"
    _assert_same_exponent(res, ref, "msd Dataset")
    win = msd_exponent(ds, window=(20.0, 300.0), n_boot=50)
    _assert_same_exponent(
        win, msd_exponent((x, y), dt=0.5, window=(20.0, 300.0), n_boot=50), "explicit window"
    )
    old = ds.drop_vars("track_span")  # a file written before track_span: span from the lags
    _assert_same_exponent(msd_exponent(old, n_boot=300, seed=4), ref, "without track_span")


def test_msd_dataset_of_tracks_of_different_lengths(rng, tmp_path):
    x, y = np.cumsum(rng.normal(size=(2, 6, 2500)), axis=2)
    x[2, 1800:] = y[2, 1800:] = np.nan  # member 2 observed for 1800 samples
    ref = msd_exponent((x, y), dt=1.0, n_boot=200)
    ds = msd((x, y), dt=1.0)
    assert ds["track_span"].values.tolist() == [2499.0] * 2 + [1799.0] + [2499.0] * 3, "spans"
    _assert_same_exponent(msd_exponent(ds, n_boot=200), ref, "different lengths")
    path = tmp_path / "msd.nc"
    ds.to_netcdf(path)
    with xr.open_dataset(path) as back:
        _assert_same_exponent(msd_exponent(back.load(), n_boot=200), ref, "netCDF round trip")
    with pytest.raises(ValueError, match=r"tau_max <= 1799"):
        msd_exponent(ds, window=(10.0, 2000.0))
    with pytest.raises(ValueError, match=r"only for array input"):
        msd_exponent(ds, dt=1.0)
    with pytest.raises(ValueError, match=r"no sampling interval"):
        msd_exponent(xr.Dataset({"msd": ds["msd"].drop_vars("lag_steps")}))


def test_run_result_observing_msd_feeds_msd_exponent():
    """cf.msd_exponent(cf.run(scene)) for a scene observing msd, and trajectory + msd."""
    import chaosfil as cf

    kw = {"ic": cf.RandomIC(6, seed=2), "t_end": 200.0, "dt_sample": 1.0, "tol": 1e-6}
    only = cf.run(cf.Scene(cf.CellularFlow(1.0), observe=["msd"], **kw))
    both = cf.run(cf.Scene(cf.CellularFlow(1.0), observe=["trajectory", "msd"], **kw))
    a, b = cf.msd_exponent(only, n_boot=100), cf.msd_exponent(both, n_boot=100)
    assert a.source == "msd" and b.source == "tracks", "msd-only read as MSD, both as tracks"
    _assert_same_exponent(a, b, "msd observable vs trajectory")
    assert a.window == (10.0, 20.0), f"default window from the span 200: {a.window}"
