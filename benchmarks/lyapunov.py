"""What Lyapunov accuracy costs: lambda_1 and run time vs tolerance and tau, the cost of the
variational system vs the plain one, and the time of one Fig. 3a point (400 ICs x T = 2e4).

Run ``python -m benchmarks.lyapunov [--quick]``; writes the section ``lyapunov`` of
``docs/accuracy.md``. Times are wall clock and process CPU (all threads); the machine's load
average is printed beside them, since other jobs share the cores.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from benchmarks._report import write_section
from chaosfil import CellularFlow, RandomIC, Scene
from chaosfil.chaos.lyapunov import lyapunov_spectrum

GAMMA = 1.0


def _timed(fn: Any, *a: Any, **kw: Any) -> tuple[Any, float, float]:
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*a, **kw)
    return out, time.perf_counter() - w0, time.process_time() - c0


def _scene(n: int, t_end: float, tol: float, seed: int = 11) -> Scene:
    return Scene(CellularFlow(GAMMA), ic=RandomIC(n, seed), t_end=t_end, tol=tol)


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
        r, wall, cpu = _timed(lyapunov_spectrum, sc, tau=tau, compact_mode=False)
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

    from chaosfil.rigid import INTEGRATORS

    flow = CellularFlow(GAMMA)
    b = int(hy.recommended_simd_size())
    ta = INTEGRATORS.get(flow, "closed", 0, tol, b)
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
            _, w, c = _timed(lyapunov_spectrum, sc, tau=tau, compact_mode=cm, workers=1, **kw)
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
    r, wall, cpu = _timed(lyapunov_spectrum, sc, **kw)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    a = ap.parse_args()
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
