"""Poincaré sections of any ODE (``poincare_section(system, ic, t_end, surface=...)``).

Oracles: closed-form crossing times (harmonic oscillator, pendulum via the complete elliptic
integral), a conserved quantity (the Hénon–Heiles energy) and its zero-velocity curve, a
published periodic orbit (Viswanath's AB orbit of the Lorenz system on ``z = 27``) and its
symmetry ``(x, y, z) -> (-x, -y, z)``, and a second method (bisection on the dense output of an
integrator built here, independent of the section's kernel).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ellipk

import chaosfil as cf
from chaosfil.results import read_netcdf, write_netcdf

LORENZ = {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"}
LORENZ_P = {"sigma": 10.0, "rho": 28.0, "beta": 8 / 3}
#: Viswanath (2003) AB orbit on z = 27: point (12 printed decimals) and period (13).
AB_POINT = (-13.763610682134, -19.578751942452, 27.0)
AB_PERIOD = 1.5586522107162
HH = {"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"}


def _lorenz() -> cf.ODE:
    return cf.ODE(LORENZ, params=LORENZ_P)


def _hh_energy(x, y, px, py):
    return 0.5 * (px**2 + py**2) + 0.5 * (x**2 + y**2) + x**2 * y - y**3 / 3


def test_harmonic_oscillator_crossings_at_closed_form_times():
    # x = cos(w t): x = 0 at t = (pi/2 + n pi)/w, dx/dt = -w sin(w t) alternates from -1
    osc = cf.ODE({"x": "y", "y": "-w**2*x"}, params={"w": 1.7})
    ds = cf.poincare_section(osc, [1.0, 0.0], 30.0, surface="x", tol=1e-15)
    n = np.arange(ds.sizes["crossing"])
    assert n.size == int((30.0 * 1.7 - math.pi / 2) // math.pi) + 1
    np.testing.assert_allclose(ds.t, (math.pi / 2 + math.pi * n) / 1.7, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ds.direction, np.where(n % 2 == 0, -1, 1))
    np.testing.assert_allclose(ds.y, -1.7 * np.where(n % 2 == 0, 1, -1), atol=1e-12)
    assert np.abs(ds.x).max() < 1e-14


@pytest.mark.parametrize("a", [0.5, 2.0, 3.1])
def test_pendulum_crossings_at_quarter_periods(a):
    # released from rest at amplitude a: theta = 0 at T/4 + n T/2, T = 4 K(m = sin^2(a/2))
    pend = cf.ODE({"theta": "omega", "omega": "-sin(theta)"})
    T = 4 * ellipk(math.sin(a / 2) ** 2)
    ds = cf.poincare_section(pend, [a, 0.0], 3.2 * T, surface=("theta", 0.0), tol=1e-15)
    n = np.arange(ds.sizes["crossing"])
    assert n.size == 6
    np.testing.assert_allclose(ds.t, T / 4 + n * T / 2, rtol=1e-12)


def test_an_angle_kept_reduced_gives_the_crossings_of_the_unreduced_system():
    # a rotating pendulum: theta grows without bound unless the system declares it an angle
    eq = {"theta": "omega", "omega": "-sin(theta)"}
    kw = {"surface": "sin(theta - 1)", "tol": 1e-14}
    red = cf.poincare_section(cf.ODE(eq, angle="theta"), [0.3, 2.5], 200.0, **kw)
    raw = cf.poincare_section(cf.ODE(eq), [0.3, 2.5], 200.0, **kw)
    assert red.sizes["crossing"] == raw.sizes["crossing"] > 100
    np.testing.assert_allclose(red.t, raw.t, rtol=0, atol=1e-10)
    assert float(red.theta.max()) < 2 * math.pi < float(raw.theta.max())
    np.testing.assert_allclose(np.sin(red.theta - 1), 0, atol=1e-14)


def test_lorenz_crossings_lie_on_the_surface_and_close_the_ab_orbit():
    ds = cf.poincare_section(_lorenz(), AB_POINT, 2.2 * AB_PERIOD, surface="z - 27", tol=1e-15)
    assert np.abs(ds.z - 27).max() <= 1e-12
    up = ds.where(ds.direction == 1, drop=True)
    # the positive crossings alternate between the orbit's point and its mirror image
    start = np.array(AB_POINT[:2])
    back = up.isel(crossing=np.argmin(np.abs(up.t.values - AB_PERIOD)))
    half = up.isel(crossing=np.argmin(np.abs(up.t.values - AB_PERIOD / 2)))
    # closure of the 12-decimal point after one period (expanding multiplier 4.7)
    assert abs(float(back.t) - AB_PERIOD) < 1e-9
    np.testing.assert_allclose([float(back.x), float(back.y)], start, atol=1e-9)
    assert abs(float(half.t) - AB_PERIOD / 2) < 1e-9
    np.testing.assert_allclose([float(half.x), float(half.y)], -start, atol=1e-9)


def _bisection_times(f0: np.ndarray, t_end: float, dt: float) -> np.ndarray:
    """Zeros of z - 27 on an independent heyoka integrator's dense output: a fine grid, then
    bisection on ``update_d_output`` (the second method)."""
    import heyoka as hy

    x, y, z = hy.make_vars("x", "y", "z")
    s, r, b = 10.0, 28.0, 8 / 3
    ta = hy.taylor_adaptive(
        [(x, s * (y - x)), (y, x * (r - z) - y), (z, x * y - b * z)], f0, tol=1e-16
    )
    grid = np.arange(0.0, t_end, dt)
    zs = ta.propagate_grid(grid)[-1][:, 2] - 27
    ta.time = 0.0
    ta.state[:] = f0
    dense = ta.propagate_until(t_end, c_output=True)[4]
    out = []
    for k in np.flatnonzero(np.sign(zs[:-1]) != np.sign(zs[1:])):
        lo, hi = grid[k], grid[k + 1]
        flo = zs[k]
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            fm = dense(mid)[2] - 27
            if np.sign(fm) == np.sign(flo):
                lo, flo = mid, fm
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return np.array(out)


def test_lorenz_crossings_agree_with_dense_output_bisection():
    f0 = np.array([1.0, 1.0, 20.0])
    ref = _bisection_times(f0, 8.0, 1e-3)
    ds = cf.poincare_section(_lorenz(), f0, 8.0, surface="z - 27", tol=1e-15)
    assert ds.sizes["crossing"] == ref.size > 10
    np.testing.assert_allclose(ds.t, ref, rtol=0, atol=1e-10)


@pytest.mark.parametrize("energy", [1 / 12, 1 / 8])
def test_henon_heiles_section_conserves_energy_inside_the_zero_velocity_curve(energy):
    hh = cf.ODE(HH)
    rng = np.random.default_rng(1)
    y = rng.uniform(-0.3, 0.4, 6)
    py = np.zeros(6)
    px = np.sqrt(2 * (energy - _hh_energy(0.0, y, 0.0, py)))  # on x = 0 at energy E
    ic = np.column_stack([np.zeros(6), y, px, py])
    ds = cf.poincare_section(hh, ic, 300.0, surface="x", direction="positive", tol=1e-15)
    h = _hh_energy(ds.x, ds.y, ds.px, ds.py)
    assert float(np.abs(h - energy).max()) < 1e-12
    # on x = 0 with px >= 0: py^2/2 + y^2/2 - y^3/3 <= E (inside the zero-velocity curve)
    assert bool((0.5 * ds.py**2 + 0.5 * ds.y**2 - ds.y**3 / 3 <= energy + 1e-12).all())
    assert bool((ds.px > 0).all()) and bool((ds.direction == 1).all())  # dx/dt = px
    assert ds.sizes["crossing"] > 6 * 20


def test_direction_filters_split_the_crossings():
    lor, f0 = _lorenz(), [1.0, 1.0, 20.0]
    every = cf.poincare_section(lor, f0, 20.0, surface=("z", 27.0), tol=1e-14)
    pos = cf.poincare_section(lor, f0, 20.0, surface=("z", 27.0), direction="positive", tol=1e-14)
    neg = cf.poincare_section(lor, f0, 20.0, surface=("z", 27.0), direction="negative", tol=1e-14)
    np.testing.assert_array_equal(np.sort(np.concatenate([pos.t, neg.t])), every.t)
    # z = 27 crossed upward where dz/dt = x y - beta z > 0
    rate = pos.x * pos.y - 8 / 3 * pos.z
    assert bool((rate > 0).all()) and bool((neg.x * neg.y - 8 / 3 * neg.z < 0).all())


def test_transient_max_crossings_and_backward_time():
    osc = cf.ODE({"x": "y", "y": "-x"})
    ds = cf.poincare_section(
        osc, [[1.0, 0.0], [2.0, 0.0]], -40.0, surface="x", direction="positive",
        t_transient=5.0, max_crossings=3, tol=1e-15,
    )  # fmt: skip
    # x = A cos t, backward in time: dx/dt = -A sin t > 0 at t = -pi/2 - 2 pi k
    expect = -math.pi / 2 - 2 * math.pi * np.arange(1, 4)
    for m in (0, 1):
        np.testing.assert_allclose(ds.t.where(ds.member == m, drop=True), expect, atol=1e-12)
    np.testing.assert_array_equal(ds.member_crossings, [3, 3])


def test_result_schema_and_netcdf_round_trip(tmp_path):
    lor = _lorenz()
    ds = cf.poincare_section(lor, [[1.0, 1.0, 20.0], [2.0, 1.0, 25.0]], 5.0, surface="z - 27")
    for v in ("t", "x", "y", "z", "member", "direction"):
        assert ds[v].dims == ("crossing",)
        assert "long_name" in ds[v].attrs
    assert ds.member_status.dims == ("section_member",)
    assert ds.member_status.values.tolist() == ["ok", "ok"]
    assert ds.attrs["section_surface"] == "z - 27"
    assert ds.attrs["system_kind"] == "ode" and "version_heyoka" in ds.attrs
    back = read_netcdf(write_netcdf(ds, tmp_path / "s.nc"))
    np.testing.assert_array_equal(back.z, ds.z)


def test_bad_input_is_one_line_naming_the_argument():
    osc = cf.ODE({"x": "y", "y": "-x"})
    cases = {
        "__import__('os')": "surface: \"__import__('os')\" is not allowed",
        "q - 1": "surface: 'q' is not allowed: unknown name",
        "2.0": "surface must depend on the state variables",
        ("q", 1.0): "surface variable must be one of the state variables x, y, got 'q'",
        3: "surface must be a formula",
    }
    for surface, text in cases.items():
        with pytest.raises(ValueError, match="^[^\n]*$") as e:
            cf.poincare_section(osc, [1.0, 0.0], 10.0, surface=surface)
        assert text in str(e.value)
    with pytest.raises(ValueError, match="direction must be one of .* got 'up'"):
        cf.poincare_section(osc, [1.0, 0.0], 10.0, surface="x", direction="up")
    with pytest.raises(ValueError, match="surface 'x - 5' = 0 is never crossed"):
        cf.poincare_section(osc, [1.0, 0.0], 10.0, surface="x - 5")
    with pytest.raises(ValueError, match="surface is required"):
        cf.poincare_section(osc, [1.0, 0.0], 10.0)
    with pytest.raises(ValueError, match="angle is the filament's section"):
        cf.poincare_section(osc, [1.0, 0.0], 10.0, surface="x", angle=0.5)
    with pytest.raises(ValueError, match=r"ic must be one state \(x, y\)"):
        cf.poincare_section(osc, [1.0, 0.0, 2.0], 10.0, surface="x")
    with pytest.raises(ValueError, match="surface applies to an ODE"):
        cf.poincare_section(cf.CellularFlow(1.0), [0.1, 0.1, 0.5], 10.0, surface="x")
    flexible = cf.FlexibleFilament(cf.CellularFlow(1.0), eta=10.0)
    with pytest.raises(ValueError, match="^poincare_section takes the rigid filament[^\n]*$"):
        cf.poincare_section(flexible, [0.1, 0.1, 0.5], 10.0)
