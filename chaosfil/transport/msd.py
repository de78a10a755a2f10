"""Mean square displacement of tracks and its scaling exponent ``nu``.

:func:`msd` computes the time-averaged MSD of each track by FFT and the ensemble average;
:func:`msd_exponent` fits ``<delta^2(tau)> ~ tau^nu`` over a lag window, with a bootstrap
confidence interval over tracks. Units: lags in the time units of the tracks (``L/U0`` for
chaosfil results), MSD in squared length units (``L^2``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._validate import finite_array, positive_float, positive_int
from chaosfil.results import index_coord, result_attrs, status_scalars
from chaosfil.transport.tracks import Tracks, as_tracks

__all__ = ["msd", "msd_exponent", "MSDExponent", "default_window", "LAGS_PER_DECADE"]

#: Lags per decade of the default (log-spaced) lag grid.
LAGS_PER_DECADE = 20
#: Default fit window: lower bound (time units, L/U0) and upper bound as a fraction of T.
WINDOW_T_MIN = 10.0
WINDOW_FRACTION = 0.1


def _tamsd_fft(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Time-averaged MSD of one uniformly sampled 2-D track at every lag ``m = 0..n-1`` samples.

    ``MSD(m) = S1(m) - 2 S2(m)`` with ``S2`` the position autocorrelation (by zero-padded FFT)
    and ``S1(m) = (n-m)^-1 sum_{k=0}^{n-m-1} (|r_k|^2 + |r_{k+m}|^2)`` (by prefix sums);
    O(n log n) (Kneller, Calandrini et al. 2011). Positions are centred first to limit round-off.
    """
    n = x.size
    r = np.stack([x - x.mean(), y - y.mean()])
    nfft = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(r, nfft, axis=1)
    s2 = np.fft.irfft(np.sum(f * f.conj(), axis=0).real, nfft)[:n]
    d = np.sum(r * r, axis=0)
    p = np.concatenate([[0.0], np.cumsum(d)])
    m = np.arange(n)
    s1 = p[n - m] + (p[n] - p[m])
    out = (s1 - 2.0 * s2) / (n - m)
    out[0] = 0.0
    return np.maximum(out, 0.0)  # round-off can leave tiny negatives where the MSD is ~0


def _default_lag_steps(n_max: int) -> np.ndarray:
    """Log-spaced integer lags 1..n_max samples, :data:`LAGS_PER_DECADE` per decade, unique."""
    if n_max < 1:
        return np.array([], dtype=int)
    k = max(2, int(np.ceil(LAGS_PER_DECADE * np.log10(max(n_max, 1)))) + 1)
    return np.unique(np.round(np.logspace(0, np.log10(n_max), k)).astype(int))


def _lag_steps(lags: Any, dt: float, n_max: int) -> np.ndarray:
    """Requested lags (time units) as sample counts, checked against the sampling grid."""
    if lags is None:
        return _default_lag_steps(n_max)
    lag = finite_array("lags", lags, ndim=(0, 1)).ravel()
    if lag.size == 0:
        raise ValueError("lags must contain at least one lag")
    steps = np.round(lag / dt)
    if np.any(np.abs(steps * dt - lag) > 1e-6 * dt):
        raise ValueError(f"lags must be multiples of the sampling interval dt={dt:g}; got {lag}")
    if np.any(steps < 0) or np.any(steps > n_max):
        raise ValueError(
            f"lags must lie in [0, {n_max * dt:g}] (the longest track span); got "
            f"values in [{lag.min():g}, {lag.max():g}]"
        )
    return np.unique(steps.astype(int))


def _member_msd(tr: Tracks, steps: np.ndarray) -> np.ndarray:
    """(N, L) time-averaged MSD per member at the lag sample counts ``steps`` (NaN beyond)."""
    out = np.full((len(tr), steps.size), np.nan)
    for i, (x, y) in enumerate(zip(tr.x, tr.y, strict=True)):
        full = _tamsd_fft(x, y)
        ok = steps < x.size
        out[i, ok] = full[steps[ok]]
    return out


