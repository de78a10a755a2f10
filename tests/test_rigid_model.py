"""The rigid model object (chaosfil.rigid_model) and the propagation engine (chaosfil.engine).

Oracles: Gauss–Legendre quadrature at a high node count (exact to rounding for these
trigonometric polynomials), an independent numpy transcription of the base-flow closed form,
the sympy form of the same definition, and cross-checks between analyses that now share one
integration.
"""

from __future__ import annotations

import math
import pkgutil
import types

import numpy as np
import pytest
import sympy as sp

import chaosfil as cf
from chaosfil import CellularFlow, RandomIC, Scene, StreamFunction
from chaosfil.flows import X, Y
from chaosfil.rigid import rigid_rhs
from chaosfil.rigid_model import THETA, closed_form_available, rigid_model

#: GL with 48 nodes integrates modes of |q| <= ~10 on a unit rod to ~1e-16 (error ~ (|q|/2)^96/96!
#: ... far below rounding); the closed form and GL then differ only by rounding, x12 on thetadot.
GL_NODES = 48
ATOL = 5e-14


def _states(rng: np.random.Generator, n: int = 400) -> np.ndarray:
    z = rng.uniform(-2.0, 2.0, (n, 3))
    z[:20, 2] = math.pi / 4 + np.pi * rng.integers(-2, 3, 20)  # the sinc's removable point
    z[20:40, 2] = 3 * math.pi / 4 + 1e-9 * rng.standard_normal(20)
    return z


@pytest.mark.parametrize("gamma, eps", [(0.9, 0.1), (1.08, 0.5), (1.4, 1.0), (0.7, -0.3)])
def test_fourier_closed_form_matches_gauss_legendre_perturbed(rng, gamma, eps):
    f = CellularFlow(gamma, eps=eps)
    assert closed_form_available(f) and rigid_model(f).method == "closed", "auto -> closed"
    z = _states(rng)
    for tol in (1e-6, 1e-12):  # both sinc branches
        closed = rigid_rhs(f, z, method="closed", tol=tol)
        quad = rigid_rhs(f, z, method="quadrature", n_nodes=GL_NODES)
        # the narrow branch (tol >= 1e-8) truncates the sinc series at 3e-14 (x12 on thetadot)
        atol = 4e-13 if tol >= 1e-8 else ATOL
        np.testing.assert_allclose(
            closed, quad, rtol=0, atol=atol, err_msg=f"gamma={gamma}, eps={eps}, tol={tol}"
        )


def test_closed_form_for_eps_0_is_the_base_formula(rng):
    """eps = 0: the Fourier form is the known closed form (independent numpy transcription)."""
    for gamma in (0.7, 1.0, 1.37):
        f = CellularFlow(gamma)
        k = math.pi * gamma
        z = _states(rng)
        x, y, th = z.T
        c, s = np.cos(th), np.sin(th)
        sa, sb = np.sinc(k * (c - s) / (2 * np.pi)), np.sinc(k * (c + s) / (2 * np.pi))
        dm, dp = k * (x - y), k * (x + y)
        h = (np.cos(dm) * sa - np.cos(dp) * sb) / (2 * k)
        hx = (np.sin(dp) * sb - np.sin(dm) * sa) / 2
        hy = (np.sin(dm) * sa + np.sin(dp) * sb) / 2
        ends = (np.cos(dm) * np.cos(k * (c - s) / 2) - np.cos(dp) * np.cos(k * (c + s) / 2)) / k
        ref = np.stack([hy, -hx, 12 * h - 6 * ends], axis=-1)
        np.testing.assert_allclose(
            rigid_rhs(f, z, method="closed"), ref, rtol=0, atol=ATOL, err_msg=f"gamma={gamma}"
        )


def test_closed_form_takes_parameters_from_their_layout(rng):
    """gamma is not par[0] here, and a phase and a constant mode appear: still exact."""
    f = StreamFunction(
        "A*sin(pi*g*x + 0.4)*cos(2*pi*g*y) + B*cos(pi*g*(x - y)) + 0.3", A=0.7, B=-0.2, g=1.2
    )
    assert f.param_names == ("A", "B", "g") and closed_form_available(f)
    z = _states(rng)
    np.testing.assert_allclose(
        rigid_rhs(f, z, method="closed"),
        rigid_rhs(f, z, method="quadrature", n_nodes=GL_NODES),
        rtol=0,
        atol=ATOL,
        err_msg="closed form vs GL, generic layout",
    )
    m = rigid_model(f)
    assert m.par_index("g") == 2
    with pytest.raises(ValueError, match="gamma"):
        m.par_index("gamma")


