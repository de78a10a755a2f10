"""Tests of chaosfil.chaos.lyapunov: analytic values, invariants and published values.

Sorted as in pynamicalsys: exact analytic exponents (linear systems), invariants (sum of the
spectrum = time-averaged divergence, the zero exponent of an autonomous flow, finiteness through
the closed form's removable singularity), published values (Lorenz), and input validation.
"""

from __future__ import annotations

import math

import heyoka as hy
import numpy as np
import pytest
import scipy.linalg

from chaosfil import (
    ODE,
    CellularFlow,
    RandomIC,
    Rigid,
    RigidFilament,
    Scene,
    read_netcdf,
    write_netcdf,
)
from chaosfil.chaos.lyapunov import LyapunovResult, lyapunov_dataset, lyapunov_spectrum

# A block upper-triangular matrix: a scaled rotation (0.3 +- 2i) coupled non-normally to a
# contracting direction (-0.8). Its tangent map e^{At} stays block upper triangular with an
# orthogonal-times-scalar top block, so the QR of e^{At} Q (Q block diagonal) has
# R_11 = R_22 = e^{0.3 t}, R_33 = e^{-0.8 t} for every interval: the finite-time exponents are
# exact (no 1/T bias) and only integration error is left.
A = np.array([[0.3, -2.0, 0.5], [2.0, 0.3, 0.7], [0.0, 0.0, -0.8]])
A_EXPONENTS = np.array([0.3, 0.3, -0.8])


def linear_system() -> list[tuple[object, object]]:
    v = hy.make_vars("x", "y", "z")
    return [(v[i], sum(float(A[i, j]) * v[j] for j in range(3))) for i in range(3)]


class LinearStandIn:
    """A pure-numpy TangentIntegrator for Z' = A Z (exact matrix exponential): checks the
    algorithm independently of heyoka (ChaosTools' habit of test stand-ins)."""

    dimension, n_deviations = 3, 3

    def reinit(self, u0: np.ndarray) -> None:
        self.n = u0.shape[0]
        self.m = np.broadcast_to(np.eye(3), (self.n, 3, 3)).copy()

    def step(self, dt: float) -> None:
        self.m = scipy.linalg.expm(A * dt) @ self.m
        self._div = getattr(self, "_div", 0.0) + np.trace(A) * dt

    def deviations(self) -> np.ndarray:
        return self.m.copy()

    def set_deviations(self, q: np.ndarray) -> None:
        self.m = np.array(q)

    def pop_div(self) -> np.ndarray:
        d, self._div = getattr(self, "_div", 0.0), 0.0
        return np.full(self.n, d)

    def status(self) -> np.ndarray:
        return np.full(self.n, "ok")


def rigid_scene(
    gamma: float = 1.0,
    t_end: float = 200.0,
    tol: float = 1e-10,
    method: str = "auto",
    ic: object = None,
) -> Scene:
    W = 1.0 / gamma
    ic = (0.1 * W, 0.1 * W, math.pi / 6) if ic is None else ic
    return Scene(
        CellularFlow(gamma),
        filament=Rigid(method=method),
        ic=ic,
        t_end=t_end,
        tol=tol,
        observe=("lyapunov",),
    )


