"""The Hénon–Heiles rows of docs/validation.md recomputed at reduced size by the functions of
``benchmarks/validation_indicators.py`` that write them: the MEGNO limits of the test orbits at
a shorter T, and the chaotic share of the section at the two energies where the figure's
reading is unambiguous (E = 1/12: curves everywhere; E = 1/6: almost all ergodic)."""

from __future__ import annotations

import numpy as np
import pytest
from benchmark_modules import load

vi = load("validation_indicators")


def test_test_orbits_have_the_energies_of_cincotta_and_simo():
    """sp and qp lie on E = 0.118 (Cincotta & Simó's energy), ch on about 1/8 (an independent
    closed form of H, so the table's starts are the ones copied)."""
    assert vi.energy(vi.TEST_ORBITS["sp"][0]) == pytest.approx(0.118, abs=1e-6)
    assert vi.energy(vi.TEST_ORBITS["qp"][0]) == pytest.approx(0.118, abs=1e-6)
    assert vi.energy(vi.TEST_ORBITS["ch"][0]) == pytest.approx(0.125, abs=2e-6)


def test_megno_of_the_test_orbits_at_reduced_length():
    """T = 1000: the tori are still below 2 (the approach is ~1/T: 1.5-1.8 here) and far from
    the chaotic orbit, whose <Y> is about lambda T / 2 (within 25 %)."""
    rows = {r["name"]: r for r in vi.megno_orbit_rows(t_end=1000.0)}
    for name in ("sp", "qp"):
        assert rows[name]["status"] == "ok" and 1.3 < rows[name]["megno"] < 2.2, rows[name]
        assert rows[name]["ftle"] < 0.01, rows[name]
    ch = rows["ch"]
    assert ch["ok"] and ch["megno"] > 10 * rows["qp"]["megno"], ch
    # the chaotic sea of Hénon–Heiles at E ~ 1/8: lambda ~ 0.05-0.06 (OURS at T = 5000: 0.059)
    assert 0.03 < ch["ftle"] < 0.09, ch


def test_section_grid_is_the_energy_curve():
    """The box's y range ends where the energy curve meets py = 0, so ``px = 0`` there; at
    1/6 it touches the saddle y = 1."""
    for E in (1 / 12, 1 / 8, 1 / 6):
        ys, pys = vi.section_grid(E, 10)
        dy = ys[1] - ys[0]
        lo, hi = ys[0] - dy, ys[-1] + dy
        for y in (lo, hi):
            assert y**2 / 2 - y**3 / 3 == pytest.approx(E, abs=1e-9)
        assert pys[-1] + (pys[1] - pys[0]) == pytest.approx(np.sqrt(2 * E))
    ys, _ = vi.section_grid(1 / 6, 10)
    assert ys[-1] + (ys[1] - ys[0]) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize(("E", "lo", "hi"), [(1 / 12, 0.0, 0.1), (1 / 6, 0.8, 1.0)])
def test_chaotic_share_at_reduced_size(E, lo, hi):
    """A 16 x 16 grid at T = 300 lands within the page's tolerance (+-0.1) of the Fig. 7
    reading at the two unambiguous energies."""
    ds = vi.section_map(E, 16, 300.0)
    frac, count = vi.chaotic_fraction(ds)
    assert count > 100, count
    assert lo <= frac <= hi, frac
    assert abs(frac - vi.FIG7_READOFF[E]) <= vi.READOFF_TOL
    # outside the energy curve nothing is integrated
    outside = ds.status.values != "ok"
    assert outside.any() and np.isnan(ds.megno.values[outside]).all()
