"""Indicator maps of any system against closed forms, a second method and known limits.

Oracles: a linear saddle, whose tangent growth is ``|w(t)|^2 = (e^{2at} + e^{-2bt})/2`` in closed
form (FLI, FTLE, and MEGNO by adaptive quadrature of that form); Cincotta & Simó's limits of
MEGNO (2 on sheared tori, 0 on an isochronous oscillator); the Lyapunov exponent of the same
chaotic Hénon–Heiles orbit from the QR method (:func:`chaosfil.lyapunov_spectrum`); the same
starts given as numbers and as formulas; the same indicator alone and beside trajectory samples in
one pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import chaosfil as cf
from chaosfil.chaos.indicators import IndicatorPart
from chaosfil.engine import TrajectoryPart, observe

HH = cf.ODE({"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"})
#: ChaosTools' chaotic test orbit of Hénon–Heiles (x, y, px, py), energy 0.125.
CHAOTIC = (0.0, -0.25, 0.42081, 0.0)


def _saddle_L(t, a, b):
    return 0.5 * np.log(0.5 * (np.exp(2 * a * t) + np.exp(-2 * b * t)))


def test_linear_saddle_matches_its_closed_form():
    a, b, T = 1.0, 0.5, 6.0
    saddle = cf.ODE({"u": "a*u", "v": "-b*v"}, params={"a": a, "b": b})
    ds = cf.indicator_map(
        saddle,
        {"u": [0.3, -0.2], "v": [0.1]},
        t_end=T,
        kind=("fli", "megno", "ftle"),
        n_times=6001,
    )
    L_T = _saddle_L(T, a, b)
    # the tangent part of a linear field does not depend on the start: every cell is alike
    np.testing.assert_allclose(ds.fli.values, L_T, rtol=1e-9, err_msg="FLI = max L = L(T)")
    np.testing.assert_allclose(ds.ftle.values, L_T / T, rtol=1e-9, err_msg="FTLE = L(T)/T")

    def Y(t):  # (2/t) int_0^t s L'(s) ds = 2 (L(t) - int_0^t L ds / t)
        return 2.0 * (_saddle_L(t, a, b) - quad(_saddle_L, 0.0, t, args=(a, b))[0] / t)

    megno = quad(Y, 1e-12, T, limit=200)[0] / T
    # trapezoidal sums with dt = 1e-3 on a smooth L: error O(dt^2 L'') ~ 1e-6
    np.testing.assert_allclose(ds.megno.values, megno, rtol=1e-5, err_msg="MEGNO vs quadrature")


def test_megno_limits_on_tori():
    """2 on the sheared tori of ``q'' = -q - q^3``, 0 on the isochronous ``q'' = -q``."""
    kw = {"t_end": 400.0, "kind": "megno", "n_times": 8001}
    sheared = cf.indicator_map(
        cf.ODE({"q": "p", "p": "-q - q**3"}), {"q": [0.8, 1.5], "p": [0]}, **kw
    )
    linear = cf.indicator_map(cf.ODE({"q": "p", "p": "-q"}), {"q": [0.3, 0.8], "p": [0]}, **kw)
    # <Y> - 2 decays like 1/T on a torus (Cincotta & Simó 2000): ~ 0.05 at T = 400
    assert np.all(np.abs(sheared.megno.values - 2.0) < 0.1), sheared.megno.values
    assert np.all(np.abs(linear.megno.values) < 0.05), linear.megno.values


def test_ftle_of_a_chaotic_orbit_agrees_with_the_qr_exponent():
    """Both follow one tangent vector along the same orbit (T <= 500, before the two
    integrations part: lambda ~ 0.05, tol 1e-12); from different starting vectors their log
    growths differ by a constant once both have aligned with the unstable direction, so
    ``(FTLE - lambda_1) T`` is the same at every T."""
    offsets = []
    for T in (200.0, 500.0):
        ds = cf.indicator_map(
            HH,
            {"y": [CHAOTIC[1]], "px": [CHAOTIC[2]]},
            fixed={"x": 0.0, "py": 0.0},
            t_end=T,
            kind=("ftle", "megno"),
            n_times=int(20 * T) + 1,
        )
        lam = cf.lyapunov_spectrum(HH, CHAOTIC, t_end=T, tau=1.0, k=1).exponents[0]
        offsets.append((float(ds.ftle[0, 0]) - lam) * T)
    assert abs(offsets[1] - offsets[0]) < 0.1, offsets
    # MEGNO grows like lambda T / 2 in chaos, up to an O(1) offset (15 % at T = 500)
    assert abs(float(ds.megno[0, 0]) / (lam * T / 2) - 1) < 0.15, (ds.megno.values, lam)


def test_a_formula_start_equals_the_same_start_as_a_number():
    E, y, py = 1 / 12, 0.1, 0.05
    px = math.sqrt(2 * E - py**2 - y**2 + 2 * y**3 / 3)
    kw = {"t_end": 50.0, "kind": "fli"}
    by_formula = cf.indicator_map(
        HH,
        {"y": [y, 0.9], "py": [py]},
        fixed={"x": 0.0, "px": "sqrt(1/6 - py**2 - y**2 + 2*y**3/3)"},
        **kw,
    )
    by_number = cf.indicator_map(HH, {"y": [y], "py": [py]}, fixed={"x": 0.0, "px": px}, **kw)
    assert float(by_formula.fli[0, 0]) == float(by_number.fli[0, 0])
    # y = 0.9 lies outside the energy curve: no start, status failed, value NaN
    assert by_formula.status.values.tolist() == [["ok", "failed"]]
    assert np.isnan(by_formula.fli[0, 1])
    assert "fixed formula" in by_formula.status_reason[0, 1].item()


def test_the_indicator_is_a_part_of_one_pass_beside_trajectory_samples():
    flow = cf.CellularFlow(0.7)
    model = cf.RigidFilament(flow).model(1e-10)
    z0 = np.array([[0.1, 0.2, math.pi / 4], [0.5, -0.3, math.pi / 4]])
    times = np.linspace(0.0, 20.0, 401)
    alone = IndicatorPart(times, 2, ("x", "y", "theta"), 2)
    observe(model, flow.param_values, z0, [alone])
    both = IndicatorPart(times, 2, ("x", "y", "theta"), 2)
    samples = TrajectoryPart(times, 24 / np.pi, 2)
    status, _ = observe(model, flow.param_values, z0, [samples, both])
    ref = TrajectoryPart(times, 24 / np.pi, 2)
    observe(model, flow.param_values, z0, [ref])
    assert status.tolist() == ["ok", "ok"]
    # the trajectory paces the shared pass (calls end elsewhere): agreement to the tolerance
    # times the growth over T = 20 (FLI < 10 here)
    np.testing.assert_allclose(both.fli, alone.fli, atol=1e-4)
    np.testing.assert_allclose(both.megno, alone.megno, atol=1e-4)
    np.testing.assert_allclose(samples.states, ref.states, atol=1e-8)


def test_filament_default_is_the_papers_section():
    flow = cf.CellularFlow(0.7)
    kw = {"t_end": 10.0, "kind": "ftle"}
    default = cf.indicator_map(flow, {"x": [0.1], "y": [0.2]}, **kw)
    explicit = cf.indicator_map(flow, {"x": [0.1], "y": [0.2]}, fixed={"theta": math.pi / 4}, **kw)
    assert float(default.ftle[0, 0]) == float(explicit.ftle[0, 0])
    assert default.attrs["indicator_fixed"] == f"theta={math.pi / 4!r}"
    # another pair of grid variables of the filament
    other = cf.indicator_map(flow, {"x": [0.1], "theta": [math.pi / 4]}, fixed={"y": 0.2}, **kw)
    assert other.ftle.dims == ("theta", "x")
    assert float(other.ftle[0, 0]) == float(default.ftle[0, 0])


@pytest.mark.parametrize(
    ("grid", "fixed", "kind", "match"),
    [
        ({"q": [0.0], "z": [0.0]}, {"px": 0, "py": 0}, "fli", "grid: 'q' is not a state variable"),
        ({"x": [0.0]}, {}, "fli", "grid must map two state variables"),
        ({"x": [0.0], "y": []}, {"px": 0, "py": 0}, "fli", "grid.y must hold at least one"),
        ({"x": [0.0], "y": [0.0]}, {"px": 0, "qq": 0}, "fli", "fixed: 'qq' is not a state"),
        ({"x": [0.0], "y": [0.0]}, {"x": 0, "px": 0, "py": 0}, "fli", "'x' is already a grid"),
        ({"x": [0.0], "y": [0.0]}, {"px": 0.0}, "fli", r"missing \['py'\]"),
        ({"x": [0.0], "y": [0.0]}, {"px": 0, "py": 0}, "lyapunov", "kind must be one of"),
        ({"x": [0.0], "y": [0.0]}, {"px": 0, "py": "__import__('os')"}, "fli", "fixed.py"),
        ({"x": [0.0], "y": [0.0]}, {"px": "py", "py": "px"}, "fli", "fixed.px"),
        ({"x": [np.nan], "y": [0.0]}, {"px": 0, "py": 0}, "fli", "grid.x"),
    ],
)
def test_bad_input_in_one_line(grid, fixed, kind, match):
    with pytest.raises(ValueError, match=match) as e:
        cf.indicator_map(HH, grid, fixed=fixed, kind=kind, t_end=1.0)
    assert "\n" not in str(e.value)


def test_bad_numbers_name_the_parameter():
    g, f = {"x": [0.0], "y": [0.0]}, {"px": 0.0, "py": 0.0}
    for kw, name in (({"t_end": -1.0}, "t_end"), ({"t_end": 1.0, "n_times": 1}, "n_times")):
        with pytest.raises(ValueError, match=name):
            cf.indicator_map(HH, g, fixed=f, **kw)


def test_sali_of_the_saddle_matches_its_closed_form():
    """``w1, w2 = (e^{at}, +-e^{-bt})/sqrt 2``: ``SALI = 2 e^{-bT} / |(e^{aT}, e^{-bT})|``."""
    a, b, T = 1.0, 0.5, 6.0
    saddle = cf.ODE({"u": "a*u", "v": "-b*v"}, params={"a": a, "b": b})
    ds = cf.indicator_map(saddle, {"u": [0.3], "v": [0.1]}, t_end=T, kind=("sali", "ftle"))
    A, B = math.exp(a * T), math.exp(-b * T)
    assert float(ds.sali[0, 0]) == pytest.approx(2 * B / math.hypot(A, B), rel=1e-9)
    assert float(ds.ftle[0, 0]) == pytest.approx(_saddle_L(T, a, b) / T, rel=1e-9)


def test_sali_tells_the_chaotic_orbit_from_the_torus():
    """Hénon–Heiles at T = 1000: SALI -> 0 exponentially in chaos (below 1e-8, Skokos 2001's
    threshold), stays O(1) on the torus; the MEGNO of the two-vector pass (renormalised at every
    sample) equals that of the normalised tangent form on the torus (two methods)."""
    qp, ch = (0.0, 0.483, 0.27898039, 0.0), CHAOTIC
    kw = {"fixed": {"x": 0.0, "py": 0.0}, "t_end": 1000.0, "n_times": 10001}
    both = cf.indicator_map(HH, {"y": [qp[1]], "px": [qp[2]]}, kind=("sali", "megno"), **kw)
    torus = cf.indicator_map(HH, {"y": [qp[1]], "px": [qp[2]]}, kind="megno", **kw)
    chaos = cf.indicator_map(HH, {"y": [ch[1]], "px": [ch[2]]}, kind="sali", **kw)
    assert float(both.sali[0, 0]) > 1e-2, both.sali.values
    assert float(chaos.sali[0, 0]) < 1e-8, chaos.sali.values
    assert float(both.megno[0, 0]) == pytest.approx(float(torus.megno[0, 0]), abs=1e-6)