# ------------------------------------------------------------------------- analytic values
@pytest.mark.parametrize("kind", ["heyoka-scalar", "heyoka-batch-threads", "numpy-stand-in"])
def test_linear_system_exact_exponents(kind: str) -> None:
    # tolerance 1e-8: the estimates are exact per interval (see A), heyoka at tol 1e-12 over
    # 40 intervals leaves ~1e-11; expm is exact to ~1e-15.
    system = {
        "heyoka-scalar": linear_system(),
        "heyoka-batch-threads": linear_system(),
        "numpy-stand-in": LinearStandIn(),
    }[kind]
    ic = np.zeros(3) if kind == "heyoka-scalar" else np.zeros((5, 3))
    res = lyapunov_spectrum(system, ic, t_end=20.0, tau=0.5)
    expo = np.atleast_2d(res.exponents)
    np.testing.assert_allclose(
        expo,
        np.broadcast_to(A_EXPONENTS, expo.shape),
        rtol=0,
        atol=1e-8,
        err_msg=f"{kind}: exponents of Z' = A Z",
    )
    np.testing.assert_allclose(
        res.div_mean, np.trace(A), atol=1e-8, err_msg=f"{kind}: div_mean must be tr A"
    )
    assert res.history.shape[-2:] == (40, 3), f"{kind}: history rows = n_tau, {res.history.shape}"
    np.testing.assert_allclose(res.times, 0.5 * np.arange(1, 41), err_msg="averaging times")
    if ic.ndim == 2:
        np.testing.assert_allclose(res.mean, A_EXPONENTS, atol=1e-8, err_msg="ensemble mean")
        assert res.stderr.shape == (3,), "stderr per exponent"


def test_linear_first_k_exponents_only() -> None:
    # k tangent vectors: the first k of the spectrum (0.3, 0.3 | -0.8), same 1e-8 argument
    for k in (1, 2):
        res = lyapunov_spectrum(linear_system(), np.zeros(3), 10.0, tau=0.5, k=k)
        np.testing.assert_allclose(
            res.exponents, A_EXPONENTS[:k], atol=1e-8, err_msg=f"first {k} exponents"
        )


def test_transient_and_history_decimation() -> None:
    res = lyapunov_spectrum(
        linear_system(), np.zeros(3), 20.0, tau=0.5, t_transient=5.0, n_history=7
    )
    assert res.n_tau == 30, f"(t_end - t_transient)/tau = 30 intervals, got {res.n_tau}"
    assert res.history.shape == (7, 3) and res.times[-1] == pytest.approx(15.0), (
        "decimated history keeps the last instant"
    )
    np.testing.assert_allclose(res.exponents, A_EXPONENTS, atol=1e-8, err_msg="with transient")


def test_without_div_variable() -> None:
    res = lyapunov_spectrum(linear_system(), np.zeros(3), 10.0, tau=0.5, div=False)
    np.testing.assert_allclose(res.exponents, A_EXPONENTS, atol=1e-8, err_msg="div=False")
    assert np.isnan(res.div_mean), "div_mean is NaN when div F is not integrated"


# ------------------------------------------------------------------------ published values
def test_lorenz_published_spectrum() -> None:
    # Lorenz (10, 28, 8/3): 0.9056, 0, -14.5723 (Sprott, Chaos and Time-Series Analysis, 2003).
    # One trajectory over T = 1000: the finite-time spread of lambda_1 between initial
    # conditions is ~0.5% (measured over 5 ICs), inside the 2% asked for; the zero exponent's
    # finite-time bias is O(1/T) ~ 1e-3, so |lambda_2| < 0.02 (2% of lambda_1 rounded up).
    lor = [
        (hy.expression("x"), 10.0 * (hy.expression("y") - hy.expression("x"))),
        (hy.expression("y"), hy.expression("x") * (28.0 - hy.expression("z")) - hy.expression("y")),
        (
            hy.expression("z"),
            hy.expression("x") * hy.expression("y") - 8.0 / 3.0 * hy.expression("z"),
        ),
    ]
    res = lyapunov_spectrum(lor, [1.0, 1.0, 20.0], 1010.0, tau=0.5, t_transient=10.0, tol=1e-10)
    l1, l2, l3 = res.exponents
    assert l1 == pytest.approx(0.9056, rel=0.02), f"lambda_1 = {l1}"
    assert abs(l2) < 0.02, f"lambda_2 = {l2} should vanish"
    assert l3 == pytest.approx(-14.5723, rel=0.02), f"lambda_3 = {l3}"
    # div F = -(10 + 1 + 8/3) exactly; the spectrum sums to it up to integration error
    assert res.exponents.sum() == pytest.approx(-41.0 / 3.0, abs=1e-8), "sum = div F"


