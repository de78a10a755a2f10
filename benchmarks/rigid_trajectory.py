"""Work-precision study of the rigid-filament trajectory.

Run from the repository root::

    python -m benchmarks.rigid_trajectory          # full (~5 min)
    python -m benchmarks.rigid_trajectory --quick  # < 2 min, docs/ untouched

One seeded ensemble (uniform in the unit cell ``[-W, W]^2``, ``W = 1/gamma``, and in theta on
``[0, 2 pi)``) is integrated to ``T = 10 L/U0`` by every method:

* heyoka through :func:`chaosfil.rigid._integrate` — closed-form H over a tolerance sweep,
  Gauss–Legendre quadrature over a node-count sweep (and the node rule's choice), SIMD batches
  on 2 threads, on 1 thread (``workers=1``) and a loop of one-member (scalar) calls;
* heyoka through a lean driver written here (one integrator copy per thread, batches to ``T``,
  no output grid), to separate the integrator's cost from ``integrate``'s bookkeeping;
* the paper's method: RK4 with Simpson's rule on 101 nodes, in numba
  (:mod:`benchmarks._paper_method`), parallel over members on 2 threads;
* scipy's ``solve_ivp`` DOP853 (closed-form field compiled with numba), serial loop.

The error of a member is ``max(|dx|, |dy|, |dtheta|)`` at ``T`` against a long-double heyoka
reference (:func:`chaosfil.rigid.reference_states`, tol 1e-18, cached in :data:`CACHE`); tables
show the median over members. Times are wall-clock for the whole ensemble, median of several
repeats after one untimed warm-up run (so JIT compilation of heyoka and numba is excluded). The
result goes to ``docs/accuracy.md`` (section ``rigid``) and ``docs/accuracy_rigid*.png``.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import chaosfil
from benchmarks import _paper_method as pm
from benchmarks._report import DOCS, cpu_model, write_section
from chaosfil import rigid
from chaosfil.rigid_model import rigid_model

T_END = 10.0
SEED = 20261214
#: The long-double references (``.npz``, read without pickle) in the user's cache directory.
CACHE = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "chaosfil-bench"
WORKERS = 2
COMMAND = "python -m benchmarks.rigid_trajectory"


# ------------------------------------------------------------------------------ data
@dataclass
class Result:
    """One method configuration: its median wall time and per-member errors."""

    group: str
    label: str
    time_s: float
    errors: np.ndarray
    note: str = ""
    extra: dict[str, Any] = field(default_factory=dict)
    fn: Callable[[], np.ndarray] | None = field(default=None, repr=False)

    @property
    def median_error(self) -> float:
        """Median over members of the per-member max-norm error at ``T``."""
        return float(np.median(self.errors))

    @property
    def p90_error(self) -> float:
        """90th percentile over members of the per-member error."""
        return float(np.percentile(self.errors, 90))


def initial_conditions(n: int, gamma: float, seed: int = SEED) -> np.ndarray:
    """``(n, 3)`` states uniform in ``[-W, W]^2 x [0, 2 pi)`` (``W = 1/gamma``, units L, rad)."""
    rng = np.random.default_rng(seed)
    w = 1.0 / gamma
    return np.column_stack(
        [rng.uniform(-w, w, n), rng.uniform(-w, w, n), rng.uniform(0.0, 2.0 * np.pi, n)]
    )


def references(flow: chaosfil.CellularFlow, ic: np.ndarray, t_end: float = T_END) -> np.ndarray:
    """Long-double reference states at ``t_end`` ``(N, 3)``, cached in an .npz in :data:`CACHE`."""
    CACHE.mkdir(parents=True, exist_ok=True)
    path = CACHE / f"rigid_ref_g{flow.gamma:g}_T{t_end:g}_N{len(ic)}_s{SEED}.npz"
    if path.exists():
        with np.load(path) as z:
            if z["ic"].shape == ic.shape and np.array_equal(z["ic"], ic):
                return z["ref"]
    times = np.array([0.0, t_end])
    t0 = time.perf_counter()
    with ThreadPoolExecutor(WORKERS) as pool:
        ref = np.array(
            list(pool.map(lambda z: rigid.reference_states(flow, z, times)[-1].astype(float), ic))
        )
    print(
        f"  references for gamma={flow.gamma:g}: {len(ic)} in {time.perf_counter() - t0:.1f} s",
        flush=True,
    )
    np.savez(path, ic=ic, ref=ref)
    return ref


_LD_TA: dict[int, Any] = {}


def exact_constant_reference(gamma: float, ic: np.ndarray, n_nodes: int = 16) -> np.ndarray:
    """An independent long-double reference at ``T`` ``(N, 3)``: 16-point Gauss–Legendre whose
    nodes and weights are computed with mpmath and entered as long-double constants (chaosfil's
    expressions carry float64 constants), pi as heyoka's exact ``hy.pi``, tol 1e-18, theta not
    reduced. Used to measure the error floor of :func:`chaosfil.rigid.reference_states`."""
    import heyoka as hy
    import mpmath

    ld = np.longdouble
    if n_nodes not in _LD_TA:
        mpmath.mp.dps = 40
        x, y, th = hy.make_vars("x", "y", "theta")
        k = hy.pi * hy.par[0]
        c, s = hy.cos(th), hy.sin(th)

        def num(v: Any) -> Any:
            return hy.expression(ld(mpmath.nstr(v, 30)))

        def phi(a: Any, b: Any) -> Any:
            return hy.sin(k * a) * hy.sin(k * b) / k

        h = hx = hy_ = hy.expression(ld(0))
        for x0 in np.polynomial.legendre.leggauss(n_nodes)[0]:
            r = mpmath.findroot(lambda t: mpmath.legendre(n_nodes, t), mpmath.mpf(x0))
            w = 2 / ((1 - r**2) * mpmath.diff(lambda t: mpmath.legendre(n_nodes, t), r) ** 2)
            si, wi = num(r / 2), num(w / 2)
            a, b = x + si * c, y + si * s
            h = h + wi * phi(a, b)
            hx = hx + wi * hy.cos(k * a) * hy.sin(k * b)
            hy_ = hy_ + wi * hy.sin(k * a) * hy.cos(k * b)
        half = num(mpmath.mpf(1) / 2)
        rhs = [
            hy_,
            -hx,
            num(12) * h
            - num(6) * (phi(x + half * c, y + half * s) + phi(x - half * c, y - half * s)),
        ]
        _LD_TA[n_nodes] = hy.taylor_adaptive(
            list(zip([x, y, th], rhs, strict=True)),
            np.zeros(3, dtype=ld),
            tol=ld(1e-18),
            fp_type=ld,
            pars=np.ones(1, dtype=ld),
            compact_mode=True,
        )
    ta = _LD_TA[n_nodes]
    out = np.empty((len(ic), 3))
    for i, z in enumerate(ic):
        ta.time = ld(0)
        ta.state[:] = z.astype(ld)
        ta.pars[0] = ld(gamma)
        ta.propagate_until(ld(T_END))
        out[i] = ta.state.astype(float)
    return out


def member_errors(
    states: np.ndarray, ref: np.ndarray, theta_reduced: bool = False
) -> tuple[np.ndarray, int]:
    """Per-member ``max(|dx|, |dy|, |dtheta|)`` and the number of members whose unwrapped theta
    is off by a multiple of 2 pi (an unwrapping slip). With ``theta_reduced`` theta is compared
    modulo 2 pi (for drivers that keep theta reduced instead of unwrapped)."""
    d = np.abs(states - ref)
    dth = states[:, 2] - ref[:, 2]
    wrapped = np.abs(dth - 2 * np.pi * np.round(dth / (2 * np.pi)))
    slips = 0 if theta_reduced else int(np.sum(np.abs(np.abs(dth) - wrapped) > 1.0))
    if theta_reduced:
        d[:, 2] = wrapped
    err = np.where(np.isfinite(d).all(axis=1), d.max(axis=1), np.inf)
    return err, slips


def timed(
    fn: Callable[[], np.ndarray],
    repeats: int,
    budget: float = 0.5,
    warm: Callable[[], Any] | None = None,
) -> tuple[dict[str, float], np.ndarray]:
    """Warm up once untimed (``warm`` or ``fn``: JIT compilation), then run ``fn`` at least
    ``repeats`` times, and more (up to 50) while the runs total less than ``budget`` seconds, so
    that short timings on a shared machine get a stable median. Returns the median and minimum
    wall time and the median process CPU time (all threads), and the last result."""
    (warm or fn)()
    wall: list[float] = []
    cpu: list[float] = []
    while len(wall) < repeats or (sum(wall) < budget and len(wall) < 50):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return {
        "wall": float(np.median(wall)),
        "wall_min": float(np.min(wall)),
        "cpu": float(np.median(cpu)),
        "n": len(wall),
    }, out


# --------------------------------------------------------------------------- methods
def heyoka_integrate(
    flow: chaosfil.CellularFlow,
    ic: np.ndarray,
    tol: float,
    method: str,
    n_nodes: int | None = None,
    workers: int = WORKERS,
) -> np.ndarray:
    """States at ``T`` from :func:`chaosfil.rigid._integrate` sampled at ``t = [0, T]``."""
    res = rigid._integrate(
        flow,
        ic,
        np.array([0.0, T_END]),
        tol,
        method=method,  # type: ignore
        n_nodes=n_nodes,
        workers=workers,
    )
    return res["states"][:, -1]


def heyoka_integrate_loop(flow: chaosfil.CellularFlow, ic: np.ndarray, tol: float) -> np.ndarray:
    """One :func:`chaosfil.rigid._integrate` call per member (N = 1: scalar integrator)."""
    return np.array([heyoka_integrate(flow, z[None], tol, "closed", workers=1)[0] for z in ic])


#: Per-thread integrator copies kept between calls by ``heyoka_direct(..., reuse=True)``.
_WORKSPACE: dict[tuple[Any, ...], list[Any]] = {}


def heyoka_direct(
    flow: chaosfil.CellularFlow,
    ic: np.ndarray,
    tol: float,
    workers: int = WORKERS,
    batch: bool = True,
    reuse: bool = False,
) -> np.ndarray:
    """A lean heyoka driver: one copy of the compiled closed-form integrator per thread, each
    thread propagating its contiguous share of SIMD batches (or single members) straight to
    ``T`` with theta kept in ``[0, 2 pi)`` by heyoka's angle reducer. With ``reuse`` the copies
    are kept for the next call (a persistent workspace), otherwise made afresh (one
    ``deepcopy`` per thread). Returns states with theta reduced."""
    import heyoka as hy

    b = int(hy.recommended_simd_size()) if batch else None
    lanes = b or 1
    key = (flow.structure_key, tol, b, workers)
    if reuse and key in _WORKSPACE:
        tas = _WORKSPACE[key]
    else:
        tpl = copy.deepcopy(rigid_model(flow, "closed", None, tol).plain(b))  # a private copy
        tas = [tpl] + [copy.deepcopy(tpl) for _ in range(workers - 1)]
        if reuse:
            _WORKSPACE[key] = tas
    pars = flow.param_values
    n = len(ic)
    starts = list(range(0, n, lanes))
    shares = [starts[i::workers] for i in range(workers)]
    out = np.empty_like(ic)

    def work(share: Sequence[int], ta: Any) -> None:
        red = hy.callback.angle_reducer([hy.expression("theta")])
        for s0 in share:
            idx = np.minimum(np.arange(s0, s0 + lanes), n - 1)
            z0 = ic[idx].T.copy()
            z0[2] %= 2 * np.pi
            if b is None:
                ta.time = 0.0
                ta.state[:] = z0[:, 0]
                ta.pars[:] = pars
                ta.propagate_until(T_END, callback=red)
                out[s0] = ta.state
            else:
                ta.set_time(np.zeros(b))
                ta.state[:] = z0
                ta.pars[:] = pars[:, None]
                ta.propagate_until(T_END, callback=red)
                k = min(b, n - s0)
                out[s0 : s0 + k] = ta.state[:, :k].T

    if workers == 1:
        work(shares[0], tas[0])
    else:
        with ThreadPoolExecutor(workers) as pool:
            list(pool.map(work, shares, tas))
    return out


def scipy_dop853(gamma: float, ic: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    """``solve_ivp(..., method="DOP853")`` member by member (serial) with the closed-form field."""
    from scipy.integrate import solve_ivp

    k = math.pi * gamma
    out = np.empty_like(ic)
    for i, z in enumerate(ic):
        sol = solve_ivp(
            pm.closed_form_field, (0.0, T_END), z, method="DOP853", rtol=rtol, atol=atol, args=(k,)
        )
        out[i] = sol.y[:, -1] if sol.success else np.nan
    return out


def check_paper_field(flow: chaosfil.CellularFlow, n: int = 2000) -> float:
    """Max difference of the numba Simpson-101 field from :func:`chaosfil.rigid.rigid_rhs`
    (closed form) at random states including theta = pi/4; asserts it is at Simpson's scale."""
    Z = initial_conditions(n, flow.gamma, seed=SEED + 1)
    Z[:10, 2] = np.pi / 4
    s, w = pm.simpson_weights(101)
    diff = float(
        np.abs(
            pm.simpson_field_many(Z, math.pi * flow.gamma, s, w)
            - rigid.rigid_rhs(flow, Z, method="closed")
        ).max()
    )
    assert diff < 1e-6, f"numba Simpson field disagrees with rigid_rhs by {diff:g}"
    cf = np.array([pm.closed_form_field(0.0, z, math.pi * flow.gamma) for z in Z[:200]])
    d2 = float(np.abs(cf - rigid.rigid_rhs(flow, Z[:200], method="closed")).max())
    assert d2 < 1e-12, f"numba closed-form field disagrees with rigid_rhs by {d2:g}"
    return diff