def msd(tracks: Any, lags: Any = None, *, dt: float | None = None, t: Any = None) -> xr.Dataset:
    """Time-averaged mean square displacement of each track, and their ensemble average.

    Parameters
    ----------
    tracks
        Tracks in any form accepted by :func:`chaosfil.transport.tracks.as_tracks`: an
        ``xarray.Dataset`` with ``x, y`` on ``(member, time)`` (as from :func:`chaosfil.run`),
        an ``(x, y)`` pair of arrays ``(T,)`` or ``(N, T)`` with ``dt`` or ``t``, or a CSV path.
        Tracks must be uniformly sampled with one common interval ``dt``; they may differ in
        length.
    lags
        Lags ``tau`` in time units, multiples of ``dt`` in ``[0, longest span]``. Default: integer
        multiples of ``dt`` log-spaced from ``dt`` to the longest span, 20 per decade.
    dt, t
        Time of array input (sampling interval, or times ``(T,)``).

    Returns
    -------
    xarray.Dataset
        ``msd`` (member, lag): time-averaged MSD
        ``delta^2(tau) = (T - tau)^-1 int_0^{T-tau} |r(t + tau) - r(t)|^2 dt`` (discrete sum),
        squared length units; ``NaN`` where ``tau`` exceeds the member's span.
        ``msd_mean`` (lag): ensemble average ``<delta^2(tau)>`` over the members that reach
        ``tau``; ``n_members`` (lag): how many; ``track_span`` (member): each member's observed
        duration (time units; :func:`msd_exponent` takes its default window from it).
        Coordinates ``member`` (from the input) and ``lag`` (time units), with ``lag_steps``
        (lag in samples) beside ``lag``; ``attrs['dt']`` is the sampling interval.

    Raises
    ------
    ValueError
        Non-uniform sampling, lags off the sampling grid or out of range, or invalid tracks.

    Notes
    -----
    FFT algorithm (Kneller, Keiner, Meinke & Seeger; Calandrini et al., Collection SFN 12, 201
    (2011)): O(T log T) per track instead of O(T^2). For a ballistic track ``r = v t`` the result
    is ``v^2 tau^2`` and for 2-D Brownian motion its expectation is ``4 D tau`` (the tests).

    Examples
    --------
    Brownian tracks (unit Gaussian steps per unit time): ``<delta^2(tau)> = 2 tau`` in 2-D:

    >>> import numpy as np
    >>> from chaosfil.transport import msd
    >>> rng = np.random.default_rng(0)
    >>> x, y = (np.cumsum(rng.normal(size=(50, 400)), axis=1) for _ in range(2))
    >>> ds = msd((x, y), dt=1.0)
    >>> ds.msd.dims
    ('member', 'lag')
    >>> ratio = ds.msd_mean.sel(lag=[1.0, 2.0, 4.0]) / (2 * ds.lag.sel(lag=[1.0, 2.0, 4.0]))
    >>> bool(np.allclose(ratio, 1, atol=0.05))
    True
    """
    tr = as_tracks(tracks, dt=dt, t=t)
    step = tr.uniform_dt()
    n_max = int(tr.lengths.max()) - 1
    steps = _lag_steps(lags, step, n_max)
    per = _member_msd(tr, steps)
    have = np.isfinite(per)
    count = have.sum(axis=0)
    with np.errstate(invalid="ignore"):
        mean = np.where(count > 0, np.nansum(per, axis=0) / np.maximum(count, 1), np.nan)
    return xr.Dataset(
        {
            "msd": (
                ("member", "lag"),
                per,
                {"long_name": "time-averaged mean square displacement", "units": "length^2"},
            ),
            "msd_mean": (
                "lag",
                mean,
                {"long_name": "ensemble average of the time-averaged MSD", "units": "length^2"},
            ),
            "n_members": (
                "lag",
                count.astype(np.int64),
                {"long_name": "members whose span reaches the lag", "units": "1"},
            ),
            "track_span": (
                "member",
                tr.spans,
                {"long_name": "observed duration of the member's track", "units": "time"},
            ),
        },
        coords={
            "member": index_coord("member", tr.member),
            "lag": ("lag", steps * step, {"long_name": "lag tau", "units": "time"}),
            "lag_steps": (
                "lag",
                steps.astype(np.int64),
                {"long_name": "lag in samples", "units": "1"},
            ),
        },
        attrs=result_attrs(method="time-averaged MSD by FFT (Calandrini et al. 2011)", dt=step),
    )