# ------------------------------------------------------------------------------ invariants
def test_rigid_sum_equals_div_mean() -> None:
    # Liouville: sum log R_ii over an interval = integral of div F, computed independently as
    # an extra ODE variable; both to heyoka's tol 1e-10 per step, so 1e-6 is a loose bound.
    res = lyapunov_spectrum(rigid_scene(1.0, t_end=200.0), tau=0.25)
    assert res.success, res.status
    s, dm = res.exponents.sum(axis=1), res.div_mean
    np.testing.assert_allclose(s, dm, rtol=0, atol=1e-6, err_msg="sum of exponents vs div_mean")
    assert dm[0] < 0, f"phase-space contraction in the chaotic sea expected, div_mean={dm}"
    assert res.exponents[0, 0] > 0.1, f"gamma = 1 is chaotic: lambda_1 = {res.exponents[0, 0]}"


@pytest.mark.slow
def test_rigid_zero_exponent_T5000() -> None:
    # The flow direction F(Z) is neutral; its finite-time estimate is
    # log(|F(Z_T)|/|F(Z_0)|)/T + O(1/T) angle terms, bounded by C/T with C = O(1-10):
    # |lambda_2| < 5e-3 at T = 5000.
    res = lyapunov_spectrum(rigid_scene(1.0, t_end=5000.0, tol=1e-10), tau=1.0)
    assert res.success, res.status
    l2 = res.exponents[0, 1]
    assert abs(l2) < 5e-3, f"zero exponent lambda_2 = {l2} at T = 5000"
    np.testing.assert_allclose(
        res.exponents.sum(), res.div_mean[0], atol=1e-6, err_msg="sum = div_mean at T = 5000"
    )


def test_closed_form_through_theta_pi_4_stays_finite() -> None:
    # theta = pi/4 exactly makes the sinc argument k(cos - sin)/2 zero: the closed form's
    # removable singularity. The variational equations must stay finite there and agree with
    # Gauss–Legendre quadrature (exact to rounding with 16 nodes at gamma = 1): over T = 4 the
    # tangent map grows by < e^2, so both paths agree to ~1e-8 (tolerance 1e-12).
    ics = np.array([[0.1, 0.2, math.pi / 4], [0.0, 0.0, math.pi / 4], [0.3, -0.1, 5 * math.pi / 4]])
    out = {}
    for method in ("closed", "quadrature"):
        sc = rigid_scene(1.0, t_end=4.0, tol=1e-12, method=method, ic=ics)
        res = lyapunov_spectrum(sc, tau=0.5)
        assert res.success and np.all(np.isfinite(res.history)), f"{method}: {res.status}"
        out[method] = res
    np.testing.assert_allclose(
        out["closed"].history,
        out["quadrature"].history,
        atol=1e-7,
        err_msg="closed form vs quadrature through theta = pi/4",
    )


def test_ensemble_batch_matches_scalar_early() -> None:
    # Same IC through the scalar integrator and a SIMD lane: equal to ~1e-12 at T = 10, before
    # chaos (lambda_1 ~ 0.4) amplifies rounding differences (e^4 ~ 55).
    sc = rigid_scene(1.0, t_end=10.0)
    z0 = np.array([[0.1, 0.1, math.pi / 6], [0.2, -0.3, 1.0], [0.4, 0.1, 2.0]])
    ens = lyapunov_spectrum(sc, z0, tau=0.5)
    one = lyapunov_spectrum(sc, z0[1], tau=0.5)
    np.testing.assert_allclose(
        ens.exponents[1], one.exponents, atol=1e-8, err_msg="batch lane vs scalar integrator"
    )
    assert one.exponents.shape == (3,) and ens.exponents.shape == (3, 3), "layouts"
    assert isinstance(ens, LyapunovResult) and ens.mean.shape == (3,)