def test_non_trigonometric_flow_has_no_closed_form():
    f = StreamFunction("x*y", wavenumber=1.0, amplitude=1.0)
    assert not closed_form_available(f)
    assert rigid_model(f, tol=1e-10).method == "quadrature"
    with pytest.raises(ValueError, match="closed"):
        rigid_model(f, "closed")


def test_sympy_form_is_the_same_definition(rng):
    f = CellularFlow(1.1, eps=0.4)
    syms = [f.symbols[k] for k in f.param_names]
    z = _states(rng, 60)[40:]  # avoid the exact removable point (sin z / z in sympy)
    for method in ("closed", "quadrature"):
        m = rigid_model(f, method, tol=1e-12)
        fn = sp.lambdify((X, Y, THETA, *syms), m.sympy_field())
        got = np.array([np.array(fn(*zz, *f.param_values), dtype=float) for zz in z])
        np.testing.assert_allclose(
            got,
            rigid_rhs(f, z, method=method, tol=1e-12),
            rtol=0,
            atol=1e-13,
            err_msg=f"sympy vs heyoka, {method}",
        )


def test_one_model_per_structure_method_nodes_tolerance():
    a, b = CellularFlow(1.0), CellularFlow(1.3)
    assert rigid_model(a, tol=1e-8) is rigid_model(b, tol=1e-8), "parameters are hy.par"
    assert rigid_model(a, tol=1e-8) is not rigid_model(a, tol=1e-10), "tolerance is a key"
    q = rigid_model(a, "quadrature", tol=1e-8)
    assert q.n_nodes > 0 and q is rigid_model(b, "quadrature", q.n_nodes, 1e-8)
    # every compiled form of a model comes from its one field definition
    m = rigid_model(a, tol=1e-8)
    assert m.plain(8) is m.plain(8) and m.cfunc() is m.cfunc()


def test_success_rule():
    import heyoka as hy

    from chaosfil.engine import lane_ok

    tl, ok = hy.taylor_outcome.time_limit, hy.taylor_outcome.success
    assert lane_ok(tl, 3.0, 3.0, True) and lane_ok(ok, 3.0, 3.0, True)
    assert not lane_ok(ok, 2.0, 3.0, True), "an accepted outcome short of the target fails"
    assert not lane_ok(tl, 3.0, 3.0, False), "a non-finite state fails"
    assert not lane_ok(hy.taylor_outcome.err_nf_state, 3.0, 3.0, True)


@pytest.mark.parametrize("scalar", [False, True])
def test_until_dense_polynomials_are_the_integration(scalar):
    """``Lanes.until_dense``: the final states are those of ``Lanes.until`` bit for bit, and the
    returned Taylor polynomials, evaluated at times inside their steps, give the states of an
    independent tol 1e-15 integration (``rigid._integrate``) to the tolerance's accuracy."""
    from chaosfil.engine import Engine
    from chaosfil.rigid import _integrate as integrate

    flow = CellularFlow(1.2)
    z0 = Scene(flow, ic=RandomIC(5, seed=9)).initial_states()
    model = rigid_model(flow, tol=1e-12)
    t_end, t_probe = 3.0, np.array([0.37, 1.5, 2.91])
    got = {}

    class Drive:
        def __init__(self, dense):
            self.dense, self.z = dense, np.full((5, 3), np.nan)
            self.probe = np.full((5, t_probe.size, 2), np.nan)

        def form(self, m, batch):
            return m.plain(batch)

        def advance(self, lanes):
            if not self.dense:
                lanes.until(t_end)
                return
            times, tcs = lanes.until_dense(t_end)
            assert times.shape == (tcs.shape[0] + 1, lanes.batch) and tcs.shape[1] == 3
            for b in range(lanes.n):
                k = np.searchsorted(times[:, b], t_probe, side="right") - 1
                tau = t_probe - times[k, b]
                for j, (kk, tt) in enumerate(zip(k, tau, strict=True)):
                    c = tcs[kk, :2, :, b]
                    self.probe[lanes.members[b], j] = np.polynomial.polynomial.polyval(tt, c.T)

        def finish(self, lanes):
            self.z[lanes.members[: lanes.n]] = lanes.state[:3, : lanes.n].T

    for dense in (False, True):
        got[dense] = Drive(dense)
        Engine(model, flow.param_values, scalar=scalar).run(z0, got[dense])
    np.testing.assert_array_equal(got[True].z, got[False].z)
    ref = integrate(flow, z0, np.concatenate([[0.0], t_probe]), tol=1e-15)["states"]
    want = ref[:, 1:, :2]  # (member, probe, x/y)
    np.testing.assert_allclose(got[True].probe, want, rtol=0, atol=1e-10)


