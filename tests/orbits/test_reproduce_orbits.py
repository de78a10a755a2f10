"""The orbits section of the report: its interval and notes come from the data given."""

from __future__ import annotations

import numpy as np
import xarray as xr

from chaosfil.reproduce.criteria import AGREES, DIFFERS, INCONCLUSIVE
from chaosfil.reproduce.orbits import START_GAMMA, attracting_interval, covers, rows


def _branch(stable):
    g = np.round(START_GAMMA + 0.005 * (np.arange(len(stable)) - 2), 6)
    return xr.Dataset({"stable": ("gamma", np.array(stable, dtype=bool))}, coords={"gamma": g})


def test_attracting_interval_is_read_from_the_stability_flags():
    lo, hi, half = attracting_interval(_branch([False, True, True, True, False]))
    assert (round(lo, 6), round(hi, 6), round(half, 6)) == (1.0825, 1.0975, 0.0025)
    assert attracting_interval(_branch([True, True, False, True, True])) is None
    lo, hi, _ = attracting_interval(_branch([True, True, True, False, False]))
    assert lo == START_GAMMA - 0.01, "an attracting end of the grid is not extended"


def test_verdicts_follow_the_data():
    name = "along x"
    window = np.round(np.arange(1.082, 1.0905, 0.001), 4)  # 9 ballistic gammas, all inside
    good = rows({name: (1.0785, 1.0915, 0.0005)}, window)
    assert [r.verdict for r in good] == [AGREES, AGREES, AGREES]
    narrow = rows({name: (1.0888, 1.0913, 0.0012)}, np.array([1.085, 1.0875, 1.09]))
    assert [r.verdict for r in narrow][:1] == [DIFFERS], "starts above 1.08: differs"
    assert narrow[2].verdict != AGREES, "1 of 3 ballistic gammas inside"
    edge = rows({name: (1.0795, 1.0913, 0.0012)}, np.array([1.085]))
    assert edge[0].verdict == INCONCLUSIVE, "lower end within its uncertainty of 1.08"
    assert edge[2].verdict == INCONCLUSIVE, "one ballistic gamma is too few to judge"
    none = rows({name: None}, np.array([]))
    assert {r.verdict for r in none} == {INCONCLUSIVE}


def test_a_branch_that_becomes_a_double_cover_is_recognised():
    g = np.array([1.08, 1.085, 1.09])
    a = xr.Dataset({"period": ("gamma", [5.9, 5.95, 6.14])}, coords={"gamma": g})
    b = xr.Dataset({"period": ("gamma", [11.8, 11.9, 12.43])}, coords={"gamma": g})
    c = covers({"a": a, "b": b})
    assert c["b"].tolist() == [True, True, False] and not c["a"].any()