@pytest.mark.parametrize("gamma", [1.0, 1.6])
def test_k1_linear_tangent_matches_qr_and_normalised_early(gamma: float) -> None:
    # k = 1 runs [Z, v] with the forward-mode tangent map, renormalised between chunks; the
    # previous normalised-tangent form and Benettin's QR every tau give the same running
    # lambda_1 before chaos separates the three step sequences (T = 12, growth < e^9 x 1e-12).
    sc = rigid_scene(gamma, t_end=12.0, tol=1e-12, ic=RandomIC(6, seed=2))
    out = {}
    for form, tangent in (("linear", "auto"), ("normalised", "normalised"), ("qr", "qr")):
        out[form] = lyapunov_spectrum(sc, tau=0.5, k=1, div=True, tangent=tangent)
        assert out[form].success, out[form].status
    for other in ("normalised", "qr"):
        np.testing.assert_allclose(
            out["linear"].history,
            out[other].history,
            rtol=0,
            atol=1e-7,
            err_msg=f"running lambda_1, linear tangent vs {other}",
        )
        np.testing.assert_allclose(
            out["linear"].div_mean, out[other].div_mean, atol=1e-9, err_msg="div_mean"
        )


@pytest.mark.parametrize("gamma", [0.7, 1.4])
def test_k3_linear_tangent_matches_variational_early(gamma: float) -> None:
    # k = 3 on the linear tangent system [Z, M' = J M] with the closed-form J (the default)
    # against heyoka's var_ode_sys, both with a QR every tau: the same running spectrum and
    # div_mean before chaos separates the two step sequences (T = 12, tol 1e-12).
    sc = rigid_scene(gamma, t_end=12.0, tol=1e-12, ic=RandomIC(6, seed=4))
    out = {t: lyapunov_spectrum(sc, tau=0.25, div=True, tangent=t) for t in ("auto", "qr")}
    assert all(r.success for r in out.values())
    np.testing.assert_allclose(
        out["auto"].history, out["qr"].history, rtol=0, atol=1e-8, err_msg="running spectrum"
    )
    np.testing.assert_allclose(out["auto"].div_mean, out["qr"].div_mean, rtol=0, atol=1e-10)
    assert not np.array_equal(out["auto"].history, out["qr"].history), "one path twice"
    ds = lyapunov_dataset(sc, tau=0.25, t_transient=0.0)
    assert "linear tangent system" in ds.attrs["lyapunov_tangent"], ds.attrs["lyapunov_tangent"]


def test_ode_linear_tangent_is_the_variational_system() -> None:
    # an ODE has no closed-form J of its own: "linear" (the default for k > 1) integrates
    # heyoka's variational system, the numbers of "qr" bit for bit
    lorenz = ODE(
        {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
        params={"sigma": 10.0, "rho": 28.0, "beta": 8 / 3},
    )
    ic = np.array([[1.0, 1.0, 1.0], [0.5, -1.0, 20.0], [2.0, 3.0, 4.0]])
    a = lyapunov_spectrum(lorenz, ic, 50.0, tangent="qr")
    b = lyapunov_spectrum(lorenz, ic, 50.0)
    np.testing.assert_array_equal(a.history, b.history)


def test_per_member_parameters() -> None:
    # per-member values run each member at its own parameters (the ODE's rho); for the
    # filament, values that keep the lattice period give the shared run's numbers bit for
    # bit, and values that change it are refused (the reductions between intervals use one
    # period)
    lorenz = ODE(
        {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
        params={"sigma": 10.0, "rho": 28.0, "beta": 8 / 3},
    )
    ic = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0]])
    both = lyapunov_spectrum(lorenz, ic, 5.0, pars=[[10.0, 28.0, 8 / 3], [10.0, 24.0, 8 / 3]])
    for i, rho in enumerate((28.0, 24.0)):
        one = lyapunov_spectrum(lorenz.with_params(rho=rho), ic, 5.0)
        np.testing.assert_allclose(both.history[i], one.history[0], rtol=0, atol=1e-9)
    fil = RigidFilament(CellularFlow(1.0))
    z0 = np.array([[0.1, 0.1, 0.5], [0.2, -0.3, 1.0]])
    for k in (1, 3):
        shared = lyapunov_spectrum(fil, z0, 20.0, k=k, tol=1e-8)
        each = lyapunov_spectrum(fil, z0, 20.0, k=k, tol=1e-8, pars=[[1.0], [1.0]])
        np.testing.assert_array_equal(each.history, shared.history)
        with pytest.raises(ValueError, match="lattice period 2; .*gamma.*1.2.* gives 1.66667"):
            lyapunov_spectrum(fil, z0, 20.0, k=k, tol=1e-8, pars=[[1.0], [1.2]])


