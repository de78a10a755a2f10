"""What the one model / one engine change buys, measured side by side in one process.

Run ``python -m benchmarks.engine [--quick] [--fig3a-full]``; writes the section ``engine`` of
``docs/accuracy.md`` (``--run-only`` / ``--events-only``: measurement 1 / 2 alone, replacing
its subsection). Three measurements, each interleaved (alternating repeats, medians, same
threads for both sides):

1. ``chaosfil.run`` on 256 rigid members to T = 10 (gamma = 1) against the paper's method
   (RK4 + Simpson 101 in numba, :mod:`benchmarks._paper_method`, 2 threads), at the loosest
   tolerance whose median error (vs a long-double reference) is no worse than the paper's.
2. Poincaré sections and sticking boxes (plain propagation with continuous output and a numba
   crossing kernel) against plain integration of the same members to the same time, per
   filament-time-unit.
3. One Fig. 3a point: 400 ICs x T = 2e4, lambda_1 only (k = 1, tol 1e-8, tau = 1); measured at
   T = 500 and extrapolated, or in full with ``--fig3a-full``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np

import chaosfil as cf
from benchmarks import _paper_method as pm
from benchmarks._report import cpu_model, write_section
from benchmarks.rigid_trajectory import initial_conditions, member_errors, references

T_END = 10.0


def _machine() -> str:
    return f"{os.cpu_count()} cores, {cpu_model()}; load average {os.getloadavg()[0]:.2f}"


def _interleave(fns: dict[str, Callable[[], Any]], rounds: int) -> dict[str, dict[str, float]]:
    for f in fns.values():
        f()  # warm-up (compilation)
    wall: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t0, c0 = time.perf_counter(), time.process_time()
            f()
            wall[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    return {
        k: {
            "wall": float(np.median(wall[k])),
            "min": float(np.min(wall[k])),
            "cpu": float(np.median(cpu[k])),
        }
        for k in fns
    }


# ----------------------------------------------------------------- 1. run vs the paper
#: The target and stretch for ``chaosfil.run`` against the paper's method.
TARGET_RUN, STRETCH_RUN = 100.0, 200.0

_RUN_EARLIER = """Earlier runs of this table on the AMD EPYC machine on 2026-12-22:
before 10:07 UTC, before the engine's per-batch bookkeeping was trimmed (`Lanes.store`, a
scalar `set_time`), 108x by medians (paper 2761 ms, `run` 25.5 ms; 134x by minima, 146x by
CPU time), and in the steady loop heyoka alone 10.0 ms, engine 13.0, `rigid._integrate`
19.6, `run` 22.8 (121x); at 09:15 UTC,
before explicit states were written to TOML one row per line (tomli_w alone: 4.2 ms for the
256 states, now 2.7 ms), 73x by medians (paper 2868 ms, `run` 39.2 ms; 126x by minima, 114x
by CPU time), and in the steady loop heyoka alone 9.0 ms, engine 12.5, `rigid._integrate`
16.7, `run` 21.7 (132x); at 09:04-09:12 UTC (without the table of layers) 80x (paper 3829 ms,
`run` 47.9 ms; 97x by minima, 128x by CPU time) and 68x (3158 ms, 46.7 ms; 86x, 120x). After
the one-engine
change, on the Intel Xeon machine (AVX-512; load average 3.08 at the start): paper 2173 ms
(CPU 2517 ms), `chaosfil.run` 13.4 ms (CPU 14.1 ms), 162x by medians (158x by minima), 179x by
CPU time, at tol 1e-07. Before the change (measured on the old main): 69x (paper
1125 ms, `run` 16.3 ms; 79x in a quieter run)."""


def run_vs_paper(n: int = 256, rounds: int = 15) -> str:
    import numba

    gamma = 1.0
    flow = cf.CellularFlow(gamma)
    ic = initial_conditions(n, gamma)
    ref = references(flow, ic)
    numba.set_num_threads(2)
    s, w = pm.simpson_weights(101)
    k = math.pi * gamma

    def paper() -> np.ndarray:
        return pm.rk4_ensemble(ic, k, T_END, 0.01, s, w)

    paper()
    err_paper = float(np.median(member_errors(paper(), ref)[0]))

    def via_run(tol: float) -> np.ndarray:
        ds = cf.run(cf.Scene(flow, ic=ic, t_end=T_END, dt_sample=T_END, tol=tol))
        return np.stack([ds.x.values[:, -1], ds.y.values[:, -1], ds.theta.values[:, -1]], -1)

    errs = {}
    for tol in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        via_run(tol)
        errs[tol] = float(np.median(member_errors(via_run(tol), ref)[0]))
    tol = max(t for t, e in errs.items() if e <= err_paper)
    tm = _interleave({"paper": paper, "run": lambda: via_run(tol)}, rounds)
    ratio = tm["paper"]["wall"] / tm["run"]["wall"]
    ratio_min = tm["paper"]["min"] / tm["run"]["min"]
    ratio_cpu = tm["paper"]["cpu"] / tm["run"]["cpu"]
    rows = "\n".join(
        f"| {t:.0e} | {e:.2e} | {'yes' if e <= err_paper else 'no'} |" for t, e in errs.items()
    )
    machine = _machine()
    layers = _run_layers(flow, ic, tol, 2 * rounds, tm["run"]["wall"], tm["paper"]["wall"])
    return f"""### 256 members to T = 10 through `chaosfil.run` vs the paper's method