@pytest.mark.parametrize("scalar", [False, True])
def test_until_dense_recorded_steps_are_heyokas_continuous_output(monkeypatch, scalar):
    """The two ways ``Lanes.until_dense`` keeps the Taylor polynomials, heyoka's continuous
    output (``c_output``) and a step callback recording ``tc`` (``write_tc``), return the same
    step boundaries and coefficients bit for bit, on the variational system too (13 rows), over
    calls of 1 and of 30 time units, and leave the same states."""
    import chaosfil.engine as engine
    from chaosfil.engine import Engine

    flow = CellularFlow(1.0)
    z0 = Scene(flow, ic=RandomIC(5, seed=2)).initial_states()
    model = rigid_model(flow, tol=1e-10)

    class Record:
        def __init__(self, variational):
            self.variational, self.calls, self.end = variational, [], None

        def form(self, m, batch):
            return m.variational(3, True, batch, True) if self.variational else m.plain(batch)

        def advance(self, lanes):
            for t in (1.0, 2.0, 32.0):
                times, tcs = lanes.until_dense(t)
                self.calls.append((times.copy(), tcs.copy()))
            self.end = lanes.state.copy()

    for variational in (False, True):
        got = {}
        for steps in (0, 10**9):  # always continuous output, always recorded
            monkeypatch.setattr(engine, "RECORD_STEPS", steps)
            got[steps] = Record(variational)
            Engine(model, flow.param_values, scalar=scalar).run(
                z0[:1] if scalar else z0, got[steps]
            )
        (a, b) = got[0], got[10**9]
        assert len(a.calls) == len(b.calls) == 3 and a.calls[2][1].shape[0] > 100
        for (ta, ca), (tb, cb) in zip(a.calls, b.calls, strict=True):
            np.testing.assert_array_equal(ta, tb)
            np.testing.assert_array_equal(ca, cb)
        np.testing.assert_array_equal(a.end, b.end)


def test_lanes_store_writes_nan_for_a_failed_lane_only():
    """``Lanes.store``: a lane that fails (x' = x^2 blows up at t = 1 from x0 = 1) gets NaN rows,
    its batch-mates the grid values as propagated (x(t) = x0 / (1 - x0 t), y = y0 e^-t)."""
    import heyoka as hy

    from chaosfil.engine import Engine
    from chaosfil.ode_model import OdeModel

    x, y = hy.make_vars("x", "y")
    model = OdeModel.of([x, y], [x * x, -1.0 * y], 0, 1e-12)
    z0 = np.array([[1.0, 1.0], [-1.0, 1.0], [-2.0, 0.5]])
    times = np.array([0.0, 0.5, 2.0])
    out = np.full((3, times.size, 2), -7.0)

    class Grid:
        def form(self, m, batch):
            return m.variational(1, batch=batch)

        def advance(self, lanes):
            lanes.store(out, 0, lanes.grid(times)[:, :2])

    status, _ = Engine(model, np.zeros(0), angle=None).run(z0, Grid())
    assert status[0].startswith("failed") and list(status[1:]) == ["ok", "ok"]
    assert np.isnan(out[0]).all(), "every row of the failed lane is NaN"
    x0, y0 = z0[1:, :1], z0[1:, 1:]
    np.testing.assert_allclose(out[1:, :, 0], x0 / (1 - x0 * times), rtol=1e-10)
    np.testing.assert_allclose(out[1:, :, 1], y0 * np.exp(-times), rtol=1e-10)


