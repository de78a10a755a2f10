"""Time-step limits of the explicit terms of the IMEX BDF2 scheme.

With ``theta_ssss`` implicit there is no grid-dependent limit; the extrapolated terms limit
``dt`` (units L/U0):

* the flow term ``U_s . n``, whose linearisation has real rates up to ``2 a`` (``a`` the largest
  strain rate along the filament, units U0/L): ``dt <= 2 / (3 a)``;
* the tension/curvature diffusion ``eta^-1 (T + 9 theta_s^2) theta_ss``:
  ``dt <= 16 eta / (9 T_ref^2)`` with ``T_ref = max(max|T + 9 theta_s^2|, eta a / 16)``; the
  second entry is the expected tension scale (``eta a / 16`` is the peak compression of a straight
  filament on the compressed axis of a strain ``a``), so a run that has drifted into a spurious
  low-tension bent state cannot pass the check.

Past these limits the scheme need not blow up (it can settle into a wrong bent state), so the
solver evaluates the limit at every step (see :mod:`chaosfil.flexible._driver`).
"""

from __future__ import annotations

import math

import numpy as np

from chaosfil.flexible._driver import SAFETY
from chaosfil.flows import CellularFlow, StreamFunction

#: Largest step chosen automatically (units L/U0): the paper's upper value (Hu et al., SM).
DT_ACCURACY = 1e-2


def strain_rate_bound(
    flow: StreamFunction, x: np.ndarray | None = None, y: np.ndarray | None = None
) -> float:
    """An upper bound on the strain rate ``|E|`` of ``flow`` (units U0/L).

    Exact for the unperturbed :class:`~chaosfil.flows.CellularFlow` (``pi gamma``); for a
    perturbed one ``pi gamma (1 + |eps| xi^2 (alpha^2 + beta^2))``; for other trigonometric
    stream functions ``amplitude * wavenumber^2``; otherwise the largest strain rate at the
    points ``x, y`` (the solver then watches the local value as the filament moves).
    """
    if isinstance(flow, CellularFlow):
        k = math.pi * flow.gamma
        return k * (1.0 + abs(flow.eps) * flow.xi**2 * (flow.alpha**2 + flow.beta**2))
    try:
        return float(flow.amplitude * flow.wavenumber**2)
    except ValueError:
        if x is None or y is None:
            raise
    g = flow.velocity_gradient(x, y)
    e1 = 0.5 * (g[..., 0, 0] - g[..., 1, 1])
    e2 = 0.5 * (g[..., 0, 1] + g[..., 1, 0])
    return float(np.sqrt(e1**2 + e2**2).max())


def expected_tension(eta: float, strain_rate: float) -> float:
    """``eta a / 16``: the peak compression of a straight rod on a compressed axis."""
    return eta * strain_rate / 16.0


def dt_limits(eta: float, strain_rate: float, tension: float) -> tuple[float, float]:
    """``(2 / (3 a), 16 eta / (9 T_ref^2))`` with ``T_ref = max(tension, eta a / 16)``."""
    tref = max(tension, expected_tension(eta, strain_rate))
    flow_lim = math.inf if strain_rate <= 0 else 2.0 / (3.0 * strain_rate)
    tens_lim = math.inf if tref <= 0 else 16.0 * eta / (9.0 * tref**2)
    return flow_lim, tens_lim


def choose_dt(eta: float, strain_rate: float, tension: float) -> float:
    """The automatic step: ``min(DT_ACCURACY, SAFETY * min(dt_limits(...)))`` (units L/U0)."""
    return min(DT_ACCURACY, SAFETY * min(dt_limits(eta, strain_rate, tension)))
