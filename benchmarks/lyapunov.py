"""What Lyapunov accuracy costs: lambda_1 and run time vs tolerance and tau, the cost of the
variational system vs the plain one, and the time of one Fig. 3a point (400 ICs x T = 2e4).

Run ``python -m benchmarks.lyapunov [--quick]``; writes the section ``lyapunov`` of
``docs/accuracy.md``. ``--fig3a`` instead measures the k = 1 path of a Fig. 3a point side by
side with the previous one (interleaved; where the cost goes, the ratio at a reduced T, the
accuracy check on the same ICs and one full-size point of each) and writes the section
``lyapunov-fig3a``. Times are wall clock and process CPU (all threads); the machine's load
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


# ------------------------------------------------------------ Fig. 3a: k = 1, new vs before
FORMS = ("linear", "normalised")
FORM_LABEL = {
    "linear": "linear tangent (now)",
    "normalised": "normalised tangent (before)",
}


def _k1(form: str, sc: Scene, workers: int = 2) -> Any:
    """lambda_1 of ``sc`` through the k = 1 form ``form`` (the Fig. 3a settings)."""
    from chaosfil.chaos import lyapunov as L

    L._K1_FORM = form
    try:
        return lyapunov_spectrum(
            sc, tau=1.0, k=1, div=False, compact_mode=False, workers=workers, n_history=1
        )
    finally:
        L._K1_FORM = "linear"


def _interleave(fns: dict[str, Any], rounds: int) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {k: {"wall": [], "cpu": [], "res": None} for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            r, w, c = _timed(f)
            out[k]["wall"].append(w)
            out[k]["cpu"].append(c)
            out[k]["res"] = r
    return out


def _raw_cost(n: int = 80, t_end: float = 200.0, rounds: int = 3) -> str:
    """Where a step's cost goes: the bare integrators (one thread, batches of 8, chunks of 10,
    no driver), CPU per filament-time-unit, interleaved."""
    import heyoka as hy

    from chaosfil.flows import to_heyoka
    from chaosfil.rigid_model import normalised_tangent_system, rigid_model, variational_system

    flow = CellularFlow(GAMMA)
    model = rigid_model(flow, "auto", None, 1e-8)
    vars_, exprs = model.heyoka_field()
    tf = model.tangent_field()
    b = 8
    derived = list(model.tangent_pars(flow.param_values))
    sym = flow._symbols[flow.param_names[0]]
    as_gamma = {hy.par[1 + j]: to_heyoka(e, {sym: hy.par[0]}) for j, e in enumerate(tf.derived)}

    def build(sys: list[Any], npar: int) -> Any:
        return hy.taylor_adaptive_batch(
            sys, np.zeros((len(sys), b)), tol=1e-8, pars=np.ones((npar, b))
        )

    dual_plain = [*zip(tf.variables, tf.exprs, strict=True), *zip(tf.tangent, tf.jv, strict=True)]
    cases = {
        "plain field (3 vars)": (model.plain(b), [GAMMA], 0),
        "normalised tangent, var_ode_sys J v (before)": (
            build(normalised_tangent_system(vars_, exprs), 1),
            [GAMMA],
            2,
        ),
        "linear tangent, var_ode_sys J v": (
            build(variational_system(vars_, exprs, k=1), 1),
            [GAMMA],
            1,
        ),
        "linear tangent, forward-mode J v, factors as expressions of gamma": (
            build([(v, hy.subs(e, as_gamma)) for v, e in dual_plain], 1),
            [GAMMA],
            1,
        ),
        "linear tangent, forward-mode J v, derived parameters (now)": (
            model.linear_tangent(False, b, False),
            [GAMMA, *derived],
            1,
        ),
    }
    z0 = _scene(n, t_end, 1e-8).initial_states()
    red = hy.callback.angle_reducer([hy.expression("theta")])

    def run(ta: Any, pars: list[float], kind: int) -> int:
        steps = 0
        for i0 in range(0, n, b):
            ta.set_time(np.zeros(b))
            st = ta.state
            st[:] = 0.0
            st[:3] = z0[i0 : i0 + b].T
            st[2] %= 2 * math.pi
            if kind:
                st[3] = 1e-3
            ta.pars[:] = np.asarray(pars)[:, None]
            t = 0.0
            while t < t_end:
                t += 10.0
                ta.propagate_until(t, callback=red)
                steps += max(r[3] for r in ta.propagate_res)
                st[:2] -= 2.0 * np.floor(st[:2] / 2.0 + 0.5)
                if kind == 1:
                    st[3:6] *= 1e-3 / np.sqrt(np.sum(st[3:6] ** 2, axis=0))
                elif kind == 2:
                    st[6:] = 0.0
        return steps

    fns = {k: (lambda c=c: run(*c)) for k, c in cases.items()}
    tm = _interleave(fns, rounds)
    rows = [
        "| integrator | heyoka decomposition (ops) | steps per batch · L/U0 | "
        "µs CPU per filament · L/U0 | × plain |",
        "|---|---:|---:|---:|---:|",
    ]
    plain = float(np.median(tm["plain field (3 vars)"]["cpu"]))
    for k, (ta, _, _) in cases.items():
        c = float(np.median(tm[k]["cpu"]))
        rows.append(
            f"| {k} | {len(ta.decomposition)} | {tm[k]['res'] / (n // b) / t_end:.2f} | "
            f"{c / (n * t_end) * 1e6:.2f} | {c / plain:.2f} |"
        )
    return "\n".join(rows)


def fig3a_compare(t_meas: float = 200.0, rounds: int = 3, full: bool = True) -> str:
    """The Fig. 3a point's k = 1 path now vs before, interleaved, same ICs."""
    n = 400
    load0 = os.getloadavg()
    parts = [
        "## Fig. 3a point: lambda_1 path, now vs before (benchmarks/lyapunov.py --fig3a)",
        "",
        f"*{time.strftime('%Y-%m-%d %H:%M')} UTC · {os.cpu_count()} cores, {_cpu()} (AVX-512; "
        f"heyoka's recommended SIMD size 4, batches of 8 = two vectors); load average "
        f"{load0[0]:.1f} / {load0[1]:.1f} / {load0[2]:.1f} (1/5/15 min) at the start — the "
        "machine is shared (the lead's `reproduce --full` runs beside it), so CPU/2 is the "
        "estimate for two otherwise idle cores.*",
        "",
        "Fig. 3a point: 400 ICs (RandomIC seed 11) × T = 2e4, gamma = 1, lambda_1 only "
        "(k = 1), tol 1e-8, tau = 1, closed-form field, non-compact, SIMD batches of 8 on "
        "2 threads.",
        "",
        "### Where the cost went",
        "",
        "The bare integrators (one thread, 80 ICs × T = 200 in chunks of 10, no driver), "
        "interleaved x3, medians. The step count is set by the base trajectory (the tangent "
        "is carried at length 1e-3, below the state's scale); the cost per step by the "
        "number of Taylor operations, where heyoka's var_ode_sys of the closed form spent "
        "~140 on the tangent (the derivative of each `select` multiplies both sinc branches, "
        "`z**-2` runs the general power recurrence), and every product with a "
        "parameter-only factor such as `pi gamma` or `1/(2 pi gamma)` was a full series "
        "product (heyoka does not fold `par * number` into a constant; a product by a bare "
        "`hy.par` costs O(1) per order).",
        "",
        _raw_cost(),
        "",
    ]
    print("\n".join(parts), flush=True)
    sc = _scene(n, t_meas, 1e-8)
    for f in FORMS:
        _k1(f, sc.replace(ic=RandomIC(16, 0), t_end=4.0))  # compile / warm the thread copies
    tm = _interleave({f: (lambda f=f: _k1(f, sc)) for f in FORMS}, rounds)
    med = {f: (float(np.median(tm[f]["wall"])), float(np.median(tm[f]["cpu"]))) for f in FORMS}
    rows = [
        f"| k = 1 path | wall s (median) | CPU s (median) | steps | lambda_1 (T = {t_meas:g}) |",
        "|---|---:|---:|---:|---|",
    ]
    for f in FORMS:
        r = tm[f]["res"]
        rows.append(
            f"| {FORM_LABEL[f]} | {med[f][0]:.2f} | {med[f][1]:.2f} | {r.steps} | "
            f"{r.mean[0]:.4f} ± {r.stderr[0]:.4f} |"
        )
    ratio_w = med["normalised"][0] / med["linear"][0]
    ratio_c = med["normalised"][1] / med["linear"][1]
    load = os.getloadavg()[0]
    parts += [
        f"### Ratio at T = {t_meas:g} (400 ICs, {100 * t_meas / 2e4:.0f} % of the work)",
        "",
        f"Through `lyapunov_spectrum`, interleaved x{rounds} (alternating, same 2 threads), "
        f"load average {load:.1f} at the end:",
        "",
        "\n".join(rows),
        "",
        f"**{ratio_c:.2f}x less CPU** ({ratio_w:.2f}x wall).",
        "",
    ]
    print("\n".join(parts[-7:]), flush=True)
    if full:
        parts += _full_points()
    return "\n".join(parts)