def test_until_dense_refuses_terminal_events():
    """A pass with terminal events (a ``stop_word``) gets a clear error from
    ``Lanes.until_dense``, which cannot resume a batch after a stop."""
    from chaosfil.engine import Engine

    class Stopping:
        stop_word = "exited"

        def form(self, m, batch):
            return m.plain(batch)

        def advance(self, lanes):
            lanes.until_dense(1.0)

    flow = CellularFlow(1.0)
    z0 = Scene(flow, ic=RandomIC(2, seed=0)).initial_states()
    with pytest.raises(ValueError, match="until_dense does not take terminal events"):
        Engine(rigid_model(flow), flow.param_values).run(z0, Stopping())


def test_run_shares_one_integration_for_samples_and_section():
    """run() with trajectory + poincare integrates once (samples and section from one plain
    run's continuous output). Its propagation calls end elsewhere than the separate analyses'
    (other steps, ~1e-14 apart per step), so it is compared with them before chaos amplifies
    that (t <= 6: growth < e^3), and the crossings must lie between samples of its own run."""
    from chaosfil.runner import sample_trajectories

    sc = Scene(
        CellularFlow(0.9),
        ic=RandomIC(5, seed=3),
        t_end=40.0,
        dt_sample=0.5,
        tol=1e-10,
        observe=("trajectory", "poincare"),
    )
    ds = cf.run(sc)
    alone = sample_trajectories(sc)
    early = ds.time.values <= 6.0
    np.testing.assert_allclose(
        ds.theta.values[:, early],
        alone.theta.values[:, early],
        rtol=0,
        atol=1e-9,
        err_msg="shared samples vs plain run",
    )
    sec = cf.poincare_section(sc)
    e1, e2 = ds.section_t.values <= 6.0, sec.t.values <= 6.0
    np.testing.assert_allclose(ds.section_t.values[e1], sec.t.values[e2], rtol=0, atol=1e-9)
    # every crossing's unwrapped theta lies between the run's own samples around it
    for i in range(ds.sizes["member"]):
        sel = ds.crossing_member.values == i
        t_c, th_c = ds.section_t.values[sel], ds.section_theta.values[sel]
        j = np.searchsorted(ds.time.values, t_c)
        lo, hi = ds.theta.values[i, j - 1], ds.theta.values[i, j]
        spread = 24 * sc.flow.amplitude * 0.5  # |thetadot| bound x dt_sample
        assert np.all(np.abs(th_c - lo) <= spread + 1e-9) and np.all(
            np.abs(th_c - hi) <= spread + 1e-9
        ), f"member {i}: crossing off its trajectory"
    assert ds.sizes["crossing"] > 20


def test_lyapunov_k1_normalised_matches_benettin():
    """k = 1 runs the normalised tangent system; k = 3 Benettin's QR: same lambda_1 before
    chaos separates the two step sequences (T = 8, growth ~e^3)."""
    sc = Scene(CellularFlow(1.0), ic=RandomIC(6, seed=2), t_end=8.0, tol=1e-12)
    one = cf.lyapunov_spectrum(sc, tau=0.5, k=1)
    three = cf.lyapunov_spectrum(sc, tau=0.5, k=3)
    np.testing.assert_allclose(
        one.history[..., 0],
        three.history[..., 0],
        rtol=0,
        atol=1e-7,
        err_msg="running lambda_1, normalised vs QR",
    )
    assert one.success and three.success


def test_top_level_names_do_not_hide_modules():
    for name in ("lyapunov_spectrum", "poincare_section", "check_reversibility", "sticking_times"):
        assert getattr(cf, name) is getattr(cf.chaos, name), name
    subs = {m.name for m in pkgutil.iter_modules(cf.__path__)}
    for name in subs & set(dir(cf)):
        assert isinstance(getattr(cf, name), types.ModuleType), f"chaosfil.{name} hides a module"
    assert callable(cf.dispersal) and callable(cf.classify) and callable(cf.phase_diagram)
    from chaosfil.pipelines.dispersal import coarsen  # the package keeps its contents

    assert callable(coarsen)