@pytest.mark.parametrize("gamma", [0.5, 1.0, 1.6])
def test_k1_cell_coordinates_match_physical_early(gamma: float) -> None:
    # The unperturbed flow's k = 1 path runs in cell coordinates (x, y kept in one cell by
    # heyoka's angle reducer, |v| measured in physical units, chunks to e^12 of growth): its
    # running lambda_1 and div_mean follow the physical-coordinate path at tol 1e-12 before
    # chaos separates the two step sequences (T = 12); the two differ (another path).
    sc = rigid_scene(gamma, t_end=12.0, tol=1e-12, ic=RandomIC(6, seed=5))
    out = {}
    for cell in (True, False):
        tangent = "cell" if cell else "linear"
        out[cell] = lyapunov_spectrum(sc, tau=0.5, k=1, div=True, tangent=tangent)
        assert out[cell].success, out[cell].status
    np.testing.assert_allclose(
        out[True].history, out[False].history, rtol=0, atol=1e-8, err_msg="running lambda_1"
    )
    np.testing.assert_allclose(out[True].div_mean, out[False].div_mean, rtol=0, atol=1e-9)
    assert not np.array_equal(out[True].history, out[False].history), "one path twice"


def test_k1_linear_tangent_statistics_match_normalised() -> None:
    # After chaos has decorrelated the two integrations (T = 300, lambda_1 T ~ 100), per-IC
    # finite-time exponents are two draws of one distribution: the paired mean difference
    # must lie within 4 standard errors of the paired differences (same ICs).
    sc = rigid_scene(1.0, t_end=300.0, tol=1e-8, ic=RandomIC(48, seed=4))
    res = {}
    for form, tangent in (("linear", "auto"), ("normalised", "normalised")):
        res[form] = lyapunov_spectrum(sc, tau=1.0, k=1, div=False, n_history=1, tangent=tangent)
    d = res["linear"].exponents[:, 0] - res["normalised"].exponents[:, 0]
    se = d.std(ddof=1) / math.sqrt(d.size)
    assert abs(d.mean()) < 4 * se, f"mean difference {d.mean():.4f} vs paired s.e. {se:.4f}"
    assert 0.25 < res["linear"].mean[0] < 0.5, f"lambda_1(gamma=1) = {res['linear'].mean[0]}"


def test_fig3a_tolerance_early_matches_tight_qr() -> None:
    # Fig. 3a runs lambda_1 at TOL_FIG3A (a lower Taylor order than 1e-8, the same steps):
    # before chaos separates the step sequences, its running lambda_1 must follow Benettin's QR
    # at tol 1e-12 (second method, tight tolerance). Local truncation <~ 1e-7 per step,
    # ~130 steps, grown like e^(lambda t) ~ e^4.4 by T = 12: ~1e-4 in log|v|, ~1e-5 in
    # log|v|/t (measured 5e-5 at worst at tol 1e-6); bound 5e-4, 100x below the per-IC spread.
    from chaosfil.reproduce.lyapunov import TOL_FIG3A

    ic = RandomIC(8, seed=2)
    ref = lyapunov_spectrum(
        rigid_scene(1.0, 12.0, 1e-12, ic=ic), tau=0.5, k=1, div=False, tangent="qr"
    )
    res = lyapunov_spectrum(rigid_scene(1.0, 12.0, TOL_FIG3A, ic=ic), tau=0.5, k=1, div=False)
    assert res.success and ref.success, (res.status, ref.status)
    np.testing.assert_allclose(
        res.history,
        ref.history,
        rtol=0,
        atol=5e-4,
        err_msg=f"running lambda_1 at tol {TOL_FIG3A:g} vs QR at tol 1e-12",
    )


