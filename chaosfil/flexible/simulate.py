"""``simulate``: many flexible filaments in a flow, in parallel, as an ``xarray.Dataset``."""

from __future__ import annotations

import math
import warnings
from concurrent.futures import ThreadPoolExecutor, as_completed

import numba
import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from chaosfil.domain import EXITED, NO_EDGES, SIDES, exit_vars
from chaosfil.flexible import _kernel_build as D
from chaosfil.flexible.filament import Flexible
from chaosfil.flexible.operators import arclength, null_weights
from chaosfil.flexible.stability import (
    DT_ACCURACY,
    DT_ACCURACY_BDF3,
    choose_dt,
    choose_order,
    dt_limits,
    strain_rate_bound,
)
from chaosfil.flows import StreamFunction
from chaosfil.results import index_coord

#: Largest number of halvings of dt below the initial one before a member is declared failed.
KMAX = 10

#: The solver's flag names by status code (``"exited"`` is :data:`chaosfil.domain.EXITED`).
STATUS_NAMES = ("ok", "adapted", "failed", "unstable", EXITED)
_REASONS = {
    D.R_NONE: "",
    D.R_DTLIMIT: "dt exceeded the explicit stability limit (flow term 2/(3a) or tension "
    "diffusion 16 eta/(9 T^2) for BDF2, 10/(21a) or 0.544 eta/T^2 for BDF3)",
    D.R_NONFINITE: "non-finite values appeared",
    D.R_RESOLUTION: "the shape became under-resolved (tangent angle jumps by more than "
    f"{D.MAX_DTHETA} rad between nodes; increase n)",
}


def _check_inputs(flow, filament, ic, t_end, dt_sample, theta0):
    if not isinstance(flow, StreamFunction):
        raise ValueError(f"flow must be a chaosfil.flows.StreamFunction, got {type(flow)!r}")
    if not isinstance(filament, Flexible):
        raise ValueError(f"filament must be a chaosfil.flexible.Flexible, got {type(filament)!r}")
    ic = np.array(ic, dtype=float, ndmin=2)
    if ic.ndim != 2 or ic.shape[1] != 3 or ic.shape[0] < 1:
        raise ValueError(
            f"ic must have shape (N, 3) = (x_c, y_c, theta_c) per member, got shape {ic.shape}"
        )
    if not np.all(np.isfinite(ic)):
        raise ValueError("ic must be finite")
    t_end, dt_sample = float(t_end), float(dt_sample)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be a finite number > 0 (units L/U0), got {t_end!r}")
    if not (math.isfinite(dt_sample) and 0 < dt_sample <= t_end):
        raise ValueError(f"dt_sample must be in (0, t_end] (units L/U0), got {dt_sample!r}")
    nsamp = int(round(t_end / dt_sample))
    if abs(nsamp * dt_sample - t_end) > 1e-9 * t_end:
        raise ValueError(f"t_end ({t_end!r}) must be a whole multiple of dt_sample ({dt_sample!r})")
    n = filament.n
    shapes = np.zeros((ic.shape[0], n))
    if theta0 is not None:
        th = np.array(theta0, dtype=float)
        if th.shape not in ((n,), (ic.shape[0], n)) or not np.all(np.isfinite(th)):
            raise ValueError(
                f"theta0 must be finite with shape ({n},) or ({ic.shape[0]}, {n}), "
                f"got shape {th.shape}"
            )
        shapes = shapes + th
    return ic, t_end, dt_sample, nsamp, shapes + ic[:, 2:3]


def _initial_state(kern, flow, filament, theta, ic):
    """Per-member (max|T + 9 theta_s^2|, node x, node y) of the initial shapes."""
    n = filament.n
    w = np.zeros((D.N_WORK, n + 4))
    g, vel = np.zeros(n), np.zeros(2)
    teff = np.zeros(len(ic))
    xs, ys = np.zeros((len(ic), n)), np.zeros((len(ic), n))
    for i in range(len(ic)):
        out = kern["rates"](
            theta[i], ic[i, 0], ic[i, 1], flow.param_values, filament.eta, filament.ds, w, g, vel
        )
        teff[i] = out[1]
        xs[i], ys[i] = w[D._X, :n], w[D._Y, :n]
    return teff, xs, ys


