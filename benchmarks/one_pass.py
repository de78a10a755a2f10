"""The engine's speed targets, measured together in one process: the one pass, the rigid
ensemble against the paper's method, a section against a plain integration.

Every timed call runs once per round, in the same order, for a few rounds (medians of the
alternating repeats, the same two worker threads everywhere), so all the ratios come from
the same moments of the shared machine:

* *one pass*: a scene observing ``trajectory``, ``poincare`` and ``lyapunov`` through
  ``chaosfil.run`` (one integration: the samples and the section are read from the tangent or
  variational system's continuous output) against ``chaosfil.lyapunov_spectrum`` of the same
  scene alone, at ``k = 1`` and ``k = 3``; target <= 1.2x;
* *paper's method*: ``chaosfil.run`` of 256 rigid filaments to T = 10 at the loosest
  tolerance no less accurate than the paper's method (RK4, dt = 0.01, Simpson 101, numba on
  two threads; ``benchmarks._paper_method``) against that method; target >= 100x;
* *section*: the Poincaré section's pass (``poincare_section`` without its post-processing)
  against a plain integration of the same members; target <= 1.5x.

It also times the two ways ``chaosfil.engine.Lanes.until_dense`` keeps the Taylor polynomials
of a call (heyoka's continuous output, ``c_output``, and the step callback recording ``tc``,
``write_tc``) over calls of several lengths: the break-even that
``chaosfil.engine.RECORD_STEPS`` is set from. The sizes are reduced (stated in the tables) so
that a run takes a few minutes on two shared cores. Writes docs/accuracy.md, section
``one-pass``.

Run: ``python -m benchmarks.one_pass [--quick]``.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import chaosfil as cf
import chaosfil.engine as engine
from benchmarks import _paper_method as pm
from benchmarks._report import cpu_model, interleave_runs, write_section
from benchmarks.engine import _Plain
from benchmarks.rigid_trajectory import initial_conditions, member_errors, references

#: The targets: the one pass within this factor of the spectrum alone, ``run`` at least this
#: many times faster than the paper's method, a section within this factor of plain.
ONE_PASS, PAPER, SECTION = 1.2, 100.0, 1.5


def _passes(fn: Callable[[], Any]) -> int:
    """How many engine passes (Engine.run calls) ``fn()`` makes."""
    calls = []
    real = engine.Engine.run

    def spy(self, *a, **k):
        calls.append(1)
        return real(self, *a, **k)

    engine.Engine.run = spy
    try:
        fn()
    finally:
        engine.Engine.run = real
    return len(calls)


def _scene(n: int, t_end: float, k: int) -> cf.Scene:
    """The benchmarked scene: ``n`` filaments at gamma = 1 observing a trajectory, a section
    and ``k`` Lyapunov exponents to ``t_end``."""
    return cf.Scene(
        cf.CellularFlow(1.0),
        ic=cf.RandomIC(n, seed=3),
        t_end=t_end,
        dt_sample=1.0,
        tol=1e-8,
        observe=["trajectory", "poincare", "lyapunov"],
        options={"lyapunov": {"tau": 1.0, "k": k}},
    )


def _one_pass_fns(n: int, t_end: float, k: int) -> dict[str, Callable[[], Any]]:
    scene = _scene(n, t_end, k)
    return {
        f"k{k} one pass": lambda: cf.run(scene),
        f"k{k} spectrum alone": lambda: cf.lyapunov_spectrum(scene, tau=1.0, k=k),
    }


def _paper_fns(n: int) -> tuple[dict[str, Callable[[], Any]], float, float, float]:
    """The paper's method and ``run`` at the loosest qualifying tolerance; that tolerance and
    both median errors (against the long-double reference)."""
    import numba  # the paper's method runs on numba's threads

    flow = cf.CellularFlow(1.0)
    ic = initial_conditions(n, 1.0)
    ref = references(flow, ic)
    numba.set_num_threads(2)
    s, w = pm.simpson_weights(101)

    def paper() -> np.ndarray:
        return pm.rk4_ensemble(ic, math.pi, 10.0, 0.01, s, w)

    def via_run(tol: float) -> np.ndarray:
        ds = cf.run(cf.Scene(flow, ic=ic, t_end=10.0, dt_sample=10.0, tol=tol))
        return np.stack([ds.x.values[:, -1], ds.y.values[:, -1], ds.theta.values[:, -1]], -1)

    err_paper = float(np.median(member_errors(paper(), ref)[0]))
    errs = {t: float(np.median(member_errors(via_run(t), ref)[0])) for t in (1e-6, 1e-7, 1e-8)}
    tol = max(t for t, e in errs.items() if e <= err_paper)
    fns = {"paper's method": paper, "run (paper's case)": lambda: via_run(tol)}
    return fns, tol, errs[tol], err_paper


def _section_fns(n: int, t_end: float) -> dict[str, Callable[[], Any]]:
    from chaosfil.chaos.poincare import section_part  # the part whose pass is timed

    flow = cf.CellularFlow(1.0)
    z0 = cf.Scene(flow, ic=cf.RandomIC(n, seed=5)).initial_states()
    model = cf.RigidFilament(flow).model(1e-10)
    pars = flow.param_values
    return {
        "plain": lambda: engine.Engine(model, pars).run(z0, _Plain(t_end)),
        "section": lambda: engine.observe(
            model, pars, z0, [section_part(cf.RigidFilament(flow), z0, t_end, tol=1e-10)]
        ),
    }


def targets(rounds: int, quick: bool) -> str:
    """All timed calls interleaved in one loop; the tables and verdicts."""
    sizes = {"k1": (8, 50.0), "k3": (8, 20.0), "paper": 64, "section": (16, 50.0)}
    if not quick:
        sizes = {"k1": (64, 400.0), "k3": (32, 100.0), "paper": 256, "section": (64, 500.0)}
    fns: dict[str, Callable[[], Any]] = {}
    for k in (1, 3):
        fns.update(_one_pass_fns(*sizes[f"k{k}"], k))
    paper, tol, err_run, err_paper = _paper_fns(sizes["paper"])
    fns.update(paper)
    fns.update(_section_fns(*sizes["section"]))
    for f in fns.values():  # compile and warm every call
        f()
    passes = {name: _passes(fns[name]) for name in fns if name.startswith("k")}
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    tm = interleave_runs(fns, rounds)
    took = time.perf_counter() - t0
    med = {name: statistics.median(v["wall"]) for name, v in tm.items()}
    cpu = {name: statistics.median(v["cpu"]) for name, v in tm.items()}

    def verdict(ok: bool) -> str:
        return "met" if ok else "not met"

    rows, lines = [], []
    for k in (1, 3):
        a, b = f"k{k} one pass", f"k{k} spectrum alone"
        n, t_end = sizes[f"k{k}"]
        r, rc = med[a] / med[b], cpu[a] / cpu[b]
        rows.append(
            f"| one pass, k = {k} ({n} filaments, T = {t_end:g}) | run: trajectory + poincare "
            f"+ lyapunov ({passes[a]} pass) | spectrum alone ({passes[b]} pass) | "
            f"{med[a]:.3f} | {med[b]:.3f} | {r:.2f} | {rc:.2f} | <= {ONE_PASS:g}x: "
            f"**{verdict(r <= ONE_PASS)}** |"
        )
    slow, fast = med["paper's method"], med["run (paper's case)"]
    r, rc = slow / fast, cpu["paper's method"] / cpu["run (paper's case)"]
    rows.append(
        f"| rigid ensemble ({sizes['paper']} filaments, T = 10) | paper's method (error "
        f"{err_paper:.1e}) | `run`, tol {tol:.0e} (error {err_run:.1e}) | "
        f"{slow:.3f} | {fast:.3f} | {r:.0f} | {rc:.0f} | "
        f">= {PAPER:g}x: **{verdict(r >= PAPER)}** |"
    )
    n, t_end = sizes["section"]
    r, rc = med["section"] / med["plain"], cpu["section"] / cpu["plain"]
    rows.append(
        f"| section ({n} filaments, T = {t_end:g}, tol 1e-10) | section's pass | plain "
        f"integration | {med['section']:.3f} | {med['plain']:.3f} | {r:.2f} | {rc:.2f} | "
        f"<= {SECTION:g}x: **{verdict(r <= SECTION)}** |"
    )
    lines = [
        "## The engine's speed targets (benchmarks/one_pass.py)",
        "",
        f"{os.cpu_count()} cores, {cpu_model()}, 2 worker threads for every call (numba's "
        "two threads for the paper's method); load average "
        f"{load0:.2f} at the start and {os.getloadavg()[0]:.2f} at the end of the timed "
        f"rounds ({took:.0f} s). Every call below ran once per round, interleaved, for "
        f"{rounds} rounds; medians. gamma = 1 everywhere; the one-pass scenes at tol 1e-8, "
        "tau = 1, samples every 1 L/U0. Sizes are reduced from the paper's work so that the "
        "whole benchmark takes a few minutes on a shared machine. The ratio is the slower "
        "over the faster side of its row's target (wall and process CPU time, all threads).",
        "",
        "| target | timed | against | wall s | wall s | ratio (wall) | ratio (CPU) | verdict |",
        "|---|---|---|---:|---:|---:|---:|---|",
        *rows,
        "",
        "The paper's method's ratio is the paper's method over `run`; the others are the "
        "combined or event pass over its baseline. The error columns are the median over "
        "members of max(|dx|, |dy|, |dtheta|) at T against the long-double reference "
        "(`benchmarks.rigid_trajectory`).",
    ]
    return "\n".join(lines)


class _Silent:
    """An observing part that asks for the continuous output and does nothing with it: what
    recording and gathering the steps cost beside a pacing part."""

    rank, dense = 0, True

    def __init__(self, end: float) -> None:
        self.end = end

    def form(self, m: Any, b: Any) -> Any:
        return m.plain(b)

    def on_call(self, lanes: Any, call: Any) -> None:
        """Nothing: the stretch is only recorded."""


def floor(rounds: int, quick: bool) -> str:
    """Where the one pass's time goes: the spectrum's engine pass alone, the same pass with
    every step recorded and gathered for an observer that does nothing, and ``run``."""
    from chaosfil.chaos.lyapunov import lyapunov_part  # the part whose pass is timed

    rows = []
    for k, (n, t_end) in (
        (1, (8, 50.0) if quick else (32, 200.0)),
        (3, (8, 20.0) if quick else (16, 50.0)),
    ):
        sc = _scene(n, t_end, k)

        def pass_of(silent: bool, sc: Any = sc, k: int = k, t_end: float = t_end) -> None:
            p = lyapunov_part(sc, tau=1.0, k=k)
            parts = [p, _Silent(t_end)] if silent else [p]
            engine.observe(p.spec.model, p.spec.pars, p.z0, parts)

        fns = {
            "the spectrum's engine pass alone": lambda f=pass_of: f(False),
            "the same, every step recorded and gathered (no observer work)": (
                lambda f=pass_of: f(True)
            ),
            "run: trajectory + poincare + lyapunov": lambda sc=sc: cf.run(sc),
        }
        for f in fns.values():
            f()
        tm = interleave_runs(fns, rounds)
        cpu = {name: statistics.median(v["cpu"]) for name, v in tm.items()}
        base = cpu["the spectrum's engine pass alone"]
        rows += [
            f"| {k} | {n} × {t_end:g} | {name} | {c:.3f} | {c / base:.2f} |"
            for name, c in cpu.items()
        ]
    return "\n".join(
        [
            "### Where the one pass's time goes",
            "",
            f"Process CPU time (all threads), medians of {rounds} interleaved rounds, the same "
            "scenes as above at smaller sizes. Recording the steps is a Python step callback "
            "per step (heyoka offers no compiled one that keeps the Taylor coefficients short "
            "of its continuous output, whose fixed cost per call is larger, table below): it "
            "is the floor of a pass that reads sections and samples from the spectrum's own "
            "integration, and what the observers themselves add is the difference to the "
            "last row.",
            "",
            "| k | members × T | what | CPU s | × the pass alone |",
            "|---|---|---|---:|---:|",
            *rows,
        ]
    )


class _Calls:
    """A pass that propagates in calls of ``span`` to ``t_end`` keeping every call's Taylor
    polynomials (``Lanes.until_dense``), and counts the steps."""

    def __init__(self, span: float, t_end: float, variational: bool) -> None:
        self.span, self.t_end, self.variational, self.steps = span, t_end, variational, 0

    def form(self, m: Any, b: Any) -> Any:
        return m.variational(3, True, b, False) if self.variational else m.plain(b)

    def advance(self, lanes: Any) -> None:
        for t in engine.span_ends(0.0, self.t_end, self.span):
            times, _ = lanes.until_dense(t)
            self.steps += times.shape[0] - 1


def dense_modes(rounds: int, t_end: float) -> str:
    """Wall time per call of ``Lanes.until_dense``, heyoka's continuous output against the
    recorded steps (``RECORD_STEPS`` set to 0 or to 1e9), one 8-lane batch on one thread."""
    flow = cf.CellularFlow(1.0)
    model = cf.RigidFilament(flow).model(1e-8)
    z0 = cf.Scene(flow, ic=cf.RandomIC(8, seed=3)).initial_states()
    rows = []
    for label, variational in (("plain", False), ("variational k = 3", True)):
        for span in (1.0, 10.0, 100.0, 500.0):
            n_calls = max(1, int(t_end / span))
            passes: dict[str, _Calls] = {}

            def call(
                mode: str,
                span: float = span,
                variational: bool = variational,
                passes: dict[str, _Calls] = passes,
                t: float = n_calls * span,
            ) -> None:
                saved = engine.RECORD_STEPS
                engine.RECORD_STEPS = 0 if mode == "dense" else 10**9
                try:
                    passes[mode] = _Calls(span, t, variational)
                    engine.Engine(model, flow.param_values, workers=1).run(z0, passes[mode])
                finally:
                    engine.RECORD_STEPS = saved

            fns = {m: (lambda m=m: call(m)) for m in ("dense", "recorded")}
            for f in fns.values():
                f()
            tm = interleave_runs(fns, rounds)
            ms = {k: statistics.median(v["wall"]) / n_calls * 1e3 for k, v in tm.items()}
            steps = passes["recorded"].steps / n_calls
            rows.append(
                f"| {label} | {span:g} | {steps:.0f} | {ms['dense']:.2f} | "
                f"{ms['recorded']:.2f} | {ms['dense'] / ms['recorded']:.2f} |"
            )
    return "\n".join(
        [
            "### Keeping a call's Taylor polynomials: continuous output or recorded steps",
            "",
            f"One 8-lane batch, gamma = 1, tol 1e-8, calls to T = {t_end:g} (or one call of "
            f"500); {cpu_model()}, one thread, load average {os.getloadavg()[0]:.2f}; "
            f"medians of {rounds} interleaved rounds. *dense*: heyoka's continuous output "
            "(`c_output=True`); *recorded*: the step callback that copies `tc` and the time "
            "from views of heyoka's buffers (`write_tc=True`), what `Lanes.until_dense` does "
            "for calls of fewer than `RECORD_STEPS` expected steps (the two give the same "
            "numbers, bit for bit, tested). Both through `Lanes.until_dense` on the engine.",
            "",
            "| system | call (L/U0) | steps per call | dense (ms per call) "
            "| recorded (ms per call) | dense / recorded |",
            "|---|---|---|---|---|---|",
            *rows,
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes, docs untouched")
    args = ap.parse_args()
    rounds = 2 if args.quick else 5
    text = "\n\n".join(
        [
            targets(rounds, args.quick),
            floor(3 if args.quick else rounds, args.quick),
            dense_modes(rounds, 100.0 if args.quick else 500.0),
        ]
    )
    print(text)
    if not args.quick:
        write_section("one-pass", text)


if __name__ == "__main__":
    main()