gamma = 1, {n} members uniform in the unit cell (seed of `benchmarks.rigid_trajectory`), error
= median over members of max(|dx|, |dy|, |dtheta|) at T against the long-double reference.
Paper's method: RK4 dt = 0.01 + Simpson 101, numba, 2 threads: median error {err_paper:.2e}.

| run tol | median error | no worse than the paper's |
|---|---|---|
{rows}

Interleaved x{rounds} at tol {tol:.0e} (the loosest that qualifies): paper
{tm["paper"]["wall"] * 1e3:.0f} ms (CPU {tm["paper"]["cpu"] * 1e3:.0f} ms), `chaosfil.run`
{tm["run"]["wall"] * 1e3:.1f} ms (CPU {tm["run"]["cpu"] * 1e3:.1f} ms):
**{ratio:.0f}x** by medians ({ratio_min:.0f}x by minima), **{ratio_cpu:.0f}x** by CPU time
({machine}). Against the target of >= {TARGET_RUN:g}x (stretch {STRETCH_RUN:g}x) by
medians: **{"met" if ratio >= TARGET_RUN else "not met"}** in this run, the stretch
{"met" if ratio >= STRETCH_RUN else "not met"}.

{layers}

{_RUN_EARLIER}
"""


class _FinalStates:
    """Engine pass: integrate to ``t``, keep the final states (no samples on the way)."""

    def __init__(self, n: int, t: float) -> None:
        self.out, self.t = np.full((n, 3), np.nan), t

    def form(self, model: Any, batch: Any) -> Any:
        return model.plain(batch)

    def advance(self, lanes: Any) -> None:
        lanes.until(self.t)

    def finish(self, lanes: Any) -> None:
        self.out[lanes.members[: lanes.n]] = lanes.state[:3, : lanes.n].T


def _run_layers(
    flow: Any, ic: np.ndarray, tol: float, rounds: int, after_paper: float, paper: float
) -> str:
    """Where the time of ``chaosfil.run`` goes: the same members to T through each layer,
    interleaved without the paper's method between the calls (so in a steady loop);
    ``after_paper`` and ``paper`` are the medians (s) of the interleaving with the paper."""
    import copy
    from concurrent.futures import ThreadPoolExecutor

    from chaosfil.engine import Engine, _reducer, default_batch
    from chaosfil.rigid import _integrate as integrate
    from chaosfil.rigid_model import rigid_model

    model = rigid_model(flow, tol=tol)
    z0 = cf.Scene(flow, ic=ic).initial_states()
    b, pars = default_batch(), np.asarray(flow.param_values, dtype=float)
    template = model.plain(b)
    pool = ThreadPoolExecutor(2)
    copies = [copy.deepcopy(template) for _ in range(2)]

    def heyoka_alone() -> None:
        def job(w: int) -> None:
            ta, red = copies[w], _reducer()
            for s0 in range(w * b, len(z0), 2 * b):
                ta.set_time(0.0)
                ta.state[:] = z0[s0 : s0 + b].T
                ta.state[2] %= 2 * math.pi
                ta.pars[:] = pars[:, None]
                ta.propagate_until(T_END, callback=red)

        list(pool.map(job, range(2)))

    eng = Engine(model, pars)
    times = np.array([0.0, T_END])
    tm = _interleave(
        {
            "heyoka alone (batches of the same integrator on 2 threads, angle reducer)": (
                heyoka_alone
            ),
            "engine, final states only (`Engine.run`, no samples)": lambda: eng.run(
                z0, _FinalStates(len(z0), T_END)
            ),
            "`rigid._integrate`, samples at 0 and T (theta unwrapped on the fine grid)": (
                lambda: integrate(flow, z0, times, tol=tol)
            ),
            "`chaosfil.run` (+ the Dataset, the scene as TOML, provenance)": lambda: cf.run(
                cf.Scene(flow, ic=ic, t_end=T_END, dt_sample=T_END, tol=tol)
            ),
        },
        rounds,
    )
    pool.shutdown()
    base = next(iter(tm.values()))["wall"]
    rows = "\n".join(
        f"| {name} | {t['wall'] * 1e3:.1f} | {t['min'] * 1e3:.1f} | {t['cpu'] * 1e3:.1f} | "
        f"{t['wall'] / base:.2f} |"
        for name, t in tm.items()
    )
    steady = tm[next(k for k in tm if k.startswith("`chaosfil.run`"))]["wall"]
    return f"""Where the time of `run` goes: the same {len(z0)} members at tol {tol:.0e} through
