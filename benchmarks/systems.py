"""The generic Lyapunov spectrum of a user ODE (Lorenz) against heyoka driven by hand and
against pynamicalsys, interleaved in one process (pynamicalsys comes with the bench extra:
``pip install -e '.[bench]'``).

What it measures: ``chaosfil.lyapunov_spectrum`` of the Lorenz system (sigma 10, rho 28,
beta 8/3, from (1, 1, 20), T = 2000, tau = 1, tol 1e-12, one thread) with and without the
``div F`` variable and in both heyoka modes, against the same computation written by hand
(one ``heyoka.taylor_adaptive`` of ``var_ode_sys``, a Python loop of ``propagate_until``,
numpy QR of the 3x3 tangent block, ``log |diag R|`` accumulated, ``Q sign(diag R)`` written
back) in the same modes, and against pynamicalsys's ``ContinuousDynamicalSystem.lyapunov``
(user vector field and Jacobian in numba, its adaptive ``rk45``) at the tolerance of its
docstring example (rtol 1e-8, atol 1e-10) and at the loosest tolerances of a ladder that
match chaosfil's accuracy. Rounds alternate the methods; the table gives medians. Compile
times (heyoka's JIT with its disk cache off, numba's first call) are measured once, outside
the timed runs.

Accuracy: (1) against the published exponents (0.9056, 0, -14.5723) and (2) against a run at
tol 1e-15 from the same IC and T: at T = 2000 both measure the finite-time fluctuation of a
chaotic trajectory (two tol-1e-15 runs differ as much), so they are shown but do not rank the
methods; (3) what ranks them: the sum rule (the exponents sum to div F = -(sigma + 1 + beta)
for any T) at T, and the short-horizon error of each exponent, the spectrum over T = 10 from
the same IC and initial tangent frame against a long-double heyoka reference (tol = long
double epsilon, QR in long double), before chaos amplifies integration errors to O(1).
"Matched accuracy" for pynamicalsys: a short-horizon error no larger than chaosfil's, in the
worst exponent and in lambda_1.

Run ``python -m benchmarks.systems [--quick] [--profile] [--rounds N]`` from the repository
root; writes the section ``systems-lyapunov`` of ``docs/accuracy.md`` (not with ``--quick``)
and prints it. ``--profile`` also prints cProfile's top entries of one chaosfil call and one
hand-driven run.
"""

from __future__ import annotations

import os

# one thread on every side (numba, BLAS), set before numba or numpy load
for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import cProfile  # noqa: E402
import inspect  # noqa: E402
import io  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import pstats  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402
from importlib.metadata import version  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from benchmarks._report import cpu_model, interleave_runs, timed, write_section  # noqa: E402

SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
IC = (1.0, 1.0, 20.0)
T_END, TAU, TOL = 2000.0, 1.0, 1e-12
#: Exact: the sum of the Lorenz exponents (div F is constant).
DIV = -(SIGMA + 1.0 + BETA)
#: Published Lorenz exponents (Sprott, *Chaos and Time-Series Analysis*, 2003).
PUBLISHED = np.array([0.9056, 0.0, -14.5723])
TOL_REF = 1e-15
#: Horizon of the short-horizon accuracy check.
T_SHORT = 10.0
#: pynamicalsys: the tolerance of its docstring example (``integrator("rk45", atol=1e-10,
#: rtol=1e-8)``), and the ladder searched for matched accuracy (atol = rtol / 100 likewise).
PYN_RTOL = 1e-8
PYN_LADDER = (1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13)
#: chaosfil's default call at looser tolerances than :data:`TOL`, searched for the loosest one
#: as accurate as pynamicalsys at :data:`PYN_RTOL`.
CF_LYAP_LADDER = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
#: Targets of the issue.
TARGET_HAND, TARGET_PYN = 1.3, 20.0


def _lorenz_pairs() -> tuple[list[Any], list[tuple[Any, Any]]]:
    """The Lorenz field as heyoka pairs, parameters as ``hy.par`` (as chaosfil builds it)."""
    import heyoka as hy

    x, y, z = hy.make_vars("x", "y", "z")
    p = hy.par
    return [x, y, z], [(x, p[0] * (y - x)), (y, x * (p[1] - z) - y), (z, x * y - p[2] * z)]


# ----------------------------------------------------------------------------- chaosfil
def _lorenz() -> Any:
    import chaosfil as cf

    return cf.ODE(
        {"x": "sigma*(y - x)", "y": "x*(rho - z) - y", "z": "x*y - beta*z"},
        params={"sigma": SIGMA, "rho": RHO, "beta": BETA},
    )


def _chaosfil(system: Any, t_end: float, div: bool, compact: bool | None, tol: float = TOL) -> Any:
    import chaosfil as cf

    return cf.lyapunov_spectrum(
        system, list(IC), t_end=t_end, tau=TAU, tol=tol, div=div, compact_mode=compact, workers=1
    )


def _auto_mode(system: Any, t_end: float) -> bool:
    """The heyoka mode that ``compact_mode=None`` picks for the timed call: the
    ``compact_mode`` the call passes to the model's tangent forms (``linear_tangent``, the
    default for k > 1, and ``variational``), recorded by wrapping them for one call."""
    model = system.model(TOL)
    seen: list[Any] = []

    def wrap(name: str) -> None:
        orig = getattr(model, name, None)
        if orig is None:
            return
        sig = inspect.signature(orig)

        def rec(*a: Any, **kw: Any) -> Any:
            seen.append(sig.bind(*a, **kw).arguments.get("compact_mode"))
            return orig(*a, **kw)

        setattr(model, name, rec)

    names = ("linear_tangent", "variational")
    for name in names:
        wrap(name)
    try:
        _chaosfil(system, t_end, True, None)
    finally:
        for name in names:
            if name in vars(model):
                delattr(model, name)
    modes = set(seen)
    if len(modes) != 1 or not isinstance(seen[0], bool):
        raise RuntimeError(f"the default call asked for the tangent forms' modes {seen}")
    return seen[0]


