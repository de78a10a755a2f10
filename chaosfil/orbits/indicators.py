"""Chaos-indicator maps on the section plane: FLI, MEGNO and FTLE.

For each start ``(x, y, theta)`` on a grid, one tangent vector ``w`` is carried with the flow,
``wdot = J(Z) w``, written as its direction ``u = w/|w|`` and its log-length ``L = ln |w|`` so
that nothing grows without bound: ``udot = J u - a u``, ``Ldot = a``, ``a = u.J u / u.u``.
From ``L`` on a time grid:

* FLI, the fast Lyapunov indicator ``max_{t <= T} ln |w(t)|`` (Froeschlé, Lega & Gonczi 1997);
* MEGNO, ``<Y>(T) = T^-1 int_0^T Y dt`` with ``Y(t) = (2/t) int_0^t s a(s) ds`` (Cincotta &
  Simó 2000): it tends to 2 on regular (quasi-periodic) orbits, to 0 on attracting ones, and
  grows like ``lambda T / 2`` in chaos;
* FTLE, ``L(T)/T``.

``w(0) = (1, 1, 1)/sqrt(3)`` in ``(x, y, theta)`` (units L, L, rad). All starts run as lanes of
heyoka batch integrators on a thread pool (``hy.ensemble_propagate_grid_batch``).

References: C. Froeschlé, E. Lega and R. Gonczi, Celest. Mech. Dyn. Astron. 67, 41 (1997),
doi:10.1023/A:1008276418601; P. M. Cincotta and C. Simó, Astron. Astrophys. Suppl. Ser. 147,
205 (2000), doi:10.1051/aas:2000108.
"""

from __future__ import annotations

import copy
import math
import threading
from typing import Any

import numpy as np
import xarray as xr

from chaosfil._validate import choice, finite_array, integer, real
from chaosfil.flows import StreamFunction
from chaosfil.rigid import rigid_field

__all__ = ["KINDS", "indicator_map"]

#: Indicators :func:`indicator_map` computes.
KINDS = ("fli", "megno", "ftle")

_TEMPLATES: dict[tuple[Any, ...], Any] = {}
_LOCK = threading.Lock()


def _template(flow: StreamFunction, method: str, tol: float, batch: int) -> tuple[Any, dict]:
    import heyoka as hy

    vars_, exprs, info = rigid_field(flow, method, None, tol=tol)
    key = (flow.structure_key, info["method"], info["n_nodes"], tol, batch)
    with _LOCK:
        if key not in _TEMPLATES:
            u = hy.make_vars("u_x", "u_y", "u_theta")
            L, Y = hy.make_vars("log_w", "megno_int")
            Ju = [sum(hy.diff(f, v) * uj for v, uj in zip(vars_, u, strict=True)) for f in exprs]
            a = sum(ui * ji for ui, ji in zip(u, Ju, strict=True)) / sum(ui * ui for ui in u)
            sys = [*zip(vars_, exprs, strict=True),
                   *((ui, ji - a * ui) for ui, ji in zip(u, Ju, strict=True)),
                   (L, a), (Y, hy.time * a)]
            npar = len(flow.param_names)
            _TEMPLATES[key] = hy.taylor_adaptive_batch(
                sys, np.zeros((8, batch)), tol=tol, pars=np.ones((npar, batch)),
                compact_mode=True)
    return _TEMPLATES[key], info