each layer, interleaved x{rounds} without the paper's method between the calls (a steady
loop; above, each `run` call follows a call of the paper's method):

| layer | wall [ms] median | wall min | CPU [ms] | × heyoka alone |
|---|---:|---:|---:|---:|
{rows}

In this loop `run` took {steady * 1e3:.1f} ms, {after_paper / steady:.2f}x less than right
after the paper's method above ({after_paper * 1e3:.1f} ms); the paper's median over the
steady `run` would be {paper / steady:.0f}x."""


# ---------------------------------------------------------------- 2. events vs plain
class _Plain:
    """Plain integration to ``t_end`` (the baseline of the event rows)."""

    def __init__(self, t_end: float) -> None:
        self.t_end = t_end

    def form(self, m: Any, b: Any) -> Any:
        return m.plain(b)

    def advance(self, lanes: Any) -> None:
        lanes.until(self.t_end)


class _DenseOutputOnly:
    """The box pass's propagation (plain, heyoka's continuous output, the same stops) without
    the crossing kernel: what the continuous output itself costs."""

    def __init__(self, t_end: float) -> None:
        self.t_end = t_end

    def form(self, m: Any, b: Any) -> Any:
        return m.plain(b)

    def advance(self, lanes: Any) -> None:
        from chaosfil.chaos._line_crossings import chunk_ends

        for t in chunk_ends(lanes.t, self.t_end):
            lanes.until_dense(t)


def _events_one(
    gamma: float, n: int, t_end: float, rounds: int, tol: float
) -> tuple[list[str], dict[str, float]]:
    """Table rows of one gamma and each pass's CPU time over plain integration's."""
    from chaosfil.chaos.poincare import section_part
    from chaosfil.chaos.sticking import box_part
    from chaosfil.engine import Engine, observe
    from chaosfil.rigid_model import rigid_model

    flow = cf.CellularFlow(gamma)
    z0 = cf.Scene(flow, ic=cf.RandomIC(n, seed=5), t_end=t_end, tol=tol).initial_states()
    model = rigid_model(flow, tol=tol)
    pars = flow.param_values

    def plain() -> None:
        Engine(model, pars).run(z0, _Plain(t_end))

    def section() -> None:
        observe(model, pars, z0, [section_part(cf.RigidFilament(flow), z0, t_end, tol=tol)])

    def boxes() -> None:
        observe(model, pars, z0, [box_part(cf.RigidFilament(flow), z0, t_end, tol=tol)])

    def dense_output_only() -> None:
        Engine(model, pars).run(z0, _DenseOutputOnly(t_end))

    tm = _interleave(
        {
            "plain": plain,
            "section": section,
            "boxes": boxes,
            "boxes_dense_output_only": dense_output_only,
        },
        rounds,
    )
    work = n * t_end
    out = []
    names = ("section", "boxes", "boxes_dense_output_only", "plain")
    for k in names:
        out.append(
            f"| {gamma} | {k.replace('_', ' ')} | {tm[k]['wall'] / work * 1e6:.2f} | "
            f"{tm[k]['cpu'] / work * 1e6:.2f} | "
            f"{tm[k]['wall'] / tm['plain']['wall']:.2f} | "
            f"{tm[k]['cpu'] / tm['plain']['cpu']:.2f} |"
        )
    return out, {k: tm[k]["cpu"] / tm["plain"]["cpu"] for k in names}


#: The rows of the section on event integrators and its variants, with the first box kernel
#: (this page, 2026-12-22 morning, AMD EPYC, 64 members, T = 1000, tol 1e-10, interleaved x9,
#: load 1.66), kept beside the new ones.
_EVENTS_HEAD = (
    "| gamma | integrator | µs wall per filament·L/U0 | µs CPU per filament·L/U0 "
    "| × plain (wall) | × plain (CPU) |\n|---|---|---|---|---|---|"
)
_EVENTS_SECTION_EVENTS = f"""{_EVENTS_HEAD}
| 0.7 | section | 6.07 | 10.72 | 1.41 | 1.31 |
| 0.7 | section sin(theta-a) | 5.79 | 10.79 | 1.34 | 1.32 |
| 0.7 | section before | 7.39 | 13.47 | 1.71 | 1.65 |
| 0.7 | section scalar | 13.04 | 24.07 | 3.02 | 2.94 |
| 0.7 | boxes | 6.20 | 11.73 | 1.44 | 1.43 |
| 0.7 | boxes dense output only | 4.78 | 9.45 | 1.11 | 1.16 |
| 0.7 | plain | 4.32 | 8.18 | 1.00 | 1.00 |
| 1.0 | section | 6.39 | 11.32 | 1.42 | 1.35 |
| 1.0 | section sin(theta-a) | 7.30 | 12.43 | 1.63 | 1.48 |
| 1.0 | section before | 9.42 | 16.16 | 2.10 | 1.93 |
| 1.0 | section scalar | 16.81 | 31.23 | 3.74 | 3.73 |
| 1.0 | boxes | 5.63 | 11.17 | 1.25 | 1.33 |
| 1.0 | boxes dense output only | 4.65 | 9.10 | 1.03 | 1.09 |
| 1.0 | plain | 4.49 | 8.38 | 1.00 | 1.00 |
| 1.4 | section | 10.45 | 18.12 | 1.96 | 1.73 |
| 1.4 | section sin(theta-a) | 10.98 | 18.11 | 2.06 | 1.73 |
| 1.4 | section before | 12.39 | 20.77 | 2.32 | 1.99 |
| 1.4 | section scalar | 19.41 | 35.80 | 3.64 | 3.42 |
| 1.4 | boxes | 8.43 | 15.99 | 1.58 | 1.53 |
| 1.4 | boxes dense output only | 7.60 | 13.79 | 1.42 | 1.32 |
| 1.4 | plain | 5.33 | 10.46 | 1.00 | 1.00 |"""


#: The event rows as measured before the callbacks wrote into buffers (this page, December
#: 2026; 64 members, T = 200, tol 1e-10, interleaved x5), kept beside the new numbers.
_EVENTS_BEFORE = """| gamma | integrator | × plain (wall) | × plain (CPU) |
|---|---|---|---|
| 0.7 | section | 2.69 | 2.32 |
| 0.7 | boxes | 4.02 | 3.33 |
| 1.4 | section | 1.96 | 1.96 |
| 1.4 | boxes | 3.50 | 3.47 |"""


#: The event rows measured with the recording callback and the event sin(theta - angle)
#: (this page, 2026-12-15 morning, 64 members, T = 200, tol 1e-10, interleaved x5, load ~2).
_EVENTS_RECORDER = """| gamma | integrator | × plain (wall) | × plain (CPU) |
|---|---|---|---|
| 0.7 | section | 1.47 | 1.47 |
| 0.7 | boxes | 1.51 | 1.52 |
| 1.0 | section | 1.49 | 1.49 |
| 1.0 | boxes | 1.96 | 1.96 |
| 1.4 | section | 1.54 | 1.52 |
| 1.4 | boxes | 2.22 | 2.20 |"""


#: The event rows before the scaled box events (this page, 2026-12-15 afternoon; same sizes,
#: section event ``sin theta cos a - cos theta sin a``, boxes the two unscaled cosine events
#: recording x and y, load 7.1), kept beside the new numbers.
_EVENTS_TWO_EVENT = """| gamma | integrator | × plain (wall) | × plain (CPU) |
|---|---|---|---|
| 0.7 | section | 1.43 | 1.44 |
| 0.7 | boxes | 1.71 | 1.69 |
| 1.0 | section | 1.43 | 1.46 |
| 1.0 | boxes | 1.94 | 2.00 |
| 1.4 | section | 1.38 | 1.46 |
| 1.4 | boxes | 2.20 | 2.27 |"""


#: Where the time beyond plain integration goes (profiled once, by hand, December 2026).
_EVENTS_PROFILE = """Where the rest goes (cProfile and variants of the callback, one worker thread,
256 members, gamma = 1, T = 200, tol 1e-8: 19 329 section crossings, 58 087 box-boundary
roots). With a callback that does nothing the section already costs 1.36x plain: heyoka's
event detection (about 1.18x) plus one Python call per root through pybind11. The old
callback added ~4 µs per root (`np.array(ta.time)`, `update_d_output` from Python, the copy,
four list appends: 2.3x plain in all); the recording callback adds ~0.8 µs (one copy of the
step's Taylor coefficients into a buffer, one tuple append: 1.64x). For the boxes the
propagation with its two events and three times as many roots is 2.1x plain before any
callback body, so 1.5x is out of reach for them while every root calls Python. Outside the
engine, the section's post-processing (projection onto the section, dedupe, theta
unwrapping) went from 51 to 27 ms (one projection call for all crossings, the strip rule
as array operations) and the visits from box roots from 110 to 27 ms. An event function
that reuses the field's `sin theta`, `cos theta` (`sin theta cos a - cos theta sin a`) saves
another ~0.05x but changes the Taylor decomposition and hence the rounding of every
trajectory (after T = 200 the crossings are no longer the same ones), so it is not used:
with `sin(theta - a)` the crossing times are bitwise those of the previous callbacks and the
states agree to 4e-15, the sticking visits exactly.