# --------------------------------------------------------------------------- by hand
class Hand:
    """heyoka's variational integrator driven by hand: one ``taylor_adaptive``, a Python loop
    of ``propagate_until``, numpy QR of the tangent block every tau; with ``div`` one more
    variable ``w' = div F`` (reset every tau), as chaosfil's ``div=True``."""

    def __init__(self, compact: bool, div: bool, tol: float = TOL) -> None:
        import heyoka as hy

        variables, sys_ = _lorenz_pairs()
        w0 = time.perf_counter()
        vsys: Any = hy.var_ode_sys(sys_, hy.var_args.vars, order=1)
        if div:
            tr = sum((hy.diff(e, v) for v, e in sys_), hy.expression(0.0))
            vsys = [*vsys.sys, (hy.expression("w"), tr)]
        self.ta = hy.taylor_adaptive(
            vsys,
            np.zeros(13 if div else 12),
            tol=tol,
            pars=[SIGMA, RHO, BETA],
            compact_mode=compact,
        )
        self.compile_s = time.perf_counter() - w0
        self.div = div

    def run(self, t_end: float, q0: np.ndarray | None = None) -> tuple[np.ndarray, float, int]:
        """Exponents ``(3,)``, mean ``div F`` (NaN without ``div``) over ``[0, t_end]`` and the
        steps taken; the tangent frame starts at ``q0`` (identity by default)."""
        ta = self.ta
        ta.time = 0.0
        st = ta.state
        st[:3] = IC
        st[3:12] = (np.eye(3) if q0 is None else q0).ravel()
        if self.div:
            st[12] = 0.0
        logs, w, steps = np.zeros(3), 0.0, 0
        n = int(round(t_end / TAU))
        for i in range(1, n + 1):
            res = ta.propagate_until(i * TAU)
            if res[0] != res[0].time_limit:  # propagate_until's "reached t"
                raise RuntimeError(f"hand-driven heyoka failed: {res[0]}")
            steps += res[3]
            q, r = np.linalg.qr(st[3:12].reshape(3, 3))
            d = np.diag(r)
            logs += np.log(np.abs(d))
            st[3:12] = (q * np.sign(d)).ravel()
            if self.div:
                w += st[12]
                st[12] = 0.0
        return logs / (n * TAU), (w / (n * TAU) if self.div else float("nan")), steps


class LongDoubleReference:
    """The hand loop in long double (heyoka ``fp_type=np.longdouble``, tol = its epsilon,
    modified Gram-Schmidt QR in long double), for the short-horizon reference."""

    def __init__(self) -> None:
        import heyoka as hy

        ld = np.longdouble
        _, sys_ = _lorenz_pairs()
        self.ta = hy.taylor_adaptive(
            hy.var_ode_sys(sys_, hy.var_args.vars, order=1),
            np.zeros(12, dtype=ld),
            tol=np.finfo(ld).eps,
            pars=np.array([SIGMA, RHO, BETA], dtype=ld),  # the same (double) values
            compact_mode=True,
            fp_type=ld,
        )

    def run(self, t_end: float, q0: np.ndarray, tau: float = TAU) -> np.ndarray:
        ld = np.longdouble
        ta = self.ta
        ta.time = ld(0.0)
        st = ta.state
        st[:3] = np.asarray(IC, dtype=ld)
        st[3:] = np.asarray(q0, dtype=ld).ravel()
        logs = np.zeros(3, dtype=ld)
        n = int(round(t_end / tau))
        for i in range(1, n + 1):
            ta.propagate_until(ld(i) * ld(tau))
            m = st[3:].reshape(3, 3).copy()
            q = np.zeros_like(m)
            for j in range(3):
                v = m[:, j].copy()
                for k in range(j):
                    v -= (q[:, k] @ v) * q[:, k]
                nrm = np.sqrt(v @ v)
                logs[j] += np.log(nrm)
                q[:, j] = v / nrm
            st[3:] = q.ravel()
        return (logs / (ld(n) * ld(tau))).astype(float)


