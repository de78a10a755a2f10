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
        raise ValueError(f"lags must lie in [0, {n_max * dt:g}] (the longest track span); got "
                         f"values in [{lag.min():g}, {lag.max():g}]")
    return np.unique(steps.astype(int))


def _member_msd(tr: Tracks, steps: np.ndarray) -> np.ndarray:
    """(N, L) time-averaged MSD per member at the lag sample counts ``steps`` (NaN beyond)."""
    out = np.full((len(tr), steps.size), np.nan)
    for i, (x, y) in enumerate(zip(tr.x, tr.y, strict=True)):
        full = _tamsd_fft(x, y)
        ok = steps < x.size
        out[i, ok] = full[steps[ok]]
    return out


def msd(tracks: Any, lags: Any = None, *, dt: float | None = None,
        t: Any = None) -> xr.Dataset:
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
        ``tau``; ``n_members`` (lag): how many. Coordinates ``member`` (from the input) and
        ``lag`` (time units), with ``lag_steps`` (lag in samples) beside ``lag``.

    Raises
    ------
    ValueError
        Non-uniform sampling, lags off the sampling grid or out of range, or invalid tracks.

    Notes
    -----
    FFT algorithm (Kneller, Keiner, Meinke & Seeger; Calandrini et al., Collection SFN 12, 201
    (2011)): O(T log T) per track instead of O(T^2). For a ballistic track ``r = v t`` the result
    is ``v^2 tau^2`` and for 2-D Brownian motion its expectation is ``4 D tau`` (the tests).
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
            "msd": (("member", "lag"), per,
                    {"long_name": "time-averaged mean square displacement", "units": "length^2"}),
            "msd_mean": ("lag", mean, {"long_name": "ensemble average of the time-averaged MSD",
                                       "units": "length^2"}),
            "n_members": ("lag", count.astype(np.int64),
                          {"long_name": "members whose span reaches the lag"}),
        },
        coords={
            "member": ("member", tr.member, {"long_name": "ensemble member"}),
            "lag": ("lag", steps * step, {"long_name": "lag tau", "units": "time"}),
            "lag_steps": ("lag", steps.astype(np.int64), {"long_name": "lag in samples"}),
        },
        attrs={"method": "time-averaged MSD by FFT (Calandrini et al. 2011)", "dt": step},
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

    def __repr__(self) -> str:
        lo, hi = self.ci
        w0, w1 = self.window
        return (f"MSDExponent(nu={self.nu:.4f}, ci=({lo:.4f}, {hi:.4f}), window=({w0:g}, {w1:g}),"
                f" n_members={self.n_members})")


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


def msd_exponent(tracks: Any, window: tuple[float, float] | None = None, *, n_boot: int = 1000,
                 seed: int | None = 0, dt: float | None = None, t: Any = None) -> MSDExponent:
    """MSD scaling exponent ``nu`` in ``<delta^2(tau)> ~ tau^nu``, with a bootstrap 95 % CI.

    Parameters
    ----------
    tracks, dt, t
        As for :func:`msd`.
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
        ``nu``, ``ci``, ``window`` and the lags/MSD used.

    Raises
    ------
    ValueError
        Invalid window (bounds, or fewer than 3 lags inside), a zero MSD in the window, or
        invalid tracks.

    Notes
    -----
    Fit: ordinary least squares of ``log <delta^2>`` on ``log tau`` over the lags of the default
    log-spaced grid of :func:`msd` (20 per decade) inside the window, so that each decade of lag
    carries equal weight. The bootstrap resamples whole tracks with replacement, recomputes the
    ensemble average and refits; ``ci`` is the 2.5 and 97.5 percentiles.

    Default window: the lower bound ``10 L/U0`` skips the intra-cell motion (a filament crosses a
    vortex of size ``W = 1/gamma`` in ``~ W/U0 ~ 1-2`` time units for ``gamma >= 0.5``, and over
    a few crossings the MSD reflects motion inside cells, not the walk between them); the upper
    bound ``T/10`` keeps at least 10 independent windows per track in the time average, whose
    relative variance grows like ``tau/T`` (Qian, Sheetz & Elson, Biophys. J. 60, 910 (1991)).
    For the paper's tracks (``T = 2e4``) this is ``10 <= tau <= 2000``: two decades. The lower
    bound assumes chaosfil units; for tracks in other units pass ``window``.
    """
    tr = as_tracks(tracks, dt=dt, t=t)
    n_boot = positive_int("n_boot", n_boot)
    step = tr.uniform_dt()
    span = float(tr.spans.min())
    if window is None:
        lo, hi = default_window(span, step)
    else:
        if len(window) != 2:
            raise ValueError(f"window must be (tau_min, tau_max), got {window!r}")
        lo, hi = positive_float("window[0]", window[0]), positive_float("window[1]", window[1])
        if not lo < hi <= span * (1 + 1e-12):
            raise ValueError(f"window must satisfy 0 < tau_min < tau_max <= {span:g} (shortest "
                             f"track span); got ({lo:g}, {hi:g})")
    steps = _default_lag_steps(int(tr.lengths.max()) - 1)
    steps = steps[(steps * step >= lo * (1 - 1e-12)) & (steps * step <= hi * (1 + 1e-12))]
    if steps.size < 3:
        raise ValueError(f"window ({lo:g}, {hi:g}) holds {steps.size} lag(s) of the log grid; "
                         f"need >= 3 (widen the window or sample more densely)")
    per = _member_msd(tr, steps)
    mean = per.mean(axis=0)
    if np.any(mean <= 0):
        raise ValueError("MSD is zero at a lag in the window (stationary tracks?); nu undefined")
    logt = np.log(steps * step)
    nu, logk = _slopes(logt, np.log(mean))
    n = len(tr)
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
    return MSDExponent(nu=float(nu), ci=ci, window=(lo, hi), lags=steps * step, msd=mean,
                       amplitude=float(np.exp(logk)), n_members=n, n_boot=n_boot,
                       nu_boot=nu_boot)
