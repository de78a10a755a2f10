"""Periodic orbits: Floquet invariants, closure by an independent integrator, symmetries,
DeVogelaere families, continuation in gamma, and chaos-indicator maps against the section.

Oracles: the flow direction is a Floquet multiplier equal to 1; Liouville's formula
``prod(multipliers) = exp(int div F)`` (div F integrated as its own variable, the multipliers
from the variational equations); closure of the orbit by scipy's DOP853 on the numpy
closed-form field of ``conftest.py`` (no chaosfil or heyoka in that loop); reversibility, which
forces ``int div F = 0`` and reciprocal multipliers on symmetric orbits; the running-orbit
numbers measured independently from random starts (period 12.43, speed 0.295-0.299 U0 at
gamma = 1.09).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import chaosfil as cf
from chaosfil.chaos import indicator_map, poincare_section
from chaosfil.orbits import (
    continue_orbit,
    flow_symmetries,
    lattice_vectors,
    periodic_orbit,
    reversing_involutions,
    symmetric_orbits,
)

G109 = cf.CellularFlow(1.09)
# section points of the two attracting running orbits at gamma = 1.09 (6 digits, as a user
# would copy them from a settled trajectory; Newton refines them)
RUNNING_X = (0.890851, 0.147301, math.pi / 4)
RUNNING_Y4 = (-0.773995, 0.893429, math.pi / 4)


@pytest.fixture(scope="module")
def running():
    return periodic_orbit(G109, RUNNING_X), periodic_orbit(G109, RUNNING_Y4)


def test_running_orbits_match_the_measured_numbers(running):
    ox, oy = running
    assert ox.lattice == (2, 0) and ox.shift[2] == 0, ox
    assert oy.lattice == (0, 4) and oy.shift[2] == 0, oy
    assert oy.period == pytest.approx(12.43, abs=0.01), (
        "the doubled running orbit's period (12.43 L/U0)"
    )
    for o in running:
        assert 0.295 <= o.speed <= 0.299, o
        assert o.stable and not o.elliptic, o
        assert o.residual < 1e-10
        np.testing.assert_allclose(o.mean_velocity, np.array(o.shift[:2]) / o.period)


def test_floquet_invariants(running):
    for o in running:
        mult = o.multipliers
        trivial = mult[np.argmin(np.abs(mult - 1))]
        assert abs(trivial - 1) < 1e-6, f"flow direction multiplier {trivial}"
        assert np.prod(mult).real == pytest.approx(math.exp(o.div_integral), rel=1e-8), (
            "Liouville: product of multipliers = exp(int div F)"
        )
        others = np.sort_complex(np.delete(mult, np.argmin(np.abs(mult - 1))))
        np.testing.assert_allclose(others, np.sort_complex(o.section_multipliers), atol=1e-6)


def test_closure_with_an_independent_integrator(running, oracles):
    for o in running:
        sol = solve_ivp(
            lambda t, z: oracles.closed_field(z, 1.09),
            (0.0, o.period),
            o.state,
            method="DOP853",
            rtol=1e-12,
            atol=1e-12,
        )
        end = sol.y[:, -1]
        want = o.state + np.array([o.shift[0], o.shift[1], o.shift[2] * math.pi])
        assert np.max(np.abs(end - want)) < 1e-7, (end, want)


def test_newton_recovers_the_orbit_from_a_perturbed_guess(running):
    ox = running[0]
    guess = ox.state + np.array([0.01, -0.01, 0.0])
    again = periodic_orbit(G109, guess)
    assert again.period == pytest.approx(ox.period, rel=1e-9)
    assert again.lattice == ox.lattice


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="guess"):
        periodic_orbit(G109, (0.1, 0.2))
    with pytest.raises(ValueError, match="CellularFlow"):
        periodic_orbit(cf.StreamFunction("sin(x)*sin(y)"), (0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="max_period"):
        periodic_orbit(G109, RUNNING_X, max_period=-1.0)


# ------------------------------------------------------------------ symmetries
def test_symmetries_of_the_cellular_flow(oracles, rng):
    syms = flow_symmetries(G109)
    names = {s.describe() for s in syms}
    assert "reversing: (x, y, theta) -> (y, x, 0.5 pi - theta)" in names, "the paper's G"
    assert "symmetry: (x, y, theta) -> (x + 1 W, y + 1 W, theta)" in names
    assert "reversing: (x, y, theta) -> (x + 1 W, y, theta)" in names, "Phi -> -Phi"
    Z = oracles.random_states(rng, 50, 1.09)
    for s in syms:  # every one verified on the independent numpy field
        lhs = oracles.closed_field(Z, 1.09) @ s.jacobian.T
        rhs = oracles.closed_field(s.apply(Z), 1.09)
        np.testing.assert_allclose(
            lhs, -rhs if s.reversing else rhs, atol=1e-12, err_msg=s.describe()
        )
    lat = {tuple(v) for v in lattice_vectors(G109)}
    assert all((p + q) % 2 == 0 for p, q in lat) and {(1, 1), (2, 0), (0, 2)} <= lat


def test_perturbed_flow_loses_the_reversing_symmetry():
    syms = flow_symmetries(cf.CellularFlow(0.7, eps=0.05))
    assert not any(s.reversing for s in syms), [s.describe() for s in syms]
    assert not reversing_involutions(cf.CellularFlow(0.7, eps=0.05))


# ------------------------------------------------------------------ DeVogelaere
@pytest.fixture(scope="module")
def symmetric_07():
    return symmetric_orbits(cf.CellularFlow(0.7), n_scan=48, max_crossings=2)


def test_symmetric_orbits_are_volume_preserving_and_symmetric(symmetric_07):
    assert len(symmetric_07) >= 3
    G = reversing_involutions(cf.CellularFlow(0.7))[0]
    for o in symmetric_07:
        assert abs(o.div_integral) < 1e-6, f"reversibility forces int div F = 0: {o}"
        mu = o.section_multipliers
        if np.max(np.abs(mu)) < 1e4:  # beyond, the small eigenvalue is lost to rounding
            assert abs(np.prod(mu) - 1) < 1e-6, f"reciprocal multipliers: {mu}"
        # the orbit passes through Fix(G) (x = y) or is mapped onto itself by G
        z = o.state
        assert abs(z[0] - z[1]) < 1e-9 or np.allclose(
            G.apply(z)[:2] % o.flow.W, z[:2] % o.flow.W, atol=1e-6
        )


def test_an_elliptic_orbit_sits_in_an_island(symmetric_07):
    ell = [o for o in symmetric_07 if o.elliptic]
    assert ell, "gamma = 0.7 has islands around elliptic orbits (Fig. S3)"
    o = ell[0]
    W = o.flow.W
    m = indicator_map(
        o.flow, {"x": [o.state[0]], "y": [o.state[1]]}, t_end=100.0, kind="megno", tol=1e-8
    )
    assert float(m["megno"].values[0, 0]) < 2.5, "MEGNO must read regular at an elliptic orbit"
    assert abs(o.state[0]) < W and abs(o.state[1]) < W


# ------------------------------------------------------------------ continuation
def test_continuation_agrees_with_direct_shooting(running):
    ox = running[0]
    ds = continue_orbit(ox, "gamma", [1.0925, 1.09])
    assert ds.status.values.tolist() == ["ok", "ok"], ds.status_reason.values
    direct = periodic_orbit(cf.CellularFlow(1.0925), (float(ds.x[0]), float(ds.y[0]), math.pi / 4))
    assert float(ds.period[0]) == pytest.approx(direct.period, rel=1e-8)
    # the orbit's own value is the orbit itself (no step taken)
    assert float(ds.period[1]) == ox.period and int(ds.steps[1]) == 0


# ------------------------------------------------------------------ indicator maps
def test_regular_regions_of_the_map_are_the_islands_of_the_section():
    """MEGNO-regular cells (<Y> < 3 at T = 100) against the cells that no sea orbit reaches.

    Sea orbits start at MEGNO-chaotic cells; their section, with its images under every
    symmetry and reversing symmetry that keeps the section (the forward sea of a dissipative
    reversible flow is an attractor, its reversed image the repeller), must leave exactly the
    islands empty. Finite-T MEGNO also counts the sticky border of an island as regular, so the
    map's regular fraction may exceed the unvisited fraction by that border: margin 0.1, and
    90 % of cells classified alike.
    """
    flow = cf.CellularFlow(0.7)
    W, nb = flow.W, 24
    edges = np.linspace(-W, W, nb + 1)
    xs = 0.5 * (edges[1:] + edges[:-1])
    megno = indicator_map(flow, {"x": xs, "y": xs}, t_end=100.0, kind="megno", tol=1e-8)
    reg = megno["megno"].values < 3.0
    X, Y = np.meshgrid(xs, xs)
    sea = np.flatnonzero(~reg.ravel())
    pick = np.random.default_rng(0).choice(sea, 32, replace=False)
    ic = np.column_stack([X.ravel()[pick], Y.ravel()[pick], np.full(32, math.pi / 4)])
    ps = poincare_section(cf.Scene(flow, ic=ic, t_end=3000.0, tol=1e-8, observe=["poincare"]))
    P = np.column_stack([ps.x.values, ps.y.values, ps.theta.values])
    U = np.concatenate(
        [P] + [g.apply(P) for g in flow_symmetries(flow) if g.preserves_section(math.pi / 4)]
    )
    cx, cy = (U[:, 0] + W) % (2 * W) - W, (U[:, 1] + W) % (2 * W) - W
    H, _, _ = np.histogram2d(cy, cx, bins=[edges, edges])
    unvisited = H == 0
    assert 0.05 < reg.mean() < 0.3, "gamma = 0.7 has islands, but most of the plane is sea"
    assert abs(unvisited.mean() - reg.mean()) < 0.1, (unvisited.mean(), reg.mean())
    assert (unvisited == reg).mean() >= 0.9
    assert not np.any(unvisited & ~reg), "no chaotic cell may stay unvisited"


def test_ftle_of_a_chaotic_start_is_near_the_lyapunov_exponent():
    flow = cf.CellularFlow(1.0)
    W = flow.W
    m = indicator_map(
        flow,
        {"x": [0.1 * W], "y": [0.1 * W]},
        fixed={"theta": math.pi / 6},
        t_end=2000.0,
        kind="ftle",
        tol=1e-9,
    )
    lam = float(m["ftle"].values[0, 0])
    # Table S2: lambda_1 = 0.392 at gamma = 1 from this start (finite-time values scatter)
    assert 0.3 < lam < 0.5, lam


def test_indicator_map_validates_input():
    with pytest.raises(ValueError, match="kind"):
        indicator_map(G109, {"x": [0.0], "y": [0.0]}, t_end=1.0, kind="lyapunov")
    with pytest.raises(ValueError, match="t_end"):
        indicator_map(G109, {"x": [0.0], "y": [0.0]}, t_end=-1.0)


def test_orbits_closing_up_to_a_rotation_symmetry(symmetric_07, oracles):
    """Legs that close up to the half-turn about a cell corner, checked by scipy on the numpy
    field: Z(T / legs) = S(Z(0)) (theta modulo pi), and the full period closes."""
    rotated = [o for o in symmetric_07 if o.legs == 2 and not o.symmetry.is_translation]
    assert rotated, "gamma = 0.7 has symmetric orbits closing up to the half-turn"
    o = rotated[0]
    g = o.flow.gamma
    leg = solve_ivp(
        lambda t, z: oracles.closed_field(z, g),
        (0.0, o.period / 2),
        o.state,
        method="DOP853",
        rtol=1e-12,
        atol=1e-12,
    ).y[:, -1]
    want = o.symmetry.apply(o.state)
    assert np.max(np.abs(leg[:2] - want[:2])) < 1e-7
    assert abs(math.remainder(leg[2] - want[2], math.pi)) < 1e-7


def test_reversing_involutions_pass_check_reversibility_and_symmetries_do_not():
    flow = cf.CellularFlow(0.7)
    invs = reversing_involutions(flow)
    assert len(invs) == 3, [g.describe() for g in invs]
    for g in invs:
        res = cf.check_reversibility(flow, g.involution(flow), checks=("identity",))
        assert res.passed, res
    half_turn = next(
        s
        for s in flow_symmetries(flow)
        if not s.reversing and s.is_involution and s.R == ((-1, 0), (0, -1))
    )
    res = cf.check_reversibility(flow, half_turn.involution(flow), checks=("identity",))
    assert not res.passed, "a symmetry that is not reversing must fail the reversing identity"
