"""The rigid-filament vector field (Hu et al. 2022, Eqs. 3–4): public entry points.

State ``Z = (x, y, theta)``: centre of mass in units of L, orientation in radians (the rod
``r(s) = r_c + s (cos theta, sin theta)``, ``s in [-1/2, 1/2]``). With ``H = int Phi(r(s)) ds``,

    xdot = dH/dy,   ydot = -dH/dx,   thetadot = 12 H - 6 (Phi(r(1/2)) + Phi(r(-1/2))).

The model itself (field definition, closed form for any finite Fourier sum, Gauss–Legendre
quadrature, every compiled form and the one cache) is :mod:`chaosfil.rigid_model`; every
integration runs through :mod:`chaosfil.engine`. This module keeps the public functions:
:func:`rigid_rhs`, :func:`rigid_field`, :func:`reference_states`, :func:`sample_times`
(sampled trajectories as Datasets are :func:`chaosfil.run`'s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from chaosfil.engine import ExitPart, TrajectoryPart, observe
from chaosfil.flows import StreamFunction
from chaosfil.rigid_model import (
    closed_form_available,
    nodes_for,
    resolve_method,
    rigid_model,
)

__all__ = [
    "rigid_rhs",
    "rigid_field",
    "closed_form_available",
    "Method",
    "theta_rate_bound",
    "reference_states",
    "sample_times",
    "resolve_method",
    "nodes_for",
    "rigid_model",
]

Method = Literal["auto", "quadrature", "closed"]


def theta_rate_bound(flow: StreamFunction) -> float:
    """Upper bound on ``|thetadot|`` (rad per L/U0): ``24 max|Phi|``.

    Notes
    -----
    From Eq. 4 of Hu, Chu, Shelley & Zhang: ``|thetadot| <= 12 |H| + 6 (|Phi(r(1/2))| +
    |Phi(r(-1/2))|) <= 24 max|Phi|``; docs/model.md ("Angles").

    Examples
    --------
    For the cellular flow ``max|Phi| = 1/(pi gamma)`` (Eq. 1), so the bound is ``24/(pi gamma)``:

    >>> import math
    >>> import chaosfil as cf
    >>> from chaosfil.rigid import theta_rate_bound
    >>> math.isclose(theta_rate_bound(cf.CellularFlow(1.0)), 24 / math.pi)
    True
    """
    return 24.0 * flow.amplitude


def rigid_field(
    flow: StreamFunction,
    method: Method = "auto",
    n_nodes: int | None = None,
    tol: float = 1e-15,
    fp_type: Any = float,
) -> tuple[list[Any], list[Any], dict[str, Any]]:
    """Heyoka variables ``[x, y, theta]``, field expressions and a model description.

    ``tol`` is the integrator tolerance the field is built for: it picks the quadrature node
    count (when ``n_nodes`` is None) and the Taylor branch of the closed form's sinc; ``fp_type``
    sets the precision of the quadrature constants. The description (``method``, ``n_nodes``)
    goes into results; flow parameters are ``hy.par[i]`` in ``flow.param_names`` order.
    The expressions are those of :func:`chaosfil.rigid_model.rigid_model` (cached).

    Notes
    -----
    The field of main text Eqs. 3-4 (supplement Eq. S8 with L = 1): xdot, ydot in U0, thetadot in
    U0/L, with the state in L and rad; docs/model.md.

    Examples
    --------
    >>> import chaosfil as cf
    >>> from chaosfil.rigid import rigid_field
    >>> variables, exprs, info = rigid_field(cf.CellularFlow(1.0))
    >>> [str(v) for v in variables], len(exprs), info["method"]
    (['x', 'y', 'theta'], 3, 'closed')
    """
    model = rigid_model(flow, method, n_nodes, tol)
    vars_, exprs = model.heyoka_field(fp_type)
    return list(vars_), list(exprs), model.info


def rigid_rhs(
    flow: StreamFunction,
    Z: Any,
    method: Method = "auto",
    n_nodes: int | None = None,
    tol: float = 1e-15,
) -> np.ndarray:
    """The rigid vector field ``F(Z)`` (units: L/(L/U0) for x, y; rad/(L/U0) for theta).

    Parameters
    ----------
    flow
        The background flow.
    Z
        States ``(..., 3)`` = ``(x, y, theta)``; x, y in units of L, theta in radians.
    method
        ``"closed"`` (Fourier closed form, for stream functions that are finite sums of
        Fourier modes), ``"quadrature"`` (Gauss–Legendre) or ``"auto"`` (closed form where it
        applies).
    n_nodes
        Quadrature nodes; by default the smallest count whose error bound is below ``tol``.
    tol
        Target field accuracy used by the node rule, and the integrator tolerance whose sinc
        branch the closed form uses.

    Returns
    -------
    numpy.ndarray
        ``(..., 3)`` array ``(xdot, ydot, thetadot)``, evaluated by the compiled heyoka
        expressions of the same model the integrators use (Hu et al. 2022, Eqs. 3–4).

    Examples
    --------
    A rod along x (``theta = 0``) in the cellular flow averages ``sin(k (x + s))`` over
    ``s in [-1/2, 1/2]``, so its velocity is the flow's at its centre times
    ``sin(k/2) / (k/2)``, ``k = pi gamma`` (Eqs. 3-4; units U0 for x, y and U0/L for theta):

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> flow, k = cf.CellularFlow(gamma=1.0), np.pi
    >>> F = cf.rigid_rhs(flow, [0.3, 0.4, 0.0])
    >>> np.allclose(F[:2], flow.velocity(0.3, 0.4) * np.sin(k / 2) / (k / 2))
    True
    >>> np.allclose(cf.rigid_rhs(flow, [0.3, 0.4, 0.2], method="quadrature"),
    ...             cf.rigid_rhs(flow, [0.3, 0.4, 0.2], method="closed"), atol=1e-13)
    True
    """
    Z = np.asarray(Z, dtype=float)
    if Z.shape[-1:] != (3,):
        raise ValueError(f"Z must have shape (..., 3) = (x, y, theta), got {Z.shape}")
    if not np.all(np.isfinite(Z)):
        raise ValueError("Z must be finite")
    cf = rigid_model(flow, method, n_nodes, tol).cfunc()
    flat = Z.reshape(-1, 3).T.copy()
    pars = np.repeat(flow.param_values[:, None], flat.shape[1], axis=1)
    out = cf(flat, pars=pars) if flow.param_names else cf(flat)
    return np.asarray(out).T.reshape(Z.shape)


def sample_times(t_end: float, dt_sample: float) -> np.ndarray:
    """Sampling grid ``0, dt, 2 dt, ..., t_end`` (t_end included, the last step may be short).

    Notes
    -----
    Times in L/U0.

    Examples
    --------
    >>> from chaosfil.rigid import sample_times
    >>> sample_times(2.5, 1.0).tolist()
    [0.0, 1.0, 2.0, 2.5]
    """
    n = int(math.floor(t_end / dt_sample + 1e-9))
    t = np.arange(n + 1) * dt_sample
    if t_end - t[-1] > 1e-9 * dt_sample:
        t = np.append(t, t_end)
    return t


def _integrate(
    flow: StreamFunction,
    ic: np.ndarray,
    times: np.ndarray,
    tol: float,
    method: Method = "auto",
    n_nodes: int | None = None,
    fp_type: Any = float,
    workers: int = 2,
    progress: bool = False,
    *,
    edges: Any = None,
) -> dict[str, Any]:
    """Integrate rigid filaments from ``ic (N, 3)`` and sample them at ``times``.

    The arrays behind :func:`reference_states` (private: the public trajectories are the
    Datasets of :func:`chaosfil.run`).
    Returns a dict with ``states (N, T, 3)`` (theta unwrapped; NaN from the failing chunk on
    for a failed member), ``status`` (N,) (``"ok"`` or ``"failed near t=...: ..."``),
    ``steps`` (N,) (integrator steps of each member's batch), ``method`` and ``n_nodes``.
    These are the samples of :class:`chaosfil.engine.TrajectoryPart` on one engine pass (the
    one sampling path of the package), beside :class:`chaosfil.engine.ExitPart` with
    ``edges``. Members run in SIMD batches on the engine's persistent pool of ``workers``
    threads; ``fp_type`` other than float64 (e.g. ``numpy.longdouble`` for references) uses
    scalar integrators.

    ``edges = (x_lo, x_hi, y_lo, y_hi)`` (units L; a bounded domain,
    :meth:`chaosfil.domain.BoundedArray.edges`) adds the exit part's terminal exit events
    (:func:`chaosfil.domain.exit_events`): a member whose centre of mass leaves the block
    stops there with status ``"exited"``, its samples at times after the exit are NaN, and the
    dict also holds ``exit_time (N,)`` (NaN for members that did not exit) and
    ``exit_side (N,)`` (side code, an index into :data:`chaosfil.domain.SIDES`; -1: none).
    Without ``edges`` the plain integrator runs (no event).
    Notes
    -----
    Units: states in L and rad, times in L/U0. Integrates Eqs. 3-4 of Hu, Chu, Shelley & Zhang on
    heyoka (Biscani & Izzo 2021, MNRAS 504, 2614); docs/model.md.

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.rigid import _integrate
    >>> ic, times = np.array([[0.1, 0.2, 0.3]]), np.array([0.0, 1.0, 2.0])
    >>> out = _integrate(cf.CellularFlow(1.0), ic, times, tol=1e-10)
    >>> out["states"].shape, out["method"]
    ((1, 3, 3), 'closed')
    """

    model = rigid_model(flow, method, n_nodes, tol)
    ic = np.asarray(ic, dtype=float)
    scalar = fp_type is not float
    if edges is not None and scalar:
        raise ValueError(
            "edges (a bounded domain) need fp_type=float (SIMD float64 integrators), "
            f"got fp_type={getattr(fp_type, '__name__', fp_type)}"
        )
    part = TrajectoryPart(times, theta_rate_bound(flow), ic.shape[0], fp_type)
    exits = None if edges is None else ExitPart(edges, ic.shape[0], float(times[-1]))
    z0 = ic.astype(fp_type) if scalar else ic
    status, _ = observe(
        model,
        flow.param_values,
        z0,
        [part] if exits is None else [part, exits],
        workers=workers,
        progress=progress,
    )
    out = {
        "states": part.states,
        "status": status,
        "steps": part.steps,
        "method": model.method,
        "n_nodes": model.n_nodes,
    }
    if exits is not None:
        out["exit_time"] = exits.exit_time
        out["exit_side"] = exits.exit_side
    return out


def reference_states(
    flow: StreamFunction, ic: Sequence[float], times: np.ndarray, tol: float = 1e-18
) -> np.ndarray:
    """A long-double (``numpy.longdouble``) heyoka reference trajectory ``(T, 3)``.

    Uses quadrature with nodes for ``tol`` (not the closed form), so it is independent of the
    fast path; on x86-64 long double carries 64 mantissa bits (~1e-19).

    Notes
    -----
    Units: x, y in L, theta in rad, times in L/U0. Eqs. 3-4 with the rod integral by quadrature in
    long double, independent of the closed form; used to check accuracy (docs/accuracy.md).

    Examples
    --------
    The reference (quadrature in long double) agrees with the float64 closed-form integration:

    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.rigid import reference_states
    >>> flow, times = cf.CellularFlow(1.0), np.array([0.0, 1.0])
    >>> ref = reference_states(flow, [0.1, 0.2, 0.3], times, tol=1e-15)
    >>> ds = cf.run(cf.Scene(flow, ic=(0.1, 0.2, 0.3), t_end=1.0, dt_sample=1.0, tol=1e-12))
    >>> fast = np.stack([ds.x[0], ds.y[0], ds.theta[0]], axis=-1)
    >>> ref.shape, bool(np.abs(ref.astype(float) - fast).max() < 1e-9)
    ((2, 3), True)
    """
    res = _integrate(
        flow,
        np.asarray(ic, dtype=float)[None],
        times,
        tol=tol,
        method="quadrature",
        fp_type=np.longdouble,
        workers=1,
    )
    return res["states"][0]