def indicator_map(flow: StreamFunction, x: Any, y: Any, *, theta: float = math.pi / 4,
                  t_end: float, kind: str = "fli", tol: float = 1e-9, method: str = "auto",
                  n_times: int = 200, workers: int = 2) -> xr.DataArray:
    """A chaos indicator on the grid ``(y, x)`` of starts ``(x, y, theta)``.

    Parameters
    ----------
    flow
        The stream function.
    x, y
        1-D grids of start positions (units L).
    theta = pi/4
        Start orientation (rad); ``pi/4`` is the paper's section.
    t_end
        Integration time (units L/U0), in ``(0, 1e5]``.
    kind = "fli"
        ``"fli"``, ``"megno"`` or ``"ftle"`` (see the module notes).
    tol = 1e-9
        heyoka tolerance.
    method = "auto"
        Field model, as :class:`~chaosfil.scene.Rigid`.
    n_times = 200
        Samples of ``ln |w|`` on ``[0, t_end]`` (the FLI maximum and the MEGNO average use them).
    workers = 2
        Threads.

    Returns
    -------
    xarray.DataArray
        Dims ``(y, x)``; attrs ``kind``, ``t_end``, ``theta``, ``tol``, ``method``, ``n_nodes``
        and the flow.
    """
    import heyoka as hy

    xs, ys = finite_array("x", x, 1), finite_array("y", y, 1)
    if xs.size == 0 or ys.size == 0:
        raise ValueError("x and y must each hold at least one value")
    theta = real("theta", theta)
    t_end = real("t_end", t_end, 0.0, 1e5, lo_open=True)
    kind = choice("kind", kind, KINDS)
    tol = real("tol", tol, 1e-16, 1e-3)
    n_times = integer("n_times", n_times, 2, 100_000)
    workers = integer("workers", workers, 1, 256)
    batch = int(hy.recommended_simd_size())
    ta, info = _template(flow, method, tol, batch)
    X, Y = np.meshgrid(xs, ys)
    starts = np.column_stack([X.ravel(), Y.ravel(), np.full(X.size, theta)])
    n = starts.shape[0]
    n_iter = -(-n // batch)
    pad = np.concatenate([starts, np.repeat(starts[-1:], n_iter * batch - n, axis=0)])
    grid = np.linspace(0.0, t_end, n_times)
    w0 = np.full(3, 1.0 / math.sqrt(3.0))
    pars = np.repeat(flow.param_values[:, None], batch, axis=1)

    def gen(tab: Any, i: int) -> Any:
        tab.set_time(np.zeros(batch))
        st = np.zeros((8, batch))
        st[:3] = pad[i * batch:(i + 1) * batch].T
        st[3:6] = w0[:, None]
        tab.state[:] = st
        if pars.size:
            tab.pars[:] = pars
        return tab

    res = hy.ensemble_propagate_grid_batch(copy.deepcopy(ta), grid, n_iter, gen,
                                           algorithm="thread", max_workers=workers)
    logw = np.empty((n_iter * batch, n_times))
    yint = np.empty_like(logw)
    for i, (*_, out) in enumerate(res):
        if not np.all(np.isfinite(out)):
            raise RuntimeError(f"indicator integration failed for starts {i * batch} to "
                               f"{(i + 1) * batch - 1} (non-finite state)")
        logw[i * batch:(i + 1) * batch] = out[:, 6, :].T
        yint[i * batch:(i + 1) * batch] = out[:, 7, :].T
    t = grid
    if kind == "fli":
        val = np.max(logw, axis=1)
    elif kind == "ftle":
        val = logw[:, -1] / t_end
    else:
        Yt = np.zeros_like(yint)
        Yt[:, 1:] = 2.0 * yint[:, 1:] / t[1:]
        val = np.trapezoid(Yt, t, axis=1) / t_end
    names = {"fli": "fast Lyapunov indicator", "megno": "mean MEGNO <Y>",
             "ftle": "finite-time Lyapunov exponent"}
    return xr.DataArray(
        val[:n].reshape(ys.size, xs.size), dims=("y", "x"),
        coords={"y": ("y", ys, {"units": "L"}), "x": ("x", xs, {"units": "L"})},
        name=kind, attrs={"kind": kind, "long_name": names[kind],
                          "units": "U0/L" if kind == "ftle" else "1", "t_end": t_end,
                          "theta": theta, "tol": tol, "method": info["method"],
                          "n_nodes": info["n_nodes"], "flow": repr(flow)})