def test_provenance_versions_are_the_installed_ones():
    import importlib.metadata as md

    from chaosfil.results import provenance

    p = provenance()
    assert p["version_numpy"] == md.version("numpy") and "created_utc" in p


@pytest.mark.parametrize("k", [1, 3])
def test_run_shares_one_integration_for_samples_and_lyapunov(k):
    """trajectory + lyapunov: the samples come from the tangent or variational system's own
    trajectory (lattice reductions undone; for k = 1 in cell coordinates, mapped back). Against
    the plain run before chaos amplifies the different rounding (t <= 8, tol 1e-12: growth ~e^3
    x 1e-12); the exponents equal a separate lyapunov_spectrum to rounding (the same
    coordinates, the same calls)."""
    from chaosfil.runner import sample_trajectories

    sc = Scene(
        CellularFlow(1.0),
        ic=RandomIC(5, seed=3),
        t_end=30.0,
        dt_sample=0.5,
        tol=1e-12,
        observe=("trajectory", "lyapunov"),
        options={"lyapunov": {"tau": 1.0, "k": k}},
    )
    ds = cf.run(sc)
    alone = sample_trajectories(sc)
    early = ds.time.values <= 8.0
    for v in ("x", "y", "theta"):
        np.testing.assert_allclose(
            ds[v].values[:, early],
            alone[v].values[:, early],
            rtol=0,
            atol=1e-9,
            err_msg=f"{v}: samples of the variational run",
        )
    assert np.all(ds.status.values == "ok")
    lam = cf.lyapunov_spectrum(sc, tau=1.0, k=k)
    np.testing.assert_allclose(ds.lyapunov_exponents.values, lam.exponents, rtol=0, atol=1e-10)


@pytest.mark.parametrize("gamma, eps", [(1.0, 0.0), (1.4, 0.0), (1.08, 0.5), (0.9, -0.3)])
@pytest.mark.parametrize("tol", [1e-8, 1e-12])
def test_tangent_field_matches_var_ode_sys(rng, gamma, eps, tol):
    """The closed-form tangent map J v (derived parameters) against heyoka's own var_ode_sys,
    at random states and at the sinc's removable points, (1) of the same model's plain field:
    J v is the Jacobian of the field that is integrated (its sinc' near 0 is the derivative of
    the branch polynomial), to rounding; (2) of a tol-1e-14 model's field (wide sinc branch,
    accurate to rounding). Narrow branch (tol >= 1e-8): the field's sinc truncation is 3e-14
    (x12 on thetadot); its derivative's, 2.2e-12, enters J v as 12 val sinc'(w) dw with
    |val| <= |C| = 1/(2 pi gamma), |dw| <= pi gamma |v_theta| / sqrt 2 (one pair at a time
    near w = 0): <= 1.5e-12 of |J v| here, 3e-12 bounds it; wide branch: rounding, 1e-13."""
    import heyoka as hy

    from chaosfil.rigid_model import variational_system

    def jacobian(model):
        v, e = model.heyoka_field()
        vs = variational_system(v, e, k=1)
        return hy.cfunc([x for _, x in vs], [x for x, _ in vs])

    flow = CellularFlow(gamma, eps=eps)
    model = rigid_model(flow, "closed", None, tol)
    tf = model.tangent_field()
    mine = hy.cfunc([*tf.exprs, *tf.jv], [*tf.variables, *tf.tangent])
    z = _states(rng, 2000)
    inputs = np.concatenate([z.T, rng.standard_normal((3, z.shape[0]))])
    n = z.shape[0]
    p_ref = np.repeat(flow.param_values[:, None], n, axis=1)
    p = np.concatenate([flow.param_values, model.tangent_pars(flow.param_values)])
    b = mine(inputs, pars=np.repeat(p[:, None], n, axis=1))
    assert len(tf.derived) > 0, "parameter-only factors are parameters of their own"
    same = jacobian(model)(inputs, pars=p_ref)
    scale = np.abs(same[3:]).max()
    np.testing.assert_allclose(b[:3], same[:3], rtol=0, atol=1e-14 * scale, err_msg="field")
    np.testing.assert_allclose(
        b[3:], same[3:], rtol=0, atol=1e-14 * scale, err_msg=f"J v of the integrated field, {flow}"
    )
    a = jacobian(rigid_model(flow, "closed", None, 1e-14))(inputs, pars=p_ref)
    np.testing.assert_allclose(b[:3], a[:3], rtol=0, atol=5e-13, err_msg="field values")
    np.testing.assert_allclose(
        b[3:],
        a[3:],
        rtol=0,
        atol=(3e-12 if tol >= 1e-8 else 1e-13) * scale,
        err_msg=f"J v, gamma={gamma}, eps={eps}",
    )