def _pick_dt(filament, a_est, teff, dt_sample):
    """Order, initial dt (rounded so that dt_sample / dt is an integer) and a warning, if any."""
    tmax = float(teff.max())
    order = choose_order(filament.scheme, filament.eta, a_est, tmax)
    if filament.dt is not None and filament.scheme == "auto":
        order = 3 if filament.dt <= min(dt_limits(filament.eta, a_est, tmax, 3)) else 2
    lim = min(dt_limits(filament.eta, a_est, tmax, order))
    note = ""
    if filament.dt is None:
        dt0 = choose_dt(filament.eta, a_est, tmax, order)
    elif filament.dt > lim:
        if not filament.adapt:
            raise ValueError(
                f"dt={filament.dt:g} exceeds the explicit stability limit {lim:.3g} of this "
                f"flow and filament (eta={filament.eta:g}, strain rate bound {a_est:.3g}, "
                f"initial max|T + 9 theta_s^2| {tmax:.3g}); use dt <= {lim:.3g}, dt=None, "
                "or adapt=True"
            )
        dt0 = choose_dt(filament.eta, a_est, tmax, order)
        note = (
            f"dt={filament.dt:g} exceeds the explicit stability limit {lim:.3g}; "
            f"using dt={dt0:.3g} instead (adapt=True)"
        )
    else:
        dt0 = filament.dt
    m0 = max(1, math.ceil(dt_sample / dt0 - 1e-9))
    return order, m0, note


def simulate(
    flow: StreamFunction,
    filament: Flexible,
    ic: np.ndarray,
    t_end: float,
    dt_sample: float,
    progress: bool = False,
    *,
    theta0: np.ndarray | None = None,
    keep_shapes: bool = False,
    workers: int | None = None,
    edges: np.ndarray | None = None,
) -> xr.Dataset:
    """Simulate flexible filaments in a steady flow.

    Parameters
    ----------
    flow
        The background flow (any :class:`~chaosfil.flows.StreamFunction`).
    filament
        The filament (``eta``, ``n``, ``dt``, ``adapt``, ``trig``).
    ic
        Shape (N, 3): per member the centre of mass ``x_c, y_c`` (units L) and the angle
        ``theta_c`` (radians) of a straight rod.
    t_end
        End time (units L/U0); a whole multiple of ``dt_sample``.
    dt_sample
        Output interval (units L/U0).
    progress
        Show a progress bar over members (tqdm).
    theta0
        Optional initial shapes: tangent angle at the ``n`` nodes, shape (n,) or (N, n); it
        is rotated by ``ic[:, 2]`` (the tangent angle is ``theta0 + theta_c``).
    keep_shapes
        Also return the node positions ``shape_x, shape_y`` and tangent angles
        ``shape_theta`` (member, time, s) at every sample.
    workers
        Threads (default: numba's thread count, at most N). Members run one per thread
        (a thread pool over a ``nogil`` numba kernel), so both cores are used.
    edges
        ``(x_lo, x_hi, y_lo, y_hi)`` (units L) of a bounded domain's block
        (:meth:`chaosfil.domain.BoundedArray.edges`), or ``None``. After every time step the
        centre of mass is tested (:func:`chaosfil.domain.segment_exit`); a member that left
        the block stops with status 4 (``exited``), its exit time interpolated linearly
        within that step, and its samples after that step are NaN. Adds ``exit_time`` and
        ``exit_side`` (:func:`chaosfil.domain.exit_vars`).

    Returns
    -------
    xarray.Dataset
        Dims ``member`` (N), ``time`` (``0, dt_sample, ..., t_end``) and, with
        ``keep_shapes``, ``s`` (n). Variables: ``x, y`` (CoM, units L) and ``theta``
        (angle of the end-to-end vector, unwrapped in time, radians), each (member, time);
        per member ``length_error`` (max over samples of ``|length - 1|``), ``max_tension``
        (max ``|T|`` over all steps), ``dt`` (smallest step used), ``dt_initial``, ``steps``,
        ``rollbacks`` (sampling intervals redone), ``status`` (0 ok, 1 adapted, 2 failed,
        3 unstable, 4 exited) and ``message``. Samples after a failure are NaN, and a warning
        is issued.

    Raises
    ------
    ValueError
        Bad input, or (``filament.adapt`` false) a ``dt`` above the initial stability limit.

    Notes
    -----
    Tangent-angle form of Tornberg & Shelley (2004), *J. Comput. Phys.* 196, 8-40, as in
    Hu, Chu, Shelley & Zhang (supplement): tension BVP, IMEX BDF2 with ``theta_ssss`` implicit
    and the rest extrapolated, Euler first step; buckling checked against Young & Shelley
    (2007), *Phys. Rev. Lett.* 99, 058303. See ``docs/flexible.md``.

    Examples
    --------
    >>> import numpy as np
    >>> import chaosfil as cf
    >>> from chaosfil.flexible import simulate
    >>> flow, filament = cf.CellularFlow(1.0), cf.Flexible(eta=50.0, n=33)
    >>> ds = simulate(flow, filament, np.array([[0.1, 0.2, 0.0]]), t_end=1.0, dt_sample=0.5)
    >>> ds.x.dims, ds.time.values.tolist(), str(ds.message.item())
    (('member', 'time'), [0.0, 0.5, 1.0], 'ok')
    >>> bool(ds.length_error.item() < 1e-12)                    # inextensible
    True
    """
    ic, t_end, dt_sample, nsamp, theta = _check_inputs(flow, filament, ic, t_end, dt_sample, theta0)
    kern = D.kernels_for(flow, filament.trig)
    teff, xs, ys = _initial_state(kern, flow, filament, theta, ic)
    a_est = strain_rate_bound(flow, xs, ys)
    order, m0, note = _pick_dt(filament, a_est, teff, dt_sample)
    if note:
        warnings.warn(note, UserWarning, stacklevel=2)
    nm, n = len(ic), filament.n
    out = {k: np.zeros((nm, nsamp + 1)) for k in ("x", "y", "theta")}
    shp = (nm, nsamp + 1, n) if keep_shapes else (nm, 1, 1)
    sx, sy, st = np.zeros(shp), np.zeros(shp), np.zeros(shp)
    diag = np.zeros((nm, D.N_DIAG))
    wnull = np.ascontiguousarray(null_weights(n))
    p = flow.param_values

    box = NO_EDGES.copy() if edges is None else np.array(edges, dtype=float).reshape(4)

    def one(i: int) -> None:
        kern["run_member"](
            theta[i],
            ic[i, 0],
            ic[i, 1],
            p,
            filament.eta,
            dt_sample,
            nsamp,
            m0,
            KMAX,
            filament.adapt,
            order,
            wnull,
            keep_shapes,
            box,
            out["x"][i],
            out["y"][i],
            out["theta"][i],
            sx[i],
            sy[i],
            st[i],
            diag[i],
        )

    one(0)  # compiles on first use, in this thread
    nthreads = min(nm, int(workers) if workers else numba.config.NUMBA_NUM_THREADS)
    _run_pool(one, range(1, nm), nthreads, progress, nm)
    ds = _to_dataset(
        flow, filament, out, (sx, sy, st), diag, dt_sample, nsamp, m0, keep_shapes, order
    )
    if edges is not None:
        ds = ds.assign(exit_vars(diag[:, D.D_EXIT_T], diag[:, D.D_EXIT_SIDE].astype(np.int64)))
    return ds


