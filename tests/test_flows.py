"""chaosfil.flows against hand-written formulas, finite differences and invariants.

Tolerances: the numpy oracles evaluate the same trigonometric functions in a different order,
so they agree to a few ulps of the *argument* k x (|k x| <= ~50 here, ulp ~7e-15) times the
derivative scale; we allow 1e-13 * (1 + k) for U and 1e-13 * (1 + k)^2 for grad U.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from chaosfil.flows import CellularFlow, StreamFunction

GAMMAS = [0.05, 0.3, 0.7, 1.0, 1.4, 3.0, 5.0]


def _points(rng, gamma, n=200):
    W = 1.0 / gamma
    return rng.uniform(-3 * W, 3 * W, n), rng.uniform(-3 * W, 3 * W, n)


# ------------------------------------------------------------- unperturbed flow
@pytest.mark.parametrize("gamma", GAMMAS)
def test_cellular_velocity_matches_hand_formula(rng, gamma):
    x, y = _points(rng, gamma)
    k = math.pi * gamma
    f = CellularFlow(gamma)
    # U = (dPhi/dy, -dPhi/dx) with Phi = sin(kx) sin(ky)/k
    u_ref = np.sin(k * x) * np.cos(k * y)
    v_ref = -np.cos(k * x) * np.sin(k * y)
    U = f.velocity(x, y)
    assert U.shape == (x.size, 2), f"velocity shape {U.shape}, expected {(x.size, 2)}"
    tol = 1e-13 * (1 + k)
    err = np.max(np.abs(U - np.stack([u_ref, v_ref], -1)))
    assert err <= tol, f"gamma={gamma}: |U - hand formula| = {err:.3e} > {tol:.1e}"
    phi_err = np.max(np.abs(f.phi(x, y) - np.sin(k * x) * np.sin(k * y) / k))
    assert phi_err <= tol, f"gamma={gamma}: |Phi - hand formula| = {phi_err:.3e}"


@pytest.mark.parametrize("gamma", GAMMAS)
def test_cellular_velocity_gradient_matches_hand_formula(rng, gamma):
    x, y = _points(rng, gamma)
    k = math.pi * gamma
    f = CellularFlow(gamma)
    cc, ss = np.cos(k * x) * np.cos(k * y), np.sin(k * x) * np.sin(k * y)
    ref = np.stack([k * cc, -k * ss, k * ss, -k * cc], -1).reshape(-1, 2, 2)
    G = f.velocity_gradient(x, y)
    assert G.shape == (x.size, 2, 2), f"gradient shape {G.shape}"
    err = np.max(np.abs(G - ref))
    tol = 1e-13 * (1 + k) ** 2
    assert err <= tol, f"gamma={gamma}: |grad U - hand formula| = {err:.3e} > {tol:.1e}"


@pytest.mark.parametrize("gamma", [0.3, 1.0, 3.0])
@pytest.mark.parametrize("eps", [0.0, 0.25])
def test_velocity_gradient_vs_central_differences(rng, gamma, eps):
    f = CellularFlow(gamma, eps=eps)
    x, y = _points(rng, gamma, 50)
    h = 1e-5
    num = np.empty((x.size, 2, 2))
    num[:, :, 0] = (f.velocity(x + h, y) - f.velocity(x - h, y)) / (2 * h)
    num[:, :, 1] = (f.velocity(x, y + h) - f.velocity(x, y - h)) / (2 * h)
    # truncation h^2/6 |d^3 U| <= h^2/6 kmax^3 (1 + eps) plus rounding ~ 1e-16 / h
    kmax = f.wavenumber
    tol = h**2 / 6 * kmax**3 * (1 + eps) + 1e-10
    err = np.max(np.abs(f.velocity_gradient(x, y) - num))
    assert err <= tol, f"gamma={gamma}, eps={eps}: |grad U - FD| = {err:.3e} > {tol:.1e}"
    # and U itself is the rotated gradient of Phi: U = (Phi_y, -Phi_x)
    phi_x = (f.phi(x + h, y) - f.phi(x - h, y)) / (2 * h)
    phi_y = (f.phi(x, y + h) - f.phi(x, y - h)) / (2 * h)
    tol = h**2 / 6 * kmax**2 * (1 + eps) + 1e-10
    err = np.max(np.abs(f.velocity(x, y) - np.stack([phi_y, -phi_x], -1)))
    assert err <= tol, f"gamma={gamma}, eps={eps}: |U - (Phi_y, -Phi_x)_FD| = {err:.3e}"


@pytest.mark.parametrize("gamma", GAMMAS)
@pytest.mark.parametrize("eps", [0.0, 0.4])
def test_incompressible(rng, gamma, eps):
    f = CellularFlow(gamma, eps=eps)
    x, y = _points(rng, gamma)
    G = f.velocity_gradient(x, y)
    div = G[:, 0, 0] + G[:, 1, 1]
    # u_x = Phi_xy = -v_y: the two are the same number up to rounding of one product
    tol = 1e-13 * (1 + f.wavenumber) ** 2
    assert np.max(np.abs(div)) <= tol, (
        f"gamma={gamma}, eps={eps}: max |div U| = {np.max(np.abs(div)):.3e}"
    )


# --------------------------------------------------------------- perturbed flow
@pytest.mark.parametrize("gamma", [0.5, 1.08, 2.0])
@pytest.mark.parametrize(
    "eps,xi,alpha,beta",
    [
        (0.1, 2 / 3, 0.5, math.sqrt(3) / 2),  # the supplement's values
        (-0.7, 0.9, 0.3, 1.3),  # generic values: no accidental symmetry
    ],
)
def test_perturbed_flow_matches_supplement(rng, gamma, eps, xi, alpha, beta):
    """Phi = Phi_0 + eps Phi_p, Phi_p = sin[k xi (a x + b y)] sin[k xi (a x - b y)]/k (Eq. S12).

    With A = k xi (a x + b y), B = k xi (a x - b y): dPhi_p/dx = xi a sin(A + B) and
    dPhi_p/dy = xi b sin(B - A), i.e. U_p = (-xi b sin(2 k xi b y), -xi a sin(2 k xi a x)):
    a form written differently from the code's symbolic derivative.
    """
    k = math.pi * gamma
    f = CellularFlow(gamma, eps=eps, xi=xi, alpha=alpha, beta=beta)
    x, y = _points(rng, gamma)
    A, B = k * xi * (alpha * x + beta * y), k * xi * (alpha * x - beta * y)
    phi_ref = np.sin(k * x) * np.sin(k * y) / k + eps * np.sin(A) * np.sin(B) / k
    u_ref = np.sin(k * x) * np.cos(k * y) - eps * xi * beta * np.sin(2 * k * xi * beta * y)
    v_ref = -np.cos(k * x) * np.sin(k * y) - eps * xi * alpha * np.sin(2 * k * xi * alpha * x)
    tol = 1e-13 * (1 + f.wavenumber)
    e_phi = np.max(np.abs(f.phi(x, y) - phi_ref))
    e_u = np.max(np.abs(f.velocity(x, y) - np.stack([u_ref, v_ref], -1)))
    assert e_phi <= tol, f"Phi differs from Eq. S12 by {e_phi:.3e}"
    assert e_u <= tol, f"U differs from the hand-derived perturbed velocity by {e_u:.3e}"
    # the perturbed gradient: u_y = -eps 2 k xi^2 b^2 cos(2 k xi b y) + unperturbed, etc.
    cc, ss = np.cos(k * x) * np.cos(k * y), np.sin(k * x) * np.sin(k * y)
    g_ref = np.stack(
        [
            k * cc,
            -k * ss - eps * 2 * k * (xi * beta) ** 2 * np.cos(2 * k * xi * beta * y),
            k * ss - eps * 2 * k * (xi * alpha) ** 2 * np.cos(2 * k * xi * alpha * x),
            -k * cc,
        ],
        -1,
    ).reshape(-1, 2, 2)
    e_g = np.max(np.abs(f.velocity_gradient(x, y) - g_ref))
    assert e_g <= tol * (1 + f.wavenumber), f"grad U (perturbed) differs by {e_g:.3e}"


def test_eps_zero_drops_the_perturbation():
    f = CellularFlow(1.0)
    assert f.param_names == ("gamma",), f"eps=0 flow carries parameters {f.param_names}"
    assert "eps" not in str(f.expr), f"eps=0 expression still has the perturbation: {f.expr}"
    g = CellularFlow(1.0, eps=0.1)
    assert set(g.param_names) == {"gamma", "eps", "xi", "alpha", "beta"}, g.param_names


# --------------------------------------------------------------------- numba
@pytest.mark.parametrize("eps", [0.0, 0.3])
def test_numba_kernels_equal_numpy(rng, eps):
    import numba

    f = CellularFlow(1.3, eps=eps)
    vel, grad = f.numba_kernels()
    p = f.param_values

    @numba.njit
    def apply(xs, ys, p):  # the kernels must be callable from other njit code
        out = np.empty((xs.size, 6))
        for i in range(xs.size):
            u, v = vel(xs[i], ys[i], p)
            a, b, c, d = grad(xs[i], ys[i], p)
            out[i, 0], out[i, 1] = u, v
            out[i, 2], out[i, 3], out[i, 4], out[i, 5] = a, b, c, d
        return out

    x, y = _points(rng, 1.3)
    out = apply(x, y, p)
    ref = np.concatenate([f.velocity(x, y), f.velocity_gradient(x, y).reshape(-1, 4)], axis=1)
    # same expression, common subexpressions factored: differences are a few ulps
    err = np.max(np.abs(out - ref))
    assert err <= 1e-13, f"numba kernels differ from numpy by {err:.3e}"
    # a flow of the same structure with another gamma shares the compiled kernels
    f2 = CellularFlow(0.6, eps=eps)
    assert f2.numba_kernels()[0] is vel, "same-structure flows should share numba kernels"
    out2 = apply(x, y, f2.param_values)
    ref2 = f2.velocity(x, y)
    assert np.max(np.abs(out2[:, :2] - ref2)) <= 1e-13, "shared kernel ignores parameter array"


# ------------------------------------------------------------ generic streams
def test_pure_strain_stream_function(rng):
    a = 2.0
    f = StreamFunction("a*x*y", a=a)
    x, y = rng.uniform(-5, 5, 30), rng.uniform(-5, 5, 30)
    U = f.velocity(x, y)
    # Phi = a x y: U = (Phi_y, -Phi_x) = (a x, -a y): exact in floating point
    np.testing.assert_array_equal(
        U, np.stack([a * x, -a * y], -1), err_msg="pure strain velocity is not (a x, -a y)"
    )
    G = f.velocity_gradient(x, y)
    np.testing.assert_array_equal(
        G,
        np.broadcast_to([[a, 0.0], [0.0, -a]], G.shape),
        err_msg="pure strain gradient is not diag(a, -a)",
    )
    np.testing.assert_array_equal(f.phi(x, y), a * x * y, err_msg="Phi != a x y")
    # a polynomial flow has no Fourier bound: the node rule must ask for one
    with pytest.raises(ValueError, match="wavenumber"):
        _ = f.wavenumber


@pytest.mark.parametrize("gamma", [0.2, 1.0, 2.7])
@pytest.mark.parametrize(
    "eps,xi,alpha,beta",
    [
        (0.0, 2 / 3, 0.5, math.sqrt(3) / 2),
        (0.3, 2 / 3, 0.5, math.sqrt(3) / 2),
        (-1.2, 1.7, 0.8, 0.4),  # perturbation wave vector (2 k xi alpha) dominates sqrt(2) k
    ],
)
def test_wavenumber_and_amplitude_vs_generic_fourier_modes(gamma, eps, xi, alpha, beta):
    f = CellularFlow(gamma, eps=eps, xi=xi, alpha=alpha, beta=beta)
    generic = StreamFunction(f.expr, **f.params)  # same expression, generic Fourier route
    # hand values: Phi_0 has modes (+-k, +-k) of modulus 1/(4k); Phi_p = [cos(A-B) -
    # cos(A+B)]/(2k) has (2 k xi alpha, 0), (0, 2 k xi beta), each of modulus 1/(4k)
    k = math.pi * gamma
    kmax = max([math.sqrt(2) * k] + ([2 * k * xi * alpha, 2 * k * xi * beta] if eps else []))
    amp = (1 + abs(eps)) / k
    for name, obj in (("CellularFlow", f), ("StreamFunction", generic)):
        assert math.isclose(obj.wavenumber, kmax, rel_tol=1e-12), (
            f"{name}.wavenumber = {obj.wavenumber} != {kmax}"
        )
        assert math.isclose(obj.amplitude, amp, rel_tol=1e-12), (
            f"{name}.amplitude = {obj.amplitude} != {amp}"
        )


def test_amplitude_bounds_phi(rng):
    f = CellularFlow(0.9, eps=0.5)
    x, y = _points(rng, 0.9, 5000)
    assert np.max(np.abs(f.phi(x, y))) <= f.amplitude * (1 + 1e-12), "amplitude < max|Phi|"


def test_string_stream_function_equals_cellular(rng):
    f = StreamFunction("sin(pi*g*x)*sin(pi*g*y)/(pi*g)", g=1.3)
    c = CellularFlow(1.3)
    x, y = _points(rng, 1.3)
    err = np.max(np.abs(f.velocity(x, y) - c.velocity(x, y)))
    assert err <= 1e-13, f"string flow differs from CellularFlow by {err:.3e}"
    assert math.isclose(f.wavenumber, c.wavenumber, rel_tol=1e-12), "wavenumber mismatch"


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "bad", [0, 0.0, -1.0, -1e-300, float("nan"), float("inf"), float("-inf"), "abc", None]
)
def test_bad_gamma_raises_naming_gamma(bad):
    with pytest.raises(ValueError, match="gamma") as info:
        CellularFlow(bad)
    assert repr(bad) in str(info.value) or str(bad) in str(info.value), (
        f"message should show the received value: {info.value}"
    )


@pytest.mark.parametrize("name", ["eps", "xi", "alpha", "beta"])
def test_bad_perturbation_parameter_names_it(name):
    kw = {"eps": 0.1, name: float("nan")}
    with pytest.raises(ValueError, match=name):
        CellularFlow(1.0, **kw)


def test_unknown_symbols_raise():
    with pytest.raises(ValueError, match=r"flow.expr: 'b' is not allowed: unknown name"):
        StreamFunction("a*x*y + b*x", a=1.0)
    with pytest.raises(ValueError, match="z"):
        StreamFunction(sp.sin(sp.Symbol("z")) * sp.Symbol("x"))


def test_non_finite_parameter_raises():
    with pytest.raises(ValueError, match="a"):
        StreamFunction("a*x*y", a=float("inf"))
