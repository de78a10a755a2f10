"""The rigid-filament vector field (Hu et al. 2022, Eqs. 3–4) and its heyoka integrators.

State ``Z = (x, y, theta)``: centre of mass in units of L, orientation in radians (the rod
``r(s) = r_c + s (cos theta, sin theta)``, ``s in [-1/2, 1/2]``). With ``H = int Phi(r(s)) ds``,

    xdot = dH/dy,   ydot = -dH/dx,   thetadot = 12 H - 6 (Phi(r(1/2)) + Phi(r(-1/2))).

``H`` and ``grad H`` are computed by Gauss–Legendre quadrature (:mod:`chaosfil.quadrature`, node
count from the flow's wavenumber and the tolerance) or, for the unperturbed cellular flow, by the
closed form

    H = [cos k(x-y) sinc(k(c-s)/2) - cos k(x+y) sinc(k(c+s)/2)] / (2k),  k = pi gamma,

written with a Taylor branch near the removable singularity so that it and every derivative stay
finite at ``theta = pi/4`` (the Poincaré section). Flow parameters are ``hy.par``: a sweep reuses
one compiled integrator per (model structure, method, nodes, tolerance, kind).
"""

from __future__ import annotations

import copy
import math
import threading
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np

from chaosfil.flows import CellularFlow, StreamFunction
from chaosfil.quadrature import gauss_legendre, node_count

__all__ = ["rigid_rhs", "rigid_field", "closed_form_available", "event_integrator", "Method",
           "theta_rate_bound"]

Method = Literal["auto", "quadrature", "closed"]

#: Smallest quadrature tolerance the node rule is asked for (the field is then exact to rounding).
_FIELD_TOL_FLOOR = 1e-20


def closed_form_available(flow: StreamFunction) -> bool:
    """True when the closed-form H applies (the unperturbed :class:`CellularFlow`)."""
    return isinstance(flow, CellularFlow) and flow.eps == 0.0


def resolve_method(flow: StreamFunction, method: Method) -> str:
    """``"closed"`` or ``"quadrature"`` for ``method`` in {"auto", "quadrature", "closed"}."""
    if method not in ("auto", "quadrature", "closed"):
        raise ValueError(f"method must be 'auto', 'quadrature' or 'closed', got {method!r}")
    if method == "closed" and not closed_form_available(flow):
        raise ValueError("method='closed' needs the unperturbed CellularFlow (eps=0); "
                         f"got {flow!r}; use method='quadrature'")
    if method == "auto":
        return "closed" if closed_form_available(flow) else "quadrature"
    return method


def nodes_for(flow: StreamFunction, tol: float) -> int:
    """Gauss–Legendre node count for ``flow`` whose field error is below ``tol``."""
    return node_count(flow.wavenumber, flow.amplitude, max(min(tol, 1e-2), _FIELD_TOL_FLOOR))


def theta_rate_bound(flow: StreamFunction) -> float:
    """Upper bound on ``|thetadot|`` (rad per L/U0): ``24 max|Phi|``."""
    return 24.0 * flow.amplitude


# --------------------------------------------------------------------------- expressions
#: Taylor branch of sinc: (z^2 bound, polynomial degree in z^2) for integrator tolerances
#: >= 1e-8 and below. Truncation at the branch edge: (1e-2)^4/9! = 3e-14 and 1/25! = 6e-26.
_SINC_BRANCHES = ((1e-8, 1e-2, 3), (0.0, 1.0, 11))


def _safe_sinc(z: Any, tol: float = 0.0) -> Any:
    """``sin(z)/z`` finite, with well-conditioned Taylor coefficients of every order.

    Near ``z = 0`` the Taylor polynomial ``sum_{n<=d} (-1)^n z^(2n)/(2n+1)!`` replaces the
    quotient. For tight tolerances (< 1e-8) the branch is wide (``z^2 < 1``, ``d = 11``):
    heyoka's division recurrence for ``sin(z)/z`` is ill-conditioned while ``|z|`` is small
    compared with its change over a step, which spoils high-order coefficients (and the
    variational equations) at the 1e-14 level long before ``z = 0``. For looser tolerances that
    level is irrelevant and a narrow branch (``z^2 < 1e-2``, ``d = 3``) costs ~15 % less. The
    divisor is guarded so that neither branch is ever evaluated at ``z = 0``.
    """
    import heyoka as hy

    r2, deg = next((r, d) for t, r, d in _SINC_BRANCHES if tol >= t)
    z2 = z * z
    near = hy.lt(z2, r2)
    coeffs = [(-1.0) ** n / math.factorial(2 * n + 1) for n in range(deg + 1)]
    poly = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        poly = c + z2 * poly
    return hy.select(near, poly, hy.sin(z) / hy.select(near, 1.0, z))


