"""Sticking times: visit bookkeeping on constructed data, and the power-law MLE."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from chaosfil import CellularFlow, RandomIC, Scene
from chaosfil.chaos.sticking import ccdf, fit_sticking, sticking_times


def _pareto(rng, beta, t_min, n):
    """Inverse-CDF sample of P(T > t) = (t/t_min)^-beta."""
    return t_min * rng.random(n) ** (-1.0 / beta)


def test_mle_recovers_known_exponent(rng):
    t = _pareto(rng, 1.5, 2.0, 5000)
    f = fit_sticking(t, t_min=2.0)
    # asymptotic sd beta/sqrt(n) = 0.021: 4 sd is a 6e-5 false-alarm rate
    assert abs(f.beta - 1.5) < 4 * f.stderr, str(f)
    assert math.isclose(f.stderr, f.beta / math.sqrt(5000))


def test_mle_stderr_matches_replicate_spread(rng):
    est = np.array([fit_sticking(_pareto(rng, 0.8, 1.0, 400), t_min=1.0).beta for _ in range(300)])
    # sd of 300 replicates is known to ~4%; the MLE bias beta/n is 0.25% here
    assert abs(est.std() / (0.8 / math.sqrt(400)) - 1) < 0.15, est.std()


def test_t_min_chosen_above_a_non_power_body(rng):
    body = rng.exponential(0.5, 3000)  # short visits, not a power law
    tail = _pareto(rng, 1.2, 5.0, 1500)
    f = fit_sticking(np.concatenate([body[body < 5.0], tail]))
    assert f.t_min >= 3.0 and abs(f.beta - 1.2) < 5 * f.stderr, str(f)


def test_ccdf_points():
    t, p = ccdf([3.0, 1.0, 2.0])
    np.testing.assert_array_equal(t, [1.0, 2.0, 3.0])
    np.testing.assert_allclose(p, [1.0, 2 / 3, 1 / 3])


def _section(W, pts, t_end):
    """A section Dataset by hand: rows (member, t, x/W, y/W)."""
    a = np.array(pts, dtype=float)
    return xr.Dataset(
        {
            "t": ("crossing", a[:, 1]),
            "x": ("crossing", a[:, 2] * W),
            "y": ("crossing", a[:, 3] * W),
            "member": ("crossing", a[:, 0].astype(int)),
        },
        attrs={"W": W, "n_members": int(a[:, 0].max()) + 1, "section_t_end": t_end},
    )


def test_section_visits_by_hand():
    W = 1 / 0.7
    pts = [  # member 0: out at 0.5; in (box 0,0) at t=1,2; out at 3; in box (1,1) at 4; out at 6
        (0, 0.5, 0.5, 0.0),
        (0, 1.0, 0.05, -0.02),
        (0, 2.0, -0.09, 0.0),
        (0, 3.0, 0.5, 0.5),
        (0, 4.0, 1.02, 0.95),
        (0, 6.0, 0.3, 0.0),
        # member 1: starts inside (left-censored) and ends inside (right-censored) elsewhere
        (1, 0.5, 0.0, 0.0),
        (1, 1.5, 0.4, 0.0),
        (1, 2.5, 2.0, 0.05),
        # a point near an odd lattice point (1, 0): not a box for lattice="even"
        (1, 2.7, 0.6, 0.0),
        (1, 3.0, 1.05, 0.02),
        (1, 3.5, 0.4, 0.4),
    ]
    ds = _section(W, pts, t_end=10.0)
    st = sticking_times(ds, include_censored=True)
    np.testing.assert_allclose(st.duration.values, [2.0, 2.0, 1.0, 0.2])
    np.testing.assert_array_equal(st.box_x.values, [0, 1, 0, 2])
    np.testing.assert_array_equal(st.censored.values, [0, 0, 1, 0])
    assert sticking_times(ds).sizes["visit"] == 3  # the left-censored one dropped
    allp = sticking_times(ds, lattice="all", include_censored=True)
    assert allp.sizes["visit"] == 5  # (1, 0) counts now
    cell = sticking_times(ds, lattice="cell", include_censored=True)
    assert sorted(cell.box_x.values.tolist()) == [0, 0, 2]


def test_continuous_visit_of_a_straight_track():
    """x = v t through the box around (2W, 0): residence 2 h W / v exactly (linear motion)."""
    W, h, v = 1.0, 0.1, 0.5
    t = np.linspace(0.0, 5.0, 501)
    x = 2 * W - 1.5 + v * t  # from 0.5 W to 3 W: only the box at 2W is an "even" box
    ds = xr.Dataset(
        {"x": (("member", "time"), x[None]), "y": (("member", "time"), np.full((1, t.size), 0.01))},
        coords={"time": t, "member": [0]},
    )
    st = sticking_times(ds, definition="continuous", W=W, half_width=h)
    assert st.sizes["visit"] == 1
    assert abs(float(st.duration[0]) - 2 * h * W / v) < 1e-12
    assert int(st.box_x[0]) == 2 and int(st.box_y[0]) == 0


def test_continuous_events_agree_with_dense_samples():
    """Event-based residences vs samples every 1e-3 of the same scalar integration."""
    from chaosfil import run

    sc = Scene(CellularFlow(0.7), ic=[[0.05, 0.02, 0.4]], t_end=40.0, dt_sample=1e-3, tol=1e-12)
    ev = sticking_times(sc, definition="continuous", include_censored=True)
    tr = sticking_times(run(sc), definition="continuous", include_censored=True)
    assert ev.sizes["visit"] >= 2
    # corner clips shorter than a sample interval can be missed by the samples only
    long_ev = ev.where(ev.duration > 5e-3, drop=True)
    long_tr = tr.where(tr.duration > 5e-3, drop=True)
    assert long_ev.sizes["visit"] == long_tr.sizes["visit"]
    # linear interpolation over dt = 1e-3 of a smooth path: error ~ dt^2 |x''| << 1e-4
    np.testing.assert_allclose(long_ev.t_enter.values, long_tr.t_enter.values, atol=1e-4)
    np.testing.assert_allclose(long_ev.duration.values, long_tr.duration.values, atol=2e-4)


def test_scene_section_sticking_runs():
    sc = Scene(CellularFlow(0.7), ic=RandomIC(2, seed=1), t_end=300.0, tol=1e-10)
    st = sticking_times(sc)
    assert st.attrs["definition"] == "section" and st.sizes["visit"] > 0
    assert np.all(st.duration > 0) and np.all(st.censored == 0)


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"half_width": 0.6}, "half_width"),
        ({"lattice": "hex"}, "lattice"),
        ({"definition": "time"}, "definition"),
        ({"t_transient": -1.0}, "t_transient"),
    ],
)
def test_bad_input_names_the_parameter(kw, name):
    ds = _section(1.0, [(0, 1.0, 0.0, 0.0)], 2.0)
    with pytest.raises(ValueError, match=name):
        sticking_times(ds, **kw)


def test_fit_bad_input():
    with pytest.raises(ValueError, match="values"):
        fit_sticking([1.0, -2.0])
    with pytest.raises(ValueError, match="t_min"):
        fit_sticking(np.arange(1.0, 100.0), t_min=1e3)
    with pytest.raises(ValueError, match="min_tail"):
        fit_sticking(np.arange(1.0, 10.0))