@dataclass(frozen=True, eq=False)
class MSDExponent:
    """Result of :func:`msd_exponent`.

    Attributes
    ----------
    nu
        MSD scaling exponent: slope of ``log <delta^2>`` against ``log tau`` (1 Brownian,
        2 ballistic, in between super-diffusive / Lévy).
    ci
        95 % bootstrap percentile interval of ``nu`` over tracks, ``(low, high)``;
        ``(nan, nan)`` for a single track (no resampling over tracks is possible).
    window
        ``(tau_min, tau_max)`` fitted, time units.
    lags, msd
        Lags (time units) and ensemble-averaged MSD (length^2) used in the fit.
    amplitude
        ``K`` in ``<delta^2> = K tau^nu`` (length^2 / time^nu).
    n_members, n_boot
        Tracks averaged, bootstrap resamples drawn.
    nu_boot
        The bootstrap replicates of ``nu`` (shape ``(n_boot,)``; empty for one track).
    source
        ``"tracks"`` or ``"msd"`` (a per-member MSD Dataset was given).

    Notes
    -----
    The exponent of main text Fig. 2b of Hu, Chu, Shelley & Zhang; docs/transport.md.

    Examples
    --------
    >>> import numpy as np
    >>> from chaosfil.transport import msd_exponent
    >>> rng = np.random.default_rng(1)
    >>> x, y = (np.cumsum(rng.normal(size=(20, 500)), axis=1) for _ in range(2))
    >>> res = msd_exponent((x, y), dt=1.0, n_boot=200)
    >>> res.n_members, res.window, bool(res.ci[0] < 1.0 < res.ci[1] or abs(res.nu - 1) < 0.1)
    (20, (10.0, 49.900000000000006), True)
    >>> float(res.dataset.nu) == res.nu, str(res.dataset.status.values)
    (True, 'ok')
    """

    nu: float
    ci: tuple[float, float]
    window: tuple[float, float]
    lags: np.ndarray
    msd: np.ndarray
    amplitude: float
    n_members: int
    n_boot: int
    nu_boot: np.ndarray
    source: str = "tracks"

    @property
    def dataset(self) -> xr.Dataset:
        """This fit as a Dataset: 0-d ``nu``, ``nu_ci_low``, ``nu_ci_high`` (1), ``tau_min``,
        ``tau_max`` (time), ``amplitude`` (length^2/time^nu), ``n_members``, ``n_boot`` and
        ``status``/``status_reason`` (``"ok"``: a fit that cannot be made raises); ``msd_mean``
        (length^2) on the fitted ``lag`` (time); ``nu_boot`` on ``bootstrap``. attrs: the
        provenance of :func:`chaosfil.results.result_attrs`, ``method`` and ``source``."""
        one = {"units": "1"}
        return xr.Dataset(
            {
                **status_scalars("ok"),
                "nu": ((), self.nu, {**one, "long_name": "MSD scaling exponent nu"}),
                "nu_ci_low": ((), self.ci[0], {**one, "long_name": "nu, 2.5 % bootstrap bound"}),
                "nu_ci_high": (
                    (),
                    self.ci[1],
                    {**one, "long_name": "nu, 97.5 % bootstrap bound"},
                ),
                "tau_min": (
                    (),
                    self.window[0],
                    {"units": "time", "long_name": "fit window, lower lag"},
                ),
                "tau_max": (
                    (),
                    self.window[1],
                    {"units": "time", "long_name": "fit window, upper lag"},
                ),
                "amplitude": (
                    (),
                    self.amplitude,
                    {"units": "length^2/time^nu", "long_name": "K in <delta^2> = K tau^nu"},
                ),
                "n_members": ((), self.n_members, {**one, "long_name": "tracks averaged"}),
                "n_boot": ((), self.n_boot, {**one, "long_name": "bootstrap resamples drawn"}),
                "msd_mean": (
                    "lag",
                    self.msd,
                    {"units": "length^2", "long_name": "ensemble-averaged MSD fitted"},
                ),
                "nu_boot": ("bootstrap", self.nu_boot, {**one, "long_name": "bootstrap nu"}),
            },
            coords={
                "lag": ("lag", self.lags, {"units": "time", "long_name": "lag tau"}),
                "bootstrap": index_coord(
                    "bootstrap", n=self.nu_boot.size, long_name="bootstrap resample"
                ),
            },
            attrs=result_attrs(
                method="least squares of log MSD on log lag; bootstrap over tracks",
                source=self.source,
            ),
        )

    def __repr__(self) -> str:
        lo, hi = self.ci
        w0, w1 = self.window
        return (
            f"MSDExponent(nu={self.nu:.4f}, ci=({lo:.4f}, {hi:.4f}), window=({w0:g}, {w1:g}),"
            f" n_members={self.n_members})"
        )


