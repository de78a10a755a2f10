"""Gauss-Legendre rule and node-count bound of chaosfil.quadrature.

The bound under test (A&S 25.4.30 rescaled to [-1/2, 1/2]) is
|E_n(exp(i w s))| <= 2 (n!)^4 w^(2n) / ((2n+1) ((2n)!)^3); it is rigorous, so the tests assert
"actual error <= bound + rounding", where rounding of an n-term weighted sum of O(1) values is
a few ulps (we allow 2 n ulps + 1e-15 for the scalar integral, and 64 ulps of the field's
scale below).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosfil.flows import CellularFlow
from chaosfil.quadrature import (
    MAX_NODES,
    field_error_bound,
    gauss_legendre,
    gl_error_bound,
    node_count,
)
from chaosfil.rigid import nodes_for, rigid_rhs

EPS = np.finfo(float).eps


# ------------------------------------------------------------------ the rule
@pytest.mark.parametrize("n", [1, 2, 3, 4, 7, 10, 16, 31, 64, MAX_NODES])
def test_weights_and_nodes(n):
    s, w = gauss_legendre(n)
    assert s.shape == w.shape == (n,), f"shapes {s.shape}, {w.shape} for n={n}"
    assert abs(w.sum() - 1.0) <= 4 * n * EPS, f"n={n}: weights sum to {w.sum()!r}, not 1"
    assert np.all(w > 0), f"n={n}: non-positive GL weight"
    assert np.all(np.abs(s) < 0.5), f"n={n}: node outside (-1/2, 1/2)"
    # symmetric nodes (needed for theta -> theta + pi invariance of the quadrature field)
    np.testing.assert_allclose(s, -s[::-1], atol=4 * EPS, err_msg=f"n={n}: nodes not symmetric")
    np.testing.assert_allclose(w, w[::-1], rtol=1e-13, err_msg=f"n={n}: weights not symmetric")


def _moment(p):
    """int_{-1/2}^{1/2} s^p ds."""
    return 0.0 if p % 2 else 0.5**p / (p + 1)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 8, 12, 20])
def test_exact_for_degree_2n_minus_1(rng, n):
    s, w = gauss_legendre(n)
    for p in range(2 * n):
        got = float(np.sum(w * s**p))
        # each term is <= w_i/2^p; rounding of the sum ~ n ulps of 1
        assert abs(got - _moment(p)) <= 8 * n * EPS, (
            f"n={n}: s^{p} integrates to {got!r}, exact {_moment(p)!r}"
        )
    # random polynomial of degree 2n - 1
    c = rng.normal(size=2 * n)
    got = float(np.sum(w * np.polynomial.polynomial.polyval(s, c)))
    exact = sum(ci * _moment(p) for p, ci in enumerate(c))
    assert abs(got - exact) <= 16 * n * EPS * np.sum(np.abs(c)), (
        f"n={n}: random degree-{2 * n - 1} polynomial off by {got - exact:.3e}"
    )
    # ... and degree 2n is NOT exact: the error is (n!)^4/((2n+1)((2n)!)^3) (2n)! s-moment
    p = 2 * n
    err = abs(float(np.sum(w * s**p)) - _moment(p))
    expected = math.factorial(n) ** 4 / ((2 * n + 1) * math.factorial(2 * n) ** 2)
    if expected > 1e-13:
        assert math.isclose(err, expected, rel_tol=1e-6), (
            f"n={n}: degree-2n error {err:.6e} != remainder formula {expected:.6e}"
        )


@pytest.mark.parametrize("bad", [0, -1, MAX_NODES + 1, 2.5, "4", None])
def test_gauss_legendre_bad_n(bad):
    with pytest.raises(ValueError, match="n"):
        gauss_legendre(bad)


# -------------------------------------------------------------- error bound
@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 6, 8, 10, 12, 16, 20])
def test_gl_bound_is_an_upper_bound(n):
    s, w = gauss_legendre(n)
    for om in np.concatenate([np.geomspace(1e-2, 60, 40), [math.sqrt(2) * math.pi * 5]]):
        approx = np.sum(w * np.exp(1j * om * s))
        exact = 2 * math.sin(om / 2) / om  # int cos(w s) ds; the sine part integrates to 0
        err = abs(approx - exact)
        bound = gl_error_bound(n, om)
        # rounding of the n-term complex sum: ~n ulps
        assert err <= bound + 2 * n * EPS + 1e-15, (
            f"n={n}, omega={om:.4g}: GL error {err:.3e} exceeds its bound {bound:.3e}"
        )
        # and the bound is tight where the integrand is smooth on the rod (omega <= 3):
        # f^(2n)(xi) = -+omega^2n cos(omega xi) ~ omega^2n, so bound/error -> 2 (the factor 2)
        if om <= 3 and err > 1e-12:
            assert bound / err <= 2.5, f"n={n}, omega={om:.3g}: bound {bound / err:.2f}x loose"


def test_gl_bound_monotone_in_omega_and_n():
    for n in range(1, 30):
        b = [gl_error_bound(n, om) for om in np.geomspace(0.1, 50, 30)]
        assert all(b1 <= b2 for b1, b2 in zip(b, b[1:], strict=False)), f"n={n}: not monotone in w"
    for om in (1.0, 5.0, 20.0):
        b = [gl_error_bound(n, om) for n in range(int(om) + 1, 60)]
        assert all(b1 >= b2 for b1, b2 in zip(b, b[1:], strict=False)), f"w={om}: not decreasing"


@pytest.mark.parametrize("tol", [1e-3, 1e-6, 1e-10, 1e-14])
@pytest.mark.parametrize("gamma", [0.05, 0.7, 1.0, 3.0, 5.0])
def test_node_count_is_the_smallest_meeting_its_bound(tol, gamma):
    f = CellularFlow(gamma)
    n = node_count(f.wavenumber, f.amplitude, tol)
    assert 2 <= n <= MAX_NODES, f"node count {n} out of range"
    assert field_error_bound(n, f.wavenumber, f.amplitude) <= tol, "bound not met at n"
    if n > 2:
        assert field_error_bound(n - 1, f.wavenumber, f.amplitude) > tol, f"n={n} not minimal"


def test_node_count_bad_tol_and_impossible():
    for bad in (0.0, -1e-8, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="tol"):
            node_count(4.0, 1.0, bad)
    with pytest.raises(ValueError, match="tol"):
        node_count(1e4, 1.0, 1e-15)  # 96 nodes cannot resolve kmax = 1e4


# ---------------------------------------------- node rule on the rigid field
def _field_scale(f):
    """|F| <= 24 max|Phi| (theta) and <= max|grad Phi| (x, y): the rounding reference."""
    return max(24 * f.amplitude, f.amplitude * f.wavenumber)


@pytest.mark.parametrize("tol", [1e-4, 1e-7, 1e-10, 1e-13])
def test_node_rule_meets_tol_on_field(rng, oracles, tol):
    """Quadrature field with nodes_for(tol) vs the closed form (chaosfil's and numpy's)."""
    worst = []
    for gamma in np.concatenate([rng.uniform(0.05, 3.0, 6), [0.05, 3.0, 5.0]]):
        f = CellularFlow(float(gamma))
        Z = oracles.random_states(rng, 200, gamma)
        n = nodes_for(f, tol)
        quad = rigid_rhs(f, Z, method="quadrature", tol=tol)
        closed = rigid_rhs(f, Z, method="closed")
        ref = oracles.closed_field(Z, gamma)
        # rounding allowance: 64 ulps of the field scale (cancellation in 12 H - 6 (...))
        slack = tol + 64 * EPS * _field_scale(f)
        e1 = np.max(np.abs(quad - closed))
        e2 = np.max(np.abs(quad - ref))
        worst.append((gamma, n, e1))
        assert e1 <= slack, f"gamma={gamma:.4g}, n={n}, tol={tol:g}: |quad - closed| = {e1:.3e}"
        assert e2 <= slack, f"gamma={gamma:.4g}, n={n}, tol={tol:g}: |quad - numpy| = {e2:.3e}"
    # the rule is not absurdly wasteful: with n - 2 nodes the error must exceed tol somewhere
    # (otherwise the bound is >> 100x loose) -- checked where n - 2 >= 2 and tol >> rounding
    gamma, n, _ = max(worst, key=lambda t: t[1])
    if n - 2 >= 2 and tol >= 1e-10:
        f = CellularFlow(float(gamma))
        Z = oracles.random_states(rng, 400, gamma)
        e = np.max(
            np.abs(
                rigid_rhs(f, Z, method="quadrature", n_nodes=n - 2) - oracles.closed_field(Z, gamma)
            )
        )
        assert e > tol, f"gamma={gamma:.3g}: {n - 2} nodes already reach tol={tol:g} ({e:.2e})"


@pytest.mark.parametrize("gamma", [0.3, 1.0, 2.2])
def test_field_error_bound_dominates_actual_error(rng, oracles, gamma):
    """field_error_bound(n) >= max actual field error for every n (not only the chosen one)."""
    f = CellularFlow(gamma)
    Z = oracles.random_states(rng, 300, gamma)
    ref = oracles.closed_field(Z, gamma)
    for n in range(2, 13):
        err = np.max(np.abs(rigid_rhs(f, Z, method="quadrature", n_nodes=n) - ref))
        bound = field_error_bound(n, f.wavenumber, f.amplitude)
        assert err <= bound + 64 * EPS * _field_scale(f), (
            f"gamma={gamma}, n={n}: field error {err:.3e} > bound {bound:.3e}"
        )