# ------------------------------------------------------------------------- pynamicalsys
def _pyn_system() -> Any:
    from numba import njit
    from pynamicalsys import ContinuousDynamicalSystem

    @njit
    def field(t: float, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        s, r, b = p
        f = np.empty(3)
        f[0] = s * (u[1] - u[0])
        f[1] = u[0] * (r - u[2]) - u[1]
        f[2] = u[0] * u[1] - b * u[2]
        return f

    @njit
    def jac(t: float, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        s, r, b = p
        j = np.empty((3, 3))
        j[0, 0], j[0, 1], j[0, 2] = -s, s, 0.0
        j[1, 0], j[1, 1], j[1, 2] = r - u[2], -1.0, -u[0]
        j[2, 0], j[2, 1], j[2, 2] = u[1], u[0], -b
        return j

    return ContinuousDynamicalSystem(
        equations_of_motion=field, jacobian=jac, system_dimension=3, parameters=[SIGMA, RHO, BETA]
    )


def _pyn(ds: Any, t_end: float, rtol: float) -> np.ndarray:
    ds.integrator("rk45", atol=rtol / 100, rtol=rtol)
    return np.asarray(ds.lyapunov(list(IC), t_end, endpoint=False))


def _pyn_frame(seed: int = 13) -> np.ndarray:
    """pynamicalsys's initial tangent frame: numba's ``np.random.seed(seed)`` then
    ``-1 + 2 rand(9)`` (numba's generator is numpy's MT19937, so numpy reproduces it),
    orthonormalised (its Gram-Schmidt QR, ``R_ii > 0``)."""
    rng = np.random.RandomState(seed)
    q, r = np.linalg.qr((-1.0 + 2.0 * rng.rand(9)).reshape(3, 3))
    return q * np.sign(np.diag(r))


# ----------------------------------------------------------------------------- report
def _err(x: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(np.asarray(x) - ref)))


def _med(v: list[float]) -> float:
    return float(np.median(v))


def _versions() -> str:
    import heyoka as hy
    import numba

    return (
        f"Python {platform.python_version()}, numpy {np.__version__}, heyoka "
        f"{hy.__version__}, numba {numba.__version__}, pynamicalsys {version('pynamicalsys')}, "
        f"chaosfil {version('chaosfil')}"
    )


def _profile(fn: Callable[[], Any], top: int = 12) -> str:
    pr = cProfile.Profile()
    pr.enable()
    fn()
    pr.disable()
    s = io.StringIO()
    pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


def _mode(cm: bool) -> str:
    return "compact" if cm else "non-compact"


def benchmark(t_end: float, rounds: int, profile: bool = False) -> str:
    import heyoka as hy

    import chaosfil as cf

    t_start = time.perf_counter()
    load0 = os.getloadavg()
    hy.llvm_state.set_diskcache_enabled(False)  # cold compiles on both heyoka sides
    lorenz = _lorenz()
    compile_s: dict[str, float] = {}

    # ---- builds and compiles, once, outside the timed runs. A tiny ODE first, so that
    # chaosfil's one-off costs (numba's cached QR, the engine) are not put on the Lorenz rows.
    tiny = cf.ODE({"u": "-u", "v": "-2*v"})  # k = 2: the QR path, as the Lorenz rows
    cf.lyapunov_spectrum(tiny, [1.0, 1.0], t_end=3.0, tau=1.0, tol=TOL, workers=1)
    for cm in (True, False):  # chaosfil's first calls: its build and compile, a 2-tau run
        for dv in (True, False):
            compile_s[f"chaosfil, {_mode(cm)}{', div' if dv else ''}: first call (T = 2)"] = timed(
                _chaosfil, lorenz, 2 * TAU, dv, cm
            )[1]
    auto_compact = _auto_mode(lorenz, t_end)
    hands = {
        (cm, dv): Hand(cm, dv) for cm in (auto_compact, not auto_compact) for dv in (True, False)
    }
    for (cm, dv), h in hands.items():
        compile_s[f"by hand, {_mode(cm)}{', div' if dv else ''}: var_ode_sys + taylor_adaptive"] = (
            h.compile_s
        )
    ds = _pyn_system()
    compile_s["pynamicalsys, first call (T = 2; numba compiles)"] = timed(_pyn, ds, 2.0, PYN_RTOL)[
        1
    ]
    compile_s["pynamicalsys, second call (T = 2)"] = timed(_pyn, ds, 2.0, PYN_RTOL)[1]

    # ---- short-horizon accuracy against the long-double reference
    w0 = time.perf_counter()
    ldref = LongDoubleReference()
    compile_s["long-double reference (compact)"] = time.perf_counter() - w0
    q_pyn = _pyn_frame()
    ref_id, ref_pyn = ldref.run(T_SHORT, np.eye(3)), ldref.run(T_SHORT, q_pyn)
    ref_self = _err(ldref.run(T_SHORT, np.eye(3), tau=TAU / 4), ref_id)
    short: dict[str, np.ndarray] = {}
    for cm in (True, False):
        for dv in (True, False):
            short[f"c{int(cm)}{int(dv)}"] = np.abs(
                _chaosfil(lorenz, T_SHORT, dv, cm).exponents - ref_id
            )
    for (cm, dv), h in hands.items():
        short[f"h{int(cm)}{int(dv)}"] = np.abs(h.run(T_SHORT)[0] - ref_id)
    for rt in PYN_LADDER:
        short[f"p{rt:g}"] = np.abs(_pyn(ds, T_SHORT, rt) - ref_pyn)
    base_key = f"c{int(auto_compact)}1"
    target = short[base_key]

    def loosest(ok: Callable[[np.ndarray], bool]) -> float | None:
        return next((rt for rt in PYN_LADDER if ok(short[f"p{rt:g}"])), None)

    match_worst = loosest(lambda e: e.max() <= target.max())
    match_l1 = loosest(lambda e: e[0] <= target[0])
    # the other way round: chaosfil's default call at the loosest tolerance that is as accurate
    # as pynamicalsys at its documented rtol, in the worst exponent and in lambda_1
    e_doc = short[f"p{PYN_RTOL:g}"]
    for t in CF_LYAP_LADDER:
        short[f"m{t:g}"] = np.abs(_chaosfil(lorenz, T_SHORT, True, None, t).exponents - ref_id)
    cf_match = next(
        (
            t
            for t in CF_LYAP_LADDER
            if short[f"m{t:g}"].max() <= e_doc.max() and short[f"m{t:g}"][0] <= e_doc[0]
        ),
        None,
    )

    # ---- the long-T runs at tol 1e-15 (the 'reference' of the last error column)
    refs = {cm: Hand(cm, False, TOL_REF) for cm in (False, True)}
    ref_long = refs[False].run(t_end)[0]
    ref_floor = _err(refs[True].run(t_end)[0], ref_long)
    short_15 = np.abs(refs[False].run(T_SHORT)[0] - ref_id)  # the hand loop at tol 1e-15

    # ---- timed, interleaved: chaosfil, by hand, pynamicalsys in turn
    rows: dict[str, tuple[str, str, Callable[[], Any]]] = {}

    def cs(cm: bool, dv: bool, default: bool = False) -> None:
        settings = (
            f"default call (`compact_mode=None` → {_mode(cm)}, `div=True`), `workers=1`"
            if default
            else f"`compact_mode={cm}`, `div={dv}`, `workers=1`"
        )
        rows[f"c{int(cm)}{int(dv)}"] = (
            "chaosfil `lyapunov_spectrum`",
            settings,
            lambda: _chaosfil(lorenz, t_end, dv, None if default else cm),
        )

    def hs(cm: bool, dv: bool) -> None:
        rows[f"h{int(cm)}{int(dv)}"] = (
            "heyoka by hand",
            f"{_mode(cm)}{', + `w′ = div F`' if dv else ''}",
            lambda: hands[(cm, dv)].run(t_end),
        )

    def ps(rt: float | None, why: str) -> None:
        rt = PYN_LADDER[-1] if rt is None else rt
        key = f"p{rt:g}"
        if key in rows:
            m, s, f = rows[key]
            rows[key] = (m, s.replace(")", f"; {why})", 1), f)
            return
        rows[key] = (
            "pynamicalsys `lyapunov`",
            f"rk45, rtol {rt:g}, atol {rt / 100:g} ({why})",
            lambda: _pyn(ds, t_end, rt),
        )

    other = not auto_compact
    cs(auto_compact, True, default=True)
    hs(auto_compact, True)
    ps(PYN_RTOL, "its docstring example")
    if cf_match is not None:
        rows[f"m{cf_match:g}"] = (
            "chaosfil `lyapunov_spectrum`",
            f"default call at tol {cf_match:g} (as accurate as pynamicalsys at rtol "
            f"{PYN_RTOL:g}), `workers=1`",
            lambda: _chaosfil(lorenz, t_end, True, None, cf_match),
        )
    cs(auto_compact, False)
    hs(auto_compact, False)
    ps(match_worst, "matched, worst exponent" if match_worst else "tightest of the ladder")
    cs(other, True)
    hs(other, True)
    ps(match_l1, "matched, λ1" if match_l1 else "tightest of the ladder")
    cs(other, False)
    hs(other, False)
    tm = interleave_runs({k: v[2] for k, v in rows.items()}, rounds)

    base = _med(tm[base_key]["wall"])
    table = [
        "| method | settings | median wall s | median CPU s | min wall s | steps | λ1 | λ2 | λ3 "
        "| Σλ − div F | short-horizon error λ1 / λ2 / λ3 | max error vs published | "
        f"max error vs tol {TOL_REF:g} run | wall / chaosfil default |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    expo: dict[str, np.ndarray] = {}
    for key, (method, settings, _) in rows.items():
        res = tm[key]["res"]
        if key[0] in "cm":
            ex, steps = np.asarray(res.exponents), f"{res.steps}"
        elif key[0] == "h":
            ex, steps = np.asarray(res[0]), f"{res[2]}"
        else:
            ex, steps = np.asarray(res, dtype=float), "–"
        expo[key] = ex
        wall = tm[key]["wall"]
        se = " / ".join(f"{e:.0e}" for e in short[key])
        table.append(
            f"| {method} | {settings} | {_med(wall):.3f} | {_med(tm[key]['cpu']):.3f} | "
            f"{min(wall):.3f} | {steps} | {ex[0]:.5f} | {ex[1]:+.1e} | {ex[2]:.5f} | "
            f"{ex.sum() - DIV:+.0e} | {se} | {_err(ex, PUBLISHED):.1e} | "
            f"{_err(ex, ref_long):.1e} | {_med(wall) / base:.2f} |"
        )
    table.append(
        f"| tol-{TOL_REF:g} run | heyoka by hand, non-compact, tol {TOL_REF:g} | – | – | – | – | "
        f"{ref_long[0]:.5f} | {ref_long[1]:+.1e} | {ref_long[2]:.5f} | "
        f"{ref_long.sum() - DIV:+.0e} | – | {_err(ref_long, PUBLISHED):.1e} | 0 | – |"
    )

    # ---- verdicts, from the numbers above
    pairs = []
    for cm in (auto_compact, other):
        for dv in (True, False):
            a, b = tm[f"c{int(cm)}{int(dv)}"], tm[f"h{int(cm)}{int(dv)}"]
            per = np.asarray(a["wall"]) / np.asarray(b["wall"])
            cpu = _med(a["cpu"]) / _med(b["cpu"])
            pairs.append((cm, dv, _med(a["wall"]) / _med(b["wall"]), per.min(), per.max(), cpu))
    head = pairs[0]
    met1 = "met" if head[2] <= TARGET_HAND else "not met"
    n_met = sum(p[2] <= TARGET_HAND for p in pairs)
    pair_txt = "; ".join(
        f"{_mode(cm)}, div={dv}: {r:.2f}x (per round {lo:.2f}–{hi:.2f}; CPU {c:.2f}x)"
        for cm, dv, r, lo, hi, c in pairs
    )
    verdict1 = (
        f"**Target 1 (within {TARGET_HAND:g}x of heyoka driven by hand): {met1}.** The default "
        f"call ({_mode(auto_compact)}, div F integrated) took {head[2]:.2f}x the wall time of "
        f"the hand loop with the same mode and variables (ratio of medians). Like with like, "
        f"chaosfil / hand: {pair_txt} — {n_met} of {len(pairs)} pairs within "
        f"{TARGET_HAND:g}x."
    )

    def pyn_ratio(rt: float | None) -> float:
        return _med(tm[f"p{(PYN_LADDER[-1] if rt is None else rt):g}"]["wall"]) / base

    def met(r: float) -> str:
        return "met" if r >= TARGET_PYN else "not met"

    def matched_txt(rt: float | None, what: str, crit: float, err: Callable[[float], float]) -> str:
        if rt is None:
            t = PYN_LADDER[-1]
            return (
                f"In {what} no rtol of the ladder reaches chaosfil's {crit:.0e} (the tightest, "
                f"{t:g}, gives {err(t):.0e}); at that rtol pynamicalsys took "
                f"{pyn_ratio(None):.0f}x and is still less accurate."
            )
        return (
            f"At matched accuracy in {what} (chaosfil {crit:.0e}; the loosest rtol that "
            f"reaches it is {rt:g}, error {err(rt):.0e}) pynamicalsys took "
            f"{pyn_ratio(rt):.0f}x."
        )

    def matched_word(rt: float | None) -> str:
        if rt is not None:
            return f"{met(pyn_ratio(rt))} at matched accuracy"
        return f"{met(pyn_ratio(rt))} at its tightest rtol, which still does not match"

    r_doc = pyn_ratio(PYN_RTOL)
    if cf_match is None:
        doc_matched = (
            f"No chaosfil tolerance of {', '.join(f'{t:g}' for t in CF_LYAP_LADDER)} is as "
            f"accurate as pynamicalsys at rtol {PYN_RTOL:g}."
        )
        doc_word = "no chaosfil tolerance matches it"
    else:
        e_m = short[f"m{cf_match:g}"]
        r_m = _med(tm[f"p{PYN_RTOL:g}"]["wall"]) / _med(tm[f"m{cf_match:g}"]["wall"])
        doc_matched = (
            f"Against chaosfil at the loosest tolerance as accurate as pynamicalsys at rtol "
            f"{PYN_RTOL:g} (tol {cf_match:g}: short-horizon error {e_m.max():.0e} in the worst "
            f"exponent, {e_m[0]:.0e} in λ1), pynamicalsys took {r_m:.1f}x (CPU "
            f"{_med(tm[f'p{PYN_RTOL:g}']['cpu']) / _med(tm[f'm{cf_match:g}']['cpu']):.1f}x)."
        )
        doc_word = f"{met(r_m)} against chaosfil at matched accuracy"
    verdict2 = (
        f"**Target 2 (≥ {TARGET_PYN:g}x faster than pynamicalsys): at its documented "
        f"tolerance {met(r_doc)} against chaosfil's default tolerance and {doc_word}; in the "
        f"worst exponent {matched_word(match_worst)}; in λ1 "
        f"{matched_word(match_l1)}.** At rtol {PYN_RTOL:g} "
        f"pynamicalsys took {r_doc:.1f}x the wall time of chaosfil's default call (CPU "
        f"{_med(tm[f'p{PYN_RTOL:g}']['cpu']) / _med(tm[base_key]['cpu']):.1f}x) and is "
        f"{'less' if e_doc.max() > target.max() else 'no less'} accurate: short-horizon error "
        f"{e_doc.max():.0e} in the worst exponent and {e_doc[0]:.0e} in λ1, against "
        f"chaosfil's {target.max():.0e} and {target[0]:.0e}. "
        + doc_matched
        + " "
        + matched_txt(
            match_worst, "the worst exponent", target.max(), lambda r: short[f"p{r:g}"].max()
        )
        + " "
        + matched_txt(match_l1, "λ1", target[0], lambda r: short[f"p{r:g}"][0])
    )
    floor_cmp = max(_err(expo[k], ref_long) for k in rows)
    h12 = short[f"h{int(auto_compact)}0"]
    l1_fall, l3_fall = h12[0] / short_15[0], h12[2] / short_15[2]
    load1 = os.getloadavg()
    spread = {c: _med([max(tm[k][c]) / min(tm[k][c]) for k in rows]) for c in ("wall", "cpu")}
    md = [
        "## Generic Lyapunov spectrum: chaosfil vs heyoka by hand vs pynamicalsys "
        "(benchmarks/systems.py)",
        "",
        f"*{os.cpu_count()} cores, {cpu_model()} · {_versions()} · load average "
        f"{load0[0]:.2f} / {load0[1]:.2f} / {load0[2]:.2f} (1/5/15 min) at the start, "
        f"{load1[0]:.2f} / {load1[1]:.2f} / {load1[2]:.2f} at the end — the machine is shared "
        "(wall above CPU means waiting for a core); spread over the rounds (max/min, median "
        f"over the rows): wall {spread['wall']:.2f}, CPU {spread['cpu']:.2f}.* "
        "Rerun: `python -m benchmarks.systems`.",
        "",
        f"Lorenz (sigma {SIGMA:g}, rho {RHO:g}, beta 8/3) from {IC}, T = {t_end:g}, tau = "
        f"{TAU:g}, heyoka tol {TOL:g}, the identity as the initial tangent frame (pynamicalsys: "
        "its random frame, seed 13). One thread everywhere (chaosfil `workers=1`, heyoka scalar "
        "integrators, NUMBA_NUM_THREADS=1). "
        f"{len(rows)} methods timed in {rounds} interleaved rounds (each round runs every "
        "method once, in the order of the table); medians. The hand loop: "
        "`propagate_until(t + tau)`, `numpy.linalg.qr` of the 3x3 tangent block, "
        "`log |diag R|` accumulated, `Q sign(diag R)` written back; with div F it integrates "
        "`w' = div F` too and resets it every tau, as chaosfil's `div=True`. pynamicalsys "
        f"{version('pynamicalsys')}: `ContinuousDynamicalSystem(equations_of_motion=f, "
        "jacobian=J, system_dimension=3, parameters=[10, 28, 8/3])` with numba `@njit` f and "
        "J, `integrator('rk45', atol=rtol/100, rtol=rtol)` (Dormand–Prince; the error control "
        "covers state and tangent vectors), `lyapunov(u, T, endpoint=False)` (averaging over "
        "exactly [0, T]); it re-orthonormalises (Gram–Schmidt) after every accepted step.",
        "",
        "\n".join(table),
        "",
        verdict1,
        "",
        verdict2,
        "",
        "Accuracy. 'Σλ − div F': the exponents sum to div F = −(sigma + 1 + beta) = "
        f"{DIV:.6f} for any T (Liouville), so this is the error of the tangent volume. "
        f"'short-horizon error': |λ_i(T = {T_SHORT:g}) − λ_i,ref| per exponent, same IC and "
        "initial frame, reference: heyoka in long double (tol = its epsilon, QR in long "
        f"double; against the same reference with tau/4 it differs by {ref_self:.0e}). "
        "pynamicalsys's ladder (λ1 / λ2 / λ3): "
        + "; ".join(
            f"rtol {rt:g}: " + " / ".join(f"{e:.0e}" for e in short[f"p{rt:g}"])
            for rt in PYN_LADDER
        )
        + ". chaosfil's default call at looser tolerances (λ1 / λ2 / λ3): "
        + "; ".join(
            f"tol {t:g}: " + " / ".join(f"{e:.0e}" for e in short[f"m{t:g}"])
            for t in CF_LYAP_LADDER
        )
        + f". The hand loop's short-horizon error at tol {TOL_REF:g} is "
        + " / ".join(f"{e:.0e}" for e in short_15)
        + f" (at tol {TOL:g}: "
        + " / ".join(f"{e:.0e}" for e in short[f"h{int(auto_compact)}0"])
        + f"): from tol {TOL:g} to {TOL_REF:g} λ1's error falls {l1_fall:.0f}x, λ3's "
        + (f"falls {l3_fall:.0f}x" if l3_fall >= 2 else f"does not (x{1 / l3_fall:.2g})")
        + f". With tau = {TAU:g} the "
        f"contracting direction shrinks by e^(λ3 tau) = {math.exp(ref_long[2] * TAU):.0e} "
        "between two QRs, so λ3 is read from a residual that small of O(1) tangent components "
        "in double precision; pynamicalsys re-orthonormalises every step (its λ3 error at the "
        f"tightest rtol: {short[f'p{PYN_LADDER[-1]:g}'][2]:.0e}). At T = {t_end:g} the "
        "errors against the published values and against the tol-1e-15 run are finite-time "
        "fluctuations of a chaotic trajectory, "
        f"not integration errors: two runs at tol {TOL_REF:g} (non-compact and compact) differ "
        f"by {ref_floor:.1e}, and the largest difference of any timed row from the tol-1e-15 "
        f"run is {floor_cmp:.1e}.",
        "",
        "Compile times (s, once per process, outside the timed runs; heyoka's disk cache off, "
        "so every heyoka compile here is cold; a chaosfil first call is its build and compile "
        "of the variational integrator and a run of two tau):",
        "",
        "| what | s |",
        "|---|---:|",
        *(f"| {k} | {v:.2f} |" for k, v in compile_s.items()),
        "",
        f"_total {time.perf_counter() - t_start:.0f} s_",
    ]
    if profile:
        print(_profile(lambda: _chaosfil(lorenz, t_end, True, None)))
        print(_profile(lambda: hands[(auto_compact, True)].run(t_end)))
    return "\n".join(md)


# ----------------------------------------------------------------------------- sections
#: Hénon–Heiles at E = 1/12 (regular: errors grow slowly, so every crossing can be compared).
HH_ENERGY = 1.0 / 12.0
HH_Y0 = np.linspace(-0.25, 0.35, 8)
#: Positive crossings of x = 0 kept per orbit.
HH_CROSSINGS = 500
#: chaosfil's tolerance ladder (its ODE default is 1e-12) and the reference tolerance.
CF_LADDER = (1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-12)
SEC_TOL_REF = 1e-15


def _hh_energy(z: np.ndarray) -> np.ndarray:
    x, y, px, py = np.moveaxis(z, -1, 0)
    return 0.5 * (px**2 + py**2) + 0.5 * (x**2 + y**2) + x**2 * y - y**3 / 3


def _hh_ics() -> np.ndarray:
    """States on x = 0, py = 0 with px > 0 at energy :data:`HH_ENERGY`."""
    pot = 0.5 * HH_Y0**2 - HH_Y0**3 / 3
    return np.column_stack(
        [np.zeros_like(HH_Y0), HH_Y0, np.sqrt(2 * (HH_ENERGY - pot)), np.zeros_like(HH_Y0)]
    )


def _cf_section(system: Any, ics: np.ndarray, tol: float) -> np.ndarray:
    """chaosfil's positive crossings of x = 0: ``(N, HH_CROSSINGS, 4)``."""
    import chaosfil as cf

    ds = cf.poincare_section(
        system, ics, 10.0 * HH_CROSSINGS, surface="x", direction="positive",
        max_crossings=HH_CROSSINGS, tol=tol, workers=1,
    )  # fmt: skip
    z = np.column_stack([ds[v].values for v in ("x", "y", "px", "py")])
    return z.reshape(ics.shape[0], HH_CROSSINGS, 4)


class _EventSection:
    """The same section with heyoka's event machinery by hand: one scalar integrator with a
    non-terminal event ``x`` (positive direction) whose Python callback keeps the dense-output
    state at each root."""

    def __init__(self, tol: float) -> None:
        import heyoka as hy

        x, y, px, py = hy.make_vars("x", "y", "px", "py")
        self.found: list[np.ndarray] = []

        def cb(ta: Any, t: float, d_sgn: int) -> None:
            if t > 0.0:  # the start lies on the surface: not a crossing
                self.found.append(ta.update_d_output(t).copy())

        ev = hy.nt_event(x, cb, direction=hy.event_direction.positive)
        sys = [(x, px), (y, py), (px, -x - 2 * x * y), (py, -y - x * x + y * y)]
        self.ta = hy.taylor_adaptive(sys, np.zeros(4), tol=tol, nt_events=[ev])

    def run(self, ics: np.ndarray) -> np.ndarray:
        out = np.empty((ics.shape[0], HH_CROSSINGS, 4))
        for i, z0 in enumerate(ics):
            self.found = []
            self.ta.time, self.ta.state[:] = 0.0, z0
            while len(self.found) < HH_CROSSINGS:
                self.ta.propagate_for(100.0)
            out[i] = np.array(self.found[:HH_CROSSINGS])
        return out


def _pyn_hh() -> Any:
    from numba import njit
    from pynamicalsys import ContinuousDynamicalSystem

    @njit
    def field(t: float, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        f = np.empty(4)
        f[0], f[1] = u[2], u[3]
        f[2] = -u[0] - 2.0 * u[0] * u[1]
        f[3] = -u[1] - u[0] * u[0] + u[1] * u[1]
        return f

    @njit
    def jac(t: float, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        j = np.zeros((4, 4))
        j[0, 2], j[1, 3] = 1.0, 1.0
        j[2, 0], j[2, 1] = -1.0 - 2.0 * u[1], -2.0 * u[0]
        j[3, 0], j[3, 1] = -2.0 * u[0], -1.0 + 2.0 * u[1]
        return j

    return ContinuousDynamicalSystem(
        equations_of_motion=field, jacobian=jac, system_dimension=4, number_of_parameters=0
    )


def _pyn_section(ds: Any, ics: np.ndarray, rtol: float) -> np.ndarray:
    ds.integrator("rk45", atol=rtol / 100, rtol=rtol)
    out = [np.asarray(ds.poincare_section(z0, HH_CROSSINGS, 0, 0.0, crossing=1)) for z0 in ics]
    return np.stack(out)[..., 1:]


def _surface_costs(z0: np.ndarray, t_end: float, rounds: int) -> tuple[list[str], str]:
    """One orbit, scalar, tol 1e-12: what the surface variable, the continuous output and
    heyoka's events cost in the integrator alone, beside chaosfil's whole call. Rows of a
    markdown table and a sentence on the steps."""
    import heyoka as hy

    import chaosfil as cf
    from chaosfil.ode_model import SURFACE_SCALE

    x, y, px, py, s = hy.make_vars("x", "y", "px", "py", "s")
    field = [(x, px), (y, py), (px, -x - 2 * x * y), (py, -y - x * x + y * y)]
    z1 = np.r_[z0, 0.0]
    plain = hy.taylor_adaptive(field, z0, tol=1e-12)
    aux = hy.taylor_adaptive([*field, (s, SURFACE_SCALE * px)], z1, tol=1e-12)
    ev = _EventSection(1e-12)
    hh = cf.ODE({"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"})

    def run(ta: Any, st: np.ndarray, **kw: Any) -> Any:
        ta.time, ta.state[:] = 0.0, st
        return ta.propagate_until(t_end, **kw)

    def events() -> Any:
        ev.found = []
        return run(ev.ta, z0)

    fns = {
        "plain `propagate_until`": lambda: run(plain, z0),
        "plain + the surface variable": lambda: run(aux, z1),
        "plain + the surface variable, continuous output (`c_output=True`)": lambda: run(
            aux, z1, c_output=True
        ),
        "plain + `nt_event(x)`, Python callback per crossing": events,
        "chaosfil `poincare_section` (the whole call, one member: scalar)": lambda: (
            cf.poincare_section(hh, z0, t_end, surface="x", direction="positive", workers=1)
        ),
    }
    for f in fns.values():
        f()
    tm = interleave_runs(fns, rounds)
    rows = [f"| {k} | {_med(v['wall']) * 1e3:.1f} |" for k, v in tm.items()]
    steps = (
        f"steps: plain {int(run(plain, z0)[3])}, with the surface variable {int(run(aux, z1)[3])}"
    )
    return rows, steps


def sections_benchmark(rounds: int) -> str:
    """Sections of Hénon–Heiles (x = 0, positive, E = 1/12, 8 orbits x 500 crossings):
    chaosfil's tolerance ladder, heyoka's events by hand and pynamicalsys's rtol ladder,
    interleaved; errors against chaosfil at tol 1e-15 and the energy on the section."""
    import chaosfil as cf

    load0 = os.getloadavg()
    hh = cf.ODE({"x": "px", "y": "py", "px": "-x - 2*x*y", "py": "-y - x**2 + y**2"})
    ics = _hh_ics()
    ref = _cf_section(hh, ics, SEC_TOL_REF)
    pyn = _pyn_hh()
    _pyn_section(pyn, ics[:1], 1e-6)  # numba compiles outside the timed runs
    events = {tol: _EventSection(tol) for tol in (1e-12,)}
    rows: dict[str, tuple[str, str, Callable[[], Any]]] = {}
    for tol in CF_LADDER:
        rows[f"c{tol:g}"] = (
            "chaosfil `poincare_section`",
            f"tol {tol:g}{' (default)' if tol == 1e-12 else ''}, `workers=1`",
            lambda tol=tol: _cf_section(hh, ics, tol),
        )
        _cf_section(hh, ics[:2], tol)  # the batch form compiles outside the timed runs
    for tol, ev in events.items():
        rows[f"e{tol:g}"] = (
            "heyoka events by hand",
            f"scalar `nt_event` + Python callback, tol {tol:g}",
            lambda ev=ev: ev.run(ics),
        )
    for rt in PYN_LADDER:
        rows[f"p{rt:g}"] = (
            "pynamicalsys `poincare_section`",
            f"rk45, rtol {rt:g}, atol {rt / 100:g}",
            lambda rt=rt: _pyn_section(pyn, ics, rt),
        )
    tm = interleave_runs({k: v[2] for k, v in rows.items()}, rounds)
    err = {k: float(np.abs(tm[k]["res"] - ref).max()) for k in rows}
    herr = {k: float(np.abs(_hh_energy(tm[k]["res"]) - HH_ENERGY).max()) for k in rows}
    wall = {k: _med(tm[k]["wall"]) for k in rows}
    base = wall["c1e-12"]
    table = [
        "| method | settings | median wall s | min wall s | max state error vs tol 1e-15 "
        "| max abs(H − E) on the section | wall / chaosfil default |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for k, (method, settings, _) in rows.items():
        table.append(
            f"| {method} | {settings} | {wall[k]:.3f} | {min(tm[k]['wall']):.3f} | "
            f"{err[k]:.1e} | {herr[k]:.1e} | {wall[k] / base:.2f} |"
        )

    def matched(p: str) -> str | None:
        """The loosest chaosfil tolerance at least as accurate as row ``p`` (both errors)."""
        return next(
            (
                f"c{t:g}"
                for t in CF_LADDER
                if err[f"c{t:g}"] <= err[p] and herr[f"c{t:g}"] <= herr[p]
            ),
            None,
        )

    lines = []
    best_ratio = math.inf
    for rt in PYN_LADDER:
        p, c = f"p{rt:g}", matched(f"p{rt:g}")
        if c is None:
            lines.append(f"rtol {rt:g}: no chaosfil tolerance of the ladder is as inaccurate")
            continue
        r = wall[p] / wall[c]
        best_ratio = min(best_ratio, r)
        lines.append(f"rtol {rt:g} ({err[p]:.0e}, H {herr[p]:.0e}): {r:.0f}x against {c[1:]}")
    verdict = "met" if best_ratio >= TARGET_PYN else "not met"
    ev_ratio = wall["e1e-12"] / base
    t_one = 6.6 * HH_CROSSINGS
    cost_rows, steps = _surface_costs(ics[0], t_one, 2 * rounds + 1)
    return "\n".join(
        [
            "## Poincaré sections: chaosfil vs heyoka's events by hand vs pynamicalsys",
            "",
            f"Hénon–Heiles, the surface x = 0 crossed with px > 0, E = 1/12, {ics.shape[0]} "
            f"orbits (y0 from {HH_Y0[0]:g} to {HH_Y0[-1]:g}, py0 = 0) x {HH_CROSSINGS} "
            "crossings each; one thread everywhere (`workers=1`, NUMBA_NUM_THREADS=1). Rounds "
            f"alternate the methods ({rounds} rounds, medians). Errors: the largest state "
            f"difference over all crossings from chaosfil at tol {SEC_TOL_REF:g} (the "
            "orbits are regular, so the crossings can be compared one by one), and the largest "
            "energy error of the section points (an invariant, independent of any reference). "
            "pynamicalsys compiled (numba) before the timed runs. Machine: "
            f"{cpu_model()}, {os.cpu_count()} cores (shared; load {load0[0]:.1f} at the start); "
            f"{_versions()}.",
            "",
            *table,
            "",
            f"**Target (≥ {TARGET_PYN:g}x faster than pynamicalsys at matched accuracy): "
            f"{verdict}.** For each pynamicalsys tolerance, the loosest chaosfil tolerance whose "
            "two errors are both no larger, and the ratio of median wall times: "
            + "; ".join(lines)
            + f". The smallest ratio is {best_ratio:.0f}x.",
            "",
            "**Surface variable or heyoka events.** chaosfil integrates the surface function as "
            "one more Taylor variable (scaled by 2^-30, out of the step-size control) and finds "
            "its roots on every step's polynomial in a numba kernel; heyoka's non-terminal "
            "event does the root finding in C++ but calls back into Python for each crossing. "
            f"At tol 1e-12 the events by hand took {ev_ratio:.2f}x chaosfil's wall time "
            "on this workload (scalar integrator, one callback per crossing). In the "
            f"integrator alone (one orbit, scalar, tol 1e-12, T = {t_one:g}, medians of "
            f"{2 * rounds + 1} interleaved rounds):",
            "",
            "| what | median wall ms |",
            "|---|---:|",
            *cost_rows,
            "",
            f"The surface variable adds no step ({steps}) and no measurable time; what costs "
            "is keeping the continuous output that the engine's one pass hands its parts, and "
            "the fixed costs of one call (the engine, the kernel, the Dataset). For one orbit "
            "heyoka's events are the cheaper way; over an ensemble the SIMD batch of the one "
            "pass makes up for it (the table above).",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="T = 200, 2 rounds; writes nothing")
    ap.add_argument("--profile", action="store_true", help="print cProfile of both sides")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    ap.add_argument(
        "--sections", action="store_true", help="only the sections comparison (systems-sections)"
    )
    a = ap.parse_args()
    if a.sections:
        md = sections_benchmark(1 if a.quick else min(a.rounds, 3))
        print(md)
        if not a.quick:
            write_section("systems-sections", md)
            print("wrote section 'systems-sections' of docs/accuracy.md")
        return
    md = benchmark(200.0 if a.quick else T_END, 2 if a.quick else a.rounds, a.profile)
    print(md)
    if not a.quick:
        write_section("systems-lyapunov", md)
        print("wrote section 'systems-lyapunov' of docs/accuracy.md")


if __name__ == "__main__":
    main()
