"""chaosfil.reproduce.transport at tiny sizes: finite numbers, files, and the nu(gamma) physics.

Sizes are chosen so that the whole module runs in well under 30 s on two shared cores. The
physics checks use properties that are robust at these sizes (measured over seeds 0-2):
at gamma = 1.09, 16 tracks x T = 3000 give nu = 1.91-1.92 (CI lower ends >= 1.84; the paper's
ballistic window 1.08-1.09), while at gamma = 1.4, 8 tracks x T = 1000 give nu = 1.06-1.10
(Brownian side).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from chaosfil.reproduce import transport as T
from chaosfil.reproduce.criteria import AGREES, DIFFERS, VERDICTS
from chaosfil.reproduce.report import Section
from chaosfil.rigid import closed_form_available
from chaosfil.transport import sample_step_lengths


def _tiny() -> T.Sizes:
    return T.Sizes(
        n=8,
        t_end=300.0,
        gammas=(1.0, 1.4),
        inset=(1.09,),
        step_gammas=(1.0,),
        factors=(1.5,),
        figure_factors=(1.5,),
        s6_np=(8,),
        s6_t=300.0,
        s6_tmax=600.0,
        s6_factor=1.5,
        s8_gammas=(1.09,),
        s8_eps=(0.0, 0.05),
        s8_n=8,
        s8_t=300.0,
        scan_factors=(1.2, 1.5),
        gof_boot=25,
    )


def test_make_writes_figures_and_finite_rows(tmp_path, monkeypatch):
    monkeypatch.setitem(T.SIZES, "quick", _tiny())
    sec = T.make(tmp_path, quick=True)
    assert isinstance(sec, Section)
    assert len(sec.figures) == 5, f"expected 5 figures, got {sec.figures}"
    for name in sec.figures:
        f = tmp_path / name
        assert f.exists() and f.stat().st_size > 1000, f"{name} missing or empty"
    assert sec.rows and all(r.paper and r.ours_text for r in sec.rows), "rows need paper, ours"
    assert "nan" not in " ".join(r.ours_text for r in sec.rows).lower(), "a row shows NaN"
    assert all(r.verdict in VERDICTS for r in sec.rows)
    assert "8 random ICs" in sec.text, "sizes must be stated in the text"
    scan = [r for r in sec.rows if "giving the paper's ordering" in r.quantity]
    steps = [r for r in sec.rows if r.quantity.startswith(("Fig. 2a", "Fig. S6")) and r not in scan]
    assert steps and all(r.gof and " D = " in r.gof for r in steps), [r.gof for r in steps]
    assert len(scan) == 1 and "f in [1.2, 1.5]" in scan[0].quantity, scan
    assert "at f = 1.5 its rows are the Fig. 2a fits" in sec.text, sec.text


def test_fig2a_scan_reextracts_steps_per_threshold():
    """Each threshold of the scan fits the steps extracted with that threshold, above it: the
    scan at f equals fit_steps at f (same steps, same bootstrap stream)."""
    s = _tiny()
    s = T.Sizes(**{**s.__dict__, "scan_factors": (1.1, 1.5), "factors": (1.1, 1.5)})
    ens = {1.0: T.simulate(1.0, 8, 300.0, dt_sample=0.2, factors=(1.1, 1.5))}
    scan = T.fig2a_scan(ens, s)[1.0]
    np.testing.assert_allclose(scan["factor"].values, [1.1, 1.5])
    np.testing.assert_allclose(scan["l_min"].values, [1.1, 1.5])
    for i, f in enumerate((1.1, 1.5)):
        fit = T.fit_steps(ens[1.0], f, gof=True, n_boot=s.gof_boot)
        assert int(scan["n"].values[i]) == fit.n == np.sum(T.pooled_steps(ens[1.0], f) >= f)
        assert str(scan["best_candidate"].values[i]) == fit.best_candidate
        c = fit.best_candidate
        assert float(scan["ks"].sel(candidate=c).values[i]) == pytest.approx(fit.ks[c])
        assert float(scan["p_value"].sel(candidate=c).values[i]) == pytest.approx(fit.p_value[c])
    # the steps at 1.5 W are not those at 1.1 W cut at 1.5 W: turning points differ
    cut = T.pooled_steps(ens[1.0], 1.1)
    assert not np.array_equal(np.sort(cut[cut >= 1.5]), np.sort(T.pooled_steps(ens[1.0], 1.5)))


def test_fig2a_scan_takes_the_shared_thresholds_from_the_fig2a_fits(scan_fit_calls):
    """At the thresholds Fig. 2a also fits, the scan's row is built from that fit and equals
    the row it computes itself (same steps, candidates, weights, best candidate's bootstrap
    stream); only the other thresholds are fitted by the scan."""
    s = T.Sizes(**{**_tiny().__dict__, "factors": (1.1, 1.5), "scan_factors": (1.1, 1.3, 1.5)})
    ens = {1.0: T.simulate(1.0, 8, 300.0, dt_sample=0.2, factors=(1.1, 1.3, 1.5))}
    fits = T.fig2a(ens, s)
    calls = scan_fit_calls
    fresh = T.fig2a_scan(ens, s)[1.0]
    assert calls == [1.1, 1.3, 1.5], calls
    calls.clear()
    reused = T.fig2a_scan(ens, s, fits=fits)[1.0]
    assert calls == [1.3], f"only l_min = 1.3 W is refitted, got {calls}"
    xr.testing.assert_equal(reused, fresh)
    for f in (1.1, 1.5):
        fit, row = fits[(1.0, f)], reused.sel(l_min=f)
        c = fit.best_candidate
        assert row["best_candidate"].item() == c and int(row["n"]) == fit.n, f
        assert row["p_value"].sel(candidate=c).item() == fit.p_value[c], f
        assert bool(row["best_fits"]) == fit.best_fits, f


def test_perturbed_flow_uses_the_closed_form_unless_nodes_are_given(monkeypatch):
    """Fig. S8 runs the perturbed flow on the closed-form field (Rigid(), method auto, which
    the perturbed flow has); n_nodes still forces Gauss-Legendre quadrature. The scenes handed
    to ``run`` are what is checked, so none is integrated."""
    seen = []

    class Handed(Exception):
        pass

    def spy(scene):
        seen.append(scene)
        raise Handed

    monkeypatch.setattr(T, "run", spy)
    for kw in ({}, {"n_nodes": 9}):
        with pytest.raises(Handed):
            T.simulate(1.09, 8, 20.0, eps=0.05, dt_msd=None, **kw)
    (auto, flow), (forced, _) = ((s.filament, s.flow) for s in seen)
    assert flow.params["eps"] == 0.05 and closed_form_available(flow), flow
    assert auto.method == "auto" and auto.n_nodes is None, auto
    assert forced.method == "quadrature" and forced.n_nodes == 9, forced


def test_simulate_reduces_to_finite_nu_and_steps():
    ens = T.simulate(
        1.0, 8, 300.0, dt_sample=0.2, dt_msd=1.0, factors=(1.1, 1.5), step_times=(150.0, 300.0)
    )
    assert ens.n_failed == 0
    assert math.isfinite(ens.nu.nu) and all(map(math.isfinite, ens.nu.ci)), ens.nu
    assert ens.nu.ci[0] <= ens.nu.nu <= ens.nu.ci[1], ens.nu
    assert set(ens.steps) == {(f, t) for f in (1.1, 1.5) for t in (150.0, 300.0)}
    for key, per in ens.steps.items():
        assert len(per) == 8, f"{key}: one array per member"
        l = np.concatenate(per)
        assert np.all(np.isfinite(l)) and np.all(l >= 0), key
    # a higher threshold keeps fewer turning points; a longer cut keeps more steps
    assert pooled_len(ens, 1.5, 300.0) < pooled_len(ens, 1.1, 300.0)
    assert pooled_len(ens, 1.5, 150.0) < pooled_len(ens, 1.5, 300.0)
    assert T.pooled_steps(ens, 1.5, n=4).size < T.pooled_steps(ens, 1.5).size
    fit = T.fit_steps(ens, 1.5)
    assert math.isclose(sum(fit.weights.values()), 1.0, abs_tol=1e-9), fit.weights
    assert fit.l_min == pytest.approx(1.5 / 1.0)


def pooled_len(ens: T.Ensemble, f: float, t: float) -> int:
    return T.pooled_steps(ens, f, t=t).size


def test_simulate_chunks_give_the_same_statistics():
    """Member i depends only on (seed, i): chunking must not change anything."""
    a = T.simulate(1.2, 8, 200.0, factors=(1.5,))
    b = T.simulate(1.2, 8, 200.0, factors=(1.5,), chunk=4)
    assert a.nu.nu == pytest.approx(b.nu.nu, abs=1e-12)
    np.testing.assert_allclose(T.pooled_steps(a, 1.5), T.pooled_steps(b, 1.5), atol=1e-12)


def test_nu_ballistic_window_vs_brownian_side():
    """Paper, Fig. 2b: nu ≈ 2 at gamma ≈ 1.08-1.09; nu near 1 at gamma = 1.4."""
    ball = T.simulate(1.09, 16, 3000.0)
    brown = T.simulate(1.4, 8, 1000.0)
    assert ball.nu.nu > 1.8, f"gamma = 1.09 should be near-ballistic, got {ball.nu}"
    assert brown.nu.nu < 1.25, f"gamma = 1.4 should be near-Brownian, got {brown.nu}"
    assert ball.nu.ci[0] > brown.nu.ci[1], (ball.nu, brown.nu)


def test_simulate_rejects_incommensurate_msd_sampling():
    with pytest.raises(ValueError, match="multiple of dt_sample"):
        T.simulate(1.0, 8, 50.0, dt_sample=0.3, dt_msd=1.0)


def _synthetic(models: dict, factors: tuple[float, ...], n: int = 3000) -> dict:
    """Ensembles whose steps at each threshold f W are a fresh sample of ``n`` from a known
    distribution on ``l >= f W`` (a model name and parameters, or a callable ``(l_min, rng)``),
    as if the turning points had been re-extracted at each threshold."""
    out = {}
    for k, (g, spec) in enumerate(models.items()):
        steps = {}
        for i, f in enumerate(factors):
            if callable(spec):
                steps[(f, 1.0)] = [spec(f / g, np.random.default_rng([k, i]))]
            else:
                steps[(f, 1.0)] = [
                    sample_step_lengths(spec[0], n, l_min=f / g, rng=[k, i], **spec[1])
                ]
        out[g] = T.Ensemble(
            gamma=g, eps=0.0, n=1, t_end=1.0, tol=T.TOL, dt_sample=0.2, nu=None, steps=steps
        )
    return out


@pytest.mark.slow
def test_scan_finds_the_ordering_only_when_the_data_follow_the_paper_models():
    """Oracle: steps drawn from the paper's models (power law at 0.7, WRW at 1.0, exponential
    at 1.4) give the ordering at every threshold with models that fit (p >= 0.1 for 9 of 9
    fits at these seeds; p is uniform under the model, so a fit p < 0.1 at one threshold
    would only shrink the range); the same models swapped give no ordering; and an
    exponential best by Akaike weight 1 on Gamma(3)-shaped steps (no candidate can fit a
    density that rises from l_min) is ordered but does not fit, so the row differs."""
    s = T.Sizes(
        step_gammas=(0.7, 1.0, 1.4), factors=(1.5,), scan_factors=(1.1, 1.3, 1.5), gof_boot=200
    )
    paper = {
        0.7: ("power_law", {"beta": 2.2}),
        1.0: ("wrw_J3", {"q": 2.5, "b": 0.4}),
        1.4: ("exponential", {"b": 1.5}),
    }
    scan = T.fig2a_scan(_synthetic(paper, s.scan_factors), s)
    rng = T.paper_order_range(scan)
    assert rng.fitting == s.scan_factors, rng
    assert T.scan_row(scan, s).verdict == AGREES
    swapped = {0.7: paper[1.4], 1.0: paper[1.0], 1.4: paper[0.7]}
    scan = T.fig2a_scan(_synthetic(swapped, s.scan_factors), s)
    assert T.paper_order_range(scan).ordered == ()
    assert T.scan_row(scan, s).verdict == DIFFERS

    def humped(l_min, r):
        return l_min + r.gamma(3.0, 0.3, 3000)

    ens = _synthetic({**paper, 1.4: humped}, s.scan_factors)
    scan = T.fig2a_scan(ens, s)
    rng = T.paper_order_range(scan)
    assert rng.clear == s.scan_factors and rng.fitting == (), rng
    assert np.all(scan[1.4]["best"].values == "exponential")
    assert np.all(scan[1.4]["ks"].sel(candidate="exponential").values > 0.1)
    row = T.scan_row(scan, s)
    assert row.verdict == DIFFERS and "γ 1.4: none" in row.gof, row.gof
    # the per-threshold Fig. 2a row: Akaike weight alone would agree; the fit says no
    fig = T.fig2a_rows(T.fig2a({g: ens[g] for g in s.step_gammas}, s), s)
    by_gamma = {r.quantity.split("γ = ")[1].split(",")[0]: r for r in fig}
    assert by_gamma["1.4"].criterion.inner.verdict(by_gamma["1.4"].ours.value) == AGREES
    assert by_gamma["1.4"].verdict == DIFFERS
    assert by_gamma["0.7"].verdict == by_gamma["1"].verdict == AGREES
