"""The paired difference of nu in the tolerance study of ``benchmarks/transport.py``: its
bootstrap is recomputed here by an explicit loop over resamples (np.polyfit per replicate),
independently of ``msd_exponent``'s vectorised replicates."""

from __future__ import annotations

import math

import numpy as np
import pytest
from benchmark_modules import load

from chaosfil.transport import msd_exponent
from chaosfil.transport.msd import default_window

bench = load("transport")

N_BOOT = 300


def _walks(n: int, t: int, rng: np.random.Generator, heavy: float) -> np.ndarray:
    """``(n, t, 2)`` random walks whose increments are Student-t with ``heavy`` dof."""
    steps = rng.standard_t(heavy, size=(n, t - 1, 2))
    return np.concatenate([np.zeros((n, 1, 2)), np.cumsum(steps, axis=1)], axis=1)


def _ensemble(tracks: np.ndarray) -> object:
    nu = msd_exponent((tracks[..., 0], tracks[..., 1]), dt=1.0, n_boot=N_BOOT)
    return bench.Ensemble(1.0, 0.0, tracks.shape[0], tracks.shape[1] - 1.0, 1e-8, 1.0, nu)


def _explicit_nu(tracks: np.ndarray, idx: np.ndarray, lags: np.ndarray) -> float:
    """nu of the resample ``idx`` by brute force: the MSD of every track at every lag (time
    average), averaged over the resampled tracks, fitted by np.polyfit."""
    x, y = tracks[idx, :, 0], tracks[idx, :, 1]
    msd = [np.mean((x[:, k:] - x[:, :-k]) ** 2 + (y[:, k:] - y[:, :-k]) ** 2) for k in lags]
    return float(np.polyfit(np.log(lags), np.log(msd), 1)[0])


def test_paired_interval_matches_an_explicit_bootstrap_over_pairs_of_tracks():
    rng = np.random.default_rng(3)
    a = _walks(30, 400, rng, 3.0)
    b = a + 0.3 * _walks(30, 400, rng, 3.0)  # the same tracks, perturbed: a correlated pair
    ea, eb = _ensemble(a), _ensemble(b)
    d, lo, hi, z = bench._dnu(ea, eb)
    lags = np.round(ea.nu.lags).astype(int)
    assert ea.nu.window == default_window(399.0, 1.0)
    # msd_exponent's replicates come from default_rng(0) drawing (n_boot, n) track indices
    idx = np.random.default_rng(0).integers(0, 30, size=(N_BOOT, 30))
    diff = np.array([_explicit_nu(a, i, lags) - _explicit_nu(b, i, lags) for i in idx])
    full = np.arange(30)
    assert d == pytest.approx(_explicit_nu(a, full, lags) - _explicit_nu(b, full, lags), rel=1e-9)
    assert (lo, hi) == pytest.approx(tuple(np.percentile(diff, (2.5, 97.5))), rel=1e-9)
    assert z == pytest.approx(abs(d) / np.std(diff, ddof=1), rel=1e-9)


def test_pairing_counts_the_correlation_of_tracks_on_the_same_starts():
    """A perturbed copy of the same tracks: the paired interval of the difference is far
    narrower than the two ensembles' own intervals combined as if independent."""
    rng = np.random.default_rng(5)
    a = _walks(40, 400, rng, 3.0)
    ea, eb = _ensemble(a), _ensemble(a + 0.1 * _walks(40, 400, rng, 3.0))
    _, lo, hi, _ = bench._dnu(ea, eb)
    half_a, half_b = (np.diff(e.nu.ci)[0] / 2 for e in (ea, eb))
    assert (hi - lo) / 2 < 0.5 * math.hypot(half_a, half_b)


def test_identical_runs_differ_by_nothing_and_unequal_sizes_are_not_paired():
    rng = np.random.default_rng(7)
    a = _walks(20, 300, rng, 4.0)
    d, lo, hi, z = bench._dnu(_ensemble(a), _ensemble(a.copy()))
    assert (d, lo, hi) == (0.0, 0.0, 0.0) and math.isnan(z)
    d, lo, hi, z = bench._dnu(_ensemble(a), _ensemble(a[:19]))
    assert math.isfinite(d) and all(math.isnan(v) for v in (lo, hi, z))
