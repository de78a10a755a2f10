"""Reversibility checks: pass on the model, FAIL on fields that break the symmetry.

Broken fields:
* the supplement's perturbed flow, ``eps != 0``: ``Phi_p = [cos(2 k xi beta y) -
  cos(2 k xi alpha x)]/(2k)`` is not swap-invariant for ``alpha != beta`` (derivation in
  ``chaosfil.chaos.reversibility``), so identity and round trips must fail. Its section law is
  nevertheless hard to tell apart (it keeps the reversing reflection ``x -> 3W - x``), so the
  statistical check is tested on
* ``Phi_0 + eps [cos(k x + 0.3) + cos(2 k y + 0.7)]/k``, which is 2W-periodic and keeps none of
  the reflections of ``Phi_0`` (swap, anti-swap, ``x -> nW - x``, ``y -> nW - y``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

import chaosfil as cf
from chaosfil import CellularFlow, RigidFilament, Scene, StreamFunction
from chaosfil.chaos.reversibility import SWAP, Involution, check_reversibility, symbolic_field
from chaosfil.flows import X, Y

G07 = 0.7
BROKEN = (
    "sin(pi*gamma*x)*sin(pi*gamma*y)/(pi*gamma)"
    " + eps*(cos(pi*gamma*x + 0.3) + cos(2*pi*gamma*y + 0.7))/(pi*gamma)"
)


def _anti_swap(z):
    z = np.asarray(z, float)
    return np.stack([-z[..., 1], -z[..., 0], -math.pi / 2 - z[..., 2]], axis=-1)


#: (x, y) -> (-y, -x) keeps Phi_0: a second reversing involution of the model.
ANTI = Involution(
    "(x, y, theta) -> (-y, -x, -pi/2 - theta)", _anti_swap, lambda x, y, t: (-y, -x, -sp.pi / 2 - t)
)


@pytest.mark.parametrize("method", ["closed", "quadrature"])
def test_identity_exact_on_model(method):
    r = check_reversibility(RigidFilament(CellularFlow(G07), method), checks=("identity",))
    c = r["identity"]
    assert c.passed and c.details["proof"] == "sympy", str(c)


def test_identity_fails_on_perturbed_flow():
    r = check_reversibility(CellularFlow(G07, eps=0.2), checks=("identity",))
    c = r["identity"]
    # an O(eps) residual: 30-digit evaluation leaves no doubt
    assert not c.passed and c.value > 1e-3, str(c)
    assert c.details["worst_state"] is not None


def test_round_trip_passes_within_lyapunov_bound():
    r = check_reversibility(
        CellularFlow(1.0), checks=("round_trip",), t_round_trip=8.0, n_round_trips=3
    )
    c = r["round_trip"]
    assert c.passed, str(c)
    # the bound grows with the measured finite-time Lyapunov exponent, which is positive
    assert all(lam > 0 for lam in c.details["ftle"]), c.details["ftle"]
    assert all(e > 0 for e in c.details["errors"])  # the check measures something real


def test_round_trip_fails_on_perturbed_flow():
    r = check_reversibility(
        CellularFlow(G07, eps=0.2), checks=("round_trip",), t_round_trip=8.0, n_round_trips=2
    )
    c = r["round_trip"]
    assert not c.passed and c.value / c.bound > 1e3, str(c)


def test_section_symmetry_passes_on_model():
    r = check_reversibility(
        CellularFlow(1.4),
        checks=("section",),
        n_section=24,
        t_section=100.0,
        n_permutations=199,
        alpha=0.01,
    )
    assert r["section"].passed, str(r["section"])


def test_section_symmetry_fails_on_broken_flow():
    flow = StreamFunction(BROKEN, gamma=G07, eps=0.3)
    r = check_reversibility(
        RigidFilament(flow, n_nodes=8),
        checks=("section",),
        cell=1 / G07,
        n_section=24,
        t_section=100.0,
        n_permutations=199,
    )
    c = r["section"]
    # p is at its floor 1/(n_perm + 1) = 0.005 when no permutation beats the observed value
    assert not c.passed and c.value <= 0.01, str(c)


def test_other_involution_and_a_non_reversing_map():
    ok = check_reversibility(
        CellularFlow(1.0),
        ANTI,
        checks=("identity", "round_trip"),
        t_round_trip=5.0,
        n_round_trips=2,
    )
    assert ok.passed, str(ok)
    # x -> -x flips Phi_0: a symmetry of nothing here, the identity must fail
    mirror = Involution(
        "(x, y, theta) -> (-x, y, pi - theta)",
        lambda z: np.stack([-z[..., 0], z[..., 1], math.pi - z[..., 2]], -1),
        lambda x, y, t: (-x, y, sp.pi - t),
    )
    bad = check_reversibility(CellularFlow(1.0), mirror, checks=("identity",))
    assert not bad.passed, str(bad)


def test_scene_input_uses_its_model():
    sc = Scene(CellularFlow(1.0), ic=[[0.1, 0.2, 0.3]], t_end=10.0)
    r = check_reversibility(sc, checks=("identity", "round_trip"), t_round_trip=4.0)
    assert r.passed and r.model["method"] == "closed", str(r)
    assert len(r["round_trip"].details["errors"]) == 1


def test_symbolic_field_matches_numeric_field():
    from chaosfil import rigid_rhs

    flow = CellularFlow(1.3)
    z = np.array([0.21, -0.37, 0.9])
    for m in ("closed", "quadrature"):
        F, _ = symbolic_field(flow, m)
        f = sp.lambdify((X, Y, sp.Symbol("theta", real=True), flow.symbols["gamma"]), F)
        np.testing.assert_allclose(f(*z, 1.3), rigid_rhs(flow, z, method=m), atol=1e-13)


def test_involution_validation():
    wrong = Involution("bad", lambda z: z, lambda x, y, t: (y, x, sp.pi / 2 - t))
    with pytest.raises(ValueError, match="disagree"):
        check_reversibility(CellularFlow(1.0), wrong, checks=("identity",))
    notinv = Involution("shift", lambda z: z + [0.1, 0, 0], lambda x, y, t: (x + 0.1, y, t))
    with pytest.raises(ValueError, match="not an involution"):
        check_reversibility(CellularFlow(1.0), notinv, checks=("identity",))
    assert SWAP.jacobian() == sp.Matrix([[0, 1, 0], [1, 0, 0], [0, 0, -1]])


@pytest.mark.parametrize(
    "kw, name",
    [
        ({"checks": ("nope",)}, "checks"),
        ({"tol": 0.0}, "tol"),
        ({"alpha": 2.0}, "alpha"),
        ({"section_mode": "mirror"}, "section_mode"),
        ({"t_round_trip": -1.0}, "t_round_trip"),
        ({"angle": 0.3, "checks": ("section",)}, "angle"),
        ({"n_section": 1}, "n_section"),
    ],
)
def test_bad_input_names_the_parameter(kw, name):
    with pytest.raises(ValueError, match=name):
        check_reversibility(CellularFlow(1.0), **kw)


def test_non_cellular_flow_needs_cell():
    with pytest.raises(ValueError, match="cell"):
        check_reversibility(StreamFunction(BROKEN, gamma=1.0, eps=0.1), checks=("section",))


# ------------------------------------------------------------------ any system
PENDULUM = {"theta": "omega", "omega": "-sin(theta)"}
HENON_HEILES = {"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"}
LORENZ = {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"}
MOMENTUM_REVERSAL = {"x": "x", "y": "y", "px": "-px", "py": "-py"}
#: bounded Hénon–Heiles starts (energies 0.02-0.12, below the escape energy 1/6)
HH_STARTS = [[0.0, 0.1, 0.2, 0.0], [0.1, -0.2, 0.3, 0.1], [0.0, -0.25, 0.42081, 0.0]]


@pytest.mark.parametrize(
    ("equations", "involution", "ic"),
    [
        (PENDULUM, {"theta": "theta", "omega": "-omega"}, None),
        (PENDULUM, {"theta": "-theta", "omega": "omega"}, None),  # the other reversor
        (HENON_HEILES, MOMENTUM_REVERSAL, HH_STARTS),
        (HENON_HEILES, np.diag([1.0, 1.0, -1.0, -1.0]), HH_STARTS),  # the same as a matrix
    ],
)
def test_reversible_odes_pass(equations, involution, ic):
    system = cf.ODE(equations)
    r = check_reversibility(system, involution, ic=ic, t_round_trip=10.0)
    assert r.passed, str(r)
    assert list(r.checks) == ["identity", "round_trip"]
    assert r["identity"].details["proof"] == "numeric"
    # the round trips measure a real, nonzero error below their bound
    trips = r["round_trip"].details
    assert all(0 < e <= b for e, b in zip(trips["errors"], trips["bounds"], strict=True))


def test_damped_pendulum_and_lorenz_fail():
    damped = cf.ODE({"theta": "omega", "omega": "-sin(theta) - 0.1*omega"})
    r = check_reversibility(damped, {"theta": "theta", "omega": "-omega"})
    # the damping term breaks the identity by 2 * 0.1 |omega|: O(0.1) of the terms
    assert not r["identity"].passed and r["identity"].value > 1e-3, str(r)
    assert not r["round_trip"].passed and r["round_trip"].value / r["round_trip"].bound > 1e3
    lorenz = cf.ODE(LORENZ, params={"sigma": 10.0, "rho": 28.0, "beta": 8 / 3})
    # (x, y, z) -> (-x, -y, z) is a symmetry of Lorenz, not a reversing one
    r = check_reversibility(
        lorenz, {"x": "-x", "y": "-y", "z": "z"}, ic=[[1.0, 1.0, 20.0]], t_round_trip=1.0
    )
    assert not r["identity"].passed and not r["round_trip"].passed, str(r)


def test_an_ode_involution_is_checked_and_the_section_is_the_filaments():
    pendulum = cf.ODE(PENDULUM)
    with pytest.raises(ValueError, match="not an involution"):
        check_reversibility(pendulum, {"theta": "omega + 1", "omega": "theta"})
    with pytest.raises(ValueError, match=r"missing \['omega'\]"):
        check_reversibility(pendulum, {"theta": "theta"})
    with pytest.raises(ValueError, match="involution.omega"):
        check_reversibility(pendulum, {"theta": "theta", "omega": "__import__('os')"})
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        check_reversibility(pendulum, np.eye(3))
    with pytest.raises(ValueError, match="involution is required"):
        check_reversibility(pendulum)
    with pytest.raises(ValueError, match="'section' is the rigid filament's") as e:
        check_reversibility(pendulum, {"theta": "theta", "omega": "-omega"}, checks=("section",))
    assert "\n" not in str(e.value)


def test_the_filament_takes_its_involution_as_formulas():
    formulas = {"x": "y", "y": "x", "theta": "pi/2 - theta"}
    a = check_reversibility(CellularFlow(G07), formulas, checks=("identity",))
    assert a.passed and a["identity"].details["proof"] == "sympy", str(a)
    b = check_reversibility(
        CellularFlow(G07), {"x": "x", "y": "y", "theta": "-theta"}, checks=("identity",)
    )
    assert not b.passed, str(b)


def test_a_round_trip_that_escapes_names_its_start():
    # above the escape energy 1/6 the Hénon–Heiles orbit leaves to infinity in finite time
    hh = cf.ODE(HENON_HEILES)
    with pytest.raises(ValueError, match=r"^ic: the round trip from start 1 ") as e:
        cf.check_reversibility(
            hh, MOMENTUM_REVERSAL, checks=("round_trip",), ic=[HH_STARTS[0], [0.0, 0.0, 3.0, 3.0]]
        )
    assert "\n" not in str(e.value)