def _closed_form_field(flow: CellularFlow, x: Any, y: Any, th: Any,
                       tol: float = 0.0) -> list[Any]:
    import heyoka as hy

    g = hy.par[0]
    k = hy.pi * g
    c, s = hy.cos(th), hy.sin(th)
    sa, sb = _safe_sinc(k * (c - s) * 0.5, tol), _safe_sinc(k * (c + s) * 0.5, tol)
    dm, dp = k * (x - y), k * (x + y)
    h = (hy.cos(dm) * sa - hy.cos(dp) * sb) / (2.0 * k)
    h_x = (hy.sin(dp) * sb - hy.sin(dm) * sa) * 0.5
    h_y = (hy.sin(dm) * sa + hy.sin(dp) * sb) * 0.5
    # Phi(r(1/2)) + Phi(r(-1/2)) by product-to-sum, reusing the arguments of H
    ends = (hy.cos(dm) * hy.cos(0.5 * k * (c - s)) - hy.cos(dp) * hy.cos(0.5 * k * (c + s))) / k
    return [h_y, -h_x, 12.0 * h - 6.0 * ends]


def _quadrature_field(flow: StreamFunction, x: Any, y: Any, th: Any, n: int,
                      fp_type: Any = float) -> list[Any]:
    import heyoka as hy

    nodes, weights = gauss_legendre(n, fp_type)
    # constants carry the integrator's precision (float64 nodes would cap a long-double
    # reference at ~1e-14)
    const = float if fp_type is float else (lambda v: hy.expression(fp_type(v)))
    c, s = hy.cos(th), hy.sin(th)
    h = h_x = h_y = 0.0
    for si, wi in zip(nodes, weights, strict=True):
        xi, yi = x + const(si) * c, y + const(si) * s
        h = h + const(wi) * flow.heyoka_phi(xi, yi)
        h_x = h_x + const(wi) * flow.heyoka_phi(xi, yi, which="phi_x")
        h_y = h_y + const(wi) * flow.heyoka_phi(xi, yi, which="phi_y")
    phi_p = flow.heyoka_phi(x + 0.5 * c, y + 0.5 * s)
    phi_m = flow.heyoka_phi(x - 0.5 * c, y - 0.5 * s)
    return [h_y, -h_x, 12.0 * h - 6.0 * (phi_p + phi_m)]


def rigid_field(flow: StreamFunction, method: Method = "auto", n_nodes: int | None = None,
                tol: float = 1e-15, fp_type: Any = float
                ) -> tuple[list[Any], list[Any], dict[str, Any]]:
    """Heyoka variables ``[x, y, theta]``, field expressions and a model description.

    ``tol`` is the integrator tolerance the field is built for: it picks the quadrature node
    count (when ``n_nodes`` is None) and the Taylor branch of the closed form's sinc; ``fp_type``
    sets the precision of the quadrature constants. The description (``method``, ``n_nodes``)
    goes into results; flow parameters are ``hy.par[i]`` in ``flow.param_names`` order.
    """
    import heyoka as hy

    x, y, th = hy.make_vars("x", "y", "theta")
    m = resolve_method(flow, method)
    if m == "closed":
        exprs, n = _closed_form_field(flow, x, y, th, tol), 0  # type: ignore[arg-type]
    else:
        n = int(n_nodes) if n_nodes is not None else nodes_for(flow, tol)
        exprs = _quadrature_field(flow, x, y, th, n, fp_type)
    return [x, y, th], exprs, {"method": m, "n_nodes": n}


# --------------------------------------------------------------------- compiled objects
_CFUNCS: dict[tuple[str, str, int], Any] = {}


def _cfunc(flow: StreamFunction, method: str, n: int) -> Any:
    """The compiled field of ``flow``'s structure (parameters are runtime inputs)."""
    import heyoka as hy

    key = (flow.structure_key, method, n)
    if key not in _CFUNCS:
        vars_, exprs, _ = rigid_field(flow, method, n if method == "quadrature" else None)
        _CFUNCS[key] = hy.cfunc(exprs, vars_)
    return _CFUNCS[key]


_EVENT_TEMPLATES: dict[tuple[Any, ...], Any] = {}


