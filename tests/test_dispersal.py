"""Dispersal histograms (Fig. 4): conservation, invariance, symmetries, fits, input errors.

Statistical tests use a fixed seed, so they are deterministic; their thresholds (p > 1e-3)
would be crossed by chance once in a thousand seeds if the property holds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import levy_stable

from chaosfil.pipelines.dispersal import (
    MOMENTS,
    coarsen,
    compare_histograms,
    diagonal_profile,
    dispersal,
    fit_levy_walk,
    isotropy,
    symmetry_test,
)
from chaosfil.pipelines.dispersal.histograms import _Accumulator, _build
from chaosfil.pipelines.dispersal.statistics import _stable_pdf

N, T = 4000, 60.0


@pytest.fixture(scope="module")
def run07():
    """4000 filaments at gamma = 0.7 to t = 60 (a few seconds of CPU)."""
    return dispersal(0.7, n=N, t_end=T, times=(30.0, T), chunk=1500, progress=False)


def test_counts_are_conserved(run07) -> None:
    total = run07["counts"].sum(("x", "y")) + run07["outside"] + run07["failed"]
    np.testing.assert_array_equal(total, N, err_msg="every filament must be counted once")
    assert int(run07["failed"].max()) == 0, "no integration should fail at tol 1e-3"
    assert int(run07["outside"].max()) == 0, "default edges cover |dx| <= gamma t + 1 W"
    dens = (run07["density"] * np.outer(np.diff(run07.x_edges), np.diff(run07.y_edges))).sum(
        ("x", "y")
    )
    np.testing.assert_allclose(dens, 1.0, rtol=1e-12, err_msg="density must integrate to 1")
    np.testing.assert_array_equal(run07["moments"].sel(moment="1"), N)


def test_moments_match_histogram(run07) -> None:
    """<x^2> from the streamed sums vs from bin centres: differ by <= the bin quantisation.

    Bins of width 1 W shift x by at most 0.5 W: |<x_c^2> - <x^2>| <= <|x|> + 1/4 (W^2)."""
    c = run07["counts"].isel(time=-1)
    xc = run07["x"]
    from_hist = float((c * xc**2).sum() / N)
    exact = float(run07["moments"].isel(time=-1).sel(moment="xx")) / N
    bound = math.sqrt(exact) + 0.25
    assert abs(from_hist - exact) <= bound, f"{from_hist} vs {exact} (bound {bound})"


def test_workers_and_chunks_do_not_change_counts(run07) -> None:
    """Counts are integers and each SIMD lane is independent: bitwise the same histogram."""
    other = dispersal(0.7, n=N, t_end=T, times=(30.0, T), chunk=999, workers=1, progress=False)
    np.testing.assert_array_equal(other["counts"], run07["counts"])
    np.testing.assert_allclose(
        other["moments"],
        run07["moments"],
        rtol=1e-12,
        err_msg="power sums (summed per chunk: order changes rounding)",
    )


@pytest.mark.parametrize("kind", ["x", "y", "xy"])
def test_mirror_symmetries_hold(run07, kind: str) -> None:
    """x -> -x, y -> -y (with theta -> pi - theta, -theta) leave the cellular flow invariant,
    so P(x, y) = P(-x, y) = P(x, -y) = P(-x, -y) in distribution for the symmetric start."""
    r = symmetry_test(coarsen(run07, 2), kind, min_count=10)
    assert r["dof"] >= 20, f"too few populated bins for a test: {r}"
    assert r["p_value"] > 1e-3, f"mirror symmetry {kind!r} rejected: {r}"


def test_histogram_comparison_detects_a_real_difference(run07) -> None:
    """The two-sample test accepts the same PDF (other seed) and rejects another gamma."""
    same = dispersal(0.7, n=N, t_end=T, times=(30.0, T), seed=1, progress=False)
    assert compare_histograms(coarsen(run07, 2), coarsen(same, 2))["p_value"] > 1e-3
    # another dynamics (gamma = 1.4) binned on the same edges must be rejected hard
    far = dispersal(1.4, n=N, t_end=T, times=(30.0, T), bins=run07.x_edges.values, progress=False)
    assert compare_histograms(coarsen(same, 2), coarsen(far, 2))["p_value"] < 1e-6


def test_stable_pdf_matches_scipy() -> None:
    """Own FFT stable density vs scipy.stats.levy_stable (S0 = S1 for skewness 0)."""
    x = np.array([0.0, 0.7, 2.0, 6.0, 20.0, 60.0])
    for beta, rtol in ((0.8, 1e-2), (1.2, 3e-3), (1.7, 1e-3)):
        np.testing.assert_allclose(
            _stable_pdf(x, beta, 2.5),
            levy_stable.pdf(x, beta, 0.0, scale=2.5),
            rtol=rtol,
            err_msg=f"beta={beta}",
        )


def _synthetic(counts_diag: np.ndarray, gamma: float, n: int, t: float):
    """A dispersal-like Dataset whose four diagonal half-branches hold ``counts_diag (4, m)``
    (outward order)."""
    half = counts_diag.shape[1]
    edges = np.arange(-half, half + 1, 1.0)
    acc = _Accumulator(edges, 1)
    nb = 2 * half
    for k in range(half):
        for b, (i, j) in enumerate(
            (
                (half + k, half + k),
                (half - 1 - k, half - 1 - k),
                (half + k, half - 1 - k),
                (half - 1 - k, half + k),
            )
        ):
            acc.counts[0, i, j] = counts_diag[b, k]
    assert acc.counts.shape == (1, nb, nb)
    return _build(acc, np.zeros(1, np.int64), np.array([t]), gamma, n, 0, 1e-3, 8, 0, 0.0, 0.0, 0.0)


def test_fit_levy_walk_recovers_known_parameters(rng) -> None:
    """Poisson counts drawn from Eq. 5 with beta = 1.4, sigma = 6 W, c t = 40 W: the MLE gets
    them back (tolerances ~3 standard errors at these counts, measured over seeds)."""
    from chaosfil.pipelines.dispersal.statistics import _eq5_shape

    d1 = math.sqrt(2) * (np.arange(40) + 0.5)
    mu = 4e4 * _eq5_shape(d1, 1.4, 6.0, 40.0)
    ds = _synthetic(rng.poisson(mu, size=(4, mu.size)), gamma=0.7, n=10**6, t=100.0)
    f = fit_levy_walk(ds, d_min=2.0)
    assert abs(float(f.beta[0]) - 1.4) < 0.1, f"beta {float(f.beta[0])}"
    assert abs(float(f.sigma[0]) - 6.0) < 0.8, f"sigma {float(f.sigma[0])}"
    assert abs(float(f.c[0]) * 100.0 - 40.0) < 1.5, f"c t {float(f.c[0]) * 100}"
    assert float(f.deviance_per_dof[0]) < 2.0, "a correct model should fit to ~1 per dof"


def _isotropy_of(pos: np.ndarray, edges: np.ndarray):
    """:func:`isotropy` of positions ``pos (n, 2 times, 2)`` at t = 250, 500 (gamma 1.4)."""
    acc = _Accumulator(edges, 2)
    acc.add(pos)
    n = pos.shape[0]
    times = np.array([250.0, 500.0])
    return isotropy(_build(acc, np.zeros(2, np.int64), times, 1.4, n, 0, 1e-3, 8, 0, 0.0, 0.0, 0.0))


def test_isotropy_on_gaussian_samples(rng) -> None:
    """Isotropic Gaussian with Var = 2 D t: z ~ N(0,1), kurtosis 2, var ratio = time ratio;
    an anisotropic one (sd_x = 1.2 sd_y) is flagged."""
    edges = np.arange(-100.0, 101.0)
    n = 200_000
    pos = np.empty((n, 2, 2))
    for j, t in enumerate((250.0, 500.0)):
        pos[:, j] = rng.normal(0, math.sqrt(0.1 * t), (n, 2))
    iso = _isotropy_of(pos, edges)
    assert np.all(np.abs(iso.z_aniso) < 4) and np.all(np.abs(iso.z_xy) < 4), iso
    np.testing.assert_allclose(iso.kurtosis, 2.0, atol=0.05)
    r, se = float(iso.var_ratio[1]), float(iso.var_ratio_se[1])
    assert abs(r - 2.0) < 4 * se, f"var ratio {r} +- {se}"
    pos[:, :, 0] *= 1.2
    aniso = _isotropy_of(pos, edges)
    assert np.all(np.abs(aniso.z_aniso) > 10), "a 20 % anisotropy must be detected"


def test_diagonal_profile_shape(run07) -> None:
    p = diagonal_profile(run07)
    assert p.sizes == {"time": 2, "d1": run07.sizes["x"] // 2}
    np.testing.assert_allclose(p.d1.values[:2], math.sqrt(2) * np.array([0.5, 1.5]))


def test_power_sums_are_the_monomials_their_names_spell(rng) -> None:
    """Each streamed sum against numpy on the same positions: moment ``"xxyy"`` is the sum of
    x^2 y^2, over every finite position, inside the bins or not; non-finite rows are skipped."""
    edges = np.arange(-3.0, 4.0)
    pos = rng.normal(0.0, 2.0, (500, 2, 2))  # some beyond the edges
    pos[:7, 1, 0] = np.nan
    acc = _Accumulator(edges, 2)
    acc.add(pos)
    for j in range(2):
        x, y = pos[:, j, 0], pos[:, j, 1]
        ok = np.isfinite(x) & np.isfinite(y)
        x, y = x[ok], y[ok]
        oracle = {
            "1": np.ones_like(x), "x": x, "y": y, "xx": x * x, "yy": y * y, "xy": x * y,
            "xxxx": x**4, "yyyy": y**4, "xxyy": x * x * y * y,
        }  # fmt: skip
        assert sorted(MOMENTS) == sorted(oracle)
        for k, name in enumerate(MOMENTS):
            assert acc.sums[j, k] == pytest.approx(oracle[name].sum(), rel=1e-12), (j, name)
        inside = (x >= -3) & (x < 3) & (y >= -3) & (y < 3)  # bins [e_i, e_i+1)
        assert acc.outside[j] == np.count_nonzero(~inside) > 0
        assert acc.counts[j].sum() + acc.outside[j] == ok.sum()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gamma": -1.0}, "gamma must be finite and > 0"),
        ({"n": 0}, "n must be an integer >= 1"),
        ({"n": 10.5}, "n must be an integer >= 1"),
        ({"times": (600.0,)}, r"times must be finite and in \(0, t_end=500\]"),
        ({"times": "late"}, "times must be"),
        ({"tol": 0.1}, r"tol must be in \(0, 1e-2\]"),
        ({"bins": [1.0, 0.0]}, "bins must be a bin width"),
        ({"bins": -1.0}, "bins must be finite and > 0"),
        ({"chunk": 0}, "chunk must be an integer >= 1"),
        ({"workers": 0}, "workers must be an integer >= 1"),
        ({"seed": -2}, "seed must be an integer >= 0"),
    ],
)
def test_bad_input_names_the_parameter(kwargs: dict, match: str) -> None:
    args = {"gamma": 0.7, "n": 10, "progress": False, **kwargs}
    with pytest.raises(ValueError, match=match):
        dispersal(**args)