def default_window(span: float, dt: float) -> tuple[float, float]:
    """Default fit window ``(max(10, 10 dt), span/10)`` in time units (see :func:`msd_exponent`).

    Raises ``ValueError`` when the window is empty (tracks shorter than about ``100`` time
    units), asking for an explicit ``window``.
    """
    lo, hi = max(WINDOW_T_MIN, 10.0 * dt), WINDOW_FRACTION * span
    if not lo < hi:
        raise ValueError(
            f"default MSD fit window (max(10, 10 dt), T/10) = ({lo:g}, {hi:g}) is empty for tracks "
            f"of span T={span:g}; pass window=(tau_min, tau_max) explicitly"
        )
    return lo, hi


def _slopes(logt: np.ndarray, logm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares slope and intercept of each row of ``logm`` (..., L) against ``logt`` (L,)."""
    tc = logt - logt.mean()
    slope = (logm - logm.mean(axis=-1, keepdims=True)) @ tc / (tc @ tc)
    return slope, logm.mean(axis=-1) - slope * logt.mean()


def _is_msd_dataset(obj: Any) -> bool:
    """True for the ``"msd"`` observable's Dataset without the tracks (no ``x, y``)."""
    return isinstance(obj, xr.Dataset) and "msd" in obj and not ("x" in obj and "y" in obj)


def _from_msd_dataset(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, float | None, float]:
    """``(lags (L,), per-member MSD (N, L), dt or None, shortest span)`` of an MSD Dataset.

    ``dt`` comes from ``attrs['dt']``, else from ``lag / lag_steps``; the span from the
    ``track_span`` variable, else (files written before it existed) from the largest lag at
    which each member's MSD is finite, which is the span itself on the default lag grid of
    equal-length tracks and a lower bound otherwise.
    """
    var = ds["msd"]
    if var.dims == ("lag",):
        var = var.expand_dims("member")
    if var.dims != ("member", "lag") or "lag" not in ds.coords:
        raise ValueError(
            f"an MSD Dataset needs 'msd' on dims ('member', 'lag') and a coordinate "
            f"'lag' (as from chaosfil.transport.msd); got msd dims {var.dims}"
        )
    lag = np.asarray(ds["lag"].values, dtype=float)
    per = np.asarray(var.values, dtype=float)
    if per.shape[0] < 1 or lag.size < 1 or np.any(~np.isfinite(lag)) or np.any(np.diff(lag) <= 0):
        raise ValueError(
            "an MSD Dataset needs at least one member and strictly increasing, finite lags"
        )
    if np.any(np.isinf(per)) or np.any(per < 0):
        raise ValueError("MSD values must be finite and >= 0 (NaN only beyond a member's span)")
    dt: float | None = None
    if "dt" in ds.attrs:
        dt = positive_float("attrs['dt']", ds.attrs["dt"])
    elif "lag_steps" in ds.coords:
        k = np.asarray(ds["lag_steps"].values, dtype=float)
        if np.any(k > 0):
            dt = float(np.median(lag[k > 0] / k[k > 0]))
    if "track_span" in ds:
        span = float(np.min(finite_array("track_span", ds["track_span"].values, ndim=(0, 1))))
    else:
        have = np.isfinite(per)
        if not np.all(have.any(axis=1)):
            raise ValueError("a member of the MSD Dataset has no finite MSD at any lag")
        span = float(np.min([lag[np.flatnonzero(h)[-1]] for h in have]))
    return lag, per, dt, span


def msd_exponent(
    tracks: Any,
    window: tuple[float, float] | None = None,
    *,
    n_boot: int = 1000,
    seed: int | None = 0,
    dt: float | None = None,
    t: Any = None,
) -> MSDExponent:
    """MSD scaling exponent ``nu`` in ``<delta^2(tau)> ~ tau^nu``, with a bootstrap 95 % CI.

    Parameters
    ----------
    tracks
        Tracks in any form accepted by :func:`msd`, or the Dataset :func:`msd` returns (the
        ``"msd"`` observable of :func:`chaosfil.run`: ``msd (member, lag)``, coordinate
        ``lag``). A Dataset holding both tracks (``x, y``) and ``msd`` (a scene observing
        ``trajectory`` and ``msd``) is read as tracks; see Notes.
    dt, t
        Time of array input, as for :func:`msd` (not with a Dataset).
    window
        ``(tau_min, tau_max)`` in time units, ``0 < tau_min < tau_max <= shortest span``.
        Default ``(max(10, 10 dt), T/10)`` with ``T`` the shortest track span; see Notes.
    n_boot
        Bootstrap resamples over tracks (>= 1; default 1000).
    seed
        Seed of the bootstrap generator (``numpy.random.default_rng``); default 0 so that
        results are reproducible.

    Returns
    -------
    MSDExponent
        ``nu``, ``ci``, ``window`` and the lags/MSD used; ``source`` says whether tracks or a
        per-member MSD were read.

    Raises
    ------
    ValueError
        Invalid window (bounds, or fewer than 3 lags inside), a zero MSD in the window, or
        invalid tracks or MSD Dataset.

    Notes
    -----
    Fit: ordinary least squares of ``log <delta^2>`` on ``log tau`` over the lags of the default
    log-spaced grid of :func:`msd` (20 per decade) inside the window, so that each decade of lag
    carries equal weight. The bootstrap resamples whole tracks with replacement, recomputes the
    ensemble average and refits; ``ci`` is the 2.5 and 97.5 percentiles.

    MSD input: a track enters the fit only through its time-averaged MSD curve
    ``delta^2_i(tau)``, so resampling tracks *is* resampling the members' MSD curves; the
    per-member ``msd`` variable carries everything the estimate and its bootstrap need. The fit
    uses the Dataset's own lags inside the window and its ``track_span`` (the shortest span sets
    the default window). For an MSD computed on the default lags (``lags=None``, as the
    ``"msd"`` observable does unless its ``lags`` option is set), this is the same lag grid,
    the same per-member values and the same random draws as for the tracks themselves, so
    ``nu``, ``ci`` and ``nu_boot`` are identical (tested). With other lags the fit is over those
    lags (not equal weight per decade unless they are log-spaced).

    Default window: the lower bound ``10 L/U0`` skips the intra-cell motion (a filament crosses a
    vortex of size ``W = 1/gamma`` in ``~ W/U0 ~ 1-2`` time units for ``gamma >= 0.5``, and over
    a few crossings the MSD reflects motion inside cells, not the walk between them); the upper
    bound ``T/10`` keeps at least 10 independent windows per track in the time average, whose
    relative variance grows like ``tau/T`` (Qian, Sheetz & Elson, Biophys. J. 60, 910 (1991)).
    For the paper's tracks (``T = 2e4``) this is ``10 <= tau <= 2000``: two decades. The lower
    bound assumes chaosfil units; for tracks in other units pass ``window``.

    Examples
    --------
    Ballistic motion ``x = 2 t`` has ``nu = 2`` and ``<delta^2> = 4 tau^2`` (main text Fig. 2b):

    >>> import numpy as np
    >>> from chaosfil.transport import msd_exponent
    >>> t = np.arange(1000.0)
    >>> res = msd_exponent((2 * t, 0 * t), dt=1.0)
    >>> round(res.nu, 6), round(res.amplitude, 6)
    (2.0, 4.0)
    """
    n_boot = positive_int("n_boot", n_boot)
    if _is_msd_dataset(tracks):
        if dt is not None or t is not None:
            raise ValueError("dt/t are only for array input; an MSD Dataset carries its lags")
        lag_all, per_all, step, span = _from_msd_dataset(tracks)
        source, tr = "msd", None
    else:
        tr = as_tracks(tracks, dt=dt, t=t)
        step = tr.uniform_dt()
        span = float(tr.spans.min())
        lag_all = _default_lag_steps(int(tr.lengths.max()) - 1) * step
        source, per_all = "tracks", None
    if window is None:
        if step is None:
            raise ValueError(
                "the MSD Dataset has no sampling interval (attrs['dt'] or "
                "coordinate 'lag_steps'); pass window=(tau_min, tau_max)"
            )
        lo, hi = default_window(span, step)
    else:
        if len(window) != 2:
            raise ValueError(f"window must be (tau_min, tau_max), got {window!r}")
        lo, hi = positive_float("window[0]", window[0]), positive_float("window[1]", window[1])
        if not lo < hi <= span * (1 + 1e-12):
            raise ValueError(
                f"window must satisfy 0 < tau_min < tau_max <= {span:g} (shortest "
                f"track span); got ({lo:g}, {hi:g})"
            )
    sel = (lag_all >= lo * (1 - 1e-12)) & (lag_all <= hi * (1 + 1e-12))
    lags = lag_all[sel]
    if lags.size < 3:
        raise ValueError(
            f"window ({lo:g}, {hi:g}) holds {lags.size} lag(s) of the "
            f"{'log grid' if tr is not None else 'MSD Dataset'}; need >= 3 (widen "
            f"the window or sample more densely)"
        )
    if tr is not None:
        per = _member_msd(tr, np.round(lags / step).astype(int))
    else:
        per = per_all[:, sel]
        if not np.all(np.isfinite(per)):
            raise ValueError(
                "the MSD Dataset has NaN inside the window (a member's span ends "
                "there); shorten the window"
            )
    mean = per.mean(axis=0)
    if np.any(mean <= 0):
        raise ValueError("MSD is zero at a lag in the window (stationary tracks?); nu undefined")
    logt = np.log(lags)
    nu, logk = _slopes(logt, np.log(mean))
    n = per.shape[0]
    if n > 1:
        rng = np.random.default_rng(seed)
        idx = rng.integers(0, n, size=(n_boot, n))
        counts = np.zeros((n_boot, n))
        np.add.at(counts, (np.arange(n_boot)[:, None], idx), 1.0)
        boot_mean = counts @ per / n  # (n_boot, L) without materialising (n_boot, n, L)
        with np.errstate(divide="ignore"):
            nu_boot, _ = _slopes(logt, np.log(boot_mean))
        ci = (float(np.percentile(nu_boot, 2.5)), float(np.percentile(nu_boot, 97.5)))
    else:
        nu_boot, ci = np.array([]), (float("nan"), float("nan"))
    return MSDExponent(
        nu=float(nu),
        ci=ci,
        window=(lo, hi),
        lags=lags,
        msd=mean,
        amplitude=float(np.exp(logk)),
        n_members=n,
        n_boot=n_boot,
        nu_boot=nu_boot,
        source=source,
    )
