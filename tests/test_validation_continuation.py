"""Rows of the continuation sections of docs/validation.md recomputed at reduced size by the
functions of ``benchmarks/validation_continuation.py`` that write them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from benchmark_modules import load

vc = load("validation_continuation")


def test_ab_periods_match_an_independent_single_shooting():
    """Multiple-shooting continuation from rho = 28 against single shooting at the same rho
    (10 decimals kept there: 1e-9 relative)."""
    rows = vc.ab_rows(vc.ab_branch((26.0, 20.0)))
    for r in rows:
        assert r["status"] == "ok", r
        assert abs(r["rel"]) < 1e-9, r


def test_the_fit_recovers_a_known_logarithmic_law():
    """Periods drawn from T = 3 - 0.75 ln(rho - 13.9) (no noise) give back its parameters."""
    rho = 13.9 + np.geomspace(1e-5, 3e-2, 7)
    fit = vc.fit_explosion(rho, 3.0 - 0.75 * np.log(rho - 13.9))
    assert fit["rho_h"] == pytest.approx(13.9, abs=1e-9)
    assert fit["b"] == pytest.approx(0.75, rel=1e-7)
    assert fit["max_residual"] < 1e-9


def test_ab_near_the_explosion_implies_sparrows_rho():
    """Three rows near rho_hom already fix rho_h to Sparrow's printed 13.926 (its last digit
    truncated: the value is 13.92656) and to 1e-4 of the unstable-manifold bisection."""
    rows = vc.ab_rows(vc.ab_branch((14.0, 13.95, 13.93)))
    assert [r["status"] for r in rows] == ["ok"] * 3, rows
    periods = [r["period"] for r in rows]
    assert periods == sorted(periods), "the period grows towards the explosion"
    fit = vc.fit_explosion([r["rho"] for r in rows], periods)
    assert 0 <= fit["rho_h"] - vc.RHO_HOM_SPARROW < 1e-3, fit
    assert abs(fit["rho_h"] - vc.RHO_HOM_MANIFOLD) < 1e-4, fit


def test_the_orbit_around_c_plus_ends_at_the_closed_form_hopf():
    h = vc.hopf_rows(vc.hopf_branch((24.6, 24.73, 24.7368)))
    assert all(r["status"] == "ok" for r in h["rows"]), h
    assert h["rho_hopf"] == pytest.approx(470 / 19, abs=1e-6)
    omega = math.sqrt(8 / 3 * (10 + 470 / 19))
    assert h["period_hopf"] == pytest.approx(2 * math.pi / omega, rel=1e-7)