# ----------------------------------------------------------------------------- study
def run_gamma(
    gamma: float, n: int, repeats: int, full: bool, quick: bool = False
) -> tuple[list[Result], dict]:
    """All method configurations for one ``gamma``; ``full`` adds the node-count, scalar and
    scipy sweeps (done at gamma = 1 only); ``quick`` thins the sweeps."""
    import numba

    flow = chaosfil.CellularFlow(gamma)
    ic = initial_conditions(n, gamma)
    ref = references(flow, ic)
    info: dict[str, Any] = {"gamma": gamma, "members": n}
    info["simpson_field_diff"] = check_paper_field(flow)
    few = min(8, n)
    d = np.abs(exact_constant_reference(gamma, ic[:few]) - ref[:few]).max(axis=1)
    info["ref_check"] = {"members": few, "median": float(np.median(d)), "max": float(d.max())}
    out: list[Result] = []

    def add(
        group: str,
        label: str,
        fn: Callable[[], np.ndarray],
        note: str = "",
        reduced: bool = False,
        reps: int = repeats,
        warm: Callable[[], Any] | None = None,
        **extra: Any,
    ) -> Result:
        tm, states = timed(fn, reps, warm=warm)
        t = tm["wall"]
        extra.update(time_min=tm["wall_min"], cpu=tm["cpu"], runs=tm["n"])
        err, slips = member_errors(states, ref, reduced)
        if slips:
            note = (note + f"; {slips} members off by 2 pi multiples in theta").lstrip("; ")
        r = Result(group, label, t, err, note, extra, fn)
        out.append(r)
        print(
            f"  g={gamma:g} {group:<34} {label:<22} {t * 1e3:9.2f} ms  "
            f"median err {r.median_error:.2e}",
            flush=True,
        )
        return r

    tols = [10.0**-e for e in ((6, 7, 8, 10, 12, 15) if quick else range(6, 16))]
    for tol in tols:
        add(
            "heyoka closed, integrate, batch 2 thr",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_integrate(flow, ic, tol, "closed"),
            tol=tol,
        )
    for tol in tols:
        add(
            "heyoka closed, direct, batch 2 thr",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_direct(flow, ic, tol),
            reduced=True,
            tol=tol,
        )
    for tol in tols:
        add(
            "heyoka closed, direct reused, batch 2 thr",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_direct(flow, ic, tol, reuse=True),
            reduced=True,
            tol=tol,
        )
    numba.set_num_threads(WORKERS)
    s, w = pm.simpson_weights(101)
    k = math.pi * gamma
    for dt in (0.1, 0.03, 0.01, 0.003) if full else (0.1, 0.03, 0.01):
        add(
            "paper: RK4 + Simpson 101, numba 2 thr",
            f"dt {dt:g}",
            lambda dt=dt: pm.rk4_ensemble(ic, k, T_END, dt, s, w),
            dt=dt,
            reps=min(repeats, 3) if dt < 0.01 else repeats,
            warm=lambda: pm.rk4_ensemble(ic[:2], k, T_END, 0.1, s, w),
        )
    if not full:
        info["interleaved"] = interleaved(out, 5 if quick else max(repeats, 7))
        return out, info

    tol_q = 1e-12
    rule = rigid.nodes_for(flow, tol_q)
    info["rule_nodes"] = rule
    for nn in sorted({4, 6, 8, 12, 16, rule}):
        add(
            f"heyoka GL quadrature tol {tol_q:.0e}, batch 2 thr",
            f"{nn} nodes" + (" (rule)" if nn == rule else ""),
            lambda nn=nn: heyoka_integrate(flow, ic, tol_q, "quadrature", nn),
            nodes=nn,
        )
    few_tols = [1e-6, 1e-12] if quick else [1e-6, 1e-9, 1e-12, 1e-15]
    for tol in few_tols:
        add(
            "heyoka closed, integrate, batch 1 thr",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_integrate(flow, ic, tol, "closed", workers=1),
            tol=tol,
        )
    for tol in few_tols:
        add(
            "heyoka closed, integrate, N=1 loop",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_integrate_loop(flow, ic, tol),
            reps=min(repeats, 3),
            tol=tol,
        )
    for tol in few_tols:
        add(
            "heyoka closed, direct, scalar 1 thr",
            f"tol {tol:.0e}",
            lambda tol=tol: heyoka_direct(flow, ic, tol, workers=1, batch=False),
            reduced=True,
            tol=tol,
        )
    # scipy: errors from all members, time on a subset scaled to the ensemble
    sub = ic[: max(8, n // 8)]
    for rt, at in ((1e-6, 1e-9), (1e-9, 1e-12), (1e-12, 1e-14))[: 2 if quick else 3]:
        t0 = time.perf_counter()
        states = scipy_dop853(gamma, ic, rt, at)
        t_all = time.perf_counter() - t0
        ts, cs = [], []
        for _ in range(3):
            t1, c1 = time.perf_counter(), time.process_time()
            scipy_dop853(gamma, sub, rt, at)
            ts.append(time.perf_counter() - t1)
            cs.append(time.process_time() - c1)
        t = float(np.median(ts)) * n / len(sub)
        tmin = float(np.min(ts)) * n / len(sub)
        tcpu = float(np.median(cs)) * n / len(sub)
        r = Result(
            "scipy DOP853, serial 1 thr",
            f"rtol {rt:.0e} atol {at:.0e}",
            t,
            member_errors(states, ref)[0],
            f"timed on {len(sub)} members x3, scaled x{n / len(sub):g} "
            f"(one full run: {t_all:.2f} s)",
            {"time_min": tmin, "cpu": tcpu, "runs": 3},
        )
        out.append(r)
        print(
            f"  g={gamma:g} {r.group:<34} {r.label:<22} {t * 1e3:9.2f} ms  "
            f"median err {r.median_error:.2e}",
            flush=True,
        )
    info["interleaved"] = interleaved(out, 5 if quick else max(repeats, 7))
    return out, info


def interleaved(results: list[Result], rounds: int) -> dict[str, Any]:
    """Re-time the headline pair (RK4 dt = 0.01 and the fastest heyoka rows at no worse median
    error) alternately, ``rounds`` times each, so that a change in machine load during the run
    affects both alike. Returns median times and ratios."""
    h = headline(results)
    rows = {"base": h["base"], "best": h["best"], "best_integrate": h["best_integrate"]}
    rows = {k: r for k, r in rows.items() if r is not None and r.fn is not None}
    ts: dict[str, list[float]] = {k: [] for k in rows}
    cs: dict[str, list[float]] = {k: [] for k in rows}
    for _ in range(rounds):
        for k, r in rows.items():
            t0, c0 = time.perf_counter(), time.process_time()
            r.fn()  # type: ignore[misc]
            ts[k].append(time.perf_counter() - t0)
            cs[k].append(time.process_time() - c0)
    med = {k: float(np.median(v)) for k, v in ts.items()}
    mn = {k: float(np.min(v)) for k, v in ts.items()}
    cpu = {k: float(np.median(v)) for k, v in cs.items()}
    res: dict[str, Any] = {
        "rounds": rounds,
        "median": med,
        "min": mn,
        "cpu": cpu,
        "labels": {k: f"{r.group}, {r.label}" for k, r in rows.items()},
    }
    for k in ("best", "best_integrate"):
        if k in med:
            res[f"ratio_{k}"] = med["base"] / med[k]
            res[f"ratio_min_{k}"] = mn["base"] / mn[k]
            res[f"ratio_cpu_{k}"] = cpu["base"] / cpu[k]
    print(
        f"  interleaved x{rounds}: "
        + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in med.items())
        + "; "
        + ", ".join(f"{k} {v:.0f}x" for k, v in res.items() if k.startswith("ratio")),
        flush=True,
    )
    return res


def overhead_probe(gamma: float = 1.0, tol: float = 1e-8) -> dict[str, float]:
    """Costs behind :func:`chaosfil.rigid._integrate`'s per-call overhead: one ``deepcopy`` of
    the compiled batch integrator (wall and CPU), and how much two threads copying at once
    gain over one (1 = the copies are serialised, e.g. by the GIL)."""
    import heyoka as hy

    flow = chaosfil.CellularFlow(gamma)
    b = int(hy.recommended_simd_size())
    tpl = copy.deepcopy(rigid_model(flow, "closed", None, tol).plain(b))
    ts, cs = [], []
    for _ in range(20):
        t0, c0 = time.perf_counter(), time.process_time()
        copy.deepcopy(tpl)
        ts.append(time.perf_counter() - t0)
        cs.append(time.process_time() - c0)

    def copies(_: int) -> None:
        for _ in range(16):
            copy.deepcopy(tpl)

    t0 = time.perf_counter()
    copies(0)
    copies(1)
    serial = time.perf_counter() - t0
    with ThreadPoolExecutor(2) as pool:
        t0 = time.perf_counter()
        list(pool.map(copies, [0, 1]))
        threaded = time.perf_counter() - t0
    return {
        "deepcopy_ms": float(np.median(ts)) * 1e3,
        "deepcopy_cpu_ms": float(np.median(cs)) * 1e3,
        "copy_speedup_2thr": serial / threaded,
        "batch": b,
    }


# ---------------------------------------------------------------------------- report
def _fine_points(gamma: float) -> int:
    """Points of the internal grid ``rigid._integrate`` propagates over per batch, samples at
    ``[0, T]`` (the engine's sampler refines the grid for exact theta unwrapping)."""
    from chaosfil.engine import sample_grid_pass

    rate = rigid.theta_rate_bound(chaosfil.CellularFlow(gamma))
    grid_pass = sample_grid_pass(np.array([0.0, T_END]), rate, lambda *_: None)
    return sum(grid.size for _, _, grid in grid_pass.chunks)


def machine_info() -> dict[str, str]:
    """CPU model, core count, package versions and the date."""
    import heyoka
    import numba
    import scipy

    return {
        "cpu": cpu_model(),
        "cores": str(os.cpu_count()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "heyoka": heyoka.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "chaosfil": chaosfil.__version__,
        "simd": str(heyoka.recommended_simd_size()),
        "load": load_average(),
    }


def _busy(mach: dict[str, str]) -> bool:
    """True when the load average exceeded the 2 cores at the start or end of the run."""
    try:
        return max(float(mach["load"]), float(mach.get("load_end", "0"))) > WORKERS + 0.5
    except ValueError:
        return False


def load_average() -> str:
    """The 1-minute load average (other jobs on the machine disturb timings)."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "?"


def headline(results: list[Result]) -> dict[str, Any]:
    """RK4 dt = 0.01 against the fastest heyoka configurations whose median error is no
    worse: over all heyoka rows and over the ``chaosfil.rigid._integrate`` rows only."""
    base = next(r for r in results if r.group.startswith("paper") and r.label == "dt 0.01")
    ok = [
        r for r in results if r.group.startswith("heyoka") and r.median_error <= base.median_error
    ]
    best = min(ok, key=lambda r: r.time_s) if ok else None
    ok_i = [r for r in ok if "integrate" in r.group]
    best_i = min(ok_i, key=lambda r: r.time_s) if ok_i else None
    return {
        "base": base,
        "best": best,
        "best_integrate": best_i,
        "ratio": base.time_s / best.time_s if best else float("nan"),
        "ratio_integrate": base.time_s / best_i.time_s if best_i else float("nan"),
    }


def plot(results: list[Result], path: Path, title: str, ax: Any = None, cpu: bool = False) -> None:
    """Work-precision diagram: median error vs wall time (or process CPU time), log-log, one
    series per group; into ``ax`` or, without it, a new figure saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(12, 6.5))
    markers = "os^vD<>phX*"
    groups = list(dict.fromkeys(r.group for r in results))
    for i, g in enumerate(groups):
        rs = [r for r in results if r.group == g]
        ts = [r.extra.get("cpu", math.nan) if cpu else r.time_s for r in rs]
        es = [max(r.median_error, 1e-17) for r in rs]
        ax.loglog(ts, es, marker=markers[i % len(markers)], ls="-", lw=0.8, ms=6, label=g)
        for r, t, e in zip(rs, ts, es, strict=True):
            if g.startswith(("paper", "scipy", "heyoka GL", "heyoka closed, integrate, batch 2")):
                ax.annotate(
                    r.label.replace("tol ", "")
                    .replace(" nodes", "n")
                    .replace(" (rule)", "*")
                    .replace("rtol ", "")
                    .split(" atol")[0],
                    (t, e),
                    fontsize=6,
                    xytext=(3, 2),
                    textcoords="offset points",
                )
    h = headline(results)
    base = h["base"]
    ax.axhline(base.median_error, color="gray", ls=":", lw=0.8)
    bt = base.extra.get("cpu", math.nan) if cpu else base.time_s
    ax.axvline(bt / 100, color="red", ls="--", lw=0.8, label="RK4 dt=0.01 time / 100")
    ax.set_xlabel(
        "process CPU time, all threads [s] (median of repeats)"
        if cpu
        else "wall time of the ensemble on 2 cores [s] (median of repeats)"
    )
    ax.set_ylabel("median over members of max(|dx|,|dy|,|dθ|) at T=10")
    ax.set_title(title, fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    if own:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        fig.tight_layout()
        fig.savefig(path, dpi=130)
        plt.close(fig)


def plot_main(results: list[Result], path: Path, title: str) -> None:
    """Two work-precision panels (wall time, CPU time) with one legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(16, 6.8), sharey=True)
    plot(results, path, title + " — wall time", ax=axes[0])
    plot(results, path, "same runs — process CPU time", ax=axes[1], cpu=True)
    axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_gammas(by_gamma: dict[float, list[Result]], path: Path, n: int) -> None:
    """One work-precision panel per gamma (the sweeps run at every gamma)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(by_gamma), figsize=(5.2 * len(by_gamma), 4.6), sharey=True)
    axes = np.atleast_1d(axes)
    for ax, (g, rs) in zip(axes, by_gamma.items(), strict=True):
        keep = [
            r
            for r in rs
            if r.group.startswith(
                ("heyoka closed, integrate, batch 2", "heyoka closed, direct, batch 2", "paper")
            )
        ]
        plot(keep, path, f"gamma = {g:g}, {n} members, T = {T_END:g}", ax=ax)
    axes[0].legend(fontsize=6, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def fmt_t(t: float) -> str:
    """Milliseconds with 3 significant digits."""
    ms = t * 1e3
    return f"{ms:.3g}" if ms < 1000 else f"{ms:.0f}"


def table(results: list[Result], base_time: float) -> str:
    """Markdown table of all configurations."""
    base = next(r for r in results if r.group.startswith("paper") and r.label == "dt 0.01")
    lines = [
        "| method | setting | wall [ms] median | wall min | CPU [ms] | runs | "
        "speed-up vs RK4 dt=0.01: wall | CPU | median error | 90th pct error | note |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for r in results:
        cpu = r.extra.get("cpu", math.nan)
        lines.append(
            f"| {r.group} | {r.label} | {fmt_t(r.time_s)} | "
            f"{fmt_t(r.extra.get('time_min', math.nan))} | {fmt_t(cpu)} | "
            f"{r.extra.get('runs', '')} | {base_time / r.time_s:.3g} | "
            f"{base.extra.get('cpu', math.nan) / cpu:.3g} | "
            f"{r.median_error:.2e} | {r.p90_error:.2e} | {r.note} |"
        )
    return "\n".join(lines)


def rk4(results: list[Result], label: str) -> Result:
    """The paper's-method row with ``label`` (e.g. ``"dt 0.01"``)."""
    return next(r for r in results if r.group.startswith("paper") and r.label == label)


def headline_text(h: dict[str, Any], il: dict[str, Any], n: int, gamma: float = 1.0) -> str:
    """The headline paragraph: speed-ups from the interleaved re-timing, sweep figures beside."""
    base, best, bi = h["base"], h["best"], h["best_integrate"]
    med = il["median"]
    txt = (
        f"**Headline (gamma = {gamma:g}, {n} members):** the paper's method (RK4 dt = 0.01, "
        f"Simpson 101, numba, 2 threads) reaches a median error of {base.median_error:.1e} in "
        f"{fmt_t(med['base'])} ms (interleaved re-timing, median of {il['rounds']} rounds; "
        f"{fmt_t(base.time_s)} ms in the sweep). "
    )
    if best is None:
        return txt + "No heyoka configuration reached that error."
    r = il["ratio_best"]
    txt += (
        f"The fastest heyoka configuration at a median error no worse than that is "
        f"*{best.group}, {best.label}* ({best.median_error:.1e}): {fmt_t(med['best'])} ms, "
        f"**{r:.0f}x faster** (target >= 100x: **{'met' if r >= 100 else 'NOT met'}**; "
        f"ratio of the fastest runs {il['ratio_min_best']:.0f}x, of process CPU time "
        f"{il['ratio_cpu_best']:.0f}x, of the sweep medians {h['ratio']:.0f}x). "
    )
    if bi is not None:
        ri = il["ratio_best_integrate"]
        txt += (
            f"Through `chaosfil.rigid._integrate` as it stands the best is *{bi.label}* "
            f"({bi.median_error:.1e}): {fmt_t(med['best_integrate'])} ms, **{ri:.0f}x** "
            f"(fastest runs {il['ratio_min_best_integrate']:.0f}x, CPU time "
            f"{il['ratio_cpu_best_integrate']:.0f}x, sweep {h['ratio_integrate']:.0f}x)"
            f"{'' if ri >= 100 else ', below the target'}"
            f"; the difference is what `integrate` adds per call, explained below."
        )
    return txt


def markdown(
    main: list[Result],
    info: dict,
    others: dict[float, tuple[list[Result], dict]],
    mach: dict[str, str],
    probe: dict[str, float],
    args: argparse.Namespace,
    png: str,
    png_g: str | None,
) -> str:
    """The ``rigid`` section of docs/accuracy.md."""
    h = headline(main)
    base = h["base"]
    n = info["members"]
    cmd = COMMAND + (" --quick" if args.quick else "")
    direct = [r for r in main if r.group.startswith("heyoka closed, direct reused, batch 2")]
    integ = [r for r in main if r.group.startswith("heyoka closed, integrate, batch 2")]
    ovh = np.median([a.time_s - b.time_s for a, b in zip(integ, direct, strict=True)])
    ovh_cpu = np.median(
        [a.extra["cpu"] - b.extra["cpu"] for a, b in zip(integ, direct, strict=True)]
    )
    parts = [
        "## Rigid filament: work-precision of the trajectory to T = 10",
        "",
        f"*{mach['cpu']}, {mach['cores']} cores (every parallel method uses 2 "
        f"threads; heyoka SIMD batch size {mach['simd']}) · Python {mach['python']}, numpy "
        f"{mach['numpy']}, heyoka {mach['heyoka']}, numba {mach['numba']}, scipy "
        f"{mach['scipy']}, chaosfil {mach['chaosfil']}; load average {mach['load']} at the "
        f"start, {mach.get('load_end', '?')} at the end (the machine is shared).* "
        f"Rerun: `{cmd}` from the repository root"
        + (" (quick mode: fewer members and repeats)." if args.quick else "."),
        "",
        headline_text(h, info["interleaved"], n),
        "",
        *(
            [
                "**Caveat: this run shared the 2 cores with other jobs** (load average "
                f"{mach['load']} -> {mach.get('load_end', '?')}), so absolute wall times are "
                "inflated several-fold and noisy (the numba OpenMP ensemble suffers most: a "
                "descheduled thread stalls its loop). The interleaved re-timing, the fastest-run "
                "ratio and the process CPU-time ratio are the most robust comparisons; rerun on an "
                "idle machine for clean absolute numbers.",
                "",
            ]
            if _busy(mach)
            else []
        ),
        "Setup: one seeded ensemble (seed "
        f"{SEED}) uniform in the unit cell [-W, W]^2 (W = 1/gamma) and theta in [0, 2 pi), the "
        "same initial conditions for every method; sampled only at t = 0 and t = 10. Error of a "
        "member: max(|dx|, |dy|, |dtheta|) at T against a long-double heyoka reference "
        "(`reference_states`, Gauss–Legendre, tol 1e-18). Its own error, measured against an "
        "independent long-double reference with exact (mpmath) Gauss–Legendre constants on "
        f"{info['ref_check']['members']} members: median {info['ref_check']['median']:.1e}, max "
        f"{info['ref_check']['max']:.1e} — this, not 1e-19, is the floor of the error column "
        "(see the note on `reference_states` below). Theta is "
        "compared unwrapped, except for the direct driver (kept in [0, 2 pi) by heyoka's angle "
        "reducer), compared modulo 2 pi. Time: wall clock of the whole ensemble, median of "
        f"{args.repeats} repeats after one untimed warm-up run, so heyoka and numba compilation "
        "are excluded. The paper's field (numba, written from Phi = sin(kx) sin(ky)/k) agrees "
        f"with `rigid_rhs` to {info['simpson_field_diff']:.1e} (Simpson's error, checked at "
        "2000 random states).",
        "",
        f"![work-precision, gamma = 1]({png})",
        "",
        table(main, base.time_s),
        "",
        "Rows: *integrate* = `chaosfil.rigid._integrate(flow, ic, [0, 10], tol, ...)`; *direct* = "
        "a lean driver in this benchmark using the same compiled integrator "
        "(`rigid_model(...).plain(batch)`), one copy per thread, each propagating its share of "
        "SIMD batches "
        "straight to T; *N=1 loop* = one `integrate` call per member (scalar integrator); "
        f"GL quadrature node sweep at tol 1e-12 (the node rule picks {info.get('rule_nodes')} "
        "nodes there). scipy uses the closed-form field compiled with numba and runs serially "
        "(one core; the GIL prevents threading it).",
        "",
        "### Why `integrate` is slower than the integrator",
        "",
        "`integrate` and the direct driver run the same compiled integrator with the same "
        "steps (their errors are identical). Against the *reused* direct driver, `integrate` "
        f"costs a median {ovh * 1e3:.0f} ms more wall time and {ovh_cpu * 1e3:.0f} ms more CPU "
        "time per call over the tolerance sweep. That is what it does beyond propagating to T: "
        f"a dense-output grid of {_fine_points(1.0)} points per batch (the internal sampling "
        "that makes the "
        "theta unwrapping exact), the unwrapping itself and per-lane status checks, in Python "
        "between heyoka calls (each worker thread keeps its own integrator copy between calls, "
        f"so the {probe['deepcopy_ms']:.2f} ms `copy.deepcopy` of a batch integrator is paid "
        "once per thread, not per call). At this ensemble size the integration itself costs "
        "little and hardly depends on the tolerance (the Taylor order grows as tol shrinks; the "
        "number of steps barely changes), so fixed costs weigh on the ratio.",
        "",
        "### Notes",
        "",
        f"- The paper's method is limited by Simpson's rule, not by RK4: dt = 0.003 reaches "
        f"{rk4(main, 'dt 0.003').median_error:.1e}, no better than dt = 0.01 "
        f"({base.median_error:.1e}); its field differs from the exact one by "
        f"{info['simpson_field_diff']:.1e}. Its cost is 101 nodes x 4 trig calls x 4 stages per "
        "step; an implementation using angle-addition recurrences along the rod would be a few "
        "times cheaper, but it would no longer be the straightforward method described.",
        "- `chaosfil.rigid.reference_states` builds its long-double expressions with long-double "
        "Gauss–Legendre nodes and weights (Newton-refined in long double); its agreement with "
        "an independent reference with exact (mpmath) constants is quoted above and sets the "
        "floor of the error column.",
        "- DOP853 (scipy) pays Python overhead per step; its rows are timed on a subset and scaled "
        "(see the note column).",
    ]
    if others:
        parts += [
            "",
            "### Other gammas",
            "",
            "Tolerance sweep (closed form) and the paper's method (dt 0.1, 0.03, 0.01) only.",
            "",
        ]
        if png_g:
            parts += [f"![work-precision per gamma]({png_g})", ""]
        parts += [
            "Speed-ups from the interleaved re-timing (sweep values in brackets).",
            "",
            "| gamma | RK4 dt=0.01: time [ms], median error | fastest heyoka at <= that "
            "error: time [ms], median error | speed-up | fastest via `integrate` | "
            "speed-up |",
            "|---:|---|---|---:|---|---:|",
        ]
        for g, (rs, inf) in [(1.0, (main, info)), *others.items()]:
            hh, il = headline(rs), inf["interleaved"]
            b, be, bei, med = hh["base"], hh["best"], hh["best_integrate"], il["median"]
            row = f"| {g:g} | {fmt_t(med['base'])}, {b.median_error:.1e} | "
            row += (
                f"{be.group.split(',')[1].strip()} {be.label}: {fmt_t(med['best'])}, "
                f"{be.median_error:.1e} | {il['ratio_best']:.0f}x ({hh['ratio']:.0f}x) | "
                if be
                else "none | - | "
            )
            row += (
                f"{bei.label}: {fmt_t(med['best_integrate'])} | "
                f"{il['ratio_best_integrate']:.0f}x ({hh['ratio_integrate']:.0f}x) |"
                if bei
                else "none | - |"
            )
            parts.append(row)
        for g, (rs, _) in others.items():
            parts += [
                "",
                f"<details><summary>gamma = {g:g} table</summary>",
                "",
                table(rs, headline(rs)["base"].time_s),
                "",
                "</details>",
            ]
    return "\n".join(parts)


def write_docs(
    main_res: list[Result],
    info: dict,
    others: dict[float, tuple[list[Result], dict]],
    mach: dict[str, str],
    probe: dict[str, float],
    args: argparse.Namespace,
) -> None:
    """Write the PNGs and the ``rigid`` section of docs/accuracy.md."""
    n = info["members"]
    png = DOCS / "accuracy_rigid.png"
    plot_main(
        main_res,
        png,
        f"Rigid filament, gamma = 1, {n} members, T = {T_END:g} ({mach['cpu']}, 2 threads)",
    )
    png_g = None
    if others:
        png_g_path = DOCS / "accuracy_rigid_gammas.png"
        plot_gammas({1.0: main_res, **{g: r for g, (r, _) in others.items()}}, png_g_path, n)
        png_g = png_g_path.name
    write_section("rigid", markdown(main_res, info, others, mach, probe, args, png.name, png_g))
    print(f"wrote {DOCS / 'accuracy.md'} (section rigid), {png}", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: run the study and write docs/accuracy.md (section ``rigid``) and PNGs."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument(
        "--quick", action="store_true", help="64 members, 3 repeats, gamma = 1 only (< 2 min)"
    )
    p.add_argument("--members", type=int, default=None, help="ensemble size (default 256)")
    p.add_argument("--repeats", type=int, default=None, help="timed repeats (default 5)")
    p.add_argument("--no-docs", action="store_true", help="do not write docs/")
    p.add_argument(
        "--docs",
        action="store_true",
        help="with --quick: write docs/ anyway (by default a quick run leaves the "
        "full run's page alone)",
    )
    args = p.parse_args(argv)
    n = args.members or (64 if args.quick else 256)
    args.repeats = args.repeats or (3 if args.quick else 5)
    t_start = time.perf_counter()
    mach = machine_info()
    print(f"rigid work-precision: {n} members, {args.repeats} repeats, {mach['cpu']}", flush=True)
    main_res, info = run_gamma(1.0, n, args.repeats, full=True, quick=args.quick)
    others: dict[float, tuple[list[Result], dict]] = {}
    if not args.quick:
        for g in (0.7, 1.4):
            others[g] = run_gamma(g, n, args.repeats, full=False)
    probe = overhead_probe()
    mach["load_end"] = load_average()
    h = headline(main_res)
    print(
        f"headline: RK4 dt=0.01 {h['base'].time_s:.3f} s; best heyoka "
        f"{h['best'].group if h['best'] else None} {h['best'].label if h['best'] else ''} "
        f"ratio {h['ratio']:.0f}x; via integrate {h['ratio_integrate']:.0f}x",
        flush=True,
    )
    if not args.no_docs and (args.docs or not args.quick):
        write_docs(main_res, info, others, mach, probe, args)
    print(f"total {time.perf_counter() - t_start:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