def _cpu() -> str:
    from benchmarks._report import cpu_model

    return cpu_model()


def _full_points() -> list[str]:
    """One full Fig. 3a point each way (before first), and the accuracy check on them."""
    sc = _scene(400, 2e4, 1e-8)
    rows = [
        "| k = 1 path | wall s | CPU s | CPU/2 s | load (1 min) before → after | lambda_1 ± s.e. |",
        "|---|---:|---:|---:|---|---|",
    ]
    res = {}
    for f in ("normalised", "linear"):
        l0 = os.getloadavg()[0]
        r, w, c = _timed(_k1, f, sc)
        res[f] = r
        rows.append(
            f"| {FORM_LABEL[f]} | {w:.1f} | {c:.1f} | {c / 2:.1f} | {l0:.1f} → "
            f"{os.getloadavg()[0]:.1f} | {r.mean[0]:.4f} ± {r.stderr[0]:.4f} |"
        )
        print(rows[-1], flush=True)
    a, b = res["linear"].exponents[:, 0], res["normalised"].exponents[:, 0]
    d = a - b
    se_d = d.std(ddof=1) / math.sqrt(d.size)
    se = math.hypot(res["linear"].stderr[0], res["normalised"].stderr[0])
    return [
        "### One full Fig. 3a point each (400 × 2e4), before then now",
        "",
        "\n".join(rows),
        "",
        "Earlier measurements of the same point, kept: 78 s on a quiet machine (issue 10: "
        "Benettin QR every tau in Python, batches of 4); 3.3 min wall / 5.1 min CPU "
        "(section 'full_runs', QR path, load 1.7–2.0); 59.0 s wall / 65.4 s CPU, CPU/2 = "
        "32.7 s (section 'engine', the normalised tangent, loaded machine).",
        "",
        f"Accuracy check on the same 400 ICs: lambda_1 now − before = {d.mean():+.4f}; "
        f"standard error of the paired differences {se_d:.4f} (of the difference of the two "
        f"means, as if independent, {se:.4f}); |difference| / s.e. = "
        f"{abs(d.mean()) / se_d:.2f}. Per-IC finite-time exponents: std {a.std(ddof=1):.4f} "
        f"(now), {b.std(ddof=1):.4f} (before). The two integrations separate by chaos "
        "within ~100 time units, yet each IC's finite-time exponent keeps part of its start "
        "(time spent near sticky regions), so the paired differences are smaller than the "
        "spread; the criterion is the paired one: the difference must be within its "
        "statistical error.",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    ap.add_argument("--fig3a", action="store_true", help="k = 1 now vs before (see above)")
    ap.add_argument("--no-full", action="store_true", help="with --fig3a: skip the full points")
    a = ap.parse_args()
    if a.fig3a:
        t0 = time.perf_counter()
        md = fig3a_compare(
            t_meas=20.0 if a.quick else 200.0, rounds=1 if a.quick else 3, full=not a.no_full
        )
        md += f"\n\n_total {time.perf_counter() - t0:.0f} s_"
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