def event_integrator(flow: StreamFunction, method: str, n: int, tol: float, tag: str,
                     make_events: Any) -> Any:
    """A scalar integrator of the rigid field with non-terminal events, compiled once per
    (flow structure, method, nodes, tolerance, ``tag``).

    ``make_events(vars_, npar)`` returns the ``hy.nt_event`` list; the events may use one extra
    parameter ``hy.par[npar]`` after the flow's (so ``pars`` has ``npar + 1`` entries).
    Callers deep-copy the returned template (its event callbacks are copied with it).
    """
    import heyoka as hy

    key = (flow.structure_key, method, n, tol, tag)
    if key not in _EVENT_TEMPLATES:
        vars_, exprs, _ = rigid_field(flow, method, n if method == "quadrature" else None,
                                      tol=tol)
        npar = len(flow.param_names)
        _EVENT_TEMPLATES[key] = hy.taylor_adaptive(
            list(zip(vars_, exprs, strict=True)), np.zeros(3), tol=tol,
            pars=np.ones(npar + 1), nt_events=make_events(vars_, npar))
    return _EVENT_TEMPLATES[key]


def rigid_rhs(flow: StreamFunction, Z: Any, method: Method = "auto",
              n_nodes: int | None = None, tol: float = 1e-15) -> np.ndarray:
    """The rigid vector field ``F(Z)`` (units: L/(L/U0) for x, y; rad/(L/U0) for theta).

    Parameters
    ----------
    flow
        The background flow.
    Z
        States ``(..., 3)`` = ``(x, y, theta)``; x, y in units of L, theta in radians.
    method
        ``"closed"`` (unperturbed cellular flow only), ``"quadrature"`` (Gauss–Legendre) or
        ``"auto"`` (closed form where it applies).
    n_nodes
        Quadrature nodes; by default the smallest count whose error bound is below ``tol``.
    tol
        Target field accuracy used by the node rule.

    Returns
    -------
    numpy.ndarray
        ``(..., 3)`` array ``(xdot, ydot, thetadot)``, evaluated by the same compiled heyoka
        expressions the integrators use (Hu et al. 2022, Eqs. 3–4).
    """
    Z = np.asarray(Z, dtype=float)
    if Z.shape[-1:] != (3,):
        raise ValueError(f"Z must have shape (..., 3) = (x, y, theta), got {Z.shape}")
    if not np.all(np.isfinite(Z)):
        raise ValueError("Z must be finite")
    m = resolve_method(flow, method)
    n = 0 if m == "closed" else (int(n_nodes) if n_nodes is not None else nodes_for(flow, tol))
    cf = _cfunc(flow, m, n)
    flat = Z.reshape(-1, 3).T.copy()
    pars = np.repeat(flow.param_values[:, None], flat.shape[1], axis=1)
    out = cf(flat, pars=pars) if flow.param_names else cf(flat)
    return np.asarray(out).T.reshape(Z.shape)


class IntegratorCache:
    """Compiled heyoka integrators, built once per key and copied for use.

    Keys: (flow structure, method, nodes, tolerance, batch size, fp type, compact mode).
    :meth:`get` returns a private deep copy; :meth:`thread_copy` returns the calling thread's
    own copy, made once and reused by every later call on that thread (the caller resets
    state, time and parameters). heyoka's on-disk JIT cache makes a rebuild in a new process
    cheap as well.
    """

    def __init__(self) -> None:
        self._store: dict[tuple[Any, ...], Any] = {}
        self._lock = threading.Lock()
        self._local = threading.local()

    def _template(self, flow: StreamFunction, method: str, n: int, tol: float,
                  batch: int | None, fp_type: Any, compact_mode: bool) -> tuple[Any, Any]:
        import heyoka as hy

        key = (flow.structure_key, method, n, tol, batch, np.dtype(fp_type).str, compact_mode)
        with self._lock:
            if key not in self._store:
                vars_, exprs, _ = rigid_field(flow, method, n if method == "quadrature" else None,
                                              tol=tol, fp_type=fp_type)
                sys = list(zip(vars_, exprs, strict=True))
                npar = len(flow.param_names)
                if batch is None:
                    ta = hy.taylor_adaptive(sys, np.zeros(3, dtype=fp_type), tol=fp_type(tol),
                                            pars=np.ones(npar, dtype=fp_type), fp_type=fp_type,
                                            compact_mode=compact_mode)
                else:
                    ta = hy.taylor_adaptive_batch(sys, np.zeros((3, batch)), tol=tol,
                                                  pars=np.ones((npar, batch)),
                                                  compact_mode=compact_mode)
                self._store[key] = ta
            return key, self._store[key]

    def get(self, flow: StreamFunction, method: str, n: int, tol: float, batch: int | None,
            fp_type: Any = float, compact_mode: bool = False) -> Any:
        """A private deep copy of the compiled integrator for this key."""
        return copy.deepcopy(self._template(flow, method, n, tol, batch, fp_type,
                                            compact_mode)[1])

    def thread_copy(self, flow: StreamFunction, method: str, n: int, tol: float,
                    batch: int | None, fp_type: Any = float, compact_mode: bool = False) -> Any:
        """The calling thread's reusable copy of the compiled integrator for this key."""
        key, tpl = self._template(flow, method, n, tol, batch, fp_type, compact_mode)
        mine = self._local.__dict__.setdefault("copies", {})
        if key not in mine:
            mine[key] = copy.deepcopy(tpl)
        return mine[key]