def _paired_lambda1(gamma: float, t_end: float, ic: RandomIC, tol: float, ref: float):
    """Mean and standard error of the per-IC lambda_1 differences (``tol`` minus ``ref``) on
    the same ICs (k = 1, tau = 1)."""
    exps = [
        lyapunov_spectrum(
            rigid_scene(gamma, t_end, t, ic=ic), tau=1.0, k=1, div=False, n_history=1
        ).exponents[:, 0]
        for t in (tol, ref)
    ]
    d = exps[0] - exps[1]
    return float(d.mean()), float(d.std(ddof=1) / math.sqrt(d.size))


@pytest.mark.parametrize("gamma", [1.0, 1.4])
def test_fig3a_tolerance_statistics_match_tol_1e8(gamma: float) -> None:
    # After chaos has decorrelated the integrations (T = 300), per-IC finite-time exponents at
    # TOL_FIG3A and at the former 1e-8 are two draws of one distribution: the paired mean
    # difference must lie within 4 standard errors of the paired differences (same ICs).
    # gamma = 1.4 has no islands and a narrow spread, so the check is the most sensitive there.
    from chaosfil.reproduce.lyapunov import TOL_FIG3A

    mean, se = _paired_lambda1(gamma, 300.0, RandomIC(48, seed=4), TOL_FIG3A, 1e-8)
    assert abs(mean) < 4 * se, f"mean difference {mean:.4f} vs paired s.e. {se:.4f}"


@pytest.mark.slow
def test_fig3a_tolerance_at_the_regular_end() -> None:
    # gamma = 0.5, the most regular point of Fig. 3a: thin chaotic layers between islands, and
    # a tolerance's errors over 2e5 steps can keep trajectories out of them. At full T = 2e4,
    # 100 ICs, lambda_1 at TOL_FIG3A must match tol 1e-10 on the same ICs within 4 paired
    # standard errors (measured at 400 ICs: -0.0009 +- 0.0012 at 1e-7; tol 1e-6 gives
    # -0.021 +- 0.001, 16 s.e., so this check fails for it).
    from chaosfil.reproduce.lyapunov import TOL_FIG3A

    mean, se = _paired_lambda1(0.5, 2e4, RandomIC(100, seed=0), TOL_FIG3A, 1e-10)
    assert abs(mean) < 4 * se, f"mean difference {mean:.4f} vs paired s.e. {se:.4f}"


@pytest.mark.slow
def test_rigid_T1e5_no_overflow() -> None:
    # 1e5 intervals: deviations renormalised every tau, theta and x, y reduced, so nothing
    # grows; the sum rule holds over the whole run.
    res = lyapunov_spectrum(rigid_scene(1.4, t_end=1e5, tol=1e-10), tau=1.0, n_history=100)
    assert res.success and np.all(np.isfinite(res.history)), res.status
    assert res.exponents[0, 0] > 0.3, f"gamma = 1.4 strongly chaotic, got {res.exponents}"
    assert abs(res.exponents[0, 1]) < 1e-3, f"zero exponent at T = 1e5: {res.exponents[0, 1]}"
    np.testing.assert_allclose(
        res.exponents.sum(), res.div_mean[0], atol=1e-6, err_msg="sum = div_mean at T = 1e5"
    )


# --------------------------------------------------------------------------------- dataset
def test_dataset_schema_and_netcdf_round_trip(tmp_path) -> None:
    sc = Scene(
        CellularFlow(1.0), ic=RandomIC(n=3, seed=1), t_end=20.0, tol=1e-8, observe=("lyapunov",)
    )
    ds = lyapunov_dataset(sc, tau=0.5)
    assert ds["lyapunov_exponents"].dims == ("member", "exponent")
    assert ds["lyapunov_history"].dims == ("member", "tau_time", "exponent")
    assert ds["div_mean"].dims == ("member",)
    assert ds["tau_time"].attrs["units"] == "L/U0" and ds["div_mean"].attrs["units"] == "U0/L"
    assert ds.attrs["lyapunov_tau"] == 0.5 and ds.attrs["lyapunov_n_tau"] == 40
    back = read_netcdf(write_netcdf(ds, tmp_path / "ly.nc"))
    np.testing.assert_array_equal(
        back["lyapunov_exponents"].values,
        ds["lyapunov_exponents"].values,
        err_msg="netCDF round trip",
    )


