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

from chaosfil.reproduce import transport as T
from chaosfil.reproduce.criteria import VERDICTS
from chaosfil.reproduce.report import Section


def _tiny() -> T.Sizes:
    return T.Sizes(n=8, t_end=300.0, gammas=(1.0, 1.4), inset=(1.09,), step_gammas=(1.0,),
                   factors=(1.5,), figure_factors=(1.5,), s6_np=(8,), s6_t=300.0,
                   s6_tmax=600.0, s6_factor=1.5, s8_gammas=(1.09,), s8_eps=(0.0, 0.05),
                   s8_n=8, s8_t=300.0, scan_factors=(1.2, 1.5), gof_boot=25)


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
    steps = [r for r in sec.rows if r.quantity.startswith(("Fig. 2a", "Fig. S6"))
             and r not in scan]
    assert steps and all(r.gof and " D = " in r.gof for r in steps), [r.gof for r in steps]
    assert len(scan) == 1 and "f in [1.2, 1.5]" in scan[0].quantity, scan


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


def test_perturbed_flow_uses_the_closed_form_unless_nodes_are_given(monkeypatch):
    """Fig. S8 runs the perturbed flow on the closed-form field (Rigid(), method auto);
    n_nodes still forces Gauss-Legendre quadrature."""
    seen = []
    real = T.run

    def spy(scene):
        seen.append(scene.filament)
        return real(scene)

    monkeypatch.setattr(T, "run", spy)
    T.simulate(1.09, 8, 20.0, eps=0.05, dt_msd=None)
    T.simulate(1.09, 8, 20.0, eps=0.05, n_nodes=9, dt_msd=None)
    assert seen[0].method == "auto" and seen[0].n_nodes is None, seen[0]
    assert seen[1].method == "quadrature" and seen[1].n_nodes == 9, seen[1]


def test_simulate_reduces_to_finite_nu_and_steps():
    ens = T.simulate(1.0, 8, 300.0, dt_sample=0.2, dt_msd=1.0, factors=(1.1, 1.5),
                     step_times=(150.0, 300.0))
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