Later (the same day): the section event is now written `sin theta cos a - cos theta sin a`
with `cos a`, `sin a` as two parameters (then `chaosfil.chaos.poincare.section_pars`), so it
adds two O(1) products per Taylor order to the field's own `sin theta`, `cos theta` instead of a
sine and a cosine series; the row *section sin(theta-a)* is the previous event function with the
same recording callback. The crossings are those of an equally accurate, differently rounded
integration (the section tests compare against brute-force roots and the reversibility
round trips, not against bits). What is left above plain integration for the section is
heyoka's event detection (the event's Taylor coefficients and the root isolation on every
step) and one Python call per root through pybind11 (~0.5 µs); with the recording callback
(~0.8 µs per root in all) that is the floor of this design, about 0.4x. For the boxes, two
event functions and three times as many roots keep them at ~2x: below 1.5x needs roots found
without a Python call each (e.g. isolating them afterwards on the stored Taylor coefficients
of every step), which heyoka's event API does not offer. A variant of the box events with
`2 pi gamma` and `cos 2 pi h` as parameters of their own (O(1) products) measured no faster
(2.47x vs 2.28x plain at gamma 1.4, load ~8)."""


#: The box detector on event integrators against the 1.5x target (variants measured by hand,
#: December 22, before the continuous output replaced it).
_EVENTS_BOXES = """The sticking boxes on event integrators, against the target of 1.5x
(December 22, before the continuous output).
heyoka sizes each step from the norms of the Taylor coefficients of the state *and* of the
event functions: with `cos(2 pi x/W) - cos(2 pi h)` and the same in y the batches took 0.2%,
10% and 18% more steps than plain integration at gamma 0.7, 1.0, 1.4 (64 members, T = 200).
The detector now (i) scales both events by 2^-30 (a power of two: the same roots and signs),
so the event integration is the plain one bit for bit (checked at tol 1e-6 to 1e-15, gamma
0.1 to 5, closed form and quadrature); the events' series are then no longer under error
control and heyoka's roots of them lie up to 1e-9 from the roots of the trajectory's own dense
output (tol 1e-10), so each root is polished by two Newton steps on the crossed coordinate's
Taylor polynomial (agreement with bisection on the plain dense output: 6e-14,
`tests/chaos/test_sticking.py`); (ii) writes `cos(2 pi x/W) = cos A cos B - sin A sin B` and
`cos(2 pi y/W) = cos A cos B + sin A sin B` with the field's own phases `A, B = pi gamma
(x +- y)` (two products per Taylor order instead of two cosine series; `cos 2 pi h` a
parameter); (iii) keeps per root four numbers in typed arrays and the coordinate's
coefficients by one `memoryview` copy, no numpy call per root. The one product event (row
*boxes product*, tried first) has the same roots and one root isolation per step instead of
two, but a product series and both coordinates to record: it measures the same as the two
events, which stay (no corner ambiguity). Variants, one worker thread, T = 200, load ~3.4
(CPU ratios, gamma 0.7 / 1.0 / 1.4): events that never fire 1.15 / 1.14 / 1.14x plain (their
series and the per-step exclusion test); firing, callbacks that do nothing 1.21 / 1.34 /
1.34x (heyoka's root isolation and one Python call per root: 0.46, 1.0, 1.5 roots per
filament·L/U0); callbacks that only append the four numbers 1.25 / 1.39 / 1.45x; the detector
1.35 / 1.53 / 1.63x; with (i), (ii) and the section's recorder instead of (iii) 1.36 / 1.63 /
1.73x; the detector before all three 1.51 / 1.92 / 2.10x. So 1.5x is reached at gamma 0.7
(1.35 to 1.40x in the runs of that day), about at 1.0 (1.51 to 1.60x) and not at 1.4 (1.63 to
1.70x): what is left there is the Python call and the copy of each of 1.5 roots per time unit
(~0.5x above events that never fire). Below that needs roots without a Python call each:
what the boxes do now."""


#: The box rows of the last event-integrator detector (this page, 2026-12-22 morning, AMD
#: EPYC, 64 members, T = 200, tol 1e-10, interleaved x5, load 3.3), kept beside the new ones.
_EVENTS_SCALED = """| gamma | integrator | × plain (wall) | × plain (CPU) |
|---|---|---|---|
| 0.7 | boxes (scaled events, Newton-polished roots) | 1.39 | 1.39 |
| 0.7 | boxes two-event | 1.55 | 1.55 |
| 0.7 | boxes product | 1.39 | 1.39 |
| 0.7 | boxes before | 1.94 | 1.93 |
| 0.7 | boxes scalar | 3.47 | 3.46 |
| 1.0 | boxes (scaled events, Newton-polished roots) | 1.51 | 1.52 |
| 1.0 | boxes two-event | 1.87 | 1.87 |
| 1.0 | boxes product | 1.55 | 1.55 |
| 1.0 | boxes before | 2.67 | 2.68 |
| 1.0 | boxes scalar | 3.78 | 3.80 |
| 1.4 | boxes (scaled events, Newton-polished roots) | 1.69 | 1.70 |
| 1.4 | boxes two-event | 2.24 | 2.25 |
| 1.4 | boxes product | 1.67 | 1.68 |
| 1.4 | boxes before | 3.19 | 3.21 |
| 1.4 | boxes scalar | 4.12 | 4.15 |"""


#: How the continuous-output section and boxes spend their time (measured by hand, 2026-12-22).
_EVENTS_DENSE = """The section and the boxes now (December 22): no event functions. A plain
propagation keeps heyoka's continuous output (`Lanes.until_dense`: the Taylor coefficients of
every step, stored by heyoka as it goes) and the numba kernel
`chaosfil.chaos._line_crossings.line_crossings` finds the crossings of the lines `theta =
pi/4 + n pi` (theta reduced modulo 2 pi after every step), resp. `x, y = (n +- h) W`, on them
after each call, without the GIL: a bound on each step's deviation from its chord (all
coefficients are read, so no crossing is missed), one root per line on monotone steps and, on
the others, each line's roots isolated by bisection with Taylor-expansion bounds (so a graze
is resolved as two crossings down to 1e-13 of a step; the first version of the kernel, in
the previous table, sampled such steps at 33 points and missed pairs closer than 1/32 of a
step), then Newton's method safeguarded by bisection to machine precision
(`tests/chaos/test_line_crossings.py`: random cubics against their companion-matrix roots,
forward and backward, a wrapped coordinate; `tests/chaos/test_poincare.py`: brute-force
roots, grazes of 1e-6 and 1e-9, the event section; `tests/chaos/test_sticking.py`: the visits
against bisection of the box indicator on the dense output, to 1e-11). The trajectory is the
plain integration's bit for bit. Measured by hand (one thread, gamma = 1.4, 8 lanes to T =
400, interleaved x15): heyoka's continuous output costs a fixed 1.4 ms per call plus about 1
µs per batch step (storing 2.7 KB of coefficients), 0.23x plain in all at 400 time units per
call; the kernel about 14 ns per step, lane and coordinate for the deviation bound and about
0.12 µs per root. One more effect, found with the section (gamma = 1.4, 64 members to T =
1000, 2 threads, CPU time in `until_dense` summed over the threads, three alternating runs):
while the pass held the previous call's coefficient arrays (views of heyoka's buffers)
during the next propagation, that propagation took 0.70-0.75 s against 0.61 s without the
kernel; releasing them first (`del times, tcs`) brought it to 0.59-0.60 s, the kernel itself
0.05 s. With the buffers held, 200 time units per call had been the cheapest of 100, 200, 500
and 1000 for the boxes; released, 500 (`CHUNK`) is cheaper than 200 (its comment has the
numbers). Row *boxes
dense output only* is the continuous output alone; the difference to rows *section* and
*boxes* is the kernel."""


def events_vs_plain(n: int = 64, t_end: float = 1000.0, rounds: int = 9, tol: float = 1e-10) -> str:
    gammas = (0.7, 1.0, 1.4)
    runs = [_events_one(g, n, t_end, rounds, tol) for g in gammas]
    rows = "\n".join(r for lines, _ in runs for r in lines)

    def span(k: str) -> str:
        v = [ratio[k] for _, ratio in runs]
        worst = gammas[int(np.argmax(v))]
        return f"{min(v):.2f}–{max(v):.2f}x (the most at gamma = {worst})"

    worst = max(ratio[k] for _, ratio in runs for k in ("section", "boxes"))
    met = (
        "met in this run"
        if worst <= 1.5
        else "missed in this run by less than that noise"
        if worst <= 1.65
        else "not met in this run"
    )
    verdict = (
        f"Against the target of 1.5x plain integration (CPU, this run): the section "
        f"{span('section')}, the boxes {span('boxes')}; the continuous output alone "
        f"{span('boxes_dense_output_only')}. So the target is {met}."
    )
    return f"""### Event integrators vs plain integration

Machine: {_machine()} at the start of this table.

{n} members (RandomIC seed 5) to T = {t_end:g}, tol {tol:.0e}, closed form, interleaved
x{rounds} (medians). *section*: the Poincaré section `theta = pi/4 (mod pi)` as
`poincare_section` integrates it (its pass, without the post-processing): a plain
propagation with heyoka's continuous output and the crossings found on it by the numba kernel
`chaosfil.chaos._line_crossings.line_crossings` (below; the section's observer part,
which records the same way beside samples or a Lyapunov spectrum). *boxes*: the sticking-box
crossings (`sticking_times(..., definition="continuous")` without the visits'
bookkeeping), the same kernel on x and y; *boxes dense output only*: that propagation
without the kernel. Where the wall and CPU columns agree, the process had about one core
(other jobs on the machine).

{_EVENTS_HEAD}
{rows}

{verdict} The ratios of this two-thread benchmark moved by up to about ±0.15 from run to
run on this machine (December 22; e.g. the section at gamma = 1.4: 1.30, 1.42, 1.53 and 1.58
in four runs of the same code, other jobs beside some of them); what is left above plain
integration is mostly heyoka's continuous output itself (below).

The run this table replaced (2026-12-22, session 6, same code for the section and the boxes,
with the section by events beside them), CPU over plain at gamma = 0.7 / 1.0 / 1.4: the
section 1.30 / 1.39 / 1.32x, the boxes 1.34 / 1.51 / 1.43x, the section by events 1.28 / 1.45
/ 1.49x, the continuous output alone 1.06 / 1.32 / 1.31x.

Previous measurement (same sizes and load conditions, 2026-12-22 morning: the section by
events; *before* the first callbacks, *scalar* on scalar integrators, *sin(theta-a)* the
event function before it reused the field's `sin theta`, `cos theta`; the boxes with the first
continuous-output kernel, which sampled non-monotone steps at 33 points):

{_EVENTS_SECTION_EVENTS}

Previous measurement (64 members, T = 200, tol 1e-10, before the buffers):

{_EVENTS_BEFORE}

Previous measurement (same sizes, recording callback, event `sin(theta - angle)`):

{_EVENTS_RECORDER}

Previous measurement (same sizes, before the scaled box events; load 7.1):

{_EVENTS_TWO_EVENT}

Previous measurement (same sizes, the box detector on event integrators and its variants:
*two-event* unscaled cosine events recording x and y, *product* one product event,
*before* the first callbacks, *scalar* on scalar integrators; AMD EPYC, load 3.3):

{_EVENTS_SCALED}

{_EVENTS_DENSE}

{_EVENTS_PROFILE}

{_EVENTS_BOXES}
"""


def _replace_subsection(markdown: str) -> None:
    """Put ``markdown`` (which starts with its ``### `` heading) in place of the subsection of
    that heading in the engine section of docs/accuracy.md, keeping the rest of the section."""
    from benchmarks._report import DOCS

    text = (DOCS / "accuracy.md").read_text()
    begin, end = "<!-- begin engine -->", "<!-- end engine -->"
    sec = text.split(begin, 1)[1].split(end, 1)[0]
    h = markdown.lstrip().split("\n", 1)[0]
    head, rest = sec.split(h, 1)
    nxt = rest.find("\n### ")
    tail = rest[nxt:] if nxt >= 0 else "\n"
    write_section("engine", head + markdown.strip() + "\n\n" + tail.lstrip("\n"))


# --------------------------------------------------------------------- 3. Fig. 3a point
def fig3a_point(t_meas: float, n: int = 400, gamma: float = 1.0) -> str:
    sc = cf.Scene(cf.CellularFlow(gamma), ic=cf.RandomIC(n, 11), t_end=t_meas, tol=1e-8)
    kw = {"tau": 1.0, "k": 1, "div": False, "compact_mode": False, "workers": 2, "n_history": 1}
    cf.lyapunov_spectrum(sc.replace(ic=cf.RandomIC(8, 0), t_end=2.0), **kw)  # compile
    t0, c0 = time.perf_counter(), time.process_time()
    r = cf.lyapunov_spectrum(sc, **kw)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    scale = 2e4 / t_meas
    what = "in full" if scale == 1 else f"at T = {t_meas:g}, extrapolated linearly in T"
    return f"""### One Fig. 3a point

{n} ICs × T = 2e4, gamma = {gamma}, lambda_1 only (k = 1: the path `lyapunov_spectrum` takes,
no Python per tau; `benchmarks.lyapunov --fig3a` compares its forms), tol 1e-8, tau = 1,
SIMD batches of 8 on 2 threads; measured {what}: wall {wall * scale:.1f} s, CPU
{cpu * scale:.1f} s (CPU/2 = {cpu * scale / 2:.1f} s: the wall time on two otherwise idle
cores). lambda_1 = {r.mean[0]:.4f} ± {r.stderr[0]:.4f}. Before the one-engine change: 78 s at
gamma = 1
on a quiet machine (Benettin QR every tau in Python over batches of 4; this page's older
section: 2.3 min as measured, 1.8 min CPU/2).
"""


def fig3a_paths(t_meas: float = 200.0, n: int = 400, rounds: int = 3) -> str:
    """The k = 1 normalised tangent vs Benettin's QR every tau (the same engine, batches of 8),
    interleaved: what removing the Python per tau buys, under the same load."""

    sc = cf.Scene(cf.CellularFlow(1.0), ic=cf.RandomIC(n, 11), t_end=t_meas, tol=1e-8)
    kw = {"tau": 1.0, "k": 1, "div": False, "compact_mode": False, "n_history": 1}

    def run(qr: bool) -> None:
        cf.lyapunov_spectrum(sc, tangent="qr" if qr else "auto", **kw)

    tm = _interleave({"normalised": lambda: run(False), "qr": lambda: run(True)}, rounds)
    return (
        f"Same work split ({n} ICs × T = {t_meas:g}), interleaved x{rounds}: normalised "
        f"tangent {tm['normalised']['wall']:.2f} s wall / {tm['normalised']['cpu']:.2f} s "
        f"CPU, QR every tau {tm['qr']['wall']:.2f} s / {tm['qr']['cpu']:.2f} s: "
        f"**{tm['qr']['wall'] / tm['normalised']['wall']:.1f}x** (wall), "
        f"{tm['qr']['cpu'] / tm['normalised']['cpu']:.1f}x (CPU)."
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes, docs untouched")
    ap.add_argument("--fig3a-full", action="store_true", help="the full 400 x 2e4 point")
    ap.add_argument(
        "--events-only",
        action="store_true",
        help="only measurement 2; replaces its subsection of the engine section",
    )
    ap.add_argument(
        "--run-only",
        action="store_true",
        help="only measurement 1; replaces its subsection of the engine section",
    )
    a = ap.parse_args()
    if a.run_only:
        md = run_vs_paper(rounds=5 if a.quick else 15)
        print(md, flush=True)
        if not a.quick:
            _replace_subsection(md)
        return
    if a.events_only:
        md = events_vs_plain(t_end=50.0 if a.quick else 1000.0, rounds=3 if a.quick else 9)
        print(md, flush=True)
        if not a.quick:
            _replace_subsection(md)
        return
    t0 = time.perf_counter()
    parts = [
        "## One model, one engine (benchmarks/engine.py)",
        "",
        f"Machine of the full run: {_machine()} at the start (a subsection measured again "
        "alone states its own).",
        "",
        "The machine is shared with other jobs: when the load average exceeds the core "
        "count, a process gets less than two cores and wall times (and wall ratios) "
        "depend on what else runs; the CPU columns (process CPU time, all threads) are "
        "the steadier measure. Both are given.",
    ]
    parts += ["", run_vs_paper(rounds=5 if a.quick else 15)]
    print(parts[-1], flush=True)
    parts += ["", events_vs_plain(t_end=50.0 if a.quick else 1000.0, rounds=3 if a.quick else 9)]
    print(parts[-1], flush=True)
    parts += ["", fig3a_point(2e4 if a.fig3a_full else (50.0 if a.quick else 500.0))]
    print(parts[-1], flush=True)
    parts += ["", fig3a_paths(t_meas=20.0 if a.quick else 200.0)]
    print(parts[-1], flush=True)
    parts += [
        "",
        f"_total {time.perf_counter() - t0:.0f} s; load average "
        f"{os.getloadavg()[0]:.2f} when done_",
    ]
    if not a.quick:
        write_section("engine", "\n".join(parts))


if __name__ == "__main__":
    main()
