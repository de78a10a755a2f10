"""Dense views of the discrete operators, for setup and for tests (numpy, not hot paths).

Lengths in units of the filament length L; the grid is ``s_j = -1/2 + j/(n-1)``.
"""

from __future__ import annotations

import functools

import numpy as np

from chaosfil.flexible import _kernels as K


def arclength(n: int) -> np.ndarray:
    """The grid ``s_j = -1/2 + j/(n-1)``, ``j = 0..n-1`` (units L)."""
    return np.linspace(-0.5, 0.5, n)


def d4_matrix(n: int) -> np.ndarray:
    """Dense ``d_ssss`` on ``n`` nodes with the free-end ghosts eliminated (units L^-4)."""
    band = K.d4_band(n)
    a = np.zeros((n, n))
    for k in range(5):
        off = k - 2
        for i in range(max(0, -off), min(n, n - off)):
            a[i, i + off] = band[k, i]
    return a * (n - 1) ** 4


@functools.lru_cache(maxsize=32)
def _null_weights(n: int) -> np.ndarray:
    a = d4_matrix(n) / (n - 1) ** 4  # integer entries: well scaled
    m = a.T.copy()
    m[n // 2, :] = 1.0  # replace one (dependent) equation by the normalisation w.1 = 1
    rhs = np.zeros(n)
    rhs[n // 2] = 1.0
    w = np.linalg.solve(m, rhs)
    w.setflags(write=False)
    return w


def null_weights(n: int) -> np.ndarray:
    """Left null vector ``w`` of :func:`d4_matrix`, normalised so that ``sum(w) = 1``.

    ``w . theta`` is the discrete rigid-rotation mode: bending does not change it. It
    approximates ``6 (1/4 - s^2) ds`` (the torque-free weight of a rigid rod).
    """
    return _null_weights(int(n))