def _run_pool(fn, items, nthreads, progress, total) -> None:
    bar = None
    if progress:
        bar = tqdm(total=total, initial=1, desc="flexible filaments", unit="member")
    with ThreadPoolExecutor(max_workers=max(1, nthreads)) as pool:
        for fut in as_completed([pool.submit(fn, i) for i in items]):
            fut.result()
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()


def _message(d: np.ndarray, dt0: float) -> str:
    status, reason = int(d[D.D_STATUS]), _REASONS[int(d[D.D_REASON])]
    if status == D.OK:
        return "ok"
    if status == D.ADAPTED:
        return (
            f"dt adapted: {int(d[D.D_ROLLBACK])} sampling interval(s) redone because "
            f"{reason}; smallest dt {d[D.D_DTMIN]:.3g} (initial {dt0:.3g})"
        )
    if status == D.EXITED:
        side = SIDES[int(d[D.D_EXIT_SIDE])]
        redone = (
            f" (dt adapted: {int(d[D.D_ROLLBACK])} sampling interval(s) redone, smallest dt "
            f"{d[D.D_DTMIN]:.3g})"
            if int(d[D.D_ROLLBACK])
            else ""
        )
        return (
            f"exited the domain's block through the {side} side at t={d[D.D_EXIT_T]:g}; "
            f"samples after that step are NaN{redone}"
        )
    if status == D.FAILED:
        return (
            f"failed at t={d[D.D_TFAIL]:g}: {reason} even with dt={d[D.D_DTLAST]:.3g} "
            f"(2^{KMAX} below the initial {dt0:.3g}); samples after t are NaN"
        )
    return (
        f"unstable at t={d[D.D_TFAIL]:g}: {reason} with the fixed dt={dt0:.3g} "
        f"(adapt=False; smallest limit seen {d[D.D_DTLIM]:.3g}); samples after t are NaN"
    )