@pytest.mark.parametrize(
    "expr", ["sin(3*x) + 0.3*cos(2*y)", "0.2*sin(x + 2*y) + 0.5*cos(3*x - y) + 0.1"]
)
@pytest.mark.parametrize("tol", [1e-7, 1e-12])
def test_tangent_field_of_other_fourier_flows(rng, expr, tol):
    """The per-pair tangent map for modes along one axis only (a = 0 or b = 0), sine modes
    (C_i != 0) and a constant mode, against heyoka's var_ode_sys of the same model's field (the
    Jacobian of the integrated field), to rounding."""
    import heyoka as hy

    from chaosfil.rigid_model import variational_system

    model = rigid_model(StreamFunction(expr, wavenumber=3.0, amplitude=1.0), "closed", None, tol)
    tf = model.tangent_field()
    mine = hy.cfunc([*tf.exprs, *tf.jv], [*tf.variables, *tf.tangent])
    v, e = model.heyoka_field()
    vs = variational_system(v, e, k=1)
    ref = hy.cfunc([x for _, x in vs], [x for x, _ in vs])
    z = _states(rng, 1000)
    inputs = np.concatenate([z.T, rng.standard_normal((3, z.shape[0]))])
    a, b = ref(inputs), mine(inputs)
    np.testing.assert_allclose(b[:3], a[:3], rtol=0, atol=1e-14 * np.abs(a[:3]).max())
    np.testing.assert_allclose(
        b[3:], a[3:], rtol=0, atol=1e-14 * np.abs(a[3:]).max(), err_msg=f"J v of {expr}"
    )


def test_tangent_pars_follow_the_flow_parameters():
    """One compiled tangent form serves every gamma: its derived parameters are evaluated from
    the parameter values given (pi gamma and 1/(2 pi gamma) and their negatives here)."""
    model = rigid_model(CellularFlow(1.0), "closed", None, 1e-8)
    for g in (0.5, 1.3):
        vals = sorted(model.tangent_pars([g]))
        k = math.pi * g
        np.testing.assert_allclose(vals, sorted([k, -k, 0.5 / k, -0.5 / k]), rtol=1e-15)
    assert rigid_model(CellularFlow(1.3), "closed", None, 1e-8) is model, "one model per structure"


@pytest.mark.parametrize("gamma", [0.3, 1.0, 1.7])
def test_cell_coordinates_are_the_scaled_field(rng, gamma):
    """The tangent system in cell coordinates (X = x / k, Y = y / k, v likewise, k = P/(2 pi),
    P = 2/gamma the lattice period) is the physical one under the linear change of variables
    S = diag(1/k, 1/k, 1): F_cell(S Z) = S F(Z) and J_cell(S Z) S v = S J(Z) v, to rounding
    (the cell form multiplies by pi^2 gamma^2 where the physical one multiplies by pi gamma
    twice); one model serves every gamma (k and the row weights are derived parameters)."""
    import heyoka as hy

    from chaosfil.rigid_model import cell_scale

    flow = CellularFlow(gamma)
    model = rigid_model(CellularFlow(1.0), "closed", None, 1e-7)
    k = cell_scale(flow)
    assert k == pytest.approx(1.0 / (math.pi * gamma), rel=1e-15)
    out = []
    for cell in (False, True):
        tf = model.tangent_field(cell)
        f = hy.cfunc([*tf.exprs, *tf.jv], [*tf.variables, *tf.tangent])
        p = np.concatenate([flow.param_values, model.tangent_pars(flow.param_values, cell)])
        out.append((f, p))
    z = _states(rng, 1000)
    phys = np.concatenate([z.T, rng.standard_normal((3, z.shape[0]))])
    scaled = phys.copy()
    scaled[[0, 1, 3, 4]] /= k
    n = z.shape[0]
    a = out[0][0](phys, pars=np.repeat(out[0][1][:, None], n, axis=1))
    b = out[1][0](scaled, pars=np.repeat(out[1][1][:, None], n, axis=1))
    b[[0, 1, 3, 4]] *= k  # back to physical units
    for rows, what in (([0, 1, 2], "field"), ([3, 4, 5], "J v")):
        np.testing.assert_allclose(
            b[rows], a[rows], rtol=0, atol=1e-14 * np.abs(a[rows]).max(), err_msg=what
        )