_POOLS: dict[int, Any] = {}


def _pool(workers: int) -> Any:
    """A persistent thread pool of ``workers`` threads (kept so that their integrator copies
    survive between calls)."""
    from concurrent.futures import ThreadPoolExecutor

    if workers not in _POOLS:
        _POOLS[workers] = ThreadPoolExecutor(max_workers=workers,
                                             thread_name_prefix="chaosfil-rigid")
    return _POOLS[workers]


INTEGRATORS = IntegratorCache()


def _unwrap_from(prev: np.ndarray, wrapped: np.ndarray) -> np.ndarray:
    """Unwrap angles ``wrapped (T, ...)`` continuing from the unwrapped ``prev (...)``."""
    seq = np.concatenate([prev[None], wrapped], axis=0)
    d = np.diff(seq, axis=0)
    d = (d + np.pi) % (2 * np.pi) - np.pi
    return prev[None] + np.cumsum(d, axis=0)


def sample_times(t_end: float, dt_sample: float) -> np.ndarray:
    """Sampling grid ``0, dt, 2 dt, ..., t_end`` (t_end included, the last step may be short)."""
    n = int(math.floor(t_end / dt_sample + 1e-9))
    t = np.arange(n + 1) * dt_sample
    if t_end - t[-1] > 1e-9 * dt_sample:
        t = np.append(t, t_end)
    return t


