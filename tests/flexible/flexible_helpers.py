"""Helpers shared by the flexible-filament tests (shapes, flows, growth-rate fits).

Everything here is independent of the solver: plain numpy formulas.
"""

from __future__ import annotations

import numpy as np

from chaosfil.flows import CellularFlow, StreamFunction


def strain_flow(a: float = 1.0) -> StreamFunction:
    """Pure strain ``Phi = a x y``: ``U = (a x, -a y)``, compressed along y."""
    return StreamFunction("a*x*y", a=a)


def cellular_flow(gamma: float = 1.0) -> CellularFlow:
    return CellularFlow(gamma)


def c_mode(s: np.ndarray) -> np.ndarray:
    """Odd (C-shaped) tangent-angle profile, ``phi_s = phi_ss = 0`` at ``s = +-1/2``, max 1."""
    phi = s / 16 - s**3 / 6 + s**5 / 5
    return phi / np.abs(phi).max()


def even_mode(s: np.ndarray) -> np.ndarray:
    """Even profile ``(s^2 - 1/4)^3`` (``phi_s = phi_ss = 0`` at the ends), max 1."""
    phi = (s**2 - 0.25) ** 3
    return phi / np.abs(phi).max()


def observed_order(errors: list[float]) -> list[float]:
    """``log2(e_i / e_{i+1})`` for errors at successively halved step sizes."""
    e = np.asarray(errors, dtype=float)
    return list(np.log2(e[:-1] / e[1:]))