def test_has_cell_form_is_the_rule_tangent_field_applies():
    """has_cell_form is True exactly where tangent_field(cell=True) builds a system."""
    for model in (
        rigid_model(CellularFlow(1.0), "closed", None, 1e-7),
        rigid_model(CellularFlow(1.0, eps=0.3), "closed", None, 1e-7),
        rigid_model(CellularFlow(1.0), "quadrature", None, 1e-7),
    ):
        try:
            model.tangent_field(cell=True)
            built = True
        except ValueError:
            built = False
        assert model.has_cell_form == built
    assert rigid_model(CellularFlow(1.0), "closed", None, 1e-7).has_cell_form


def test_cell_coordinates_need_a_known_period():
    """The perturbed flow has no known lattice period and the quadrature form no cell
    variant: asking for either is a clear error, not a silently wrong system."""
    with pytest.raises(ValueError, match="lattice period"):
        rigid_model(CellularFlow(1.0, eps=0.3), "closed", None, 1e-7).tangent_field(cell=True)
    with pytest.raises(ValueError, match="lattice period"):
        rigid_model(CellularFlow(1.0), "quadrature", None, 1e-7).tangent_field(cell=True)


@pytest.mark.parametrize("tol", [1e-7, 1e-12])
def test_sinc_pair_within_its_truncation_bounds(tol):
    """sinc and sinc' as the tangent builds them (_safe_sinc_pair) against 30-digit mpmath, on
    and off the Taylor branch: within the truncation bounds of _SINC_BRANCHES (narrow branch,
    z^2 < 1e-2: z^8/9! and 8 |z|^7/9! for sinc'; wide, z^2 < 1: z^24/25!, 26 |z|^25/27!) plus
    rounding."""
    import heyoka as hy
    import mpmath

    from chaosfil.rigid_model import _safe_sinc_pair

    z = hy.make_vars("z")
    s, ds = _safe_sinc_pair(z, tol)
    fn = hy.cfunc([s, ds], [z])
    r2 = 1e-2 if tol >= 1e-8 else 1.0
    zs = np.concatenate([np.linspace(0.0, 1.2 * math.sqrt(r2), 401), [1e-300, 1e-8, 2.2, -0.07]])
    got = fn(zs[None, :])
    with mpmath.workdps(30):
        want_s = [1.0 if v == 0 else float(mpmath.sin(v) / v) for v in zs]
        want_ds = [0.0 if v == 0 else float((mpmath.cos(v) - mpmath.sin(v) / v) / v) for v in zs]
    a = np.abs(zs)
    near = a * a < r2
    if tol >= 1e-8:
        bound_s, bound_ds = a**8 / math.factorial(9), 8 * a**7 / math.factorial(9)
    else:
        bound_s, bound_ds = a**24 / math.factorial(25), 26 * a**25 / math.factorial(27)
    # rounding: 1e-15; off the branch (cos z - sinc z)/z also divides their rounding by z
    off = np.where(near, 0.0, 1e-15 / np.maximum(a, 1e-300))
    np.testing.assert_array_less(np.abs(got[0] - want_s), np.where(near, bound_s, 0.0) + 1e-15)
    np.testing.assert_array_less(
        np.abs(got[1] - want_ds), np.where(near, bound_ds, 0.0) + 1e-15 + off
    )
    # the bounds are tight: the narrow branch's sinc' error at its edge is most of 2.2e-12
    if tol >= 1e-8:
        edge = near & (a > 0.099)
        assert np.abs(got[1] - want_ds)[edge].max() > 0.5 * 8 * 0.099**7 / math.factorial(9)
