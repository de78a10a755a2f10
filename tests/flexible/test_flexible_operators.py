"""The discrete operators against independent references (fast, no flow involved)."""

from __future__ import annotations

import numpy as np
import pytest
from flexible_helpers import observed_order
from scipy.optimize import brentq

from chaosfil.flexible import _kernels as K
from chaosfil.flexible.operators import arclength, d4_matrix, null_weights


def beam_wavenumbers(count: int) -> np.ndarray:
    """Roots of cos k cosh k = 1 (free-free Euler-Bernoulli beam), k > 0."""
    f = lambda k: np.cos(k) * np.cosh(k) - 1.0  # noqa: E731
    return np.array(
        [brentq(f, j * np.pi, (j + 1) * np.pi, xtol=1e-14) for j in range(1, count + 1)]
    )


def test_d4_spectrum_converges_to_free_free_beam():
    """Eigenvalues of d_ssss with theta_s = theta_ss = 0: 0 (rotation) and k_j^4.

    theta is the slope of a free-free beam, so its nonzero eigenvalues are the beam's
    k^4 with cos k cosh k = 1 (k_1 = 4.7300). Second order expected: errors fall 4x per
    halving of ds; an order in [1.9, 2.1] allows for the pre-asymptotic n = 51.
    """
    k4 = beam_wavenumbers(3) ** 4
    assert abs(k4[0] - 500.5639) < 1e-3, "reference root k_1 = 4.73004"
    errs = []
    for n in (51, 101, 201):
        ev = np.linalg.eigvals(d4_matrix(n))
        assert np.abs(ev.imag).max() == 0.0, "spectrum must be real"
        ev = np.sort(ev.real)
        assert abs(ev[0]) < 1e-5 * k4[0], f"n={n}: rotation mode must be a null mode"
        errs.append(np.abs(ev[1:4] / k4 - 1).max())
    orders = observed_order(errs)
    print("d4 eigenvalue relative errors", errs, "orders", orders)
    assert all(1.9 < o < 2.1 for o in orders), f"second order expected, got {orders}"


@pytest.mark.parametrize("n", [51, 101, 401])
def test_null_weights_are_the_torque_free_weight(n):
    """w^T D4 = 0, sum w = 1, and w approximates 6 (1/4 - s^2) ds (rigid torque balance)."""
    w = null_weights(n)
    ds = 1.0 / (n - 1)
    a = d4_matrix(n) * ds**4
    assert np.abs(w @ a).max() < 1e-12, "left null vector of D4"
    assert abs(w.sum() - 1) < 1e-13, "normalisation"
    s = arclength(n)
    # 6 (1/4 - s^2) vanishes at the ends; the discrete weight differs there by O(ds^2)
    assert np.abs(w / ds - 6 * (0.25 - s**2)).max() < 0.5 * ds, "torque-free weight"


@pytest.mark.parametrize("alpha,beta", [(1.0, 1e-2), (3.0, 2e8), (1.0, 1e12)])
def test_band_lu_solves_like_dense(rng, alpha, beta):
    """No-pivot banded LU of alpha I + beta D4 against numpy's pivoted dense solve.

    The projected solve is checked on the stiffest case: its rigid-rotation mode must be
    exact to rounding (w.x = w.b / alpha), whatever beta.
    """
    n = 101
    a = alpha * np.eye(n) + beta * d4_matrix(n) / (n - 1) ** 4
    lu = np.empty((5, n))
    K.band_factor(K.d4_band(n), alpha, beta, lu)
    b = rng.standard_normal(n)
    x = np.empty(n)
    K.band_solve(lu, b, x)
    ref = np.linalg.solve(a, b)
    rel = np.linalg.norm(a @ x - b) / (np.linalg.norm(a) * np.linalg.norm(x))
    assert rel < 1e-14, f"backward error {rel:.2e} of the banded solve"
    w = null_weights(n)
    xp = np.empty(n)
    K.solve_projected(lu, alpha, np.ascontiguousarray(w), b.copy(), xp)
    assert abs(w @ xp - w @ b / alpha) < 1e-14 * (1 + abs(w @ b)), "rotation mode exact"
    # the rest agrees with the dense solve to its conditioning
    dev = xp - (w @ xp) - (ref - (w @ ref))
    assert np.abs(dev).max() < 1e-9 * (1 + np.abs(ref).max()), "deformation part"


def test_tension_solver_matches_dense_solve(rng):
    """Thomas solve of 2 T_ss - theta_s^2 T = r, T = 0 at the ends, vs a dense matrix."""
    n = 101
    ds = 1.0 / (n - 1)
    t1 = rng.standard_normal(n) * 3
    r = rng.standard_normal(n)
    tens, work = np.zeros(n), np.zeros(n)
    K.tension_solve(t1, r.copy(), ds, tens, work)
    m = n - 2
    a = (
        np.diag(np.full(m, -4.0 / ds**2) - t1[1:-1] ** 2)
        + np.diag(np.full(m - 1, 2 / ds**2), 1)
        + np.diag(np.full(m - 1, 2 / ds**2), -1)
    )
    ref = np.linalg.solve(a, r[1:-1])
    assert tens[0] == 0 and tens[-1] == 0, "T = 0 at the ends"
    assert np.abs(tens[1:-1] - ref).max() < 1e-12 * np.abs(ref).max(), "interior values"
    assert np.all(np.linalg.eigvalsh(a) < 0), "the tension operator is negative definite"