# --------------------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"tau": 0.0}, "tau"),
        ({"tau": -1.0}, "tau"),
        ({"t_end": 0.5, "tau": 1.0}, "t_end"),
        ({"t_end": 1.0, "tau": 1.0}, "t_end"),
        ({"t_transient": -1.0}, "t_transient"),
        ({"ic": np.zeros((2, 4))}, "ic"),
        ({"ic": np.zeros((3, 3, 1))}, "ic"),
        ({"ic": [np.nan, 0.0, 0.0]}, "ic"),
        ({"k": 4}, "k"),
        ({"tol": 0.1}, "tol"),
    ],
)
def test_bad_input_names_parameter(kwargs: dict, match: str) -> None:
    base = {"ic": np.zeros(3), "t_end": 10.0, "tau": 0.5}
    base.update(kwargs)
    with pytest.raises(ValueError, match=match):
        lyapunov_spectrum(linear_system(), **base)


def test_not_a_system() -> None:
    with pytest.raises(ValueError, match="system"):
        lyapunov_spectrum(42, np.zeros(3), 10.0)


def test_failed_member_is_reported_not_raised() -> None:
    # x' = x^2 blows up at t = 1/x0 for x0 > 0; the other members (x0 < 0) decay like
    # -1/(t - 1/x0). The failing lane shares a SIMD batch with the healthy ones.
    x, y = hy.make_vars("x", "y")
    sys = [(x, x * x), (y, -1.0 * y)]
    ic = np.array([[1.0, 1.0], [-1.0, 1.0], [-2.0, 1.0]])
    res = lyapunov_spectrum(sys, ic, 3.0, tau=0.5, tol=1e-10)
    assert res.status[0].startswith("failed") and not res.success, res.status
    assert np.all(np.isnan(res.exponents[0])), "failed member -> NaN"
    assert np.all(res.status[1:] == "ok"), res.status
    np.testing.assert_allclose(res.exponents[1:, 1], -1.0, atol=1e-9, err_msg="y' = -y")
    np.testing.assert_allclose(
        res.mean, np.nanmean(res.exponents[1:], axis=0), err_msg="mean over healthy members"
    )


def test_run_observable_lyapunov() -> None:
    # chaosfil.run dispatches "lyapunov" to chaosfil.chaos.lyapunov_dataset (package __init__
    # owned by the chaos package); only the variational system is built.
    from chaosfil import run

    sc = Scene(
        CellularFlow(1.4),
        ic=RandomIC(2, seed=5),
        t_end=10.0,
        tol=1e-8,
        observe=("lyapunov",),
        options={"lyapunov": {"tau": 0.5}},
    )
    ds = run(sc)
    assert "lyapunov_exponents" in ds and "x" not in ds, "only the observed quantity"
    assert ds.attrs["lyapunov_tau"] == 0.5


