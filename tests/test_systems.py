"""Systems: ODE from formulas or heyoka pairs, the rigid and flexible filaments, as_system."""

import heyoka as hy
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import chaosfil as cf
from chaosfil.systems import System, as_system

LORENZ = {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"}
LORENZ_PARAMS = {"sigma": 10.0, "rho": 28.0, "beta": 8 / 3}


def lorenz() -> cf.ODE:
    return cf.ODE(LORENZ, params=LORENZ_PARAMS)


def test_systems_satisfy_the_protocol():
    flow = cf.CellularFlow(1.0)
    for s in (lorenz(), cf.RigidFilament(flow), cf.FlexibleFilament(flow, eta=10.0)):
        assert isinstance(s, System)
        assert len(s.names) == len(s.units) == s.dimension
        assert s.param_values.shape == (len(s.param_names),)


def test_formulas_and_heyoka_pairs_give_the_same_spectrum():
    """The same Lorenz system written as text and as heyoka expressions (a second route
    to the same equations) gives the same exponents."""
    x, y, z = hy.make_vars("x", "y", "z")
    s, r, b = hy.par[0], hy.par[1], hy.par[2]
    pairs = cf.ODE(
        [(x, s * (y - x)), (y, x * (r - z) - y), (z, x * y - b * z)], params=LORENZ_PARAMS
    )
    ic = [1.0, 1.0, 20.0]
    a = cf.lyapunov_spectrum(lorenz(), ic, t_end=30.0, tau=0.5, tol=1e-14)
    c = cf.lyapunov_spectrum(pairs, ic, t_end=30.0, tau=0.5, tol=1e-14)
    np.testing.assert_allclose(a.exponents, c.exponents, rtol=0, atol=1e-9)


def test_linear_system_parameters_are_runtime():
    """x' = a x, y' = -b y has the exponents (a, -b) exactly, for the parameter values the
    system carries; with_params changes them without a new system being written."""
    lin = cf.ODE({"x": "a*x", "y": "-b*y"}, params={"a": 0.5, "b": 1.0})
    r1 = cf.lyapunov_spectrum(lin, [1.0, 1.0], t_end=20.0)
    r2 = cf.lyapunov_spectrum(lin.with_params(a=0.25), [1.0, 1.0], t_end=20.0)
    np.testing.assert_allclose(r1.exponents, [0.5, -1.0], atol=1e-10)
    np.testing.assert_allclose(r2.exponents, [0.25, -1.0], atol=1e-10)
    assert lin.model() is lin.with_params(a=0.25).model()  # compiled once


def test_rigid_filament_is_the_scene_system():
    """A scene's spectrum equals the spectrum of its system from the same states."""
    flow = cf.CellularFlow(1.0)
    scene = cf.Scene(flow, ic=cf.RandomIC(3, seed=2), t_end=10.0, tol=1e-9)
    a = cf.lyapunov_spectrum(scene)
    b = cf.lyapunov_spectrum(cf.RigidFilament(flow), scene.initial_states(), 10.0, tol=1e-9)
    np.testing.assert_array_equal(a.exponents, b.exponents)
    assert isinstance(scene.system, cf.RigidFilament)


def test_with_params_of_rigid_filament_moves_gamma():
    fil = cf.RigidFilament(cf.CellularFlow(1.0))
    g = fil.with_params(gamma=0.5)
    assert g.flow == cf.CellularFlow(0.5)
    assert g.lattice == pytest.approx(2 * cf.CellularFlow(0.5).W)
    with pytest.raises(ValueError, match="has no parameter 'rho'; its parameters are gamma"):
        fil.with_params(rho=1.0)


@settings(max_examples=30, deadline=None)
@given(
    rho=st.floats(-1e6, 1e6, allow_nan=False),
    which=st.sampled_from(sorted(LORENZ_PARAMS)),
)
def test_with_params_sets_one_value_and_keeps_the_others(rho, which):
    new = lorenz().with_params(**{which: rho})
    assert new.params[which] == rho
    assert {k: v for k, v in new.params.items() if k != which} == {
        k: v for k, v in LORENZ_PARAMS.items() if k != which
    }
    assert lorenz().params == LORENZ_PARAMS  # the original is unchanged


@pytest.mark.parametrize(
    ("equations", "params", "match"),
    [
        ({"x": "__import__('os').system('true')"}, {}, r"equations\.x: .* is not allowed"),
        ({"x": "y"}, {}, "unknown name; use x, pi, E or a declared parameter"),
        ({"x": "a*x"}, {"x": 1.0}, "parameter name 'x' is reserved"),
        ({"sin": "1"}, {}, "state variable name 'sin' is reserved"),
        ({}, {}, "at least one state variable"),
        ({"x": "a*x"}, {"a": float("nan")}, r"params\.a must be a real number"),
        ({"x": "x"}, [1.0], "params must be a mapping"),
    ],
)
def test_bad_equations_are_refused_in_one_line(equations, params, match):
    with pytest.raises(ValueError, match=match) as e:
        cf.ODE(equations, params=params)
    assert "\n" not in str(e.value)


def test_heyoka_pairs_with_unnamed_parameters_are_refused():
    x, v = hy.make_vars("x", "v")
    with pytest.raises(ValueError, match=r"use hy.par\[1\], but params names 1"):
        cf.ODE([(x, v), (v, -hy.par[1] * x)], params={"w": 1.0})
    q = hy.make_vars("q")
    with pytest.raises(ValueError, match=r"variables \['q'\] that are not state variables"):
        cf.ODE([(x, v), (v, -q)])


def test_unknown_parameter_of_an_ode_is_refused():
    with pytest.raises(ValueError, match="the ODE has no parameter 'r'; its parameters are sigma"):
        lorenz().with_params(r=1.0)


def test_flexible_filament_refuses_a_vector_field_analysis():
    fil = cf.FlexibleFilament(cf.CellularFlow(1.0), eta=10.0)
    with pytest.raises(ValueError, match="needs a rigid filament") as e:
        cf.lyapunov_spectrum(fil, [0.1, 0.2, 0.3], t_end=5.0)
    assert "\n" not in str(e.value)


def test_as_system():
    flow = cf.CellularFlow(1.0)
    assert isinstance(as_system(flow), cf.RigidFilament)
    ode = lorenz()
    assert as_system(ode) is ode
    with pytest.raises(ValueError, match="takes a system .* got 3"):
        as_system(3)


def test_describe_is_netcdf_safe():
    for s in (lorenz(), cf.RigidFilament(cf.CellularFlow(1.0))):
        d = s.describe()
        assert all(k.startswith("system_") for k in d)
        assert all(isinstance(v, str | int | float) for v in d.values())


def test_a_flow_a_filament_and_a_scene_give_the_same_section():
    flow = cf.CellularFlow(1.0)
    ic = [[0.1, 0.1, 0.5], [0.3, -0.2, 1.0]]
    a = cf.poincare_section(flow, ic, 30.0, tol=1e-9)
    b = cf.poincare_section(cf.RigidFilament(flow), ic, 30.0, tol=1e-9)
    c = cf.poincare_section(cf.Scene(flow, ic=ic, t_end=30.0, tol=1e-9))
    for other in (b, c):
        np.testing.assert_array_equal(a.t.values, other.t.values)
        np.testing.assert_array_equal(a.x.values, other.x.values)


@pytest.mark.parametrize(
    ("analysis", "args"),
    [
        (cf.symmetric_orbits, ()),
    ],
)
def test_filament_analyses_refuse_another_system_in_one_line(analysis, args):
    with pytest.raises(ValueError, match=f"{analysis.__name__} takes the rigid filament") as e:
        analysis(lorenz(), *args)
    assert "\n" not in str(e.value)


def test_a_scene_of_a_system_holds_its_flow_and_filament():
    rigid = cf.RigidFilament(cf.CellularFlow(1.0), method="quadrature", n_nodes=12)
    scene = cf.Scene(rigid, t_end=1.0)
    assert scene.filament == cf.Rigid("quadrature", 12) and scene.flow == rigid.flow
    flex = cf.FlexibleFilament(cf.CellularFlow(1.0), eta=10.0, n=31)
    fscene = cf.Scene(flex, t_end=1.0)
    assert fscene.filament == flex.filament
    assert cf.Scene.from_toml(fscene.to_toml()) == fscene
    with pytest.raises(ValueError, match="takes its filament from the system"):
        cf.Scene(rigid, filament=cf.Flexible(10.0))
    with pytest.raises(ValueError, match="pass an ODE to the analyses directly"):
        cf.Scene(lorenz())


# ------------------------------------------------------------------ symmetries
HALF_TURN = {"x": "-x", "y": "-y"}  # (x, y, z) -> (-x, -y, z), Lorenz (1963)


def test_a_declared_symmetry_is_read_the_same_from_formulas_and_from_a_matrix():
    by_text = cf.ODE(LORENZ, params=LORENZ_PARAMS, symmetries={"half_turn": HALF_TURN})
    by_matrix = cf.ODE(
        LORENZ, params=LORENZ_PARAMS, symmetries={"half_turn": np.diag([-1.0, -1.0, 1.0])}
    )
    assert by_text.symmetries == by_matrix.symmetries
    (s,) = by_text.symmetries
    assert s.is_linear and not s.reversing
    assert by_text.describe()["system_symmetries"] == "half_turn: (x, y, z) -> (-x, -y, z)"
    assert "system_symmetries" not in lorenz().describe()
    # parameters that keep the symmetry keep it
    assert by_text.with_params(rho=24.0).symmetries == by_text.symmetries


def test_a_declared_symmetry_maps_solutions_to_solutions_symbolically():
    """An oracle independent of the compiled check: the parsed equations, substituted
    exactly (sympy), satisfy ``A F(Z) = F(S Z)`` identically for every parameter value."""
    import sympy as sp

    from chaosfil.expressions import parse_expression

    ode = cf.ODE(LORENZ, params=LORENZ_PARAMS, symmetries={"half_turn": HALF_TURN})
    (s,) = ode.symmetries
    Z = sp.symbols("x y z", real=True)
    F = [parse_expression(f, LORENZ_PARAMS, variables=("x", "y", "z")) for f in LORENZ.values()]
    image = dict(zip(Z, sp.Matrix(s.matrix) * sp.Matrix(Z) + sp.Matrix(s.offset), strict=True))
    residual = sp.Matrix(s.matrix) * sp.Matrix(F) - sp.Matrix([f.xreplace(image) for f in F])
    assert sp.simplify(residual) == sp.zeros(3, 1)


def test_a_reversing_symmetry_is_told_from_a_symmetry():
    """The pendulum is reversible under ``(theta, omega) -> (theta, -omega)`` with ``t -> -t``
    (``A F(Z) = -F(S Z)``); declared as a plain symmetry it is refused."""
    from chaosfil.systems import Symmetry

    eqs = {"theta": "omega", "omega": "-sin(theta)"}
    flip = Symmetry.from_formulas("flip", {"omega": "-omega"}, ("theta", "omega"), True)
    ode = cf.ODE(eqs, symmetries=[flip])
    assert ode.describe()["system_symmetries"].endswith("(reversing)")
    with pytest.raises(ValueError, match=r"symmetries\.flip: .* is not a symmetry of the eq"):
        cf.ODE(eqs, symmetries={"flip": {"omega": "-omega"}})


@pytest.mark.parametrize(
    ("symmetries", "match"),
    [
        ({"s": {"x": "-x"}}, r"symmetries\.s: \(x, y, z\) -> \(-x, y, z\) is not a symmetry"),
        ({"s": {"x": "x**2"}}, r"symmetries\.s\.x: 'x\*\*2' must be affine in the state"),
        ({"s": {"x": "__import__('os')"}}, r"symmetries\.s\.x: .* is not allowed"),
        ({"s": {"w": "-x"}}, r"symmetries\.s: 'w' is not a state variable"),
        ({"s": np.eye(2)}, r"symmetries\.s must act on the 3 state variables"),
        ({"s": ["-x", "-y"]}, r"symmetries\.s must give 3 formulas"),
        ("x -> -x", "symmetries must be a mapping"),
    ],
)
def test_a_bad_symmetry_is_refused_in_one_line(symmetries, match):
    with pytest.raises(ValueError, match=match) as e:
        cf.ODE(LORENZ, params=LORENZ_PARAMS, symmetries=symmetries)
    assert "\n" not in str(e.value)


def test_parameters_that_break_a_symmetry_are_refused():
    """``x' = y, y' = -x + a x^2`` has the half-turn only at ``a = 0``."""
    ode = cf.ODE({"x": "y", "y": "-x + a*x**2"}, params={"a": 0.0}, symmetries={"h": HALF_TURN})
    with pytest.raises(ValueError, match=r"symmetries\.h: .* is not a symmetry"):
        ode.with_params(a=1.0)


def test_the_protocols_symmetries_are_what_periodic_orbit_takes():
    """The declared half-turn, as the matrices ``periodic_orbit(..., symmetries=...)`` takes,
    closes Viswanath's AB orbit (its own image) after one crossing of z = 27, two legs."""
    from benchmark_modules import load

    x, y, period = load("validation").VISWANATH["AB"]
    ode = cf.ODE(LORENZ, params=LORENZ_PARAMS, symmetries={"half_turn": HALF_TURN})
    matrices = [s.matrix for s in ode.symmetries if s.is_linear and not s.reversing]
    orbit = cf.periodic_orbit(
        ode, (x + 1e-3, y, 27.0), surface="z - 27", tol=1e-15, symmetries=matrices
    )
    assert orbit.status == "ok", orbit.status_reason
    assert (orbit.crossings, orbit.legs) == (1, 2)
    assert orbit.period == pytest.approx(period, rel=1e-9)


def test_the_rigid_filament_carries_its_flow_group():
    """The filament's maps are those the flow group confirms symbolically
    (``flow_symmetries``), among them the reversing symmetry ``G: (x, y, theta) -> (y, x,
    pi/2 - theta)`` and the translation by ``(W, W)`` of the paper's setting; each holds on the
    closed-form field (a second form of the field from the screen's quadrature); the perturbed
    flow keeps fewer; a flow without a lattice declares none."""
    from chaosfil.orbits import flow_symmetries

    flow = cf.CellularFlow(0.7)
    fil = cf.RigidFilament(flow)
    syms = fil.symmetries
    group = flow_symmetries(flow)
    assert len(syms) == len(group) == 32
    for s, g in zip(syms, group, strict=True):
        np.testing.assert_allclose(s.apply([[0.1, 0.2, 0.3]]), g.apply([[0.1, 0.2, 0.3]]))
        assert s.reversing == g.reversing
    W = flow.W
    G = [s for s in syms if s.matrix == ((0, 1, 0), (1, 0, 0), (0, 0, -1)) and s.reversing]
    assert any(abs(s.offset[2] - np.pi / 2) < 1e-15 and s.offset[:2] == (0, 0) for s in G)
    shifts = [s.offset[:2] for s in syms if s.matrix == ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    assert (W, W) in shifts
    Z = np.random.default_rng(3).uniform(-2, 2, (20, 3))
    F = cf.rigid_rhs(flow, Z, method="closed")
    for s in syms:
        FS = cf.rigid_rhs(flow, s.apply(Z), method="closed")
        np.testing.assert_allclose(
            F @ np.array(s.matrix).T, -FS if s.reversing else FS, atol=1e-13, err_msg=s.name
        )
    assert len(fil.describe()["system_symmetries"].split("; ")) == 32
    assert 0 < len(cf.RigidFilament(cf.CellularFlow(0.7, eps=0.1)).symmetries) < 32
    psi = cf.StreamFunction("sin(x)*sin(y)")
    assert cf.RigidFilament(psi).symmetries == ()