def _to_dataset(flow, filament, out, shapes, diag, dt_sample, nsamp, m0, keep, order) -> xr.Dataset:
    nm = diag.shape[0]
    dt0 = dt_sample / m0
    time = np.arange(nsamp + 1) * dt_sample
    status = diag[:, D.D_STATUS].astype(np.int8)
    messages = np.array([_message(d, dt0) for d in diag], dtype=object)
    mem = ("member",)
    ds = xr.Dataset(
        {
            "x": (("member", "time"), out["x"], {"units": "L", "long_name": "centre of mass x"}),
            "y": (("member", "time"), out["y"], {"units": "L", "long_name": "centre of mass y"}),
            "theta": (
                ("member", "time"),
                out["theta"],
                {"units": "rad", "long_name": "end-to-end orientation, unwrapped"},
            ),
            "length_error": (
                mem,
                diag[:, D.D_LENERR],
                {"units": "L", "long_name": "max over samples of |polygon length - 1|"},
            ),
            "max_tension": (
                mem,
                diag[:, D.D_TMAX],
                {"units": "B/L^2", "long_name": "max |T| over all steps"},
            ),
            "dt": (mem, diag[:, D.D_DTMIN], {"units": "L/U0", "long_name": "smallest step"}),
            "dt_initial": (mem, np.full(nm, dt0), {"units": "L/U0", "long_name": "first step"}),
            "steps": (
                mem,
                diag[:, D.D_STEPS].astype(np.int64),
                {"units": "1", "long_name": "time steps"},
            ),
            "rollbacks": (
                mem,
                diag[:, D.D_ROLLBACK].astype(np.int64),
                {"units": "1", "long_name": "sampling intervals redone with a smaller dt"},
            ),
            "status": (
                mem,
                status,
                {
                    "units": "1",
                    "long_name": "solver outcome flag",
                    "flag_values": np.arange(len(STATUS_NAMES), dtype=np.int8),
                    "flag_meanings": " ".join(STATUS_NAMES),
                },
            ),
            "message": (mem, messages, {"long_name": "what the solver reports"}),
        },
        coords={
            "member": index_coord("member", n=nm),
            "time": ("time", time, {"units": "L/U0", "long_name": "time"}),
        },
        attrs={
            "model": "flexible",
            "method": f"tangent-angle IMEX BDF{order} (Tornberg & Shelley 2004), theta_ssss "
            "implicit, " + ("Euler first step" if order == 2 else "started by BDF2 sub-steps"),
            "scheme": f"bdf{order}",
            "flow": repr(flow),
            "eta": filament.eta,
            "n": filament.n,
            "trig": filament.trig,
            "dt_sample": dt_sample,
            "dt_accuracy_cap": DT_ACCURACY if order == 2 else DT_ACCURACY_BDF3,
            "success": int(bool(np.all((status <= D.ADAPTED) | (status == D.EXITED)))),
        },
    )
    if keep:
        dims = ("member", "time", "s")
        ds["shape_x"] = (dims, shapes[0], {"units": "L", "long_name": "node x"})
        ds["shape_y"] = (dims, shapes[1], {"units": "L", "long_name": "node y"})
        ds["shape_theta"] = (dims, shapes[2], {"units": "rad", "long_name": "tangent angle"})
        ds = ds.assign_coords(s=("s", arclength(filament.n), {"units": "L"}))
    bad = (status == D.FAILED) | (status == D.UNSTABLE)
    if bad.any():
        warnings.warn(
            f"{int(bad.sum())} of {nm} flexible filament(s) did not finish: {messages[bad][0]}",
            RuntimeWarning,
            stacklevel=3,
        )
    elif (status == D.ADAPTED).any():
        warnings.warn(
            f"{int((status == D.ADAPTED).sum())} of {nm} flexible filament(s) "
            f"adapted dt: {messages[status == D.ADAPTED][0]}",
            UserWarning,
            stacklevel=3,
        )
    return ds
