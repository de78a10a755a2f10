"""Shared fixtures: a seeded random generator and independent numpy oracles.

The oracles here are written from the equations of Hu, Chu, Shelley & Zhang (and the design
notes) with numpy only; they never call chaosfil, so agreement with chaosfil is evidence, not
a tautology.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

SEED = 20240611


@pytest.fixture
def rng() -> np.random.Generator:
    """A freshly seeded generator per test: every test is reproducible on its own."""
    return np.random.default_rng(SEED)


# ------------------------------------------------------------------ numpy oracles
def np_phi(x, y, gamma):
    """Phi_gamma = sin(k x) sin(k y)/k, k = pi gamma (main text, Eq. 1)."""
    k = math.pi * gamma
    return np.sin(k * x) * np.sin(k * y) / k


def np_closed_field(Z, gamma):
    """Rigid field (Eqs. 3-4) from the closed-form H, using np.sinc (sin(pi u)/(pi u)).

    H = [cos k(x-y) sinc(k(c-s)/2) - cos k(x+y) sinc(k(c+s)/2)] / (2k), derived from
    sin a sin b = [cos(a-b) - cos(a+b)]/2 and int_{-1/2}^{1/2} cos(A + B s) ds = cos A sinc(B/2).
    """
    Z = np.asarray(Z, dtype=float)
    x, y, th = Z[..., 0], Z[..., 1], Z[..., 2]
    k = math.pi * gamma
    c, s = np.cos(th), np.sin(th)
    sa = np.sinc(k * (c - s) / (2 * math.pi))  # np.sinc(u) = sin(pi u)/(pi u)
    sb = np.sinc(k * (c + s) / (2 * math.pi))
    dm, dp = k * (x - y), k * (x + y)
    H = (np.cos(dm) * sa - np.cos(dp) * sb) / (2 * k)
    H_x = (-np.sin(dm) * sa + np.sin(dp) * sb) / 2
    H_y = (np.sin(dm) * sa + np.sin(dp) * sb) / 2
    ends = np_phi(x + c / 2, y + s / 2, gamma) + np_phi(x - c / 2, y - s / 2, gamma)
    return np.stack([H_y, -H_x, 12 * H - 6 * ends], axis=-1)


def np_gl_field(Z, gamma, n=48):
    """Rigid field by n-point Gauss-Legendre quadrature of Phi and grad Phi along the rod.

    Nodes from numpy's leggauss, not from chaosfil. n = 48 integrates exp(i w s) with
    |w| <= sqrt(2) pi 5 ~ 22 to far below rounding (A&S 25.4.30 bound ~1e-40).
    """
    Z = np.asarray(Z, dtype=float)
    x, y, th = Z[..., 0:1], Z[..., 1:2], Z[..., 2:3]
    t, w = np.polynomial.legendre.leggauss(n)
    t, w = t / 2, w / 2
    k = math.pi * gamma
    c, s = np.cos(th), np.sin(th)
    X, Y = x + t * c, y + t * s
    H = np.sum(w * np.sin(k * X) * np.sin(k * Y), axis=-1) / k
    H_x = np.sum(w * np.cos(k * X) * np.sin(k * Y), axis=-1)
    H_y = np.sum(w * np.sin(k * X) * np.cos(k * Y), axis=-1)
    x, y, c, s = x[..., 0], y[..., 0], c[..., 0], s[..., 0]
    ends = np_phi(x + c / 2, y + s / 2, gamma) + np_phi(x - c / 2, y - s / 2, gamma)
    return np.stack([H_y, -H_x, 12 * H - 6 * ends], axis=-1)


def random_states(rng, n, gamma, span=2.0):
    """n states with x, y uniform in [-span W, span W] and theta uniform in [-pi, pi)."""
    W = 1.0 / gamma
    xy = rng.uniform(-span * W, span * W, size=(n, 2))
    th = rng.uniform(-math.pi, math.pi, size=(n, 1))
    return np.concatenate([xy, th], axis=1)


@pytest.fixture
def oracles():
    """The numpy oracles as a namespace (fixtures keep test modules free of conftest imports)."""

    class _O:
        phi = staticmethod(np_phi)
        closed_field = staticmethod(np_closed_field)
        gl_field = staticmethod(np_gl_field)
        random_states = staticmethod(random_states)

    return _O
