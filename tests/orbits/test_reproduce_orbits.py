"""The orbits section of the report: its interval and notes come from the data given."""

from __future__ import annotations

import numpy as np
import xarray as xr

from chaosfil.reproduce.orbits import START_GAMMA, _overlap_note, attracting_interval


def _branch(stable):
    g = np.round(START_GAMMA + 0.005 * (np.arange(len(stable)) - 2), 6)
    return xr.Dataset({"stable": ("gamma", np.array(stable, dtype=bool))}, coords={"gamma": g})


def test_attracting_interval_is_read_from_the_stability_flags():
    lo, hi, half = attracting_interval(_branch([False, True, True, True, False]))
    assert (round(lo, 6), round(hi, 6), round(half, 6)) == (1.0825, 1.0975, 0.0025)
    assert attracting_interval(_branch([True, True, False, True, True])) is None
    lo, hi, _ = attracting_interval(_branch([True, True, True, False, False]))
    assert lo == START_GAMMA - 0.01, "an attracting end of the grid is not extended"


def test_overlap_note_follows_the_data():
    iv = (1.08, 1.09, 0.0025)
    assert "2 of 2 inside" in _overlap_note(iv, np.array([1.08, 1.085]))
    assert "0 of 1 inside" in _overlap_note(iv, np.array([1.2]))
    assert "no γ on the grid" in _overlap_note(iv, np.array([]))
