"""The (gamma, eta) phase diagram: rigid vs flexible dispatch, states, schema, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import chaosfil as cf
from chaosfil.phase_diagram import phase_scenes


def test_scenes_dispatch_rigid_and_flexible():
    sc = phase_scenes([0.9, 1.2], [0.0, 50.0], n_ic=2, t_end=10.0, n_points=31)
    assert [type(s.filament).__name__ for s in sc] == ["Rigid", "Flexible"] * 2
    assert [s.flow.gamma for s in sc] == [0.9, 0.9, 1.2, 1.2], "gamma-major order"
    a, b = sc[0].ic.states(sc[0].flow), sc[2].ic.states(sc[2].flow)
    np.testing.assert_allclose(a[:, :2] / sc[0].flow.W, b[:, :2] / sc[2].flow.W, rtol=1e-14,
                               err_msg="the same draws in units of W at every point")


@pytest.fixture(scope="module")
def small():
    # eta = 1000 is the paper's trapped state (Video 1 at gamma 1.2); eta = 0 the rigid filament
    return cf.phase_diagram([1.2], [0.0, 1000.0], n_ic=3, t_end=150.0, n_points=31,
                            window=(5.0, 15.0))


def test_trapped_at_large_eta_transported_when_rigid(small):
    st = small.state_member.sel(gamma=1.2)
    assert list(st.sel(eta=1000.0).values) == ["trapped"] * 3, st.values
    assert "trapped" not in st.sel(eta=0.0).values, "rigid filaments at 1.2 are not trapped"
    np.testing.assert_allclose(small.fraction.sum("state"), 1.0, atol=1e-12)
    assert small.dominant.sel(gamma=1.2, eta=1000.0).item() == "trapped"


def test_store_path_gives_the_same_states(small, tmp_path):
    again = cf.phase_diagram([1.2], [0.0, 1000.0], n_ic=3, t_end=150.0, n_points=31,
                             window=(5.0, 15.0), store=tmp_path)
    np.testing.assert_array_equal(again.state_member.values, small.state_member.values)
    np.testing.assert_allclose(again.nu_median.values, small.nu_median.values, rtol=0,
                               atol=1e-12, equal_nan=True)


@pytest.mark.parametrize("kw, name", [({"gammas": [0.0]}, "gammas"), ({"etas": [-1.0]}, "etas"),
                                      ({"gammas": []}, "gammas"),
                                      ({"etas": [float("nan")]}, "etas")])
def test_bad_axes(kw, name):
    args = {"gammas": [1.0], "etas": [0.0]} | kw
    with pytest.raises(ValueError, match=name):
        cf.phase_diagram(args["gammas"], args["etas"], n_ic=1, t_end=10.0)
