"""What Lyapunov accuracy costs: lambda_1 and run time vs tolerance and tau, the cost of the
variational system vs the plain one, and the time of one Fig. 3a point (400 ICs x T = 2e4).

Run ``python -m benchmarks.lyapunov [--quick]``; writes the section ``lyapunov`` of
``docs/accuracy.md``. ``--fig3a`` instead measures the lambda_1 path of a Fig. 3a point now
(cell coordinates) against the previous one (physical coordinates), both at its tolerance
(interleaved: the candidates for its cost, the ratio at a reduced T; full-size points at
``--gammas``, with ``--seeds`` IC sets at the first, and the paired accuracy check of both
against tol 1e-10 on the same ICs) and writes the section ``lyapunov-fig3a``. Times are wall
clock and process CPU (all threads); the machine's load average is printed beside them, since
other jobs share the cores.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import time
from typing import Any

import numpy as np

from benchmarks._report import interleave_runs, timed, write_section
from chaosfil import CellularFlow, RandomIC, Scene
from chaosfil.chaos.lyapunov import lyapunov_spectrum
from chaosfil.reproduce.lyapunov import TOL_FIG3A
from chaosfil.rigid_model import TANGENT_LENGTH

GAMMA = 1.0


def _scene(n: int, t_end: float, tol: float, seed: int = 11, gamma: float = GAMMA) -> Scene:
    return Scene(CellularFlow(gamma), ic=RandomIC(n, seed), t_end=t_end, tol=tol)


def tol_tau_table(n: int, t_end: float) -> str:
    rows = [
        "| tol | tau | lambda_1 (mean ± s.e.) | lambda_2 | sum − div_mean | wall s | CPU s |",
        "|---|---|---|---|---|---|---|",
    ]
    cases = [(t, 1.0) for t in (1e-6, 1e-8, 1e-10, 1e-12)]
    cases += [(1e-10, tau) for tau in (0.1, 0.25, 2.0, 5.0)]
    for tol, tau in cases:
        sc = _scene(n, t_end, tol)
        lyapunov_spectrum(sc.replace(t_end=2 * tau), tau=tau, compact_mode=False)  # compile
        r, wall, cpu = timed(lyapunov_spectrum, sc, tau=tau, compact_mode=False)
        gap = np.max(np.abs(r.exponents.sum(axis=1) - r.div_mean))
        rows.append(
            f"| {tol:.0e} | {tau:g} | {r.mean[0]:.4f} ± {r.stderr[0]:.4f} | "
            f"{r.mean[1]:+.1e} | {gap:.1e} | {wall:.2f} | {cpu:.2f} |"
        )
        print(rows[-1], flush=True)
    return "\n".join(rows)


def _plain_cost(n: int, t_end: float, tol: float, tau: float) -> tuple[float, float]:
    """CPU and wall of the plain (non-variational) batch system over the same work."""
    import heyoka as hy

    from chaosfil.rigid_model import rigid_model

    flow = CellularFlow(GAMMA)
    b = int(hy.recommended_simd_size())
    ta = copy.deepcopy(rigid_model(flow, "closed", None, tol).plain(b))
    z0 = _scene(n, t_end, tol).initial_states()
    red = hy.callback.angle_reducer([hy.expression("theta")])
    w0, c0 = time.perf_counter(), time.process_time()
    for i0 in range(0, n, b):
        idx = np.minimum(np.arange(i0, i0 + b), n - 1)
        ta.set_time(np.zeros(b))
        ta.state[:] = z0[idx].T
        ta.pars[:] = GAMMA
        for _ in range(int(round(t_end / tau))):
            ta.propagate_for(tau, callback=red)
    return time.perf_counter() - w0, time.process_time() - c0


def cost_table(n: int, t_end: float, tol: float = 1e-10, tau: float = 1.0) -> str:
    work = n * t_end
    wall, cpu = _plain_cost(n, t_end, tol, tau)
    rows = [
        "| system | µs CPU per (trajectory · L/U0) | × plain |",
        "|---|---|---|",
        f"| plain (3 vars, chunks of tau) | {cpu / work * 1e6:.1f} | 1 |",
    ]
    base = cpu
    for label, kw in (
        ("variational k=3 + div F (13 vars)", {"k": 3, "div": True}),
        ("variational k=3 (12 vars)", {"k": 3, "div": False}),
        ("variational k=1 (6 vars, lambda_1 only)", {"k": 1, "div": False}),
    ):
        for cm in (False, True):
            sc = _scene(n, t_end, tol)
            lyapunov_spectrum(sc.replace(t_end=2 * tau), tau=tau, compact_mode=cm, workers=1, **kw)
            _, w, c = timed(lyapunov_spectrum, sc, tau=tau, compact_mode=cm, workers=1, **kw)
            rows.append(
                f"| {label}{', compact' if cm else ''} | {c / work * 1e6:.1f} | {c / base:.1f} |"
            )
            print(rows[-1], flush=True)
    return "\n".join(rows)


def fig3a_point(
    n: int = 400, t_full: float = 2e4, t_meas: float = 250.0, tol: float = 1e-8, tau: float = 1.0
) -> str:
    sc = _scene(n, t_meas, tol)
    kw = {"tau": tau, "k": 1, "div": False, "compact_mode": False, "workers": 2, "n_history": 10}
    lyapunov_spectrum(sc.replace(ic=RandomIC(8, 0), t_end=2 * tau), **kw)  # compile / cache
    r, wall, cpu = timed(lyapunov_spectrum, sc, **kw)
    scale = t_full / t_meas
    load = os.getloadavg()[0]
    text = (
        f"One Fig. 3a point = {n} ICs × T = {t_full:g} (γ = {GAMMA}, k = 1: normalised "
        f"tangent system, tol {tol:g}, tau {tau:g}, non-compact, SIMD batches of 8 on 2 "
        f"threads; see also section 'engine'). Measured {n} ICs × "
        f"T = {t_meas:g} ({100 / scale:.2g}% of the work): wall {wall:.1f} s, CPU "
        f"{cpu:.1f} s (load average {load:.1f} on {os.cpu_count()} cores). Extrapolated "
        f"(linear in T): wall {wall * scale / 60:.1f} min as measured; "
        f"{cpu * scale / 2 / 60:.1f} min on 2 otherwise idle cores (CPU/2). "
        f"lambda_1 (T = {t_meas:g}) = {r.mean[0]:.3f} ± {r.stderr[0]:.3f}."
    )
    print(text, flush=True)
    return text


# ------------------------------------------------------- Fig. 3a: lambda_1, tol now vs before
#: Tolerance of the Fig. 3a lambda_1 ensembles before the one-engine change and now.
TOL_BEFORE, TOL_NOW = 1e-8, TOL_FIG3A


def _k1(sc: Scene, workers: int = 2, tangent: str = "auto") -> Any:
    """lambda_1 of ``sc`` at its tolerance with the Fig. 3a settings (k = 1)."""
    return lyapunov_spectrum(
        sc,
        tau=1.0,
        k=1,
        div=False,
        compact_mode=False,
        workers=workers,
        n_history=1,
        tangent=tangent,
    )


def _vector_isa() -> str:
    """The widest x86 vector extension of this CPU, as ``/proc/cpuinfo`` lists it."""
    try:
        flags = next(
            ln for ln in open("/proc/cpuinfo").read().splitlines() if ln.startswith("flags")
        ).split()
    except (OSError, StopIteration):
        return "vector extensions unknown"
    if "avx512f" in flags:
        return "AVX-512"
    return "AVX2, no AVX-512" if "avx2" in flags else "no AVX2"


def _bare_tangent(
    tol: float, batch: int, sinc: tuple[Any, ...] | None = None, **llvm: Any
) -> tuple[Any, list[float]]:
    """The closed-form linear tangent system ``[Z' = F, v' = J v]`` at ``tol`` as a batch
    integrator with heyoka's ``llvm`` options (``compact_mode`` too), and its parameter values;
    ``sinc`` replaces the sinc branches (``chaosfil.rigid_model._SINC_BRANCHES``)."""
    import heyoka as hy

    from chaosfil import rigid_model as rm

    flow = CellularFlow(GAMMA)
    if sinc is None:
        model = rm.rigid_model(flow, "auto", None, tol)
        tf = model.tangent_field()
    else:
        old, rm._SINC_BRANCHES = rm._SINC_BRANCHES, sinc
        try:
            model = rm.RigidModel(flow, "closed", 0, tol)  # uncached: its own sinc
            tf = model.tangent_field()
        finally:
            rm._SINC_BRANCHES = old
    sys_ = [*zip(tf.variables, tf.exprs, strict=True), *zip(tf.tangent, tf.jv, strict=True)]
    npar = 1 + len(tf.derived)
    ta = hy.taylor_adaptive_batch(
        sys_, np.zeros((len(sys_), batch)), tol=tol, pars=np.ones((npar, batch)), **llvm
    )
    return ta, [GAMMA, *model.tangent_pars(flow.param_values)]


def _run_bare(ta: Any, pars: list[float], z0: np.ndarray, t_end: float) -> int:
    """Integrate ``z0`` in batches to ``t_end`` in chunks of 10 as the k = 1 pass does (x, y
    to the cell, tangent back to 1e-3; theta by heyoka's angle reducer); batch steps."""
    import heyoka as hy

    red = hy.callback.angle_reducer([hy.expression("theta")])
    n, b, steps = z0.shape[0], ta.batch_size, 0
    for i0 in range(0, n, b):
        idx = np.minimum(np.arange(i0, i0 + b), n - 1)
        ta.set_time(np.zeros(b))
        st = ta.state
        st[:] = 0.0
        st[:3] = z0[idx].T
        st[2] %= 2 * math.pi
        st[3] = 1e-3
        ta.pars[:] = np.asarray(pars)[:, None]
        t = 0.0
        while t < t_end:
            t += 10.0
            ta.propagate_until(t, callback=red)
            steps += max(r[3] for r in ta.propagate_res)
            st[:2] -= 2.0 * np.floor(st[:2] / 2.0 + 0.5)
            st[3:6] *= 1e-3 / np.sqrt(np.sum(st[3:6] ** 2, axis=0))
    return steps


#: The bare-integrator candidates: label -> (tol, batch, sinc branches, heyoka options).
#: The entire sinc takes its Taylor polynomial for |z| < 2.5 (beyond |z| = pi gamma/sqrt 2 at
#: gamma = 1; truncation 2e-18), so no 1/z pole is left in the field.
CANDIDATES: dict[str, tuple[float, int, Any, dict[str, Any]]] = {
    "tol 1e-8, batch 8 (before)": (1e-8, 8, None, {}),
    "tol 1e-8, fast_math=True": (1e-8, 8, None, {"fast_math": True}),
    "tol 1e-8, slp_vectorize=True": (1e-8, 8, None, {"slp_vectorize": True}),
    "tol 1e-8, compact mode": (1e-8, 8, None, {"compact_mode": True}),
    "tol 1e-8, batch 4": (1e-8, 4, None, {}),
    "tol 1e-8, batch 16": (1e-8, 16, None, {}),
    "tol 1e-8, entire sinc (Taylor branch for abs(z) < 2.5, degree 12)": (
        1e-8,
        8,
        ((0.0, 6.25, 12, False),),
        {},
    ),
    "tol 1e-7, batch 8 (now)": (1e-7, 8, None, {}),
    "tol 1e-7, batch 4": (1e-7, 4, None, {}),
    "tol 5e-7": (5e-7, 8, None, {}),
    "tol 1e-6, batch 8": (1e-6, 8, None, {}),
    "tol 1e-6, batch 4": (1e-6, 4, None, {}),
    "tol 1e-6, batch 16": (1e-6, 16, None, {}),
    "tol 1e-6, fast_math=True": (1e-6, 8, None, {"fast_math": True}),
    "tol 1e-5": (1e-5, 8, None, {}),
}
K1_PATHS = {
    False: f"tol {TOL_NOW:g} through lyapunov_spectrum, physical coordinates (before; 1 thread)",
    True: f"tol {TOL_NOW:g} through lyapunov_spectrum, cell coordinates (now; 1 thread)",
}


def _candidates(n: int = 80, t_end: float = 200.0, rounds: int = 5) -> str:
    """The bare integrators of :data:`CANDIDATES` (one thread), interleaved, and the same
    work through ``lyapunov_spectrum`` (what the engine and its pass add)."""
    z0 = _scene(n, t_end, TOL_NOW).initial_states()
    built = {k: _bare_tangent(tol, b, s, **o) for k, (tol, b, s, o) in CANDIDATES.items()}
    fns: dict[str, Any] = {k: (lambda c=c: _run_bare(*c, z0, t_end)) for k, c in built.items()}
    sc = _scene(n, t_end, TOL_NOW)
    for cell, label in K1_PATHS.items():
        _k1_path(sc.replace(t_end=4.0), cell, workers=1)  # compile
        fns[label] = lambda cell=cell: _k1_path(sc, cell, workers=1).steps
    interleave_runs(fns, 1)  # warm-up round, discarded
    tm = interleave_runs(fns, rounds)
    before = float(np.median(tm["tol 1e-8, batch 8 (before)"]["cpu"]))
    from chaosfil import rigid_model as rm

    d_order = rm.rigid_model(sc.flow, tol=TOL_NOW).linear_tangent(batch=8).order
    rows = [
        "| linear tangent integrator (closed form, 6 variables) | Taylor order | ops | "
        "steps per batch · L/U0 | µs CPU per filament · L/U0, median (min) | × before |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for k in fns:
        ta, b = (built[k][0], built[k][0].batch_size) if k in built else (None, 8)
        c = np.asarray(tm[k]["cpu"])
        per = 1e6 / (n * t_end)
        rows.append(
            f"| {k} | {ta.order if ta else d_order} | {len(ta.decomposition) if ta else '–'} | "
            f"{tm[k]['res'] / math.ceil(n / b) / t_end:.2f} | {np.median(c) * per:.2f} "
            f"({c.min() * per:.2f}) | {np.median(c) / before:.2f} |"
        )
    return "\n".join(rows)


def _k1_path(sc: Scene, cell: bool, workers: int = 2) -> Any:
    """The k = 1 path in cell coordinates (now) or physical ones (before)."""
    return _k1(sc, workers, "cell" if cell else "linear")


def fig3a_compare(
    t_meas: float = 200.0,
    rounds: int = 5,
    full: bool = True,
    gammas: tuple[float, ...] = (1.0,),
    seeds: tuple[int, ...] = (11,),
) -> str:
    """The Fig. 3a point's lambda_1 path now (cell coordinates) vs before (physical ones), at
    tol :data:`TOL_NOW`: the candidates measured, the ratio at a reduced T, full points and
    the paired check of both against tol 1e-10 on the same ICs."""
    n = 400
    load0 = os.getloadavg()
    import heyoka as hy

    from chaosfil.chaos import lyapunov as L

    parts = [
        "## Fig. 3a point: lambda_1, now vs before (benchmarks/lyapunov.py --fig3a)",
        "",
        f"*{os.cpu_count()} cores, {_cpu()} "
        f"({_vector_isa()}; heyoka {hy.__version__}, recommended SIMD size "
        f"{hy.recommended_simd_size()}); load average {load0[0]:.1f} / {load0[1]:.1f} / "
        f"{load0[2]:.1f} (1/5/15 min) at the start — the machine is shared (other jobs "
        "run beside it), so CPU/2 is the estimate for two otherwise idle cores.*",
        "",
        "Fig. 3a point: 400 ICs (RandomIC seed 11) × T = 2e4, lambda_1 only (k = 1, the "
        f"linear tangent), tau = 1, closed-form field, non-compact, SIMD batches of 8 on 2 "
        f"threads, tol {TOL_NOW:g} (`chaosfil.reproduce.lyapunov.TOL_FIG3A`). Before: "
        "physical coordinates, x, y mapped into the cell between chunks of at most "
        f"{L._CHUNK:g} L/U0 (tangent at {TANGENT_LENGTH:g}, e^{L._CHUNK_GROWTH:g} of growth "
        "in the fastest lane). Now: cell coordinates (x, y kept in the cell by heyoka's angle "
        f"reducer after every step), so chunks of up to {L._CELL_CHUNK:g} L/U0 (tangent at "
        f"{L._CELL_LENGTH:g}, e^{L._CELL_GROWTH:g} of growth).",
        "",
        "### Candidates",
        "",
        f"The bare integrators (one thread, 80 ICs × T = 200 in chunks of 10, physical "
        f"coordinates, no engine pass), interleaved x{rounds} after a warm-up round, medians "
        "(minimum in brackets: the machine is shared), and the same work through "
        "`lyapunov_spectrum` on both paths. The step count does not follow the "
        "tolerance: heyoka's step is the radius of convergence of the trajectory's Taylor "
        "series (estimated from its last two coefficients) over e², and that radius is set "
        "by the solution's complex-time singularities, not by the sinc's 1/z (the entire "
        "sinc takes the same steps). The tolerance sets the Taylor order "
        "(ceil(−ln(tol)/2) + 1: 11 at 1e-8, 8 at 1e-6), and the cost of a step grows about "
        "as its square. fast_math lets LLVM assume that no value is NaN or infinite "
        "(heyoka sets every fast-math flag) and changes the bits; batches of 8 (two AVX2 "
        "vectors) stay the fastest; heyoka's opt_level is already its maximum, 3. For "
        "k = 1 the tangent is renormalised between propagation chunks whatever tau is, and "
        "exactly (the linear flow commutes with the scaling): tau only places the running "
        "estimates, so a larger tau saves nothing.",
        "",
        _candidates(rounds=rounds),
        "",
    ]
    print("\n".join(parts), flush=True)
    sc = _scene(n, t_meas, TOL_NOW)
    for cell in (False, True):
        _k1_path(sc.replace(ic=RandomIC(16, 0), t_end=4.0), cell)  # compile / warm
    tm = interleave_runs({c: (lambda c=c: _k1_path(sc, c)) for c in (False, True)}, rounds)
    med = {c: (float(np.median(tm[c]["wall"])), float(np.median(tm[c]["cpu"]))) for c in tm}
    rows = [
        f"| path | wall s (median) | CPU s (median) | steps | lambda_1 (T = {t_meas:g}) |",
        "|---|---:|---:|---:|---|",
    ]
    for c in (False, True):
        r = tm[c]["res"]
        rows.append(
            f"| {'cell coordinates (now)' if c else 'physical coordinates (before)'} | "
            f"{med[c][0]:.2f} | {med[c][1]:.2f} | {r.steps} | "
            f"{r.mean[0]:.4f} ± {r.stderr[0]:.4f} |"
        )
    parts += [
        f"### Ratio at T = {t_meas:g} (400 ICs, gamma = 1, {100 * t_meas / 2e4:.0f} % of the work)",
        "",
        f"Through `lyapunov_spectrum`, interleaved x{rounds} (alternating, same 2 threads), "
        f"load average {os.getloadavg()[0]:.1f} at the end:",
        "",
        "\n".join(rows),
        "",
        f"**{med[False][1] / med[True][1]:.2f}x less CPU** "
        f"({med[False][0] / med[True][0]:.2f}x wall).",
        "",
    ]
    print("\n".join(parts[-8:]), flush=True)
    if full:
        parts += _full_points(gammas, seeds)
    return "\n".join(parts)


def _cpu() -> str:
    from benchmarks._report import cpu_model

    return cpu_model()


#: The reference tolerance of the paired accuracy check (order 13).
TOL_REF = 1e-10


def _full_points(gammas: tuple[float, ...], seeds: tuple[int, ...]) -> list[str]:
    """Full Fig. 3a points (400 × 2e4) per gamma: the reference at :data:`TOL_REF`, then
    before and now at :data:`TOL_NOW` (timed one after the other), and the paired check of
    both against the reference on the same ICs, per IC seed (the first gamma takes every seed,
    the others the first) and pooled over the seeds."""
    rows = [
        "| gamma | seed | run | wall s | CPU s | CPU/2 s | load (1 min) before → after | "
        "steps | lambda_1 ± s.e. |",
        "|---|---:|---|---:|---:|---:|---|---:|---|",
    ]
    paired = [
        "| gamma | seed | run | lambda_1 − reference | s.e. of the paired differences | "
        "difference / s.e. |",
        "|---|---|---|---:|---:|---:|",
    ]
    runs = {"reference": (TOL_REF, False), "before": (TOL_NOW, False), "now": (TOL_NOW, True)}
    walls: dict[float, list[float]] = {}  # gamma -> wall s of the "now" runs
    worst_z = 0.0  # the largest |difference| / s.e. of the "now" rows
    for gi, g in enumerate(gammas):
        diffs: dict[str, list[np.ndarray]] = {"before": [], "now": []}
        for seed in seeds if gi == 0 else seeds[:1]:
            res = {}
            for name, (tol, cell) in runs.items():
                sc = _scene(400, 2e4, tol, seed=seed, gamma=g)
                _k1_path(sc.replace(ic=RandomIC(16, 0), t_end=4.0), cell)  # compile / warm
                l0 = os.getloadavg()[0]
                r, w, c = timed(_k1_path, sc, cell)
                res[name] = r
                if name == "now":
                    walls.setdefault(g, []).append(w)
                rows.append(
                    f"| {g:g} | {seed} | {name} (tol {tol:g}) | {w:.1f} | {c:.1f} | "
                    f"{c / 2:.1f} | {l0:.1f} → {os.getloadavg()[0]:.1f} | {r.steps} | "
                    f"{r.mean[0]:.4f} ± {r.stderr[0]:.4f} |"
                )
                print(rows[-1], flush=True)
            ref = res["reference"].exponents[:, 0]
            for name in diffs:
                d = res[name].exponents[:, 0] - ref
                diffs[name].append(d)
                paired.append(_paired_row(g, str(seed), name, d))
                print(paired[-1], flush=True)
                if name == "now":
                    worst_z = max(worst_z, abs(_z(d)))
        if len(diffs["now"]) > 1:
            for name, ds in diffs.items():
                paired.append(_paired_row(g, "pooled", name, np.concatenate(ds)))
                print(paired[-1], flush=True)
    return [
        "### Full Fig. 3a points (400 × 2e4): reference, before, now",
        "",
        "\n".join(rows),
        "",
        "Accuracy check on the same 400 ICs (paired: the integrations separate by chaos "
        "within ~100 time units, yet each IC's finite-time exponent keeps part of its start, "
        "time spent near sticky regions, so the paired differences are smaller than the "
        f"spread), against the physical path at tol {TOL_REF:g}; the criterion is that each "
        "difference lies within about two of its standard errors:",
        "",
        "\n".join(paired),
        "",
        _verdict(walls, worst_z),
    ]


#: The tolerances of :func:`fig3a_tolerance` (5e-7: Taylor order 9, between 1e-7's 10 and
#: 1e-6's 8).
FIG3A_TOLS = (1e-6, 5e-7, 1e-7, 1e-8)


def fig3a_tolerance(
    gamma: float = 0.5,
    seed: int = 11,
    n: int = 400,
    t_end: float = 2e4,
    tols: tuple[float, ...] = FIG3A_TOLS,
) -> str:
    """How loose Fig. 3a's tolerance can be: lambda_1 of the path now (cell coordinates) at
    each of ``tols`` paired against the physical path at :data:`TOL_REF` on the same ``n``
    ICs, at the most regular end of Fig. 3a (``gamma = 0.5``: thin chaotic layers between
    islands, where an integration error shows first). A tolerance passes when its paired
    difference is within two standard errors; the block ends on the loosest that passes with
    every tighter one."""
    from chaosfil.rigid_model import rigid_model

    rows = [
        "| tol | Taylor order | steps | CPU s | lambda_1 ± s.e. | lambda_1 − reference | "
        "s.e. of the paired differences | difference / s.e. |",
        "|---|---:|---:|---:|---|---:|---:|---:|",
    ]
    flow = CellularFlow(gamma)
    runs = {TOL_REF: False, **{t: True for t in tols}}
    diffs: dict[float, np.ndarray] = {}  # paired differences from the reference, per tol
    for tol, cell in runs.items():
        sc = _scene(n, t_end, tol, seed=seed, gamma=gamma)
        _k1_path(sc.replace(ic=RandomIC(16, 0), t_end=4.0), cell)  # compile / warm
        r, _, c = timed(_k1_path, sc, cell)
        order = rigid_model(flow, tol=tol).linear_tangent(batch=8).order
        if tol == TOL_REF:
            ref = r.exponents[:, 0]
            rows.append(
                f"| {tol:g} (reference, physical coordinates) | {order} | {r.steps} | {c:.1f} "
                f"| {r.mean[0]:.4f} ± {r.stderr[0]:.4f} | – | – | – |"
            )
        else:
            d = diffs[tol] = r.exponents[:, 0] - ref
            rows.append(
                f"| {tol:g} | {order} | {r.steps} | {c:.1f} | {r.mean[0]:.4f} ± "
                f"{r.stderr[0]:.4f} | {d.mean():+.5f} | {_se(d):.5f} | {_z(d):+.2f} |"
            )
        print(rows[-1], flush=True)
    passing = []  # from the tightest: the tolerances that pass with every tighter one
    for t in sorted(tols):
        if abs(_z(diffs[t])) > 2.0:
            break
        passing.append(t)
    loosest = (
        f"The loosest tolerance that passes, with every tighter one, is **{max(passing):g}**"
        if passing
        else "**No tolerance** of this table is within two standard errors"
    )
    return "\n".join(
        [
            "## Fig. 3a's tolerance (benchmarks/lyapunov.py --fig3a-tol)",
            "",
            f"*{_cpu()}, {os.cpu_count()} cores; load average "
            f"{' / '.join(f'{x:.1f}' for x in os.getloadavg())} when done.*",
            "",
            f"gamma = {gamma:g}, {n} ICs (RandomIC seed {seed}) × T = {t_end:g}, lambda_1 (k = 1) "
            f"on the path now (cell coordinates, tau = 1), each tolerance paired against the "
            f"physical path at tol {TOL_REF:g} on the same ICs (CPU: all threads of the "
            "process). The paired differences are smaller than the spread of the exponents: "
            "each IC's finite-time exponent keeps part of its start.",
            "",
            "\n".join(rows),
            "",
            f"{loosest}; the reproduction runs Fig. 3a at tol {TOL_NOW:g} "
            "(`chaosfil.reproduce.lyapunov.TOL_FIG3A`).",
        ]
    )


#: The target for one Fig. 3a point (wall s on this machine's 2 cores).
TARGET_S = 30.0


def _verdict(walls: dict[float, list[float]], worst_z: float) -> str:
    """The sentence on the targets, from the runs of this block."""
    slowest = max(walls, key=lambda g: max(walls[g]))
    t_max = max(walls[slowest])
    met = "met" if t_max <= TARGET_S else "not met"
    acc = "within" if worst_z <= 2.0 else "outside"
    return (
        f"**Against the target of {TARGET_S:g} s per point (this run):** the slowest full "
        f"point of the path now took {t_max:.1f} s wall (gamma = {slowest:g}; "
        + ", ".join(f"gamma = {g:g}: {max(w):.1f} s" for g, w in walls.items())
        + f"), so the target is **{met}** in this run. The largest paired difference of the "
        f"path now from the reference is {worst_z:.2f} standard errors, {acc} the criterion of "
        "about two."
    )


def _se(d: np.ndarray) -> float:
    """Standard error of the mean of the paired differences ``d``."""
    return float(d.std(ddof=1) / math.sqrt(d.size))


def _z(d: np.ndarray) -> float:
    return float(d.mean()) / _se(d)


def _paired_row(g: float, seed: str, name: str, d: np.ndarray) -> str:
    return f"| {g:g} | {seed} | {name} | {d.mean():+.5f} | {_se(d):.5f} | {_z(d):+.2f} |"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    ap.add_argument("--fig3a", action="store_true", help="the Fig. 3a lambda_1 path now vs before")
    ap.add_argument("--no-full", action="store_true", help="with --fig3a: skip the full points")
    ap.add_argument(
        "--gammas",
        default="1.0",
        help="with --fig3a: comma-separated gammas of the full points (default 1.0)",
    )
    ap.add_argument(
        "--seeds",
        default="11",
        help="with --fig3a: IC seeds of the first gamma's full points (default 11)",
    )
    ap.add_argument(
        "--fig3a-tol",
        action="store_true",
        help="Fig. 3a's lambda_1 at looser tolerances, paired against 1e-10 at gamma = 0.5",
    )
    a = ap.parse_args()
    if a.fig3a_tol:
        md = fig3a_tolerance(n=16 if a.quick else 400, t_end=200.0 if a.quick else 2e4)
        print(md)
        if not a.quick:
            write_section("lyapunov-fig3a-tol", md)
        return
    if a.fig3a:
        t0 = time.perf_counter()
        md = fig3a_compare(
            t_meas=20.0 if a.quick else 200.0,
            rounds=1 if a.quick else 5,
            full=not a.no_full,
            gammas=tuple(float(g) for g in a.gammas.split(",")),
            seeds=tuple(int(x) for x in a.seeds.split(",")),
        )
        md += (
            f"\n\n_total {time.perf_counter() - t0:.0f} s; load average "
            f"{' / '.join(f'{x:.1f}' for x in os.getloadavg())} when done_"
        )
        if not a.quick:
            write_section("lyapunov-fig3a", md)
        return
    n, t_end = (4, 100.0) if a.quick else (16, 1000.0)
    t0 = time.perf_counter()
    parts = [
        "## Lyapunov spectrum (benchmarks/lyapunov.py)",
        "",
        f"γ = {GAMMA}, {n} random ICs in the unit cell (seed 11), T = {t_end:g}, closed-form "
        "field, heyoka variational equations, QR every tau. lambda_1 is an ensemble mean ± "
        "standard error; 'sum − div_mean' is the largest member gap between the summed "
        "spectrum and the independently integrated time average of div F.",
        "",
        tol_tau_table(n, t_end),
        "",
        "### Cost of the variational system",
        "",
        f"Same ICs, T = {t_end / 4:g}, tol 1e-10, tau = 1, one thread, SIMD batches of 4; CPU "
        "time per trajectory and unit time (QR and Python overhead included for the "
        "variational rows). Non-compact rows assume heyoka's disk cache is warm (a cold "
        "compile costs 10–30 s once per machine).",
        "",
        cost_table(n, t_end / 4),
        "",
        "### One Fig. 3a point",
        "",
        fig3a_point(t_meas=25.0 if a.quick else 250.0),
    ]
    parts += [
        "",
        f"_total {time.perf_counter() - t0:.0f} s; load average "
        f"{os.getloadavg()[0]:.1f} when done_",
    ]
    write_section("lyapunov", "\n".join(parts))
    print(f"wrote section 'lyapunov' ({math.ceil(time.perf_counter() - t0)} s)")


if __name__ == "__main__":
    main()