def _fine_grids(times: np.ndarray, sub: int, batch: int | None) -> list[tuple[int, int, Any]]:
    """The internal sampling grids, chunk by chunk: ``(i0, i1, grid)`` with ``sub`` points per
    output interval between ``times[i0]`` and ``times[i1]`` (repeated over a batch's lanes)."""
    chunk = max(1, 4096 // sub)
    out = []
    for i0 in range(0, times.size - 1, chunk):
        i1 = min(i0 + chunk, times.size - 1)
        fine = np.linspace(times[i0], times[i1], (i1 - i0) * sub + 1)
        out.append((i0, i1, fine if batch is None else np.repeat(fine[:, None], batch, axis=1)))
    return out


def _propagate_batch(ta: Any, Z0: np.ndarray, pars: np.ndarray, times: np.ndarray,
                     grids: list[tuple[int, int, Any]], sub: int,
                     reducer: Any) -> tuple[np.ndarray, list[str], int]:
    """Propagate one batch (or scalar) integrator over ``times`` on the internal ``grids``
    (:func:`_fine_grids`), unwrapping theta. Returns ``(states (T, 3, B), statuses, steps)``."""
    import heyoka as hy

    batch = Z0.shape[1]
    scalar = not hasattr(ta, "batch_size")
    if scalar:
        ta.time = Z0.dtype.type(0)
    else:
        ta.set_time(np.zeros(batch))
    ta.state[:] = Z0[:, 0] if scalar else Z0
    ta.pars[:] = pars[:, 0] if scalar else pars
    out = np.empty((times.size, 3, batch), dtype=Z0.dtype)
    out[0] = Z0
    theta_prev = Z0[2].copy()
    ta.state[2] = ta.state[2] % (2 * np.pi)
    status, steps = ["success"] * batch, 0
    ok = (hy.taylor_outcome.time_limit, hy.taylor_outcome.success)
    sel = slice(sub - 1, None, sub)
    for i0, i1, grid in grids:
        res = ta.propagate_grid(grid, callback=reducer)
        if scalar:
            vals, outcomes, steps = res[-1][:, :, None], [res[0]], steps + int(res[3])
        else:
            vals, outcomes = res[-1], [r[0] for r in ta.propagate_res]
            steps += int(max(r[3] for r in ta.propagate_res))
        fine_theta = _unwrap_from(theta_prev, vals[1:, 2, :])
        theta_prev = fine_theta[-1]
        out[i0 + 1:i1 + 1, :2] = vals[1:][sel, :2]
        out[i0 + 1:i1 + 1, 2] = fine_theta[sel]
        finite = np.isfinite(vals).all(axis=(0, 1))
        if not finite.all() or any(o not in ok for o in outcomes):
            for k in range(batch):
                if not finite[k] or outcomes[0 if scalar else k] not in ok:
                    status[k] = f"failed near t={times[i0]:g}: {outcomes[0 if scalar else k]}"
            out[i1 + 1:] = np.nan
            break
    return out, status, steps


def integrate(flow: StreamFunction, ic: np.ndarray, times: np.ndarray, tol: float,
              method: Method = "auto", n_nodes: int | None = None, fp_type: Any = float,
              workers: int = 2, progress: bool = False) -> dict[str, Any]:
    """Integrate rigid filaments from ``ic (N, 3)`` and sample them at ``times``.

    Returns a dict with ``states (N, T, 3)`` (theta unwrapped), ``status`` (N,), ``steps``,
    ``method`` and ``n_nodes``. Members run in batches of twice heyoka's recommended SIMD size
    on a persistent pool of ``workers`` threads (heyoka releases the GIL while propagating a
    grid); ``fp_type`` other than float64 (e.g. ``numpy.longdouble`` for references) uses
    scalar integrators.
    """
    import heyoka as hy

    from chaosfil._progress import progress_bar

    m = resolve_method(flow, method)
    n = 0 if m == "closed" else (int(n_nodes) if n_nodes is not None else nodes_for(flow, tol))
    ic = np.asarray(ic, dtype=float)
    nmem = ic.shape[0]
    scalar = fp_type is not float  # one member still runs in a (padded) batch: same bits
    # two SIMD vectors per lane group: measured 1.3-1.8x faster than one on small ensembles
    # (fewer Python-level batches) and on long runs (dispersal)
    batch = 1 if scalar else 2 * int(hy.recommended_simd_size())
    # internal sampling so that theta moves by < pi/2 between points: exact unwrapping
    dt_out = float(np.max(np.diff(times))) if times.size > 1 else 1.0
    sub = max(1, math.ceil(dt_out * theta_rate_bound(flow) / (0.5 * math.pi)))
    pars_all = flow.param_values
    key = (flow, m, n, tol, None if scalar else batch, fp_type, fp_type is not float)
    INTEGRATORS.thread_copy(*key)  # compile once, on this thread, before the pool starts
    t_fp = times.astype(fp_type)
    grids = _fine_grids(t_fp, sub, None if scalar else batch)
    pars = np.repeat(pars_all[:, None], batch, axis=1).astype(fp_type)
    states = np.empty((nmem, times.size, 3))
    status = np.empty(nmem, dtype=object)
    starts = list(range(0, nmem, batch))
    # each task is a run of consecutive batches, so that Python overhead is paid per task
    per_task = max(1, min(16, len(starts) // (4 * max(1, workers))))
    tasks = [starts[i:i + per_task] for i in range(0, len(starts), per_task)]

    def job(task: list[int]) -> int:
        ta = INTEGRATORS.thread_copy(*key)  # this worker's copy, reused across calls
        reducer = hy.callback.angle_reducer([hy.expression("theta")])
        steps = 0
        for start in task:
            idx = np.minimum(np.arange(start, start + batch), nmem - 1)
            st, stt, nst = _propagate_batch(ta, ic[idx].T.astype(fp_type), pars, t_fp, grids,
                                            sub, reducer)
            k = min(batch, nmem - start)
            states[start:start + k] = np.moveaxis(st[:, :, :k], 2, 0)
            status[start:start + k] = stt[:k]
            steps += nst
        return steps

    total_steps = 0
    with progress_bar(len(starts), "rigid filaments", progress) as bar:
        for task, steps in zip(tasks, _pool(max(1, workers)).map(job, tasks), strict=True):
            total_steps += steps
            bar.update(len(task))
    return {"states": states, "status": status.astype(str), "steps": total_steps,
            "method": m, "n_nodes": n}


def reference_states(flow: StreamFunction, ic: Sequence[float], times: np.ndarray,
                     tol: float = 1e-18) -> np.ndarray:
    """A long-double (``numpy.longdouble``) heyoka reference trajectory ``(T, 3)``.

    Uses quadrature with nodes for ``tol`` (not the closed form), so it is independent of the
    fast path; on x86-64 long double carries 64 mantissa bits (~1e-19).
    """
    res = integrate(flow, np.asarray(ic, dtype=float)[None], times, tol=tol,
                    method="quadrature", fp_type=np.longdouble, workers=1)
    return res["states"][0]