# ------------------------------------------------------------- one integration for all
@pytest.mark.parametrize(
    ("k", "observe"),
    [
        (1, ("trajectory", "poincare", "lyapunov")),
        (3, ("trajectory", "poincare", "lyapunov")),
        (1, ("poincare", "lyapunov")),
    ],
)
def test_run_integrates_once_for_samples_section_and_spectrum(monkeypatch, k, observe) -> None:
    """run() on a scene observing a section and a spectrum (and samples) propagates once (a
    spy on the engine), and each observable equals its separate computation before chaos
    separates the step sequences (alone, k = 1 runs in cell coordinates and a section's calls
    end elsewhere, so rounding differs: t <= 6, tol 1e-10, growth ~e^3): the running spectrum
    and the crossings; the final exponents at T = 40 differ only by that amplified rounding
    (measured <= 3e-7; bound 1e-4). Every crossing, over the whole run and across the
    pass's lattice reductions of x, y (chunks of 10), lies on the run's own sampled
    trajectory (|U| <= 1, so within dt_sample of the samples around it; a missed shift is off
    by 2W = 2)."""
    import chaosfil as cf
    from chaosfil.engine import Engine

    opts = {"lyapunov": {"k": k, "tau": 0.5}}
    sc = Scene(
        CellularFlow(1.0),
        ic=RandomIC(5, seed=3),
        t_end=40.0,
        dt_sample=0.05,
        tol=1e-10,
        observe=observe,
        options=opts,
    )
    calls = []
    real_run = Engine.run

    def spy(self, *a, **kw):
        calls.append(type(a[1]).__name__)
        return real_run(self, *a, **kw)

    monkeypatch.setattr(Engine, "run", spy)
    ds = cf.run(sc)
    assert len(calls) == 1, f"one integration for all observables, got {calls}"
    monkeypatch.setattr(Engine, "run", real_run)

    alone = lyapunov_spectrum(sc, k=k, tau=0.5)
    early = ds.tau_time.values <= 6.0
    np.testing.assert_allclose(
        ds.lyapunov_history.values[:, early],
        alone.history[:, early],
        rtol=0,
        atol=1e-8,
        err_msg="running spectrum, t <= 6",
    )
    np.testing.assert_allclose(
        ds.lyapunov_exponents.values, alone.exponents, rtol=0, atol=1e-4, err_msg="spectrum"
    )
    sec = cf.poincare_section(sc)
    e1, e2 = ds.section_t.values <= 6.0, sec.t.values <= 6.0
    assert e1.sum() == e2.sum() > 5, "the same early crossings"
    for v in ("t", "x", "y", "theta"):
        np.testing.assert_allclose(
            ds[f"section_{v}"].values[e1],
            sec[v].values[e2],
            rtol=0,
            atol=1e-8,
            err_msg=f"early crossings, {v}",
        )
    assert ds.sizes["crossing"] > 40 and ds.section_t.values.max() > 20, "crossings after t = 10"
    if "trajectory" not in observe:
        assert "x" not in ds, "no samples stored when none are observed"
        return
    for i in range(ds.sizes["member"]):
        sel = ds.crossing_member.values == i
        t_c = ds.section_t.values[sel]
        j = np.searchsorted(ds.time.values, t_c)
        for v in ("x", "y"):
            c = ds[f"section_{v}"].values[sel]
            lo, hi = ds[v].values[i, j - 1], ds[v].values[i, j]
            assert np.all(np.abs(c - lo) <= 0.05 + 1e-9) and np.all(
                np.abs(c - hi) <= 0.05 + 1e-9
            ), f"member {i}: crossing {v} off its own trajectory"


def test_compact_mode_by_default_only_for_a_field_that_compiles_slowly():
    import chaosfil as cf
    from chaosfil.chaos.lyapunov import lyapunov_part

    lorenz = cf.ODE(
        {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
        params={"sigma": 10.0, "rho": 28.0, "beta": 8 / 3},
    )
    assert not lorenz.model(1e-12).compiles_slowly
    assert not lyapunov_part(lorenz, [1.0, 1.0, 20.0], t_end=10.0).compact
    filament = cf.RigidFilament(cf.CellularFlow(1.0))
    assert lyapunov_part(filament, [0.1, 0.2, 0.3], t_end=10.0).compact
    assert not lyapunov_part(filament, [0.1, 0.2, 0.3], t_end=10.0, compact_mode=False).compact
    # the two modes are the same arithmetic up to rounding (grown by the chaos over T = 5)
    a = cf.lyapunov_spectrum(lorenz, [1.0, 1.0, 20.0], t_end=5.0, compact_mode=True)
    b = cf.lyapunov_spectrum(lorenz, [1.0, 1.0, 20.0], t_end=5.0)
    np.testing.assert_allclose(a.exponents, b.exponents, rtol=1e-8)
